"""What limits the bench-uncertainty sweep: per-draw best over many controllers, and where
the draws that none of them keeps within 3 mm lie.

Each configuration runs the 200 draws of ``examples/bench-uncertainty-continuous.toml`` in
the reference engine (``simulate_reference`` on ``case_config`` of each case, the same
figures as the FMU sweep). A configuration is a change of the case's inputs (another preset
or law) and of its gains. The per-draw best over all of them is an upper bound on what any
one of them, or any switch between them, keeps within the bound: a measured floor of this
family of controllers, whatever the valve activity (the TV bounds are ignored here).

Each draw's presliding mode is the rod's mass on the LuGre bristles:
f_n = sqrt(sigma0 / M) / (2 pi), zeta = (sigma1 + sigma2) / (2 sqrt(sigma0 M)).

    python experiments/sweep_floor.py              # 30 configurations, about 6 min on 2 cores
    python experiments/sweep_floor.py --quick      # the preset alone
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import multiprocessing
from pathlib import Path

import numpy as np

from pneumo_fmu.engines.monolithic import simulate_reference
from pneumo_fmu.model.params import BENCH_EFFECT_GROUPS, BENCH_EFFECTS, BenchParameters
from pneumo_fmu.studies.codec import gains_with
from pneumo_fmu.studies.sweep_spec import case_config, expand_cases, load_spec

SPEC = Path(__file__).resolve().parent.parent / "examples" / "bench-uncertainty-continuous.toml"
BOUND_MM = 3.0

#: (label, input changes, gain changes)
CONFIGURATIONS = (
    ("continuous (the preset)", {}, {}),
    ("  without its start-of-motion window", {}, {"start_window": 0.0}),
    ("  without its input delay (L_y 100, window at 130 rad/s)", {},
     {"obs_delay": 0, "L_y": 100.0, "obs_omega_start": 130.0}),
    ("  without either (L_y 100)", {}, {"obs_delay": 0, "L_y": 100.0, "start_window": 0.0}),
    ("  obs_delay 2", {}, {"obs_delay": 2}),
    ("  obs_delay 4", {}, {"obs_delay": 4}),
    ("  obs_delay 5", {}, {"obs_delay": 5}),
    ("  obs_delay 8", {}, {"obs_delay": 8}),
    ("  window 0.3 s, 135 rad/s, L_y 300", {}, {"start_window": 0.3, "obs_omega_start": 135.0,
                                                "L_y_start": 300.0}),
    ("  obs_reset 1", {}, {"obs_reset": 1.0}),
    ("  obs_reset 1, obs_F_ff 35", {}, {"obs_reset": 1.0, "obs_F_ff": 35.0}),
    ("  obs_F_ff 50", {}, {"obs_F_ff": 50.0}),
    ("  obs_F_ff 70", {}, {"obs_F_ff": 70.0}),
    ("  obs_omega 110", {}, {"obs_omega": 110.0}),
    ("  obs_omega 130", {}, {"obs_omega": 130.0}),
    ("  obs_omega 150", {}, {"obs_omega": 150.0}),
    ("  obs_omega 200", {}, {"obs_omega": 200.0}),
    ("  obs_omega 200, no window", {}, {"obs_omega": 200.0, "start_window": 0.0}),
    ("  obs_omega 300", {}, {"obs_omega": 300.0}),
    ("  L_y 50", {}, {"L_y": 50.0}),
    ("  L_y 300", {}, {"L_y": 300.0}),
    ("  obs_omega 200, L_y 1000", {}, {"obs_omega": 200.0, "L_y": 1000.0}),
    ("  lambda = c_sigma 40", {}, {"lambda_": 40.0, "c_sigma": 40.0}),
    ("  lambda = c_sigma 90", {}, {"lambda_": 90.0, "c_sigma": 90.0}),
    ("  lambda = c_sigma 120, obs_omega 200", {}, {"lambda_": 120.0, "c_sigma": 120.0,
                                                   "obs_omega": 200.0}),
    ("  obs_omega 130, obs_reset 1, obs_F_ff 50", {}, {"obs_omega": 130.0, "obs_reset": 1.0,
                                                       "obs_F_ff": 50.0}),
    ("  obs_omega 150, L_y 300, obs_reset 1", {}, {"obs_omega": 150.0, "L_y": 300.0,
                                                   "obs_reset": 1.0}),
    ("paper: twisting", {"preset": "paper", "law": "twisting"}, {}),
    ("paper: prescribed", {"preset": "paper", "law": "prescribed"}, {}),
    ("low-chattering", {"preset": "low-chattering", "law": "twisting"}, {}),
)


#: Groups of bench effects returned to the ``bench`` preset's values for the draws none keeps:
#: unions of :data:`~pneumo_fmu.model.params.BENCH_EFFECT_GROUPS` (the lines with their wall
#: exchange, the valves with their spools).
GROUPS = {"lines": ("lines", "thermal"), "friction": ("friction",), "valves": ("spool", "valves")}


def _restored(inputs, groups):
    """The case's inputs with the effects of ``groups`` at the bench preset's values."""
    out = dict(inputs)
    for group in groups:
        for name in (n for g in GROUPS[group] for n in BENCH_EFFECT_GROUPS[g]):
            out[f"bench_effects.{name}"] = getattr(BENCH_EFFECTS, name)
    return out


def _cases():
    return [c.inputs for c in expand_cases(load_spec(SPEC)).cases]


def _max_error(args):
    inputs, changes, gains = args
    config, _ = case_config({**inputs, **changes})
    if gains:
        config = dataclasses.replace(config, gains=gains_with(config.gains, gains))
    error = simulate_reference(config).metrics["max_pos_error_mm"]
    return error if math.isfinite(error) else math.inf


def presliding_mode(inputs, mass):
    """``(f_n [Hz], zeta [-])`` of the rod on its LuGre bristles."""
    s0 = inputs["bench_effects.sigma0"]
    damping = inputs["bench_effects.sigma1"] + inputs["bench_effects.sigma2"]
    return math.sqrt(s0 / mass) / (2 * math.pi), damping / (2 * math.sqrt(s0 * mass))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the preset alone")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    cases = _cases()
    configs = CONFIGURATIONS[:1] if args.quick else CONFIGURATIONS
    errors = []
    with multiprocessing.Pool(args.workers) as pool:
        for label, changes, gains in configs:
            e = np.array(pool.map(_max_error, [(c, changes, gains) for c in cases]))
            errors.append(e)
            print(f"{label:45s} {100 * np.mean(e <= BOUND_MM):5.1f} % within {BOUND_MM:g} mm",
                  flush=True)
    errors = np.array(errors)
    best = errors.min(axis=0)
    print(f"per-draw best of {len(configs)} configurations: "
          f"{100 * np.mean(best <= BOUND_MM):.1f} % within {BOUND_MM:g} mm; "
          f"{int(np.sum(best > BOUND_MM))} draws none keeps within it")
    mass = BenchParameters().M
    line = np.array([c["bench_effects.line_L"] for c in cases])
    mode = np.array([presliding_mode(c, mass) for c in cases])
    light = (mode[:, 0] >= 10.0) & (mode[:, 1] < 0.15)
    preset = errors[0] <= BOUND_MM
    print("the preset, by line length and presliding mode (light: f_n >= 10 Hz, zeta < 0.15):")
    for name, m in (("lines < 2 m, mode not light", (line < 2) & ~light),
                    ("lines < 2 m, light mode", (line < 2) & light),
                    ("lines >= 2 m, mode not light", (line >= 2) & ~light),
                    ("lines >= 2 m, light mode", (line >= 2) & light)):
        print(f"  {name:30s} {int(m.sum()):4d} draws  {100 * np.mean(preset[m]):5.1f} % within")
    out = best > BOUND_MM
    if out.any():
        print(f"draws none keeps within {BOUND_MM:g} mm: lines {line[out].min():.2f}-"
              f"{line[out].max():.2f} m long (range 0.5-3.0 m), "
              f"{int(np.sum(light[out]))} of {int(out.sum())} with a light presliding mode")
        print("those draws under the preset, with effects returned to the bench preset's values:")
        with multiprocessing.Pool(args.workers) as pool:
            for groups in (("lines",), ("friction",), ("valves",), ("lines", "friction")):
                jobs = [(_restored(cases[i], groups), {}, {}) for i in np.flatnonzero(out)]
                e = np.array(pool.map(_max_error, jobs))
                print(f"  {' and '.join(groups):20s} {int(np.sum(e <= BOUND_MM)):3d} of "
                      f"{int(out.sum())} within {BOUND_MM:g} mm")
    print(json.dumps({"labels": [c[0].strip() for c in configs],
                      "within_percent": [float(100 * np.mean(e <= BOUND_MM)) for e in errors],
                      "best_within_percent": float(100 * np.mean(best <= BOUND_MM))}))


if __name__ == "__main__":
    main()
