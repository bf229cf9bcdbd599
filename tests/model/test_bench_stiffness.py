"""The bench plant's sub-step rule keeps RK4 stable and accurate at the corners of every
documented range: its integrator against scipy's Radau (a stiff, implicit reference) to
1e-3 relative, at each range's two ends and at the stiffest combination."""

import math
import random

import numpy as np
import pytest

from pneumo_fmu.model import benchplant
from pneumo_fmu.model.benchplant import (
    BenchConstants,
    bench_rhs,
    bench_stiffness,
    initial_state,
    integrate_segment,
)
from pneumo_fmu.model.params import (
    BENCH_EFFECT_RANGES,
    BENCH_EFFECTS,
    BenchParameters,
    RealisticEffects,
)

#: the states compared: the mechanics, the pressures, the air, the bristle, the line flows
COMPARED = ("y", "v", "p_P", "p_N", "m_air", "z", "p_sup", "m_exh", "m_P", "m_N", "p_LP",
            "p_LN", "q_LP", "q_LN")
#: the stiffest corner: the fastest bristle (sigma0 high, F_C low), the shortest and widest
#: line, the fastest spool, the largest valves
STIFFEST = {"sigma0": BENCH_EFFECT_RANGES["sigma0"][1], "F_C": BENCH_EFFECT_RANGES["F_C"][0],
            "F_s": BENCH_EFFECT_RANGES["F_s"][0], "line_L": 0.5, "line_d": 7e-3,
            "f_spool": 150.0, "gain_P": 1.15, "gain_N": 1.15, "leak_P": 2.0, "leak_N": 2.0}


def _corner(name, end):
    lo, hi, _ = BENCH_EFFECT_RANGES[name]
    value = lo if end == "low" else hi
    changes = {name: value}
    if name == "F_C" and value > BENCH_EFFECTS.F_s:
        changes["F_s"] = value
    if name == "F_s" and value < BENCH_EFFECTS.F_C:
        changes["F_C"] = value
    return BENCH_EFFECTS.replace(**changes)


CORNERS = {"stiffest": BENCH_EFFECTS.replace(**STIFFEST),
           **{f"{n} {e}": _corner(n, e) for n in BENCH_EFFECT_RANGES for e in ("low", "high")}}


def _start(c, v0):
    """Mid-stroke, moving at v0 with the bristle at its sliding deflection, chambers at
    4 and 3.5 bar."""
    x = initial_state((0.0, v0, 4e5, 3.5e5), BenchParameters(), c)
    g = c.F_C + (c.F_s - c.F_C) * math.exp(-((v0 / c.v_s) ** 2))
    x[12] = math.copysign(g / c.sigma0, v0) if c.lugre else 0.0
    return x


def _commands(seed, n=8):
    rng = random.Random(seed)
    return [(rng.uniform(-10.0, 10.0), rng.uniform(-10.0, 10.0)) for _ in range(n)]


def _compare(effects, integrate, v0=0.66, dt=1e-3, seed=0):
    """max over the compared states of max |RK4 - Radau| / max |Radau| over ``n`` periods."""
    from scipy.integrate import solve_ivp

    c = BenchConstants(BenchParameters(), RealisticEffects(), effects, f_v=150.0)
    x = _start(c, v0)
    xr = np.array(x)
    ours, ref = [], []
    for w_P, w_N in _commands(seed):
        x = integrate(x, w_P, w_N, dt, c)
        sol = solve_ivp(lambda t, s, a, b: bench_rhs(s, a, b, c), (0.0, dt), xr,
                        method="Radau", args=(w_P, w_N), rtol=1e-8,
                        atol=1e-11 * np.maximum(np.abs(xr), 1.0))
        assert sol.success, sol.message
        xr = sol.y[:, -1]
        ours.append(list(x))
        ref.append(xr.copy())
    ours, ref = np.array(ours), np.array(ref)
    idx = [benchplant.BENCH_STATE_NAMES.index(n) for n in COMPARED]
    errors = {}
    for name, i in zip(COMPARED, idx, strict=True):
        scale = np.max(np.abs(ref[:, i]))
        if scale > 0.0:
            errors[name] = float(np.max(np.abs(ours[:, i] - ref[:, i])) / scale)
    return errors


