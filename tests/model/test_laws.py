"""Beyond the paper: super-twisting, implicit laws, equivalent control, Levant's
differentiator, and the chattering-free configuration on the realistic plant."""

import math

import numpy as np
import pytest
from conftest import rerun_from_saved_state

from pneumo_fmu.engines.monolithic import simulate_reference
from pneumo_fmu.fmi.interface import build_controller, start_values
from pneumo_fmu.model.config import SimulationConfig, preset_config
from pneumo_fmu.model.control import (
    LEVANT_LAMBDAS,
    SlidingModeController,
    implicit_prescribed_convergence,
    implicit_pressure_law,
    implicit_super_twisting,
    implicit_twisting,
    levant_differentiator,
    prescribed_convergence,
    pressure_law,
    super_twisting,
    super_twisting_gains,
    twisting,
)
from pneumo_fmu.model.params import BenchParameters, ControllerGains, RealisticEffects
from pneumo_fmu.model.reference import reference

H = 1e-3


def _chattering_free(**changes):
    return preset_config("low-chattering", **changes)


# -- pure laws on the sampled models of their derivations ------------------------------------

def _integrator(law, s0, n=200, d=0.0):
    """s(k+1) = s(k) + h (d + w(k)): the sampled model of (30) after the feedback."""
    s, out = s0, []
    for _ in range(n):
        s = s + H * (d + law(s))
        out.append(s)
    return np.array(out)


def _double_integrator(law, s0, sd0, n=200, d=0.0):
    """Backward-Euler model (I6) of s1'' = d + w."""
    s, sd, out = s0, sd0, []
    for _ in range(n):
        w = law(s, sd)
        sd = sd + H * (w + d)
        s = s + H * sd
        out.append((s, sd, w))
    return np.array(out)


def test_implicit_pressure_law_is_the_projection_and_reaches_zero_exactly():
    assert implicit_pressure_law(50.0, 1e5, 1e5, H) == pytest.approx(-5e4)  # interior
    assert implicit_pressure_law(500.0, 1e5, 1e5, H) == pressure_law(500.0, 1e5, 1e5)
    implicit = _integrator(lambda s: implicit_pressure_law(s, 1e5, 1e5, H), 2050.0)
    explicit = _integrator(lambda s: pressure_law(s, 1e5, 1e5), 2050.0)
    assert np.all(implicit[20:] == 0.0)
    assert np.abs(explicit[20:]).min() >= 50.0
    assert np.mean(np.diff(np.sign(explicit[20:])) != 0) > 0.9


def test_implicit_super_twisting_reaches_zero_exactly_where_the_explicit_one_chatters():
    k1, k2 = super_twisting_gains(1e5)
    z = [0.0]

    def implicit(s):
        w, z[0], s_pred = implicit_super_twisting(s, z[0], k1, k2, H)
        assert s + H * w == pytest.approx(s_pred, abs=1e-9)  # the prediction of (I3)
        return w

    def explicit(s):
        w, z[0] = super_twisting(s, z[0], k1, k2, H)
        return w

    s_imp = _integrator(implicit, 500.0, 400)
    z[0] = 0.0
    s_exp = _integrator(explicit, 500.0, 400)
    assert np.all(s_imp[300:] == 0.0)
    assert np.abs(s_exp[300:]).max() > 1e-3


def test_implicit_twisting_reaches_the_origin_and_a_fixed_point_under_a_constant_drift():
    law = lambda s, sd: implicit_twisting(s, sd, 40.0, 150.0, H)  # noqa: E731
    free = _double_integrator(law, 2e-3, -0.05)
    assert np.all(np.abs(free[40:, :2]) < 1e-100)  # s1 = s1' = 0 to rounding
    assert np.all(free[-10:, 0] == 0.0)
    drift = _double_integrator(law, 2e-3, -0.05, d=5.0)
    # the fixed point of the derivation: s1 = h^2 d, s1' = 0, v1 = -d (no switching)
    np.testing.assert_allclose(drift[60:, 0], H * H * 5.0, rtol=1e-9)
    np.testing.assert_allclose(drift[60:, 2], -5.0, rtol=1e-12)
    assert np.abs(drift[60:, 1]).max() < 1e-15
    explicit = _double_integrator(lambda s, sd: twisting(s, sd, 40.0, 150.0), 2e-3, -0.05)
    assert np.abs(explicit[40:, 0]).min() > 0
    assert np.mean(np.diff(np.sign(explicit[40:, 2])) != 0) > 0.2


