"""Continuous position laws, the model observer, the minimum-air pressure reference and the
disturbance scenario."""

import math

import numpy as np
import pytest

from pneumo_fmu.engines.monolithic import simulate_reference
from pneumo_fmu.model.config import LOAD_STEP, PRESETS, preset_config
from pneumo_fmu.model.control import (
    CONTINUOUS_LAWS,
    LAWS,
    SlidingModeController,
    check_gains,
    continuous_twisting,
    continuous_twisting_gains,
    discontinuous_integral,
    estimate_perturbation_rate,
    super_twisting_sigma,
)
from pneumo_fmu.model.params import ControllerGains
from pneumo_fmu.model.reference import TrajectoryParameters, min_air_pressure, reference


def _double_integrator(law, n=6000, h=1e-3, L=50.0):
    """x1'' = rho(t) + w with |rho'| <= L, sampled at h; returns max |x1| over the last second."""
    x1, x2, eta = 0.05, 0.0, 0.0
    tail = []
    for k in range(n):
        t = k * h
        w, eta = law(x1, x2, eta)
        for _ in range(10):  # the plant between samples, held control
            rho = 0.5 * L / 3.0 * math.sin(3.0 * (t))
            x1, x2 = x1 + h / 10 * x2, x2 + h / 10 * (rho + w)
            t += h / 10
        if k >= n - 1000:
            tail.append(abs(x1))
    return max(tail)


@pytest.mark.parametrize("name", ["cta", "dia", "sta"])
def test_continuous_laws_stabilise_a_perturbed_double_integrator(name):
    L = 50.0
    kc = continuous_twisting_gains(L)
    from pneumo_fmu.model.control import discontinuous_integral_gains, super_twisting_gains

    kd = discontinuous_integral_gains(L)
    ks = super_twisting_gains(L)
    laws = {
        "cta": lambda x1, x2, e: continuous_twisting(x1, x2, e, kc, 1e-3),
        "dia": lambda x1, x2, e: discontinuous_integral(x1, x2, e, kd, 1e-3),
        "sta": lambda x1, x2, e: super_twisting_sigma(x1, x2, e, 10.0, ks, 1e-3),
    }
    assert _double_integrator(laws[name], L=L) < 1e-4  # from 50 mm, the perturbation rejected


def test_implicit_super_twisting_on_sigma_keeps_an_order_h_bias():
    """The implicit prediction sigma+ = sigma + h w ignores the perturbation its integral term
    cancels: at a fixed point sigma = h rho (O(h)), against O(h^2) for the explicit form."""
    from pneumo_fmu.model.control import implicit_super_twisting_sigma, super_twisting_gains

    L, h, c = 50.0, 1e-3, 10.0
    ks = super_twisting_gains(L)
    err = _double_integrator(lambda x1, x2, e: implicit_super_twisting_sigma(x1, x2, e, c, ks, h),
                             L=L)
    rho_max = 0.5 * L / 3.0
    assert 1e-4 < err <= 1.05 * h * rho_max / c


def test_continuous_twisting_gains_scale_homogeneously_and_meet_the_integral_condition():
    k1, k2, k3, k4 = continuous_twisting_gains(8.0)
    assert (k1, k2) == pytest.approx((25.0 * 4.0, 15.0 * math.sqrt(8.0)))
    assert k3 > k4 + 8.0
    with pytest.raises(ValueError, match="parameter L_y = -1.0 is outside"):
        continuous_twisting_gains(-1.0)


def test_gain_checker_covers_the_continuous_laws():
    gains = ControllerGains(L_y=800.0)
    ok = check_gains(gains, 10.0, 8e4, L_y=500.0)
    assert ok["continuous_twisting_C3"] and ok["super_twisting_position_S3"]
    bad = check_gains(gains, 10.0, 8e4, L_y=5000.0)
    assert not bad["continuous_twisting_C3"] and not bad["super_twisting_position_S3"]


def test_perturbation_rate_is_estimated_along_a_run():
    run = simulate_reference(preset_config("continuous", stop_time=2.0))
    est = estimate_perturbation_rate(run.data, run.config.controller_model(), run.config.gains)
    assert 0.0 < est["L_y_p99"] <= est["L_y_max"]


def test_every_law_has_an_fmu_code_and_continuous_laws_keep_their_integral_in_the_state():
    assert set(CONTINUOUS_LAWS) <= set(LAWS) and len(set(LAWS.values())) == len(LAWS)
    ctrl = SlidingModeController("super-twisting", observer="high-gain")
    for _ in range(3):
        ctrl.step((-0.125, 0.0, 3e5, 3.3e5), (-0.124, 0.0, 0.0, 0.0, 3e5, 0.0))
    state = ctrl.get_state()
    other = SlidingModeController("super-twisting", observer="high-gain")
    other.set_state(state)
    meas, ref = (-0.125, 0.001, 3.01e5, 3.3e5), (-0.124, 0.0, 0.0, 0.0, 3e5, 0.0)
    assert other.step(meas, ref) == ctrl.step(meas, ref)
    assert state["eta"] != 0.0 and state["x_obs"] is not None


