"""The preset ``holding`` commissioned, on the bench without the line delay: which preset
gains and which commissioned gains meet the whole objective.

A candidate is ``(preset changes, commissioning changes)``: gains of the preset ``holding``
(they change the commissioning run, so each distinct set is commissioned anew), then what
commissioning writes on top (``delay_fraction``: the fraction of the measured delay written
as ``obs_delay``; any other name: a gain written as it is, over ``RETUNED``). Scored on:

- the bench preset at noise seeds 0-5, tracking (max, steady-state, pressure, TV) and the
  ``disturbance`` scenario (the 50 N load step, ``deflection_mm``), each commissioned on its
  own run as ``simulate --commission`` does, against ``--law twisting`` at the same seed;
- the first ``--draws`` draws of ``examples/bench-objective.toml`` as the sweep runs them
  (``case_plan``: commissioned on the undrifted plant, then run on the drifted one), in the
  reference engine; a refused identification counts as a failed case.

    python experiments/holding_objective.py --only base --draws 40     # one worker, ~5 min
    python experiments/holding_objective.py --twisting                 # the rows to beat

Commissionings are cached in ``results/holding_objective/cache.json`` (per preset changes).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from pneumo_fmu.engines.monolithic import simulate_reference
from pneumo_fmu.model.config import preset_config
from pneumo_fmu.model.metrics import OBJECTIVE_BOUNDS, within_bounds
from pneumo_fmu.model.params import effects_for
from pneumo_fmu.studies.codec import gains_with
from pneumo_fmu.studies.commission import commission_report, commissioned_gains
from pneumo_fmu.studies.sweep_cases import case_plan, drifted
from pneumo_fmu.studies.sweep_spec import expand_cases, load_spec

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "examples" / "bench-objective.toml"
CACHE = ROOT / "results" / "holding_objective" / "cache.json"
SEEDS = range(6)
ROW = ("max_pos_error_mm", "steady_pos_error_mm", "max_pressure_error_bar")
KEYS = (*ROW, "tv_uP_V_per_s", "tv_uN_V_per_s")

#: name: (changes of the preset holding's gains, changes of what commissioning writes)
CANDIDATES = {
    "base": ({}, {}),
    "half-delay": ({}, {"delay_fraction": 0.5}),
    "full-delay": ({}, {"delay_fraction": 1.0}),
    "no-delay": ({}, {"delay_fraction": 0.0}),
    "band0.7": ({"hold_band": 7e-4, "hold_release": 2e-3}, {}),
    "band1.5": ({"hold_band": 1.5e-3, "hold_release": 3e-3}, {}),
    "release1.5": ({"hold_release": 1.5e-3}, {}),
    "lp70": ({"obs_lp": 70.0, "L_p": 1.3e5}, {}),
    "omega70": ({}, {"obs_omega": 70.0}),
    "Ly50": ({}, {"L_y": 50.0}),
    "vff1": ({"obs_v_ff": 1e-3}, {}),
    "vff1.5": ({"obs_v_ff": 1.5e-3}, {}),
}


def _key(preset_changes, label):
    # the commissioning run drops the rest hold: its bands do not change it
    run = {k: v for k, v in preset_changes.items() if not k.startswith("hold_")}
    return json.dumps(run, sort_keys=True) + "|" + label


def _load_cache():
    return json.loads(CACHE.read_text()) if CACHE.exists() else {}


def _save_cache(cache):
    CACHE.parent.mkdir(parents=True, exist_ok=True)
    CACHE.write_text(json.dumps(cache, indent=1))


def bench_configs(preset, seed, **settings):
    """The tracking and disturbance configurations of ``preset`` at noise ``seed``."""
    sensors = effects_for("bench")[1].replace(seed=seed)
    return {sc: preset_config(preset, plant="bench", scenario=sc, sensors=sensors, **settings)
            for sc in ("tracking", "disturbance")}


def cases(draws):
    """``[(label, undrifted config, drift)]``: seeds 0-5 (both scenarios), then the draws."""
    out = []
    for s in SEEDS:
        for sc, cfg in bench_configs("holding", s).items():
            out.append((f"seed {s} {sc}", cfg, {}))
    for c in expand_cases(load_spec(SPEC)).cases[:draws]:
        config, _, drift = case_plan({**c.inputs, "preset": "holding"})
        out.append((f"draw {c.index}", config, drift))
    return out


def commissioning(config, preset_changes, label, cache):
    key = _key(preset_changes, label)
    if key not in cache:
        try:
            found = commission_report(config, force=True)
            cache[key] = {"F_C": found.fit.gains["lugre_F_C"], "delay": found.delay,
                          "supply": found.supply, "problems": list(found.problems)}
        except ValueError as exc:  # the stroke test did not settle
            cache[key] = {"error": str(exc)}
        _save_cache(cache)
    return cache[key]


def commissioned_config(config, found, comm_changes):
    """``config`` with the gains the candidate's commissioning writes: those of
    ``commissioned_gains``, ``delay_fraction`` x the measured delay as ``obs_delay`` when
    given, the other changes on top."""
    comm = dict(comm_changes)
    fraction = comm.pop("delay_fraction", None)
    gains = commissioned_gains(config.gains, {"lugre_F_C": found["F_C"]}, found["delay"])
    if fraction is not None and found["delay"]:
        comm["obs_delay"] = int(round(fraction * found["delay"]))
    return dataclasses.replace(config, gains=gains_with(gains, comm),
                               nominal=config.nominal.replace(p_s=found["supply"]))


def score(name, draws, cache, verbose):
    preset_changes, comm_changes = CANDIDATES[name]
    rows = {}
    for label, config, drift in cases(draws):
        if preset_changes:
            config = dataclasses.replace(config, gains=gains_with(config.gains,
                                                                  preset_changes))
        found = commissioning(config, preset_changes, label, cache)
        if "error" in found:
            rows[label] = {"refused": True, "error": found["error"]}
            continue
        run = drifted(commissioned_config(config, found, comm_changes), drift)
        m = {k: float(v) for k, v in simulate_reference(run).metrics.items()}
        m["refused"] = bool(found["problems"])
        m["delay"] = found["delay"]
        rows[label] = m
    return rows


def twisting_rows():
    out = {}
    for s in SEEDS:
        for sc, cfg in bench_configs("paper", s, law="twisting").items():
            out[f"seed {s} {sc}"] = {k: float(v) for k, v in
                                     simulate_reference(cfg).metrics.items()}
    return out


def ok(m):
    return (not m.get("refused")) and bool(within_bounds(m, OBJECTIVE_BOUNDS)["all"])


def report(name, rows, twist):
    seeds_ok, worse = 0, []
    for s in SEEDS:
        tr, di = rows[f"seed {s} tracking"], rows[f"seed {s} disturbance"]
        ttr, tdi = twist[f"seed {s} tracking"], twist[f"seed {s} disturbance"]
        bad = [k for k in ROW if tr[k] > ttr[k]]
        if di["deflection_mm"] > tdi["deflection_mm"]:
            bad.append("deflection_mm")
        if bad:
            worse.append(f"seed {s}: " + ",".join(bad))
        seeds_ok += ok(tr)
        print(f"  seed {s} " + " ".join(f"{tr[k]:8.4g}" for k in KEYS)
              + f"  defl {di['deflection_mm']:.3f} (twisting {tdi['deflection_mm']:.3f})"
              f"  delay {tr['delay']}  obj {'yes' if ok(tr) else 'no'}"
              f"{'  REFUSED' if tr['refused'] else ''}")
    draws = [m for lab, m in rows.items() if lab.startswith("draw")]
    each = {k: sum(1 for m in draws if "error" not in m
                   and within_bounds(m, {k: OBJECTIVE_BOUNDS[k]})[k]) for k in OBJECTIVE_BOUNDS}
    print(f"{name:16s} seeds {seeds_ok}/6 objective; worse than twisting: "
          f"{'; '.join(worse) or 'none'}; draws {sum(ok(m) for m in draws)}/{len(draws)} "
          f"objective (" + ", ".join(f"{k.split('_')[1]} {v}" for k, v in each.items())
          + f"; refused {sum(1 for m in draws if m.get('refused'))})", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=40)
    ap.add_argument("--only", default=None, help="comma-separated candidate names")
    ap.add_argument("--twisting", action="store_true", help="print twisting's rows")
    args = ap.parse_args(argv)
    tfile = CACHE.parent / "twisting.json"
    if not tfile.exists():
        CACHE.parent.mkdir(parents=True, exist_ok=True)
        tfile.write_text(json.dumps(twisting_rows(), indent=1))
    twist = json.loads(tfile.read_text())
    if args.twisting:
        for lab, m in twist.items():
            print(f"twisting {lab:22s} " + " ".join(f"{m[k]:8.4g}" for k in KEYS)
                  + (f" defl {m['deflection_mm']:.3f}" if "deflection_mm" in m and
                     lab.endswith("disturbance") else ""))
    cache = _load_cache()
    for name in (args.only.split(",") if args.only else ()):
        report(name, score(name, args.draws, cache, False), twist)


if __name__ == "__main__":
    main()
