"""A measured floor for the whole objective on the uncertain bench: the fraction of draws an
oracle controller, one that knows the draw's plant, keeps within 3 mm AND 0.06 bar AND the
valve-activity bounds (:data:`~pneumo_fmu.model.metrics.OBJECTIVE_BOUNDS`).

Each configuration runs the first ``--draws`` draws of
``examples/bench-uncertainty-continuous.toml`` in the reference engine's loop
(:func:`friction_oracle.closed_loop`), with the plant's friction structure as drawn (LuGre)
and switched to ``stribeck`` and to ``elastoplastic`` (``bench_effects.friction_model``).
Every oracle configuration knows, of the draw's plant:

- **its friction force**, whatever its structure: the plant's force at each sample
  (:func:`friction_oracle.plant_friction_force`) replaces the controller's LuGre model, in
  the observer's prediction (as a known load) and in the acceleration estimate; its rate
  enters the jerk feedforward, low-passed at ``rate`` rad/s (0: none). ``told`` > 0
  low-passes the told force itself at that many rad/s before the controller sees it (a
  first order): the bristle force of a stiff bench changes within a sample, faster than
  the valves can answer, and cancelling it whole excites the loop. ``told`` None leaves
  the knowledge unused: the configuration keeps its own friction feedforward (an oracle
  may ignore what it knows, so those rows belong to the family too);
- **its delay**: ``obs_delay`` is the command's dead time in samples
  (:func:`~pneumo_fmu.studies.commission.line_delay`, the board's delay: 0 or 1);
- **its supply and mass** in the controller's nominal model (``nominal.p_s``, ``nominal.M``;
  the spec draws neither, so this changes nothing on its draws);
- **its valve null offsets** (``offset_P``, ``offset_N``), taken off the commands before the
  plant (one row without them);

and keeps the pressure reference (``allocate`` = 0). The tunings are the preset
``continuous``'s law and the preset ``holding``'s (the same law with the rest hold,
``hold_band`` / ``hold_release``) with other observer bandwidths (``obs_omega``), pressure
corrections (``obs_lp``) and hold bands. The per-draw best over the oracle tunings is the
floor of that family; the presets ``continuous`` and ``holding`` (obs_lp 50), told nothing,
are the first rows and are not in it.

    python experiments/objective_oracle.py --draws 60 --workers 1
    # 2700 runs, 15 configurations x 60 draws x 3 structures: 15 min 30 s with one
    # worker on the shared 2 cores (0.34 s a run)
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math
import multiprocessing
import time
from pathlib import Path

import numpy as np
from friction_oracle import LUGRE, closed_loop, plant_friction_force
from sweep_floor import _cases

from pneumo_fmu.model.config import RunResult
from pneumo_fmu.model.control import estimation
from pneumo_fmu.model.metrics import OBJECTIVE_BOUNDS, within_bounds
from pneumo_fmu.model.params import BENCH_EFFECTS
from pneumo_fmu.studies.codec import gains_with
from pneumo_fmu.studies.commission import line_delay
from pneumo_fmu.studies.sweep_spec import case_config

#: The plant's friction structures the draws run with (None: as drawn, LuGre).
STRUCTURES = (None, "stribeck", "elastoplastic")

#: The oracle's tuning common to most rows: no start-of-motion window (the told force needs
#: none).
_QUIET = {"start_window": 0.0}

#: The rest hold of the preset ``holding`` on top of :data:`_QUIET`.
_HOLD = {**_QUIET, "hold_band": 3e-4, "hold_release": 9e-4}

#: (label, oracle, input changes, gain changes, told force cut-off [rad/s] (0: unfiltered;
#: None: the friction not told, the configuration's own feedforward kept), friction-rate
#: cut-off [rad/s] (0: no rate feedforward), valve offsets told); oracle False: the
#: configuration as it is, told nothing (not in the per-draw best).
CONFIGURATIONS = (
    ("continuous (the preset, told nothing)", False, {}, {}, 0.0, 0.0, False),
    ("holding, obs_lp 50 (told nothing)", False, {"preset": "holding"}, {"obs_lp": 50.0},
     0.0, 0.0, False),
    ("oracle continuous, no window, force at 30 rad/s", True, {}, _QUIET, 30.0, 0.0, True),
    ("oracle holding, no window, force at 30 rad/s, obs_lp 50", True, {},
     {**_HOLD, "obs_lp": 50.0}, 30.0, 0.0, True),
    ("oracle holding, friction not told, obs_lp 100", True, {"preset": "holding"}, {}, None,
     0.0, True),
    ("  obs_lp 70", True, {"preset": "holding"}, {"obs_lp": 70.0}, None, 0.0, True),
    ("  obs_lp 50", True, {"preset": "holding"}, {"obs_lp": 50.0}, None, 0.0, True),
    ("  obs_lp 30", True, {"preset": "holding"}, {"obs_lp": 30.0}, None, 0.0, True),
    ("  obs_lp 70, obs_omega 60", True, {"preset": "holding"},
     {"obs_lp": 70.0, "obs_omega": 60.0}, None, 0.0, True),
    ("  obs_lp 50, obs_omega 60", True, {"preset": "holding"},
     {"obs_lp": 50.0, "obs_omega": 60.0}, None, 0.0, True),
    ("  obs_lp 70, obs_omega 100", True, {"preset": "holding"},
     {"obs_lp": 70.0, "obs_omega": 100.0}, None, 0.0, True),
    ("  obs_lp 70, hold 0.5 / 1.5 mm", True, {"preset": "holding"},
     {"obs_lp": 70.0, "hold_band": 5e-4, "hold_release": 1.5e-3}, None, 0.0, True),
    ("  obs_lp 50, valve offsets not told", True, {"preset": "holding"}, {"obs_lp": 50.0},
     None, 0.0, False),
    ("oracle holding, window kept, force at 10 rad/s, obs_lp 70", True,
     {"preset": "holding"}, {"obs_lp": 70.0}, 10.0, 0.0, True),
    ("oracle continuous, no window, force at 30 rad/s, obs_lp 70", True, {},
     {**_QUIET, "obs_lp": 70.0}, 30.0, 0.0, True),
)


def oracle_config(inputs, structure=None, changes=None, gains=None, oracle=True,
                  friction=True):
    """The :class:`SimulationConfig` of one draw under one configuration.

    Parameters
    ----------
    inputs : dict
        The draw's flat inputs (a case of the spec).
    structure : str, optional
        The plant's friction structure (``bench_effects.friction_model``; None: as drawn).
    changes : dict, optional
        Input changes (another preset or law).
    gains : dict, optional
        Gain changes on top of the oracle's.
    oracle : bool
        Give the controller the draw's delay, supply and mass and a LuGre observer (whose
        model :func:`told_plant` replaces by the plant's force), and allocate = 0;
        False: the configuration as the inputs give it.
    friction : bool
        With ``oracle``: the LuGre observer whose model the plant's force replaces; False:
        the configuration's own friction feedforward (the friction not told).
    """
    inputs = {**inputs, **(changes or {})}
    if structure is not None:
        inputs["bench_effects.friction_model"] = structure
    config, _ = case_config(inputs)
    if not oracle:
        return dataclasses.replace(config, gains=gains_with(config.gains, gains or {}))
    lugre = {f"lugre_{n}": getattr(BENCH_EFFECTS, n) for n in LUGRE} if friction else {}
    own = {"obs_delay": line_delay(config), "allocate": False, **lugre, **(gains or {})}
    nominal = config.nominal.replace(p_s=config.bench.p_s, M=config.bench.M)
    return dataclasses.replace(config, nominal=nominal, gains=gains_with(config.gains, own))


def told_plant(told=0.0, rate=estimation.FRICTION_RATE_CUTOFF, valves=True):
    """A context of :func:`friction_oracle.closed_loop`: the controller told the plant.

    The controller's LuGre model is replaced by the plant's friction force, low-passed at
    ``told`` rad/s (0: as it is; None: the friction not told, the model kept), and its rate
    in the jerk feedforward is low-passed at ``rate`` rad/s (0: no feedforward).
    ``valves``: each valve's null offset (``offset_P``, ``offset_N``) is taken off its
    command before the plant (the recorded commands, whose activity is scored, are the
    controller's).
    """

    @contextlib.contextmanager
    def context(plant):
        saved = estimation.lugre_step, estimation.FRICTION_RATE_CUTOFF
        filtered = []

        def lugre_step(z, v, h, *params):
            force = plant_friction_force(plant)
            if told and filtered:  # backward Euler of F' = told (force - F)
                wh = told * h
                force = filtered[0] + (force - filtered[0]) * wh / (1.0 + wh)
            filtered[:] = [force]
            return z, force

        lugre_told = lugre_step if told is not None else saved[0]
        if valves:
            step, c = plant.step, plant.const
            plant.step = lambda u_P, u_N, h: step(u_P - c.off_P * c.u_max,
                                                   u_N - c.off_N * c.u_max, h)
        estimation.lugre_step, estimation.FRICTION_RATE_CUTOFF = lugre_told, rate
        try:
            yield
        finally:
            estimation.lugre_step, estimation.FRICTION_RATE_CUTOFF = saved

    return context


def run(inputs, structure, oracle, changes, gains, told, rate, valves):
    """``{metric: value}`` of the bounded metrics of one draw under one configuration (a row
    of :data:`CONFIGURATIONS` without its label)."""
    config = oracle_config(inputs, structure, changes, gains, oracle, told is not None)
    data = closed_loop(config, told_plant(told, rate, valves) if oracle else None)
    metrics = RunResult(config, data, 0.0).metrics
    return {k: (v if math.isfinite(v) else math.inf)
            for k, v in ((k, metrics[k]) for k in OBJECTIVE_BOUNDS)}


def _run(args):
    return run(*args)


#: Short names of the bounds, as printed.
NAMES = {"max_pos_error_mm": "3 mm", "max_pressure_error_bar": "0.06 bar",
         "tv_uP_V_per_s": "TV u_P", "tv_uN_V_per_s": "TV u_N"}


def within(rows):
    """:func:`~pneumo_fmu.model.metrics.within_bounds` of metric rows under
    :data:`OBJECTIVE_BOUNDS`: ``{bound: bool array}`` and ``"all"``."""
    return within_bounds({k: np.array([r[k] for r in rows]) for k in OBJECTIVE_BOUNDS},
                         OBJECTIVE_BOUNDS)


def fractions(flags):
    """``{bound, "all" or "position and pressure": fraction [%]}`` of :func:`within` flags."""
    out = {k: 100 * float(np.mean(v)) for k, v in flags.items()}
    out["position and pressure"] = 100 * float(np.mean(
        flags["max_pos_error_mm"] & flags["max_pressure_error_bar"]))
    return out


def _line(label, frac):
    cells = "  ".join(f"{NAMES[k]} {frac[k]:5.1f}" for k in OBJECTIVE_BOUNDS)
    return (f"  {label:50s} {frac['all']:5.1f} %   {cells}   3 mm and 0.06 bar "
            f"{frac['position and pressure']:5.1f}")


def nearest_misses(flag_sets):
    """``(counts, alone)``: how many draws fail at least n = 0..4 bounds under every tuning
    of ``flag_sets`` (a list of :func:`within` flags), the fewest over the tunings; and, of
    the draws whose fewest is one, how many fail each bound alone."""
    failed = np.array([[~f[k] for k in OBJECTIVE_BOUNDS] for f in flag_sets])  # tuning, bound, draw
    fewest = failed.sum(axis=1).min(axis=0)
    counts = [int(np.sum(fewest == n)) for n in range(len(OBJECTIVE_BOUNDS) + 1)]
    alone = dict.fromkeys(OBJECTIVE_BOUNDS, 0)
    for d in np.flatnonzero(fewest == 1):
        tuning = int(np.argmin(failed[:, :, d].sum(axis=1)))
        alone[list(OBJECTIVE_BOUNDS)[int(np.argmax(failed[tuning, :, d]))]] += 1
    return counts, alone


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=60, help="the first N draws (default 60)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", help="write every run's metrics to this JSON file")
    args = ap.parse_args(argv)
    cases = _cases()[:args.draws]
    bounds = ", ".join(f"{k} <= {v:g}" for k, v in OBJECTIVE_BOUNDS.items())
    print(f"whole objective: {bounds}; {len(cases)} draws; fractions [%] within it, then "
          "within each bound", flush=True)
    report, runs = {}, {}
    start = time.perf_counter()
    with multiprocessing.Pool(args.workers) as pool:
        for structure in STRUCTURES:
            name = structure or "lugre"
            print(f"plant friction {name}:", flush=True)
            table, oracle_flags, single, parent = {}, [], {}, ""
            runs[name] = {}
            for label, *configuration in CONFIGURATIONS:
                rows = pool.map(_run, [(c, structure, *configuration) for c in cases])
                runs[name][label.strip()] = rows
                flags = within(rows)
                table[label.strip()] = fractions(flags)
                if configuration[0]:
                    oracle_flags.append(flags)
                    parent = parent if label.startswith(" ") else label
                    full = f"{parent}, {label.strip()}" if label.startswith(" ") else label
                    single[full] = table[label.strip()]["all"]
                print(_line(label, table[label.strip()]) +
                      f"   ({time.perf_counter() - start:.0f} s)", flush=True)
            # the per-draw best: a draw counts when one oracle tuning keeps it (each bound on
            # its own: when one tuning meets that bound)
            best = {k: np.any([f[k] for f in oracle_flags], axis=0) for k in oracle_flags[0]}
            best = fractions(best)
            best["position and pressure"] = 100 * float(np.mean(np.any(
                [f["max_pos_error_mm"] & f["max_pressure_error_bar"] for f in oracle_flags],
                axis=0)))
            table["per-draw best of the oracle tunings"] = best
            table["best single oracle tuning"] = max(single.items(), key=lambda kv: kv[1])
            print(_line("per-draw best of the oracle tunings", best), flush=True)
            print("  best single oracle tuning: {} ({:.1f} %)".format(
                *table["best single oracle tuning"]), flush=True)
            counts, alone = nearest_misses(oracle_flags)
            table["fewest bounds failed"] = counts
            table["failing one bound alone"] = alone
            print(f"  draws by the fewest bounds any oracle tuning fails (0..4): {counts}; "
                  "of those failing one, the bound: "
                  + ", ".join(f"{NAMES[k]} {n}" for k, n in alone.items()), flush=True)
            report[name] = table
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps({"draws": len(cases), "runs": runs}))
    print(json.dumps(report))


if __name__ == "__main__":
    main()
