"""What the controller would have to know of the friction to keep 95 % of the uncertain
benches within 3 mm: oracle variants of the preset ``continuous`` on the 200 bench draws.

Each configuration runs the 200 draws of ``examples/bench-uncertainty-continuous.toml`` in the
reference engine's loop (the Gauss-Seidel loop of ``simulate_reference``; the first
configuration, the preset unchanged, reproduces its figures). The controller is the preset's
with up to three changes that no controller on the nominal model can make, each an upper
bound of a class of controllers:

- **friction** in the observer's prediction and in the acceleration estimate, instead of the
  nominal viscous friction b v (the residual d^ then holds the rest), and its rate
  dF_f/dt / M in the jerk feedforward A1 of (28):
  - ``plant``: the plant's own friction force at each sample (sigma0 z + sigma1 z' + sigma2 v
    of its LuGre state), what no observer can estimate better;
  - ``true``: a LuGre state in the controller, driven by the observer's velocity v^, with the
    draw's parameters (exact exponential update of z over a sample, stable for stiff
    bristles);
  - ``nominal``: the same with the ``bench`` preset's parameters, which the controller can
    know;
  - a tuple of names: the draw's values of those parameters, the preset's for the rest;
- **exact delay**: ``obs_delay`` set to the draw's board delay plus its line transport delay
  L / c in whole samples (the preset: 3 for every draw);
- **allocation**: when the position row asks more of u_N than its saturation, u_N stays at
  the saturation and u_P takes the rest of the row (the pressure reference is given up).

The last rows keep the nominal friction with the exact delay and the allocation, and speed up
the observer: what the same law reaches without knowing the friction, at the cost of valve
activity.

``perturb`` > 0 multiplies each LuGre parameter of the draw by 1 + U(-perturb, perturb) (a
generator per draw, seeded with its noise seed): how well an identification would have to
know them.

    python experiments/friction_oracle.py      # 20 configurations, about 8 min on 2 cores
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math
import multiprocessing

import numpy as np
from sweep_floor import BOUND_MM, _cases

from pneumo_fmu.model.benchplant import bench_force
from pneumo_fmu.model.config import RESULT_FIELDS, RunResult, result_dtype
from pneumo_fmu.model.control import estimation
from pneumo_fmu.model.params import BENCH_EFFECTS
from pneumo_fmu.model.reference import reference
from pneumo_fmu.studies.codec import gains_with
from pneumo_fmu.studies.commission import line_delay
from pneumo_fmu.studies.sweep_spec import case_config

LUGRE = ("F_s", "F_C", "v_s", "sigma0", "sigma1", "sigma2")  # the LuGre fields of the group

#: (label, friction, exact delay, allocation, perturb[, gain changes])
CONFIGURATIONS = (
    ("continuous (the preset)", None, False, False, 0.0),
    ("  u_P takes the position row when u_N saturates", None, False, True, 0.0),
    ("the plant's friction force, told", "plant", False, False, 0.0),
    ("  and the exact delay", "plant", True, False, 0.0),
    ("  and the exact delay and the allocation", "plant", True, True, 0.0),
    ("LuGre state with the draw's parameters", "true", False, False, 0.0),
    ("  and the exact delay", "true", True, False, 0.0),
    ("  and the allocation", "true", False, True, 0.0),
    ("  and both", "true", True, True, 0.0),
    ("  both, the draw's parameters within 10 %", "true", True, True, 0.10),
    ("  both, within 25 %", "true", True, True, 0.25),
    ("  both, within 50 %", "true", True, True, 0.50),
    ("  both, the draw's F_s, F_C, v_s, sigma0 only", ("F_s", "F_C", "v_s", "sigma0"), True,
     True, 0.0),
    ("  both, the draw's F_s, F_C, sigma0 only", ("F_s", "F_C", "sigma0"), True, True, 0.0),
    ("  both, the bench preset's parameters", "nominal", True, True, 0.0),
    ("the nominal friction, exact delay", None, True, False, 0.0),
    ("  and the allocation", None, True, True, 0.0),
    ("  and the allocation, obs_omega 140", None, True, True, 0.0, {"obs_omega": 140.0}),
    ("  and the allocation, obs_omega 200", None, True, True, 0.0, {"obs_omega": 200.0}),
    ("  and the allocation, obs_omega 250", None, True, True, 0.0, {"obs_omega": 250.0}),
)


def _lugre_params(friction, effects, perturb, seed):
    """The LuGre parameters the controller believes (the ``bench`` preset's for ``plant``,
    whose force replaces the model's)."""
    if friction in ("nominal", "plant"):
        return BENCH_EFFECTS
    names = LUGRE if friction == "true" else friction
    values = {n: getattr(effects, n) for n in names}
    if perturb:
        rng = np.random.default_rng(seed)
        values = {n: v * (1.0 + perturb * rng.uniform(-1.0, 1.0)) for n, v in values.items()}
    merged = {n: values.get(n, getattr(BENCH_EFFECTS, n)) for n in LUGRE}
    merged["F_s"] = max(merged["F_s"], merged["F_C"])  # a perturbed F_s stays a breakaway
    return BENCH_EFFECTS.replace(**merged)


def plant_friction_force(plant):
    """The bench plant's friction force at its present state [N], whatever its friction
    structure (``bench_effects.friction_model``): what the ``plant`` oracle tells."""
    x = plant.x
    return bench_force(x[1], x[12], x[2], x[3], plant.const)[0]


@contextlib.contextmanager
def _plant_friction(plant):
    """The controller's LuGre model replaced, for one run, by the plant's own force."""
    saved = estimation.lugre_step

    def told(z, v, h, *params):
        return z, plant_friction_force(plant)

    estimation.lugre_step = told
    try:
        yield
    finally:
        estimation.lugre_step = saved


def simulate(inputs, friction=None, exact_delay=False, allocate=False, perturb=0.0,
             gains=None):
    """``(config, result rows)`` of one draw under one configuration (the module docstring);
    ``gains``: changes of the preset's gains.

    The friction, the delay and the allocation are the controller's own options
    (``lugre_*``, ``obs_delay``, ``allocate`` of ControllerGains); the ``plant`` friction
    replaces its LuGre model by the plant's force.
    """
    config, _ = case_config(inputs)
    changes = dict(gains or {})
    if exact_delay:
        changes["obs_delay"] = line_delay(config)
    if allocate:
        changes["allocate"] = 1.0
    if friction is not None:
        params = _lugre_params(friction, config.plant_bench_effects(), perturb,
                               int(inputs.get("sensors.seed", 0)))
        changes.update({f"lugre_{n}": getattr(params, n) for n in LUGRE})
    config = dataclasses.replace(config, gains=gains_with(config.gains, changes))
    return config, closed_loop(config, _plant_friction if friction == "plant" else None)


def closed_loop(config, context=None):
    """The result rows of ``config`` run in the loop of ``simulate_reference``.

    ``context``: None, or a callable of the plant returning the context manager the loop
    runs in (:func:`_plant_friction`: the controller told the plant's friction force).
    """
    plant = config.make_plant()
    ctrl = config.make_controller()
    tp = config.trajectory_params()
    Ts, n = config.Ts, config.n_steps
    out = np.empty((n + 1, len(RESULT_FIELDS)))
    u = ctrl.outputs
    with contextlib.nullcontext() if context is None else context(plant):
        for k in range(n + 1):  # the loop of simulate_reference
            ref = reference((k - 1) * Ts + Ts if k else 0.0, tp)
            if k < n:
                u = ctrl.step(plant.measured, ref)
            x = plant.x
            out[k] = (k * Ts, x[0], x[1], plant.acceleration, x[2], x[3], *plant.measured,
                      x[4], *plant.air, *u, *ref)
            if k < n:
                plant.step(u[0], u[1], Ts)
    return np.ascontiguousarray(out).view(result_dtype()).ravel()


def run(inputs, *configuration):
    """``(max position error [mm], TV u_N [V/s])`` of one draw under one configuration."""
    config, data = simulate(inputs, *configuration)
    metrics = RunResult(config, data, 0.0).metrics
    error = metrics["max_pos_error_mm"]
    return (error if math.isfinite(error) else math.inf), metrics["tv_uN_V_per_s"]


def _run(args):
    inputs, configuration = args
    return run(inputs, *configuration)


def _saturation_before_peak(args):
    """Fraction of the 0.3 s before the peak error where u_N is saturated."""
    inputs, configuration = args
    _, data = simulate(inputs, *configuration)
    error = np.abs(data["y"] - data["y_d"])
    k = int(np.argmax(error))
    return float(np.mean(np.abs(data["u_N"][max(0, k - 300):k + 1]) >= 10.0 - 1e-9))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    cases = _cases()
    rows = []
    with multiprocessing.Pool(args.workers) as pool:
        for label, *configuration in CONFIGURATIONS:
            r = np.array(pool.map(_run, [(c, configuration) for c in cases]))
            within = 100 * np.mean(r[:, 0] <= BOUND_MM)
            rows.append([label.strip(), float(within)])
            print(f"{label:52s} {within:5.1f} % within {BOUND_MM:g} mm, median "
                  f"{np.median(r[:, 0]):.3f} mm, median TV u_N {np.median(r[:, 1]):4.0f} V/s",
                  flush=True)
        # the draws that fail with the plant's friction force and the exact delay
        told = CONFIGURATIONS[3][1:]
        r = np.array(pool.map(_run, [(c, told) for c in cases]))
        failing = [cases[i] for i in np.flatnonzero(r[:, 0] > BOUND_MM)]
        sat = pool.map(_saturation_before_peak, [(c, told) for c in failing])
        print(f"{len(failing)} draws fail with the plant's friction force and the exact delay; "
              f"u_N saturated over {100 * min(sat):.0f}-{100 * max(sat):.0f} % of the 0.3 s "
              "before their peak error. Of them, within the bound:")
        for label, change, configuration in (
                ("with the allocation", {}, CONFIGURATIONS[4][1:]),
                ("with lines of 0.5 m", {"bench_effects.line_L": 0.5}, told),
                ("with lines of 7 mm bore", {"bench_effects.line_d": 0.007}, told)):
            e = np.array(pool.map(_run, [({**c, **change}, configuration) for c in failing]))
            print(f"  {label:25s} {int(np.sum(e[:, 0] <= BOUND_MM)):3d} of {len(failing)}")
        # the rows on the realistic plant and the bench preset, for the nominal rows
        print("the nominal rows on the realistic plant (the preset's delay: no lines, no board "
              "delay) and the bench preset (exact delay):")
        fixed = {"scenario": "tracking", "stop_time": 8.0, "preset": "continuous"}
        for label, *configuration in CONFIGURATIONS:
            if configuration[0] is None and configuration[1] and configuration[2]:
                gains = configuration[4] if len(configuration) > 4 else {}
                cells = []
                for fidelity, delay in (("realistic", False), ("bench", True)):
                    config, data = simulate({**fixed, "fidelity": fidelity}, None, delay, True,
                                            0.0, gains)
                    m = RunResult(config, data, 0.0).metrics
                    cells.append(f"{fidelity} {m['max_pos_error_mm']:.3f} mm, TV u_N "
                                 f"{m['tv_uN_V_per_s']:.0f} V/s")
                print(f"  {label.strip():40s} " + "; ".join(cells), flush=True)
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
