"""The controller's LuGre state settles on the plant's friction."""

import math

import pytest

from pneumo_fmu.model import control
from pneumo_fmu.model.benchplant import BenchConstants, bench_force
from pneumo_fmu.model.params import (
    BENCH_EFFECT_RANGES,
    BENCH_EFFECTS,
    BenchParameters,
    RealisticEffects,
)

#: the stiffest bristles a bench may have: the top of the sigma0 range, a pre-sliding
#: F_s / sigma0 = 90 N / 6e6 N/m = 15 um, near the 10 um floor of PRESLIDING_RANGE
STIFF = BENCH_EFFECT_RANGES["sigma0"][1]


@pytest.mark.parametrize("v", [-0.2, -0.01, 0.003, 0.05])
def test_the_lugre_state_settles_on_the_plants_friction_with_stiff_bristles(v):
    params = BENCH_EFFECTS.replace(sigma0=STIFF)
    const = BenchConstants(BenchParameters(), RealisticEffects(), params)
    z = 0.0
    for _ in range(2000):  # 2 s at 1 ms: h sigma0 |v| / g > 2 at -0.2, 0.05 m/s (Euler diverges)
        z, force = control.lugre_step(z, v, 1e-3, params.F_C, params.F_s, params.v_s,
                                      params.sigma0, params.sigma1, params.sigma2)
    # the controller's model has no pressure: compare at atmospheric pressure in both chambers
    f_plant, dz = bench_force(v, z, const.p_atm, const.p_atm, const)
    assert abs(dz) < 1e-12
    assert force == pytest.approx(f_plant, rel=1e-9)
    g = params.F_C + (params.F_s - params.F_C) * math.exp(-((v / params.v_s) ** 2))
    assert force == pytest.approx(math.copysign(g, v) + params.sigma2 * v, rel=1e-9)


def test_the_lugre_force_rate_is_low_passed_before_the_feedforward():
    from pneumo_fmu.model.control.estimation import FRICTION_RATE_CUTOFF, ModelObserver
    from pneumo_fmu.model.params import ControllerGains

    gains = ControllerGains(lugre_sigma0=5e5, lugre_sigma1=50.0)
    obs = ModelObserver(gains)
    cm = control.ControllerModel()
    h = 1e-3
    meas = (0.0, 0.0, 3e5, 3e5)
    obs.observe(meas, h, 0.0, False, False, (0.0, 0.0), cm)
    before = obs.F_fr
    obs.x_obs[1] = 0.05  # the estimated velocity jumps: the force steps within one sample
    obs.observe(meas, h, 0.0, False, False, (0.0, 0.0), cm)
    raw = (obs.F_fr - before) / h
    wh = FRICTION_RATE_CUTOFF * h
    assert obs.dF_fr == pytest.approx(raw * wh / (1.0 + wh), rel=1e-12)
    assert abs(obs.dF_fr) < abs(raw)
    state = obs.get_state()
    assert state["dF_fr"] == obs.dF_fr  # the filter's state is saved and restored
