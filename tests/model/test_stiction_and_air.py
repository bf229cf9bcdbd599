"""The friction feedforward of the observer and the preset continuous on the bench plant,
and the air floor of a leaking three-way valve."""

import dataclasses

import numpy as np
import pytest
from conftest import ROOT

from pneumo_fmu.engines.monolithic import simulate_reference
from pneumo_fmu.model.airfloor import air_floor, holding_draw, null_pressure
from pneumo_fmu.model.config import PRESETS, preset_config
from pneumo_fmu.model.control import SlidingModeController, model_observer, observer_friction
from pneumo_fmu.model.params import BenchParameters, ControllerGains
from pneumo_fmu.model.reference import TrajectoryParameters
from pneumo_fmu.model.valve import iso6358_flow, iso6358_flow_array

EXAMPLES = ROOT / "examples"
#: The preset continuous's first version: the observer's friction on its estimate (no
#: feedforward, no start-of-motion window, no input delay).
ON_ESTIMATE = {"obs_F_c": 30.0, "obs_F_ff": 0.0, "L_y": 300.0, "start_window": 0.0,
               "obs_delay": 0}
#: Its second version: the feedforward, before the window and the input delay.
FEEDFORWARD = {"L_y": 100.0, "start_window": 0.0, "obs_delay": 0}


def test_friction_feedforward_follows_the_desired_velocity_only():
    assert observer_friction(0.3, 0.0, 0.0, 50.0, 0.01) == 0.0  # at rest: no friction
    assert observer_friction(-0.3, 0.2, 0.0, 50.0, 0.01) == pytest.approx(50.0)
    assert observer_friction(0.2, 0.0, 30.0, 0.0, 0.01) == pytest.approx(30.0)
    # while the reference moves the feedforward replaces the term on the estimate
    assert observer_friction(-0.3, 0.2, 30.0, 50.0, 0.01, 0.003) == pytest.approx(50.0)
    assert observer_friction(0.0, 0.003, 0.0, 30.0, 0.01, 0.003) == pytest.approx(
        30.0 * np.tanh(1.0))
    assert observer_friction(-0.3, 0.2, 30.0, 0.0, 0.01) == pytest.approx(-30.0)


@pytest.mark.slow
def test_the_friction_sign_from_the_reference_removes_the_start_of_motion_error():
    """The preset's second version (the feedforward) against its first (the friction on the
    estimate), all else equal."""
    ff = simulate_reference(preset_config("continuous", gains=FEEDFORWARD)).metrics
    est = simulate_reference(preset_config("continuous", gains=ON_ESTIMATE)).metrics
    assert ff["max_pos_error_mm"] < 0.5 * est["max_pos_error_mm"]
    assert ff["steady_pos_error_mm"] < est["steady_pos_error_mm"]


def test_feedforward_changes_the_observers_prediction_in_motion_only():
    cm = SlidingModeController("super-twisting", observer="high-gain").model
    xh, meas, u = [0.0, 0.05, 0.0, 3e5, 3.3e5], (0.0, 0.05, 3e5, 3.3e5), (1.0, -1.0)
    base = model_observer(xh, meas, u, 1e-3, cm, 80.0, 100.0)
    rest = model_observer(xh, meas, u, 1e-3, cm, 80.0, 100.0, F_ff=50.0, v_d=0.0)
    moving = model_observer(xh, meas, u, 1e-3, cm, 80.0, 100.0, F_ff=50.0, v_d=0.1)
    assert rest == base
    assert moving[1] == pytest.approx(base[1] - 1e-3 * 50.0 * np.tanh(10.0) / cm.M)


def test_bad_feedforward_is_refused_with_its_range():
    with pytest.raises(ValueError, match="obs_F_ff"):
        ControllerGains(obs_F_ff=-1.0)
    with pytest.raises(ValueError, match="obs_v_ff"):
        ControllerGains(obs_v_ff=0.0)


@pytest.mark.slow
def test_the_preset_hunts_at_rest_on_the_bench_and_the_twisting_law_does_not():
    """Bench plant, 8 s, noise seed 0: against the physical stiction of the bench (pre-sliding
    56 um) the preset's continuous law sticks and slips while the reference is at rest (its
    error jumps by millimetres between 3 and 5.2 s, at y_d = +125 mm), the paper's twisting
    law, whose discontinuous inputs keep the rod moving, holds within 0.5 mm. The preset's
    feedforward, which removed the hunting of its first version on the previous bench (soft
    bristles of 2.7 mm), does not remove it on this one (docs/bench.md)."""
    paper = simulate_reference(preset_config("paper", plant="bench"))
    preset = simulate_reference(preset_config("continuous", plant="bench"))

    def at_rest_ptp(run):
        t, e = run.data["time"], run.data["y"] - run.data["y_d"]
        return np.ptp(e[(t > 3.0) & (t < 5.2)])

    assert at_rest_ptp(preset) > 2e-3  # measured: 4.16 mm
    assert at_rest_ptp(paper) < 0.5e-3  # measured: 0.36 mm
    # 2.37 against 0.225 mm; the maximum errors are now alike (2.92 against 2.94 mm)
    assert preset.metrics["steady_pos_error_mm"] > 2 * paper.metrics["steady_pos_error_mm"]
    assert PRESETS["continuous"].gains["obs_F_c"] == 0.0


def test_array_flow_is_the_iso6358_flow():
    b = BenchParameters()
    p = np.linspace(1.05e5, 7e5, 400)
    want = [iso6358_flow(5e-10, b.p_s, x, b.b_cr, b.T) for x in p]
    np.testing.assert_allclose(iso6358_flow_array(5e-10, b.p_s, p, b.b_cr, b.T), want,
                               rtol=1e-12, atol=0.0)