def test_implicit_prescribed_law_lands_on_the_curve_and_vanishes_to_rounding():
    law = lambda s, sd: implicit_prescribed_convergence(s, sd, 120.0, 10.0, H)  # noqa: E731
    traj = _double_integrator(law, 2e-3, -0.05, n=120)
    interior = np.abs(traj[:, 2]) < 120.0
    k = int(np.argmax(interior))
    # from the first interior sample on, s1' = g(s1) on the discrete curve (I9)
    s, sd = traj[k:-1, 0], traj[k:-1, 1]
    np.testing.assert_allclose(sd, -10.0 * np.sqrt(np.abs(s)) * np.sign(s), rtol=0, atol=1e-9)
    assert np.abs(traj[-20:, 0]).max() < 1e-20
    explicit = _double_integrator(lambda s, sd: prescribed_convergence(s, sd, 120.0, 10.0),
                                  2e-3, -0.05, n=120)
    assert np.abs(explicit[-20:, 0]).max() > 1e-5
    assert np.mean(np.diff(np.sign(explicit[-20:, 2])) != 0) > 0.2


@pytest.mark.parametrize(("s1", "s1_dot"), [(1e-3, 0.5), (-2e-4, 0.02), (0.0, 0.0),
                                             (3e-7, -1e-4), (-0.2, -3.0)])
def test_implicit_twisting_solves_its_inclusion(s1, s1_dot):
    lm, lM = 40.0, 150.0
    w = implicit_twisting(s1, s1_dot, lm, lM, H)
    r1, r2 = (lM + lm) / 2, (lM - lm) / 2
    lo = hi = w
    for x, c in ((s1 + H * s1_dot + H * H * w, r1), (s1_dot + H * w, r2)):
        tol = 1e-12 * (abs(s1) + abs(s1_dot) + 1e-30)
        if abs(x) <= tol:
            lo, hi = lo - c, hi + c
        else:
            lo, hi = lo + c * np.sign(x), hi + c * np.sign(x)
    assert lo <= 1e-9 and hi >= -1e-9


def test_super_twisting_gains_satisfy_levants_condition():
    k1, k2 = super_twisting_gains(2e5, margin=1.5)
    assert k2 > 2e5 and k1**2 >= 4 * 2e5 * (k2 + 2e5) / (k2 - 2e5) * (1 - 1e-12)
    with pytest.raises(ValueError, match="parameter st_margin = 1.0"):
        super_twisting_gains(1e5, margin=1.0)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_levant_differentiator_keeps_its_discrete_accuracy_on_polynomials(n):
    """Started exact on a polynomial of degree n, (D1) stays within its discrete accuracy
    O(L h^(n+1-i)) (the Taylor terms are exact; only the sign term, fed by rounding, acts)."""
    coef = [0.3, -1.2, 2.0, 0.7][: n + 1]
    f = np.polynomial.Polynomial(coef)
    L = 50.0
    z = [f.deriv(i)(0.0) for i in range(n + 1)]
    for k in range(500):
        z = levant_differentiator(z, f(k * H), L, H)
    t = 500 * H
    for i in range(n + 1):
        assert abs(z[i] - f.deriv(i)(t)) <= 20 * L * H ** (n + 1 - i)
    assert len(LEVANT_LAMBDAS[n]) == n + 1


