"""Which gains commissioning should write: the whole objective over commissioned benches.

Each case is commissioned once (``commission_report(config, force=True)``: the stroke test's
supply and delay, the friction fit of the commissioning run) and the result cached; every
candidate then makes its gains from what was measured and runs the case once more in the
reference engine. A candidate's score is the fraction of cases meeting the whole objective
(``OBJECTIVE_BOUNDS``: max position error, max pressure error, TV u_P and TV u_N), over the
first ``--draws`` draws of ``examples/bench-uncertainty-continuous-commissioned.toml`` and,
reported apart, the bench preset at noise seeds 0-5.

A candidate is a way to turn the measurements into gains (``CANDIDATES``):

- ``friction``: ``lugre`` (the identified model in the observer, ``lugre_*``), ``ff`` (the
  identified F_C as the Coulomb feedforward ``obs_F_ff`` on the desired velocity), ``c`` (as
  ``obs_F_c`` on the estimated velocity, the feedforward off) or ``keep`` (the config's);
- ``delay``: ``measured`` (the stroke test's as ``obs_delay``) or ``keep``;
- the rest: gains written as they are (``allocate``, ``obs_omega``, ``L_y``, ...).

    python experiments/commission_objective.py                  # commissions, then scores
    python experiments/commission_objective.py --only current,quiet
    python experiments/commission_objective.py --structures     # + stribeck, elastoplastic

The cache (``results/commission_objective/cache.json``) holds the commissioning of each
case; delete it when the commissioning run or the fit changes.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing
from pathlib import Path

import numpy as np

from pneumo_fmu.engines.monolithic import simulate_reference
from pneumo_fmu.model.metrics import OBJECTIVE_BOUNDS, within_bounds
from pneumo_fmu.studies.codec import gains_with
from pneumo_fmu.studies.commission import commission_report, commissioned_gains
from pneumo_fmu.studies.sweep_spec import case_config, expand_cases, load_spec

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "examples" / "bench-uncertainty-continuous-commissioned.toml"
CACHE = ROOT / "results" / "commission_objective" / "cache.json"
SEEDS = range(6)
STRUCTURES = ("stribeck", "elastoplastic")
SHORT = {"max_pos_error_mm": "mm", "max_pressure_error_bar": "bar", "tv_uP_V_per_s": "uP",
         "tv_uN_V_per_s": "uN"}
KEYS = ("max_pos_error_mm", "steady_pos_error_mm", "max_pressure_error_bar", "tv_uP_V_per_s",
        "tv_uN_V_per_s")

#: name: (friction, delay, gains written as they are), or "commissioned": the gains of
#: ``commissioned_gains``, what commissioning writes now
CANDIDATES = {
    "commissioned": "commissioned",
    # what commissioning wrote before (the LuGre model, the measured delay, allocation)
    "current": ("lugre", "measured", {"allocate": 1.0, "obs_omega": 60.0, "L_y": 100.0}),
    "lugre-noalloc": ("lugre", "measured", {"allocate": 0.0, "obs_omega": 60.0, "L_y": 100.0}),
    "lugre-noalloc-keepdelay": ("lugre", "keep", {"allocate": 0.0, "obs_omega": 60.0,
                                                  "L_y": 100.0}),
    "ff": ("ff", "measured", {"allocate": 0.0}),
    "ff-keepdelay": ("ff", "keep", {"allocate": 0.0}),
    "ff-60-100": ("ff", "measured", {"allocate": 0.0, "obs_omega": 60.0, "L_y": 100.0}),
    "c-nowin": ("c", "measured", {"allocate": 0.0, "start_window": 0.0}),
    "c-nowin-d0": ("c", "keep", {"allocate": 0.0, "start_window": 0.0, "obs_delay": 0}),
    "keep": ("keep", "keep", {"allocate": 0.0}),
}
#: a screening grid around the quietest of those: the identified F_C on the estimate or as
#: the feedforward, no start-of-motion window, the preset's delay or none, and the
#: observer's bandwidth and L_y
for _fr in ("c", "ff"):
    for _d in (0, 3):
        for _w in (40.0, 60.0, 80.0):
            for _ly in (40.0, 70.0):
                CANDIDATES[f"{_fr}-nowin-d{_d}-w{_w:g}-L{_ly:g}"] = (
                    _fr, "keep", {"allocate": 0.0, "start_window": 0.0, "obs_delay": _d,
                                  "obs_omega": _w, "L_y": _ly})
#: around the best of that grid (c, no window, delay 3, 80 rad/s, L_y 40)
_BEST = {"allocate": 0.0, "start_window": 0.0, "obs_delay": 3, "obs_omega": 80.0, "L_y": 40.0}
for _name, _fr, _more in (
        ("L30", "c", {"L_y": 30.0}), ("L50", "c", {"L_y": 50.0}),
        ("w70", "c", {"obs_omega": 70.0}), ("w90", "c", {"obs_omega": 90.0}),
        ("w100-L30", "c", {"obs_omega": 100.0, "L_y": 30.0}),
        ("Fc0.8", "c*0.8", {}), ("Fc1.2", "c*1.2", {}), ("Fc1.5", "c*1.5", {}),
        ("vc0.005", "c", {"obs_v_c": 0.005}), ("vc0.02", "c", {"obs_v_c": 0.02}),
        ("d2", "c", {"obs_delay": 2}), ("d4", "c", {"obs_delay": 4}),
        ("lam40", "c", {"lambda_": 40.0, "c_sigma": 40.0}),
        ("lam80", "c", {"lambda_": 80.0, "c_sigma": 80.0}),
        ("win", "c", {"start_window": 0.25}),
        ("lp60", "c", {"obs_lp": 60.0}), ("lp150", "c", {"obs_lp": 150.0})):
    CANDIDATES[f"best-{_name}"] = (_fr, "keep", {**_BEST, **_more})
_QUIET = {k: v for k, v in _BEST.items() if k != "obs_delay"}
CANDIDATES.update({
    "best-L30-win": ("c", "keep", {**_BEST, "L_y": 30.0, "start_window": 0.25}),
    "best-L30-d4": ("c", "keep", {**_BEST, "L_y": 30.0, "obs_delay": 4}),
    "best-half": ("c", "half", _QUIET),
    "best-half-L30": ("c", "half", {**_QUIET, "L_y": 30.0}),
})
#: a longer delay holds the rest better (steady-state 0.12 mm at the whole measured delay)
#: but makes u_N busier: with a slower observer?
for _x in ("x0.75", "x1"):
    for _w in (50.0, 60.0, 70.0):
        for _ly in (30.0, 40.0):
            CANDIDATES[f"ss-{_x}-w{_w:g}-L{_ly:g}"] = ("c", _x, {**_QUIET, "obs_omega": _w,
                                                               "L_y": _ly})
for _x in ("x0.6", "x0.65", "x0.7"):
    for _w in (55.0, 60.0, 65.0):
        for _ly in (40.0, 50.0):
            CANDIDATES[f"ss-{_x}-w{_w:g}-L{_ly:g}"] = ("c", _x, {**_QUIET, "obs_omega": _w,
                                                               "L_y": _ly})


def bench_cases(draws):
    """``[(label, inputs)]``: the bench preset at seeds 0-5, then the first ``draws`` draws."""
    base = {"preset": "continuous", "fidelity": "bench", "scenario": "tracking",
            "stop_time": 8.0}
    out = [(f"seed {s}", {**base, "sensors.seed": s}) for s in SEEDS]
    cases = expand_cases(load_spec(SPEC)).cases[:draws]
    out += [(f"draw {c.index}", {k: v for k, v in c.inputs.items() if k != "commission"})
            for c in cases]
    return out


def structure_cases():
    base = {"preset": "continuous", "fidelity": "bench", "scenario": "tracking",
            "stop_time": 8.0}
    return [(f"{m} seed {s}", {**base, "bench_effects.friction_model": m, "sensors.seed": s})
            for m in STRUCTURES for s in SEEDS]


def _commission(args):
    label, inputs = args
    config, _ = case_config(inputs)
    try:
        found = commission_report(config, force=True)
    except ValueError as exc:  # the stroke test did not settle
        return label, {"error": str(exc)}
    return label, {"fit": found.fit.gains, "delay": found.delay, "supply": found.supply,
                   "problems": list(found.problems)}


def candidate_gains(config, found, candidate):
    """The gains ``candidate`` (a value of :data:`CANDIDATES`) makes from ``found``."""
    if candidate == "commissioned":  # what commission.py writes
        return commissioned_gains(config.gains, found["fit"], found["delay"])
    friction, delay, rest = candidate
    fit = found["fit"]
    changes = {}
    friction, _, scale = friction.partition("*")  # "c*0.8": 0.8 x the identified F_C
    F_C = fit["lugre_F_C"] * float(scale or 1.0)
    if friction == "lugre":
        changes.update(fit)
    elif friction == "ff":
        changes.update(obs_F_ff=F_C, obs_F_c=0.0)
    elif friction == "c":
        changes.update(obs_F_c=F_C, obs_F_ff=0.0)
    if delay == "measured" and found["delay"]:
        changes["obs_delay"] = found["delay"]
    elif delay == "half" and found["delay"]:  # half the measured response delay
        changes["obs_delay"] = int(round(found["delay"] / 2))
    elif delay.startswith("x") and found["delay"]:  # "x0.75": 0.75 x the measured delay
        changes["obs_delay"] = int(round(float(delay[1:]) * found["delay"]))
    changes.update(rest)
    return gains_with(config.gains, changes)


def _score(args):
    label, inputs, found, candidate = args
    config, _ = case_config(inputs)
    if "error" in found:
        return label, dict.fromkeys(KEYS, float("nan"))
    gains = candidate_gains(config, found, candidate)
    config = dataclasses.replace(config, gains=gains,
                                 nominal=config.nominal.replace(p_s=found["supply"]))
    m = simulate_reference(config).metrics
    return label, {k: float(m[k]) for k in KEYS}


def _load_cache():
    return json.loads(CACHE.read_text()) if CACHE.exists() else {}


def commissionings(cases, workers):
    """``{label: commissioning}`` of ``cases``, from the cache or computed (and cached)."""
    cache = _load_cache()
    todo = [(lab, inp) for lab, inp in cases if lab not in cache]
    if todo:
        with multiprocessing.Pool(workers) as pool:
            for label, found in pool.imap_unordered(_commission, todo):
                cache[label] = found
        CACHE.parent.mkdir(parents=True, exist_ok=True)
        CACHE.write_text(json.dumps(cache, indent=1))
    return {lab: cache[lab] for lab, _ in cases}


def _passes(rows):
    cols = {k: np.array([r[k] for r in rows]) for k in KEYS}
    return within_bounds(cols, OBJECTIVE_BOUNDS)


def evaluate(name, cases, found, workers):
    """Rows of every case under candidate ``name``, and the fractions it meets."""
    candidate = CANDIDATES[name]
    with multiprocessing.Pool(workers) as pool:
        rows = dict(pool.map(_score, [(lab, inp, found[lab], candidate)
                                      for lab, inp in cases]))
    return rows


def report(name, cases, rows, verbose):
    seeds = [rows[lab] for lab, _ in cases if lab.startswith("seed")]
    draws = [rows[lab] for lab, _ in cases if lab.startswith("draw")]
    other = [(lab, rows[lab]) for lab, _ in cases if not lab.startswith(("seed", "draw"))]
    line = [f"{name:28s}"]
    for title, part in (("seeds", seeds), ("draws", draws)):
        if part:
            ok = _passes(part)
            line.append(f"{title} {int(ok['all'].sum())}/{len(part)} all ("
                        + ", ".join(f"{SHORT[k]} {int(v.sum())}" for k, v in ok.items()
                                    if k != "all") + ")")
    print("  ".join(line), flush=True)
    if verbose:
        for lab, r in [(f"seed {i}", s) for i, s in enumerate(seeds)] + other:
            print(f"    {lab:24s} " + " ".join(f"{r[k]:8.4g}" for k in KEYS))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=40)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--only", default=None, help="comma-separated candidate names")
    ap.add_argument("--structures", action="store_true",
                    help="also the bench preset with the stribeck and elastoplastic friction")
    ap.add_argument("--no-draws", action="store_true", help="the bench preset seeds only")
    ap.add_argument("--json", default=None, help="write every row to this file")
    args = ap.parse_args(argv)
    workers = min(args.workers, 2)
    cases = bench_cases(0 if args.no_draws else args.draws)
    if args.structures:
        cases += structure_cases()
    found = commissionings(cases, workers)
    names = args.only.split(",") if args.only else list(CANDIDATES)
    out = {}
    for name in names:
        rows = evaluate(name, cases, found, workers)
        report(name, cases, rows, verbose=True)
        out[name] = rows
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