@pytest.mark.slow
def test_continuous_preset_meets_the_bounds_on_the_8_s_tracking_run():
    """15x below the paper's twisting on both inputs at 0.5 mm, 0.05 mm and 0.01 bar."""
    paper = simulate_reference(preset_config("paper")).metrics
    cont = simulate_reference(preset_config("continuous")).metrics
    assert cont["tv_uP_V_per_s"] <= paper["tv_uP_V_per_s"] / 15.0
    assert cont["tv_uN_V_per_s"] <= paper["tv_uN_V_per_s"] / 15.0
    assert cont["max_pos_error_mm"] <= 0.5 and cont["steady_pos_error_mm"] <= 0.05
    assert cont["max_pressure_error_bar"] <= 0.01
    assert "continuous" in PRESETS


@pytest.mark.parametrize("M", [12.0, 25.0])
def test_continuous_preset_on_a_plant_of_another_mass(M):
    from pneumo_fmu.model.params import BenchParameters

    cont = simulate_reference(preset_config("continuous", bench=BenchParameters(M=M))).metrics
    assert cont["max_pos_error_mm"] <= 0.5


@pytest.mark.slow
def test_min_air_reference_is_c1_and_within_reach():
    tp = TrajectoryParameters(pressure_reference="min-air")
    t = np.arange(0.0, 8.0, 1e-4)
    r = np.array([reference(x, tp) for x in t])
    p, dp = r[:, 4], r[:, 5]
    assert np.abs(np.gradient(p, t) - dp).max() < 50.0  # dp_Pd is the derivative of p_Pd
    assert np.abs(np.diff(dp)).max() < 200.0  # and continuous (C1)
    assert p.min() >= tp.p_min + tp.p_margin
    assert p.max() < TrajectoryParameters().p_lo  # below the paper's lowest level
    p1, _ = min_air_pressure((0.0, 0.0, 0.0, 0.0), tp.replace(p_dwell=3e5))
    assert p1 >= 3e5


def test_min_air_reference_saves_air_at_the_same_accuracy():
    paper = simulate_reference(preset_config("continuous", stop_time=4.0)).metrics
    low = simulate_reference(preset_config("continuous", stop_time=4.0,
                                           pressure_reference="min-air")).metrics
    assert low["air_g"] < 0.9 * paper["air_g"]
    assert low["max_pos_error_mm"] < 0.5


def test_disturbance_scenario_applies_the_load_step_and_reports_the_deflection():
    cfg = preset_config("paper", scenario="disturbance")
    assert cfg.load_step() == LOAD_STEP
    run = simulate_reference(cfg)
    quiet = simulate_reference(preset_config("paper"))
    t = run.data["time"]
    before = t < LOAD_STEP[1]
    assert np.array_equal(run.data["y"][before], quiet.data["y"][before])
    assert run.metrics["deflection_mm"] > 0.3
    assert "deflection_mm" not in quiet.metrics


@pytest.mark.parametrize("bad", [{"observer": "kalman"}, {"pressure_reference": "max-air"},
                                 {"law": "terminal"}])
def test_bad_options_are_refused_clearly(bad):
    with pytest.raises(ValueError, match="is not one of"):
        preset_config("continuous", **bad)


def _window_run(gains, n_rest=50, n_move=400):
    """Outputs of the continuous law with the observer over a rest then a move."""
    ctrl = SlidingModeController("super-twisting", gains, Ts=1e-3, observer="high-gain")
    meas = (-0.125, 0.0, 3e5, 3.3e5)
    out = []
    for k in range(n_rest + n_move):
        v_d = 0.0 if k < n_rest else 0.05
        out.append(ctrl.step(meas, (-0.125, v_d, 0.0, 0.0, 3e5, 0.0)))
    return out, ctrl


def test_start_of_motion_window_changes_the_gains_for_its_length_only():
    preset = PRESETS["continuous"].controller_gains()
    assert preset.start_window == 0.25
    off, _ = _window_run(preset.replace(start_window=0.0))
    on, ctrl = _window_run(preset)
    # identical up to the first sample of the move (sample 50), different from there
    assert on[:50] == off[:50] and on[50] != off[50]
    # a window whose gains are the rest's changes nothing, bit for bit
    same = preset.replace(obs_omega_start=preset.obs_omega, L_y_start=preset.L_y)
    assert _window_run(same)[0] == off
    # the clock: 399 samples after the start, 0.399 s (to rounding), kept in the state
    state = ctrl.get_state()
    assert state["since_start"] == pytest.approx(0.399, abs=1e-9)
    other = SlidingModeController("super-twisting", preset, Ts=1e-3, observer="high-gain")
    other.set_state(state)
    meas, ref = (-0.125, 0.0, 3e5, 3.3e5), (-0.125, 0.05, 0.0, 0.0, 3e5, 0.0)
    assert other.step(meas, ref) == ctrl.step(meas, ref)