def _fixed_step(x, w_P, w_N, span, c):
    """The integrator as it was before the step rule: sub-steps of 1e-4 s whatever the
    plant (the same RK4, the number of sub-steps forced)."""
    c.substep = lambda v, s, h_max=1e-4: max(1, math.ceil(s / h_max - 1e-9))
    try:
        return benchplant.integrate_segment_python(x, w_P, w_N, span, c)
    finally:
        del c.substep


@pytest.mark.slow
@pytest.mark.parametrize("corner", list(CORNERS))
def test_the_integrator_matches_radau_at_the_corners_of_every_range(corner):
    pytest.importorskip("scipy")
    errors = _compare(CORNERS[corner], integrate_segment)
    worst = max(errors, key=errors.get)
    assert errors[worst] <= 1e-3, f"{worst}: relative error {errors[worst]:.3g}"


@pytest.mark.slow
def test_fixed_sub_steps_leave_rk4_s_stability_region_at_the_stiffest_corner():
    """What the step rule fixes: at sigma0 = 1e6, F_C = 20 N and 0.66 m/s the bristle's rate
    sigma0 |v| / F_C = 3.3e4 1/s puts |lambda| h = 3.3 beyond RK4's 2.78 at h = 1e-4 s."""
    pytest.importorskip("scipy")
    effects = BENCH_EFFECTS.replace(sigma0=1e6, F_C=20.0, F_s=60.0)
    rates = bench_stiffness(BenchParameters(), RealisticEffects(), effects)
    assert rates["bristle"] * 0.66 * 1e-4 > 2.78
    with np.errstate(all="ignore"):
        try:
            errors = _compare(effects, _fixed_step)
        except (ValueError, OverflowError):  # diverged so far that a temperature went < 0
            errors = {"diverged": math.nan}
    assert not max(errors.values()) <= 1e-3  # large, or nan once it diverged
    assert max(_compare(effects, integrate_segment).values()) <= 1e-3


def test_the_preset_keeps_the_sub_step_of_the_realistic_plant():
    c = BenchConstants(BenchParameters(), RealisticEffects(), BENCH_EFFECTS, f_v=150.0)
    assert c.h_const == 1e-4
    assert c.substep(0.0, 1e-3) == 10
    assert c.substep(0.1, 1e-3) == 10  # the preset's bristle: 1.6e6 / 42 * 0.25 m/s = 9.7e3 1/s
    # faster the bristle asks for shorter sub-steps: 1.6e6 / 42 * 0.35 m/s = 1.3e4 1/s at
    # 0.2 m/s, 1.6e6 / 42 * 0.81 m/s = 3.1e4 1/s at 0.66 m/s
    assert c.substep(0.2, 1e-3) == 14
    assert c.substep(0.66, 1e-3) == math.ceil(1e-3 * c.z_rate * (0.66 + c.v_margin)) == 32
    stiff = BenchConstants(BenchParameters(), RealisticEffects(),
                           BENCH_EFFECTS.replace(sigma0=1e6, F_C=20.0), f_v=150.0)
    assert stiff.substep(0.66, 1e-3) == math.ceil(1e-3 * 1e6 / 20.0 * (0.66 + stiff.v_margin))


def test_a_plant_too_stiff_to_integrate_is_refused_with_its_mode():
    with pytest.raises(ValueError, match=r"the bench plant's pressure mode, .* is too stiff"):
        BenchConstants(BenchParameters(C_max=1e-6), RealisticEffects(),
                       BENCH_EFFECTS.replace(line_L=0.01, line_d=1e-3), f_v=0.0)
