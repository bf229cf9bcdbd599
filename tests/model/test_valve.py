import math

import numpy as np
import pytest

from pneumo_fmu.model.params import RHO0, BenchParameters
from pneumo_fmu.model.valve import fit_affine_model, fit_report, iso6358_flow, valve_flow

BENCH = BenchParameters()


def test_choked_flow_is_the_iso_formula():
    q = iso6358_flow(2.5e-8, 7e5, 1e5, 0.3, 293.15)
    assert q == pytest.approx(2.5e-8 * 7e5 * RHO0)


def test_flow_reverses_and_vanishes_at_equal_pressures():
    assert iso6358_flow(1e-8, 3e5, 3e5, 0.3, 293.15) == 0.0
    assert iso6358_flow(1e-8, 2e5, 5e5, 0.3, 293.15) == pytest.approx(
        -iso6358_flow(1e-8, 5e5, 2e5, 0.3, 293.15)
    )


@pytest.mark.parametrize("ratio", [0.3, 0.999, 1.0])
def test_flow_is_continuous_in_pressure(ratio):
    p1 = 6e5
    eps = 1e-9 * p1
    lo = iso6358_flow(1e-8, p1, ratio * p1 - eps, 0.3, 293.15)
    hi = iso6358_flow(1e-8, p1, ratio * p1 + eps, 0.3, 293.15)
    assert abs(hi - lo) < 1e-9 * 1e-8 * p1 * RHO0 * 1e3


def test_valve_input_saturates_at_10_volts():
    assert valve_flow(25.0, 3e5, BENCH) == valve_flow(10.0, 3e5, BENCH)
    assert valve_flow(-99.0, 3e5, BENCH) == valve_flow(-10.0, 3e5, BENCH)


def test_null_leakage_balances_inside_the_supply_range():
    # at u = 0 both paths leak: the chamber settles strictly between p_atm and p_s
    p = np.linspace(1.1e5, 6.9e5, 400)
    q = np.array([valve_flow(0.0, pi, BENCH) for pi in p])
    assert q[0] > 0 > q[-1]
    assert np.max(np.abs(q)) < 0.03 * BENCH.C_max * BENCH.p_s * RHO0


def test_flow_is_affine_in_u_for_each_sign():
    for p in (1.5e5, 3e5, 5e5, 6.5e5):
        q0 = valve_flow(0.0, p, BENCH)
        for sign in (1, -1):
            slope = valve_flow(sign * 5.0, p, BENCH) - q0
            assert valve_flow(sign * 10.0, p, BENCH) - q0 == pytest.approx(2 * slope, rel=1e-12)


def test_fit_degree_is_the_lowest_meeting_the_error_target():
    rows = {r["degree"]: r for r in fit_report(degrees=range(3, 7))}
    # RMS error target 0.5 % of the choked full-open flow: degree 4 misses it, 5 meets it
    assert rows[4]["rms_rel"] > 0.005
    assert rows[5]["rms_rel"] < 0.005
    assert rows[5]["max_rel"] < 0.025
    # and higher degrees buy little (the characteristic has square-root ends)
    assert rows[6]["rms_rel"] > 0.8 * rows[5]["rms_rel"]


def test_fitted_psi_is_positive_and_close_over_the_operating_range():
    model = fit_affine_model(BENCH)
    assert model.degree == 5
    q_ref = BENCH.C_max * BENCH.p_s * RHO0
    for p in np.linspace(1.5e5, 6.0e5, 50):
        for positive in (True, False):
            assert model.psi(p, positive) > model.psi_floor
        for u in (-10.0, -3.0, 0.0, 4.0, 10.0):
            assert abs(model.flow(u, p) - valve_flow(u, p, BENCH)) < 0.025 * q_ref


def test_fit_rejects_bad_degree():
    with pytest.raises(ValueError, match=r"degree = 0 .*\[1, 12\]"):
        fit_affine_model(BENCH, degree=0)


def test_affine_flow_never_pushes_out_of_the_supply_range():
    model = fit_affine_model(BENCH)
    assert model.flow(10.0, 7.2e5) <= 0.0
    assert model.flow(-10.0, 0.9e5) >= 0.0
    assert math.isfinite(model.flow(10.0, 50e5))