def test_levant_differentiator_converges_on_a_sine():
    z = [0.0, 0.0, 0.0]
    err = []
    for k in range(4000):
        t = k * H
        err.append(z[1] - 2 * math.pi * math.cos(2 * math.pi * t))
        z = levant_differentiator(z, math.sin(2 * math.pi * t), 300.0, H)
    assert max(abs(e) for e in err[2000:]) < 0.05 * 2 * math.pi


# -- the ideal plant: exact sliding set of the implicit laws ------------------------------

def _ideal(law, pressure, disc, Ts=1e-3):
    cfg = SimulationConfig(law=law, plant="ideal", accel="model", pressure_law=pressure,
                           equivalent_control=True, discretization=disc, stop_time=2.0, Ts=Ts)
    d = simulate_reference(cfg).data
    return d[d["time"] > 0.5]


@pytest.mark.parametrize("law", ["twisting", "prescribed"])
@pytest.mark.parametrize("pressure", ["smc", "super-twisting"])
def test_implicit_laws_reach_the_discrete_sliding_set_on_the_ideal_plant(law, pressure):
    imp, exp = _ideal(law, pressure, "implicit"), _ideal(law, pressure, "explicit")
    g = ControllerGains()
    # every sample of the sliding phase is interior: the set-valued sign is resolved inside
    # (-1, 1), so the predicted sliding variables at the next sample are exactly 0 (pressure,
    # and s1 or s1' for twisting) or on the prescribed curve: no switching at all
    for row in imp:
        s1, s1d, s2 = float(row["s1"]), float(row["s1_dot"]), float(row["s2"])
        assert abs(s2) < H * (g.C1 + g.k1)
        w1 = (implicit_twisting(s1, s1d, g.lambda_m, g.lambda_M, H) if law == "twisting"
              else implicit_prescribed_convergence(s1, s1d, g.alpha, g.k, H))
        assert abs(w1) < (g.lambda_m if law == "twisting" else g.alpha)
    assert np.abs(np.diff(imp["u_N"])).sum() < 1e-2 * np.abs(np.diff(exp["u_N"])).sum()
    # what is left is the sampled model's one-step error: |s1| = O(Ts^3), |s2| = O(Ts^2),
    # against the explicit law's quasi-sliding |s1| = O(Ts^2) with sign switching
    assert np.abs(imp["s1"]).max() < 1e-3 * np.abs(exp["s1"]).max()
    assert np.abs(imp["s2"]).max() < 1e-2 * np.abs(exp["s2"]).max() or pressure != "smc"
    assert np.mean(np.diff(np.sign(exp["s1"])) != 0) > 0.2
    half = _ideal(law, pressure, "implicit", Ts=5e-4)
    slope1 = math.log2(np.abs(imp["s1"]).max() / np.abs(half["s1"]).max())
    slope2 = math.log2(np.abs(imp["s2"]).max() / np.abs(half["s2"]).max())
    assert slope1 > 2.6 and slope2 > 1.6


# -- the realistic plant: chattering-free, accurate, robust --------------------------------

@pytest.fixture(scope="module")
def paper_twisting():
    return simulate_reference(SimulationConfig()).metrics


def test_chattering_free_configuration_divides_the_total_variation_by_five(paper_twisting):
    m = simulate_reference(_chattering_free()).metrics
    assert m["tv_uP_V_per_s"] * 5 <= paper_twisting["tv_uP_V_per_s"]
    assert m["tv_uN_V_per_s"] * 5 <= paper_twisting["tv_uN_V_per_s"]
    assert m["max_pos_error_mm"] <= 1.0 and m["max_pressure_error_bar"] <= 0.03


@pytest.mark.slow
@pytest.mark.parametrize(
    "plant", [{"bench": BenchParameters(M=12.0)}, {"bench": BenchParameters(M=25.0)},
              {"effects": RealisticEffects(F_c=60.0)}], ids=["M=12kg", "M=25kg", "F_c=60N"])