def test_the_leak_at_rest_depends_on_the_pressure_held():
    """Flat (choked supply leak) at low pressure, least at the null pressure."""
    b = BenchParameters()
    p0 = null_pressure(b)
    assert 3e5 < p0 < b.p_s
    low = holding_draw(np.array([1.5e5, 2.0e5]), b)
    assert low[0] == pytest.approx(low[1], rel=1e-12)
    p = np.linspace(1.2e5, 6.9e5, 300)
    assert abs(p[np.argmin(holding_draw(p, b))] - p0) < 0.02e5
    assert float(holding_draw(p0, b)) < 0.8 * low[0]


@pytest.mark.slow
def test_air_floor_is_below_every_measured_run_and_rises_with_the_lowest_pressure():
    coarse = {"n_levels": 41, "dt": 0.05}
    floor, t, p_P, p_N = air_floor(**coarse)
    assert t[-1] == pytest.approx(8.0) and p_P[0] == p_P[-1]
    assert min(p_P.min(), p_N.min()) >= 1.1e5 - 1e-6
    leak_only = 8.0 * 2 * float(holding_draw(2e5))
    assert 0.9 * leak_only < floor
    higher = air_floor(p_lo=2e5, **coarse)[0]
    assert higher > floor
    tp = TrajectoryParameters(pressure_reference="min-air")
    run = simulate_reference(preset_config("continuous", trajectory=tp)).metrics
    assert higher < run["air_g"] * 1e-3


@pytest.mark.slow
def test_the_continuous_uncertainty_example_draws_the_same_benches():
    from pneumo_fmu.studies.sweep_spec import case_config, expand_cases, load_spec

    spec = load_spec(EXAMPLES / "bench-uncertainty-continuous.toml")
    base = load_spec(EXAMPLES / "bench-uncertainty.toml")
    assert spec.random == base.random and spec.samples == base.samples
    cases = expand_cases(spec).cases
    assert len(cases) == 200 and {c.inputs["preset"] for c in cases} == {"continuous"}
    config, _ = case_config(cases[0].inputs)  # a small case of the sweep: its first draw
    assert config.plant == "bench" and config.gains == PRESETS["continuous"].controller_gains()
    metrics = simulate_reference(config).metrics
    assert np.isfinite(metrics["max_pos_error_mm"]) and metrics["max_pos_error_mm"] > 0


def test_the_observers_restart_at_each_start_of_motion_and_its_state():
    with pytest.raises(ValueError, match="obs_reset"):
        ControllerGains(obs_reset=0.5)
    gains = PRESETS["continuous"].controller_gains(obs_reset=1.0)
    ctrl = SlidingModeController("super-twisting", gains, Ts=1e-3, observer="high-gain")
    meas, rest, moving = (0.0, 0.0, 4e5, 4e5), (0.0,) * 6, (0.0, 0.01, 0.0, 0.0, 4e5, 0.0)
    for _ in range(200):  # at rest with the pressures off the model's balance: d^ moves
        ctrl.step(meas, rest)
    assert ctrl.state_observer.x_obs[2] != 0.0 and ctrl.get_state()["v_d_prev"] == 0.0
    state = ctrl.get_state()
    ctrl.step(meas, moving)  # the first sample of a move: d^ restarts from 0
    restarted = ctrl.state_observer.x_obs[2]
    assert abs(restarted) < 0.1 * abs(state["x_obs"][2])
    assert ctrl.get_state()["v_d_prev"] == 0.01
    ctrl.set_state(state)
    assert ctrl.get_state() == state
    gains0 = PRESETS["continuous"].controller_gains()
    off = SlidingModeController("super-twisting", gains0, Ts=1e-3, observer="high-gain")
    off.set_state(state)
    off.step(meas, moving)  # without the option d^ goes on from its value at rest
    d_off = off.state_observer.x_obs[2]
    assert abs(d_off - state["x_obs"][2]) < 0.1 * abs(state["x_obs"][2] - restarted)


@pytest.mark.slow
@pytest.mark.parametrize("draw", [63, 184])
def test_the_start_of_motion_window_brings_failing_uncertain_benches_within_3_mm(draw):
    """Two draws of the bench-uncertainty sweep that the preset continuous fails without its
    start-of-motion window (its second version: 4.72 and 4.92 mm) and that the window alone
    (1.71, 1.46 mm) and the preset as it is (1.65, 2.38 mm) bring within the paper's 3 mm, on
    the bench recalibrated without the line delay (``python experiments/start_window_draws.py``
    lists every draw); the restart example keeps the same draws and its own gains."""
    from pneumo_fmu.studies.sweep_spec import case_config, expand_cases, load_spec

    base = load_spec(EXAMPLES / "bench-uncertainty-continuous.toml")
    reset = load_spec(EXAMPLES / "bench-uncertainty-continuous-reset.toml")
    assert reset.random == base.random and reset.samples == base.samples
    config, _ = case_config(expand_cases(reset).cases[draw].inputs)
    assert config.gains == PRESETS["continuous"].controller_gains(obs_reset=1.0, obs_F_ff=35.0)
    config, _ = case_config(expand_cases(base).cases[draw].inputs)
    assert config.gains.start_window > 0.0
    # the preset's second version, then with the window alone, then the preset as it is
    without = dataclasses.replace(config, gains=config.gains.replace(**FEEDFORWARD))
    window = dataclasses.replace(config, gains=config.gains.replace(L_y=100.0, obs_delay=0))
    runs = [simulate_reference(c).metrics["max_pos_error_mm"] for c in (without, window, config)]
    assert runs[0] > 3.3 and runs[1] < 2.2 and runs[2] < 2.5
