"""The rest hold on the bench: does freezing the integral actions at rest stop the dwells'
stick-slip hunting, and does the preset ``holding`` meet the whole objective?

Every run is the 8 s tracking scenario in the reference engine (``simulate_reference``, the
same figures as the FMUs). The parts, each printing one line per run (max, steady-state and
pressure error, TV u_P and u_N, the peak-to-peak position error in the second half of each
dwell, and whether the whole objective ``OBJECTIVE_BOUNDS`` holds):

- ``bench``: the bench preset, noise seeds 0-5, the presets ``holding`` and ``continuous``
  and the paper's twisting;
- ``load``: a 50 N load step on the rod over [3.5 s, 5.0 s] of the high dwell (the plant's
  ``F_load``, as a master sets the plant FMU's input), its deflection: the max |y - y_d|
  over [3.5 s, 5.25 s];
- ``realistic``: the realistic plant, where ``continuous`` keeps 0.5 mm, 0.01 bar, TV 48 /
  290 V/s;
- ``friction``: the friction structures ``stribeck`` and ``elastoplastic`` of the bench
  preset;
- ``draws``: the whole-objective fraction over the first N draws of
  ``examples/bench-uncertainty-continuous.toml`` with the preset ``holding``;
- ``--commission``: every part's ``holding`` runs commissioned first
  (``pneumo_fmu.studies.commission.commissioned``; a refused identification is forced and
  counted); ``--gain NAME=V`` changes the gains of ``holding`` (on top of the commissioned
  ones with ``--commission``), and leaves the other controllers out.

    python experiments/rest_hold.py bench load realistic friction         # about 1 min
    python experiments/rest_hold.py draws --draws 40                      # about 2 min
    python experiments/rest_hold.py draws --draws 40 --commission --gain allocate=0
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing
from pathlib import Path

import numpy as np

from pneumo_fmu.engines.monolithic import simulate_reference
from pneumo_fmu.model.config import preset_config
from pneumo_fmu.model.metrics import OBJECTIVE_BOUNDS, within_bounds
from pneumo_fmu.model.params import effects_for
from pneumo_fmu.studies.codec import gains_with
from pneumo_fmu.studies.commission import CommissioningError, commissioned
from pneumo_fmu.studies.sweep_spec import case_config, expand_cases, load_spec

SPEC = Path(__file__).resolve().parent.parent / "examples" / "bench-uncertainty-continuous.toml"
#: (label, preset, settings of preset_config)
CONTROLLERS = (("holding", "holding", {}), ("continuous", "continuous", {}),
               ("twisting", "paper", {"law": "twisting"}))
#: The load step: force [N] on the rod, on and off [s], and the deflection's window [s].
LOAD = (50.0, 3.5, 5.0, (3.5, 5.25))


def dwell_peak_to_peak(result):
    """Peak-to-peak position error [mm] over the second half of each dwell of a run."""
    from pneumo_fmu.model.metrics import dwell_peak_to_peak as per_dwell

    cfg = result.config
    return per_dwell(result.data, cfg.trajectory_params().dwell_intervals(cfg.duration))


def _commissioned(config, changes):
    """``config`` commissioned (forced when refused), ``changes`` on top; and whether the
    identification was refused."""
    try:
        config, refused = commissioned(config), False
    except CommissioningError:
        config, refused = commissioned(config, force=True), True
    if changes:
        config = dataclasses.replace(config, gains=gains_with(config.gains, changes))
    return config, refused


def _step_load(t, y, v):
    return LOAD[0] if LOAD[1] <= t < LOAD[2] else 0.0


def _run(args):
    config, commission, changes, load = args
    refused = False
    if commission:
        config, refused = _commissioned(config, changes)
    elif changes:
        config = dataclasses.replace(config, gains=gains_with(config.gains, changes))
    r = simulate_reference(config, load=_step_load if load else None)
    m = dict(r.metrics)
    if load:
        t = r.data["time"]
        mask = (t >= LOAD[3][0]) & (t <= LOAD[3][1])
        m["deflection_mm"] = float(np.abs(r.data["y"] - r.data["y_d"])[mask].max() * 1e3)
    m["p2p_mm"] = max(dwell_peak_to_peak(r))
    m["objective"] = bool(within_bounds(m, OBJECTIVE_BOUNDS)["all"])
    m["refused"] = refused
    return m


def _line(label, m):
    extra = f" deflection {m['deflection_mm']:.3f} mm" if "deflection_mm" in m else ""
    return (f"{label:44s} max {m['max_pos_error_mm']:6.3f} ss {m['steady_pos_error_mm']:6.3f} "
            f"mm  {m['max_pressure_error_bar']:.4f} bar  TV {m['tv_uP_V_per_s']:6.1f} / "
            f"{m['tv_uN_V_per_s']:7.1f} V/s  dwell p2p {m['p2p_mm']:6.3f} mm"
            f"{extra}  objective {'yes' if m['objective'] else 'no'}"
            f"{'  (identification refused, forced)' if m['refused'] else ''}")


def _jobs(part, args):
    """(label, job) of a part."""
    bench_sensors = effects_for("bench")[1]
    out = []
    for label, preset, settings in CONTROLLERS:
        comm = args.commission and preset == "holding"
        if args.changes and preset != "holding":
            continue  # the gains given are the preset holding's
        tag = label + (" --commission" if comm else "")
        if part == "bench":
            for seed in range(6):
                cfg = preset_config(preset, plant="bench",
                                    sensors=bench_sensors.replace(seed=seed), **settings)
                out.append((f"{tag}, seed {seed}", (cfg, comm, args.changes, False)))
        elif part == "load":
            cfg = preset_config(preset, plant="bench", **settings)
            out.append((f"{tag}, 50 N step", (cfg, comm, args.changes, True)))
        elif part == "realistic":
            cfg = preset_config(preset, plant="realistic", **settings)
            out.append((f"{tag}, realistic plant", (cfg, comm, args.changes, False)))
        elif part == "friction":
            for model in ("stribeck", "elastoplastic"):
                cfg = preset_config(preset, plant="bench", **settings)
                cfg = dataclasses.replace(cfg, bench_effects=cfg.plant_bench_effects().replace(
                    friction_model=model))
                out.append((f"{tag}, friction {model}", (cfg, comm, args.changes, False)))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("parts", nargs="+", choices=("bench", "load", "realistic", "friction",
                                                 "draws"))
    ap.add_argument("--draws", type=int, default=40, help="first N draws of the spec")
    ap.add_argument("--preset", default="holding", help="the draws' preset (default holding)")
    ap.add_argument("--commission", action="store_true")
    ap.add_argument("--gain", action="append", default=[], metavar="NAME=V",
                    help="a gain of the preset holding (on top of the commissioned ones with "
                    "--commission); the other controllers are then left out")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    args.changes = {n.strip(): float(v) for n, _, v in (g.partition("=") for g in args.gain)}
    with multiprocessing.Pool(args.workers) as pool:
        for part in args.parts:
            if part == "draws":
                cases = expand_cases(load_spec(SPEC)).cases[:args.draws]
                jobs = [(case_config({**c.inputs, "preset": args.preset})[0], args.commission,
                         args.changes, False) for c in cases]
                rows = pool.map(_run, jobs)
                keys = ("max_pos_error_mm", "max_pressure_error_bar", "tv_uP_V_per_s",
                        "tv_uN_V_per_s")
                each = {k: np.mean([within_bounds(r, {k: OBJECTIVE_BOUNDS[k]})[k]
                                    for r in rows]) for k in keys}
                passed = sum(r["objective"] for r in rows)
                print(f"{args.preset}{' --commission' if args.commission else ''}"
                      f"{' ' + str(args.changes) if args.changes else ''}, first "
                      f"{len(rows)} draws: whole objective {100 * passed / len(rows):.1f} %"
                      f" ({passed} of {len(rows)}); each bound: "
                      + ", ".join(f"{k} {100 * v:.1f} %" for k, v in each.items())
                      + f"; refused identifications {sum(r['refused'] for r in rows)}; "
                      f"median dwell p2p {np.median([r['p2p_mm'] for r in rows]):.3f} mm",
                      flush=True)
                continue
            labelled = _jobs(part, args)
            for (label, _), m in zip(labelled, pool.map(_run, [j for _, j in labelled]),
                                     strict=True):
                print(_line(label, m), flush=True)
    return 0


if __name__ == "__main__":
    main()