def test_chattering_free_configuration_is_robust(plant):
    config = _chattering_free(**plant)
    assert config.nominal.M == 17.0  # the controller keeps its nominal model
    m = simulate_reference(config).metrics
    assert m["max_pos_error_mm"] <= 1.0 and m["max_pressure_error_bar"] <= 0.03


# -- state, options, FMU ------------------------------------------------------------------

def test_controller_state_holds_the_new_internal_states():
    cfg = _chattering_free(discretization="implicit")
    plant, ctrl = cfg.make_plant(), cfg.make_controller()
    tp = cfg.trajectory_params()

    def run(k0, n):
        out = []
        for k in range(k0, k0 + n):
            u = ctrl.step(plant.measured, reference(k * cfg.Ts, tp))
            plant.step(u[0], u[1], cfg.Ts)
            out.append(u)
        return out

    run(0, 301)
    state, pstate = ctrl.get_state(), plant.get_state()
    assert state["z_st"] != 0.0 and len(state["z_diff"]) == 3
    first = run(301, 200)
    ctrl.set_state(state)
    plant.set_state(pstate)
    assert run(301, 200) == first


def test_the_paper_options_take_the_papers_code_path():
    assert SlidingModeController().paper
    assert not SlidingModeController(differentiator="levant").paper


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"pressure_law": "pid"}, "pressure law 'pid'"),
     ({"discretization": "rk4"}, "discretization 'rk4'"),
     ({"differentiator": "fft"}, "differentiator 'fft'"),
     ({"equivalent_control": 1}, "equivalent_control = 1")],
)
def test_controller_rejects_bad_new_options(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SlidingModeController(**kwargs)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [("L_p", 0.0, r"parameter L_p = 0.0 is outside the allowed range \(0, inf\)"),
     ("st_margin", 0.5, r"parameter st_margin = 0.5"),
     ("L_a", -1.0, r"parameter L_a = -1.0"),
     ("diff_order", 6, r"parameter diff_order = 6 is outside the allowed range \[1, 5\]"),
     ("diff_order", 1.5, r"parameter diff_order = 1.5 is not an integer")],
)
def test_new_gains_are_validated(field, value, match):
    with pytest.raises(ValueError, match=match):
        ControllerGains(**{field: value})


def test_simulation_config_rejects_a_bad_option():
    with pytest.raises(ValueError, match="discretization 'trapezoidal'"):
        SimulationConfig(discretization="trapezoidal")


def test_fmu_parameters_map_the_options_both_ways():
    cfg = _chattering_free(discretization="implicit")
    params = dict(start_values(cfg)["SlidingModeController"])
    assert params["pressure_law"] == 2 and params["discretization"] == 2
    assert params["equivalent_control"] == 1 and params["differentiator"] == 2
    assert params["L_p"] == 1e5 and params["L_a"] == cfg.gains.L_a
    lib = {("lambda_" if k == "lambda" else k): v for k, v in params.items()}
    ctrl = build_controller(lib, 1e-3)
    assert (ctrl.pressure_law, ctrl.discretization, ctrl.equivalent_control,
            ctrl.differentiator) == ("super-twisting", "implicit", True, "levant")
    assert ctrl.gains.L_p == pytest.approx(1e5) and ctrl.gains.lambda_M == 60.0
    with pytest.raises(ValueError, match="parameter equivalent_control = 3"):
        build_controller({**lib, "equivalent_control": 3}, 1e-3)


def test_fmus_reproduce_the_new_options_and_restore_their_state(fmu_dir):
    from pneumo_fmu.engines.master import CoupledSystem, co_simulate

    cfg = _chattering_free(discretization="implicit", stop_time=1.0)
    ref = simulate_reference(cfg)
    fmu = co_simulate(cfg, fmu_dir, "gauss-seidel")
    np.testing.assert_array_equal(ref.data, fmu.data)
    with CoupledSystem(cfg, fmu_dir) as system:
        system.run(400)
        first, again = rerun_from_saved_state(system, 400)
    np.testing.assert_array_equal(first, again)