@pytest.mark.parametrize("name", ["start_window", "obs_omega_start", "L_y_start"])
def test_start_of_motion_window_gains_are_checked(name):
    with pytest.raises(ValueError, match=name):
        ControllerGains(**{name: -1.0})


def test_window_samples_are_counted_not_rounded():
    """A window of 0.25 s at 1 ms holds 250 samples: the observer's bandwidth differs from
    the rest's on samples 0..249 after the start and on no other."""
    preset = PRESETS["continuous"].controller_gains()
    ctrl = SlidingModeController("super-twisting", preset, Ts=1e-3, observer="high-gain")
    flags = []
    for k in range(400):
        flags.append(ctrl.clock.tick(0.0 if k < 10 else 0.05, 1e-3)[1])
    assert sum(flags) == 250 and flags.index(True) == 10 and not any(flags[260:])


@pytest.mark.slow
def test_continuous_preset_with_twice_the_coulomb_friction():
    """The robustness row: Coulomb friction doubled (60 N) on the realistic plant with the
    controller on its nominal model, within 0.5 mm; the start-of-motion window is what
    brings it there."""
    from pneumo_fmu.model.params import REALISTIC_EFFECTS

    effects = REALISTIC_EFFECTS.replace(F_c=2 * REALISTIC_EFFECTS.F_c)
    config = preset_config("continuous", effects=effects)
    without = preset_config("continuous", effects=effects, gains={"start_window": 0.0})
    assert simulate_reference(config).metrics["max_pos_error_mm"] <= 0.5
    assert simulate_reference(without).metrics["max_pos_error_mm"] > 1.0


def test_observer_input_delay_holds_the_inputs_back_by_its_samples():
    """With obs_delay = n the observer's prediction is driven by the input sent n samples
    before the one a delay-free observer uses; the pending inputs are part of the state."""
    from pneumo_fmu.model.control import model_observer

    gains = PRESETS["continuous"].controller_gains()
    assert gains.obs_delay == 3
    ctrl = SlidingModeController("super-twisting", gains, Ts=1e-3, observer="high-gain")
    meas, ref = (-0.125, 0.0, 3e5, 3.3e5), (-0.124, 0.0, 0.0, 0.0, 3.1e5, 0.0)
    sent, states = [], []
    for _ in range(12):
        x_obs = ctrl.state_observer.x_obs
        states.append(None if x_obs is None else list(x_obs))
        sent.append(ctrl.outputs[:2])
        ctrl.step(meas, ref)
    # sample 10 predicted the last period with the input sent at sample 10 - 1 - 3
    g, cm = ctrl.gains, ctrl.model
    expected = model_observer(states[10], meas, sent[10 - 3], 1e-3, cm, g.obs_omega, g.obs_lp,
                              g.obs_F_c, g.obs_v_c, g.obs_F_ff, 0.0, g.obs_v_ff)
    at_once = model_observer(states[10], meas, sent[10], 1e-3, cm, g.obs_omega, g.obs_lp,
                             g.obs_F_c, g.obs_v_c, g.obs_F_ff, 0.0, g.obs_v_ff)
    assert expected[3:] != at_once[3:]  # the inputs differ enough to tell them apart
    other = SlidingModeController("super-twisting", gains, Ts=1e-3, observer="high-gain")
    other.set_state({**ctrl.get_state(), "x_obs": states[10],
                     "u_pending": [list(u) for u in sent[7:10]],
                     "outputs": [*sent[10], 0.0, 0.0, 0.0, 0.0]})
    observed = other.state_observer.observe(meas, 1e-3, 0.0, False, False, other.outputs[:2],
                                             other.model)
    assert list(observed[2:4]) == expected[3:5]
    assert other.state_observer.u_pending == [sent[8], sent[9], sent[10]]
    assert len(ctrl.get_state()["u_pending"]) == 3 and any(u != (0.0, 0.0) for u in sent)
    with pytest.raises(ValueError, match="pending inputs"):
        other.set_state({**ctrl.get_state(), "u_pending": []})
    with pytest.raises(ValueError, match="obs_delay"):
        ctrl.set_gains(gains.replace(obs_delay=2))
    for bad in (-1, 51, 1.5):
        with pytest.raises(ValueError, match="obs_delay"):
            ControllerGains(obs_delay=bad)
