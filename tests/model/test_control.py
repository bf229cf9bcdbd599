import itertools

import numpy as np
import pytest

from pneumo_fmu.engines.monolithic import simulate_reference
from pneumo_fmu.model.config import SimulationConfig
from pneumo_fmu.model.control import (
    ControllerModel,
    SlidingModeController,
    alpha_term,
    check_gains,
    decouple,
    det_B,
    estimate_bounds,
    feedback_A,
    lie_derivatives,
    prescribed_convergence,
    pressure_law,
    twisting,
)
from pneumo_fmu.model.params import BenchParameters, ControllerGains, effects_for
from pneumo_fmu.model.plant import PlantConstants, core_rhs

MODEL = ControllerModel()
BENCH = BenchParameters()
# the ideal plant: its flow is the controller's affine model
IDEAL = PlantConstants(BENCH, effects_for("ideal")[0], MODEL.valve)

STATES = [
    (-0.1, 0.2, 3.0e5, 3.6e5),
    (0.05, -0.4, 4.2e5, 4.4e5),
    (0.2, 0.0, 2.0e5, 2.5e5),
    (-0.2, -0.1, 5.5e5, 5.9e5),
]
INPUTS = [(2.5, -1.0), (-4.0, 3.0), (7.0, 6.0), (-1.5, -8.0)]


def _accel(x):
    y, v, p_P, p_N = x
    return (BENCH.S_P * p_P - BENCH.S_N * p_N - BENCH.b * v - BENCH.F_ext) / BENCH.M


def _plant_derivatives(x, u):
    """(dx/dt, jerk) of the ideal plant, the jerk by central differences along dx/dt."""
    full = (*x, 0.0, u[0], u[1], x[1])
    d = np.array(core_rhs(full, u[0], u[1], IDEAL))[:4]
    eps = 1e-7
    jerk = (_accel(np.array(x) + eps * d) - _accel(np.array(x) - eps * d)) / (2 * eps)
    return d, jerk


@pytest.mark.parametrize(("x", "u"), list(itertools.product(STATES, INPUTS)))
def test_lie_derivatives_match_the_plant(x, u):
    d, jerk = _plant_derivatives(x, u)
    L = lie_derivatives(x, MODEL, np.sign(u[0]), np.sign(u[1]))
    assert L["Lf_h1"] == pytest.approx(d[0])
    assert L["Lf2_h1"] == pytest.approx(d[1], rel=1e-12)
    jerk_lie = L["Lf3_h1"] + L["Lg1_Lf2_h1"] * u[0] + L["Lg2_Lf2_h1"] * u[1]
    assert jerk_lie == pytest.approx(jerk, rel=1e-6, abs=1e-6)
    dp_lie = L["Lf_h2"] + L["Lg1_h2"] * u[0] + L["Lg2_h2"] * u[1]
    assert dp_lie == pytest.approx(d[2], rel=1e-12)
    assert L["Lg1_Lf2_h1"] > 0 > L["Lg2_Lf2_h1"] and L["Lg1_h2"] > 0 and L["Lg2_h2"] == 0


@pytest.mark.parametrize("x", STATES)
@pytest.mark.parametrize(("v1", "v2"), [(40.0, 1e5), (-150.0, -2e5), (150.0, -1e5), (-40.0, 2e5)])
def test_static_feedback_leaves_alpha_plus_v(x, v1, v2):
    """With U = B^-1 (A + V): s1'' = alpha + v1 (29) and s2' = Phi + v2 (30) on the model."""
    lam = 20.0
    ref = (x[0] - 1e-3, x[1] + 0.01, 0.3, 2.0, x[2] + 500.0, 1e4)
    a = _accel(x)
    A1, A2 = feedback_A(x[0], x[1], a, x[2], x[3], ref, lam, MODEL)
    u = decouple(A1 + v1, A2 + v2, x[0], x[2], x[3], MODEL)
    assert np.sign(u[0]) == np.sign(A2 + v2)
    d, jerk = _plant_derivatives(x, u)
    s1_ddot = lam * (a - ref[2]) + (jerk - ref[3])
    s2_dot = d[2] - ref[5]
    L = lie_derivatives(x, MODEL)
    Phi = L["Lf_h2"] + MODEL.k * MODEL.S_P * x[2] * x[1] / (MODEL.V_P0 + MODEL.S_P * x[0])
    assert s1_ddot == pytest.approx(alpha_term(*x, MODEL) + v1, rel=1e-6, abs=1e-5)
    assert s2_dot == pytest.approx(Phi + v2, rel=1e-9, abs=1e-3)


def test_det_B_never_vanishes_over_the_physical_domain():
    ys = np.linspace(-BENCH.l / 2, BENCH.l / 2, 21)
    ps = np.linspace(BENCH.p_atm, BENCH.p_s, 21)
    dets = [
        det_B(y, pP, pN, MODEL, sP, sN)
        for y in ys for pP in ps for pN in ps for sP in (1, -1) for sN in (1, -1)
    ]
    assert min(dets) > 0


def test_sliding_laws():
    assert pressure_law(200.0, 1e5, 1e5) == -2e5
    assert pressure_law(-1.0, 1e5, 1e5) == 2e5
    assert twisting(0.1, -1.0, 40.0, 150.0) == -40.0  # s s' <= 0: lambda_m
    assert twisting(0.1, 1.0, 40.0, 150.0) == -150.0  # s s' > 0: lambda_M
    assert twisting(-0.1, -1.0, 40.0, 150.0) == 150.0
    # on the prescribed curve s' = g(s) = -k sqrt|s| sgn s, above it the law pushes down
    assert prescribed_convergence(0.04, -2.0 + 1e-3, 120.0, 10.0) == -120.0
    assert prescribed_convergence(0.04, -2.0 - 1e-3, 120.0, 10.0) == 120.0


def test_controller_sign_resolution_uses_no_past_sample():
    ctrl = SlidingModeController()
    meas = (-0.1, 0.0, 3.0e5, 3.4e5)
    ref = (-0.1, 0.0, 0.0, 0.0, 3.2e5, 0.0)
    first = ctrl.step(meas, ref)
    ctrl.reset()
    ctrl.outputs = (-10.0, 10.0, 0.0, 0.0, 0.0, 0.0)  # a previous sample of opposite signs
    assert ctrl.step(meas, ref) == first
    assert first[0] > 0  # pressure below the reference: fill chamber P


def test_default_gains_satisfy_the_sufficient_conditions():
    run = simulate_reference(SimulationConfig(plant="realistic", stop_time=8.0))
    C0, C1 = estimate_bounds(run.data[::5])
    assert 0 < C0 < 40 and 0 < C1 < 2e5
    report = check_gains(ControllerGains(), C0, C1)
    assert report["twisting_16"] and report["twisting_17"]
    assert report["prescribed_19"] and report["pressure_33"]
    weak = check_gains(ControllerGains(lambda_m=C0 / 2, lambda_M=C0), C0, C1)
    assert not weak["twisting_16"] and not weak["twisting_17"]


def test_model_based_acceleration_is_exact_on_the_model():
    ctrl = SlidingModeController(accel="model")
    x = STATES[0]
    out = ctrl.step(x, (x[0], 0.0, 0.0, 0.0, x[2], 0.0))
    assert out[5] == pytest.approx(_accel(x))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"law": "pid"}, "law 'pid'"), ({"accel": "psychic"}, "estimator 'psychic'"),
     ({"Ts": 0.0}, r"parameter Ts = 0.0")],
)
def test_controller_rejects_bad_options(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SlidingModeController(**kwargs)


@pytest.mark.parametrize("law", ["twisting", "prescribed", "continuous-twisting",
                                 "discontinuous-integral", "super-twisting"])
@pytest.mark.parametrize("options", [
    {},
    {"pressure_law": "super-twisting", "discretization": "implicit"},
    {"differentiator": "levant", "observer": "high-gain"},
])
def test_the_options_are_objects_chosen_once_owning_disjoint_state_keys(law, options):
    from pneumo_fmu.model.control import estimation, switching
    from pneumo_fmu.model.control.controller import STATE_KEYS

    ctrl = SlidingModeController(law, **options)
    position = {"twisting": switching.Twisting, "prescribed": switching.PrescribedConvergence,
                "continuous-twisting": switching.ContinuousTwisting,
                "discontinuous-integral": switching.DiscontinuousIntegral,
                "super-twisting": switching.SuperTwistingSigma}[law]
    assert type(ctrl.position) is position
    assert ctrl.position.implicit == (options.get("discretization") == "implicit")
    assert isinstance(ctrl.pressure, switching.SuperTwistingPressure
                      if options.get("pressure_law") else switching.FirstOrderPressure)
    assert isinstance(ctrl.accel_estimator, estimation.LevantEstimator
                      if options.get("differentiator") else estimation.FilteredDifference)
    assert (ctrl.state_observer is None) == ("observer" not in options)
    assert (ctrl.clock is None) == ("observer" not in options and not position.needs_clock)
    owned = [k for part in ctrl._parts for k in part.state_keys]
    assert len(owned) == len(set(owned)) and set(owned) <= set(STATE_KEYS)
    ctrl.step((0.01, 0.0, 3e5, 2.5e5), (0.0, 0.01, 0.0, 0.0, 3e5, 0.0))
    state = ctrl.get_state()
    assert tuple(state) == STATE_KEYS
    other = SlidingModeController(law, **options)
    other.set_state(state)
    assert other.get_state() == state
