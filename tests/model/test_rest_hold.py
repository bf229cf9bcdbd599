"""The rest hold (pneumo_fmu.model.control.hold): at rest, inside a band of the position
error, the position law's switching part is dropped and the integral actions freeze; the
preset ``holding`` stops the stick-slip hunting of ``continuous`` in the bench's dwells."""

import dataclasses
import math

import numpy as np
import pytest

from pneumo_fmu.model.control import (
    ControllerModel,
    SlidingModeController,
    model_observer,
    rest_hold,
    twin_refusal,
)
from pneumo_fmu.model.metrics import dwell_peak_to_peak
from pneumo_fmu.model.params import ControllerGains

BAND, RELEASE = 3e-4, 9e-4


@pytest.mark.parametrize(("held", "e_y", "v_d", "expected"), [
    (False, 1e-4, 0.0, True),     # at rest, inside the band: engages
    (False, -2.9e-4, 0.0, True),  # either side
    (False, 5e-4, 0.0, False),    # between the bands: does not engage
    (True, 5e-4, 0.0, True),      # ... but a hold on stays on (hysteresis)
    (True, -9e-4, 0.0, True),     # the release band's edge included
    (True, 9.1e-4, 0.0, False),   # out of the release band
    (True, 0.0, 1e-3, False),     # the reference moves
    (False, 0.0, -1e-6, False),
])
def test_rest_hold_engages_in_the_band_at_rest_and_releases_outside_the_wider_one(
        held, e_y, v_d, expected):
    assert rest_hold(held, e_y, v_d, BAND, RELEASE) is expected


def test_a_zero_band_never_holds():
    assert not rest_hold(False, 0.0, 0.0, 0.0, RELEASE)


def test_the_held_observer_keeps_its_disturbance_estimate():
    cm = ControllerModel()
    xh = [0.01, 0.0, 0.7, 3e5, 2.5e5]
    meas = (0.0102, 0.0, 3.01e5, 2.49e5)  # a position error the correction acts on
    free = model_observer(xh, meas, (0.1, -0.1), 1e-3, cm, 80.0, 100.0)
    held = model_observer(xh, meas, (0.1, -0.1), 1e-3, cm, 80.0, 100.0, hold_d=True)
    assert free[2] != 0.7 and held[2] == 0.7
    # the rest of the estimate is corrected as before
    assert held[:2] == free[:2] and held[3:] == free[3:]


def _controller(**gains):
    g = ControllerGains(lambda_=60.0, c_sigma=60.0, L_y=70.0, obs_omega=80.0, **gains)
    return SlidingModeController("super-twisting", g, pressure_law="super-twisting",
                                 equivalent_control=True, observer="high-gain")


def _at_rest(ctrl, e_y, n=50):
    """Step ``ctrl`` n samples at rest with a position error e_y; the integral terms
    (eta of the law, d^ of the observer) at each sample."""
    out = []
    for k in range(n):
        meas = (e_y + 1e-6 * (k % 3), 0.0, 3.0e5 + 50.0 * (k % 2), 2.6e5)
        ctrl.step(meas, (0.0, 0.0, 0.0, 0.0, 3e5, 0.0))
        out.append((ctrl.position.eta, ctrl.state_observer.x_obs[2], ctrl.outputs[1]))
    return np.array(out)


def test_inside_the_band_the_integral_terms_freeze_and_out_of_it_they_run():
    held = _at_rest(_controller(hold_band=BAND, hold_release=RELEASE), 1e-4)
    # the first sample initialises the observer; from the second the hold is on
    assert np.ptp(held[1:, 0]) == 0.0 and np.ptp(held[1:, 1]) == 0.0
    free = _at_rest(_controller(), 1e-4)
    assert np.ptp(free[1:, 0]) > 0.0 and np.ptp(free[1:, 1]) > 0.0
    # outside the release band the hold does not engage
    outside = _at_rest(_controller(hold_band=BAND, hold_release=RELEASE), 2e-3)
    assert np.ptp(outside[1:, 0]) > 0.0 and np.ptp(outside[1:, 1]) > 0.0


def test_the_hold_is_state_that_save_restore_and_reset_keep():
    ctrl = _controller(hold_band=BAND, hold_release=RELEASE)
    _at_rest(ctrl, 1e-4, n=5)
    state = ctrl.get_state()
    assert state["held"] is True
    other = _controller(hold_band=BAND, hold_release=RELEASE)
    other.set_state(state)
    assert other.get_state() == state and other.rest_hold.held
    # between the bands, the restored hold stays on where a fresh one would not engage
    ref = (0.0, 0.0, 0.0, 0.0, 3e5, 0.0)
    other.step((5e-4, 0.0, 3e5, 2.6e5), ref)
    assert other.rest_hold.held
    other.reset()
    assert other.get_state()["held"] is False
    with pytest.raises(ValueError, match="held = 'yes' is not a bool"):
        other.set_state({**state, "held": "yes"})


def test_the_compiled_twin_refuses_the_rest_hold():
    g = ControllerGains(hold_band=BAND)
    ctrl = SlidingModeController("twisting", g, compiled=None)
    assert twin_refusal(ctrl) == "hold_band (the twin has no rest hold)"
    assert ctrl.native is None
    with pytest.raises(ValueError, match="cannot run this configuration: hold_band"):
        SlidingModeController("twisting", g, compiled=True)
    paper = SlidingModeController("twisting", compiled=True)
    with pytest.raises(ValueError, match="cannot run these gains: hold_band"):
        paper.set_gains(g)


@pytest.mark.parametrize(("gains", "match"), [
    ({"hold_band": -1e-4}, r"parameter hold_band = -0.0001 is outside the allowed range "
                           r"\[0, 0.0125\]"),
    ({"hold_band": 0.02, "hold_release": 0.0125}, r"parameter hold_band = 0.02 is outside"),
    ({"hold_band": math.nan}, "parameter hold_band = nan is outside"),
    ({"hold_release": 0.0}, r"parameter hold_release = 0.0 is outside the allowed range "
                            r"\(0, 0.0125\]"),
    ({"hold_release": 0.02}, "parameter hold_release = 0.02 is outside"),
    ({"hold_band": 1e-3, "hold_release": 1e-3}, "parameter hold_release = 0.001 must exceed "
                                                "hold_band = 0.001"),
])
def test_rest_hold_gains_out_of_range_are_refused(gains, match):
    with pytest.raises(ValueError, match=match):
        ControllerGains(**gains)


def test_the_rest_hold_is_a_group_of_the_gains():
    g = ControllerGains(hold_band=BAND, hold_release=RELEASE)
    assert g.hold.hold_band == BAND and g.hold.hold_release == RELEASE
    assert ControllerGains.from_groups(hold=g.hold) == dataclasses.replace(
        ControllerGains(), hold_band=BAND, hold_release=RELEASE)


def _dwell_peak_to_peak(result):
    """Peak-to-peak position error [mm] over the second half of each dwell of a run."""
    cfg = result.config
    return dwell_peak_to_peak(result.data, cfg.trajectory_params().dwell_intervals(cfg.duration))


#: The hunting figure [mm]: the peak-to-peak position error in the second half of a dwell,
#: which the ``continuous`` preset exceeds on the bench preset (5.4 mm in its high dwell).
HUNTING_MM = 0.5


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 4])
def test_the_holding_preset_stops_the_hunting_of_continuous_in_the_dwells(seed):
    from pneumo_fmu.engines.monolithic import simulate_reference
    from pneumo_fmu.model.config import preset_config
    from pneumo_fmu.model.params import effects_for

    sensors = effects_for("bench")[1].replace(seed=seed)
    runs = {}
    for name in ("continuous", "holding"):
        config = preset_config(name, plant="bench", sensors=sensors)
        runs[name] = simulate_reference(config)
    assert max(_dwell_peak_to_peak(runs["continuous"])) > HUNTING_MM
    assert max(_dwell_peak_to_peak(runs["holding"])) < HUNTING_MM
    m = runs["holding"].metrics
    # and the whole objective holds on this bench, hunting gone from the TV of u_N too
    from pneumo_fmu.model.metrics import OBJECTIVE_BOUNDS, within_bounds

    assert within_bounds(m, OBJECTIVE_BOUNDS)["all"], m
    assert m["tv_uN_V_per_s"] < runs["continuous"].metrics["tv_uN_V_per_s"]


def test_the_holding_preset_is_continuous_with_the_rest_hold():
    from pneumo_fmu.model.config import PRESETS

    holding, continuous = PRESETS["holding"], PRESETS["continuous"]
    assert holding.options == continuous.options
    assert holding.controller_gains() == continuous.controller_gains(
        hold_band=1e-3, hold_release=2e-3, L_p=1.4e5, obs_lp=85.0, obs_v_ff=1e-3)


@pytest.mark.slow
def test_holding_commissioned_beats_twisting_on_the_bench_preset_and_the_load_step():
    """Seed 0 of the bench preset, commissioned: 2.42 mm, 0.170 mm, 0.0555 bar and a 50 N
    step deflection of 0.199 mm, against twisting's 2.945 mm, 0.225 mm, 0.0577 bar and
    0.508 mm (docs/controller.md, "Rest hold"); the whole objective holds."""
    from pneumo_fmu.engines.monolithic import simulate_reference
    from pneumo_fmu.model.config import preset_config
    from pneumo_fmu.model.metrics import OBJECTIVE_BOUNDS, within_bounds
    from pneumo_fmu.studies.commission import commissioned

    rows = {}
    for scenario in ("tracking", "disturbance"):
        rows["holding", scenario] = simulate_reference(commissioned(preset_config(
            "holding", plant="bench", scenario=scenario))).metrics
        rows["twisting", scenario] = simulate_reference(preset_config(
            "paper", law="twisting", plant="bench", scenario=scenario)).metrics
    held, twisting = rows["holding", "tracking"], rows["twisting", "tracking"]
    assert within_bounds(held, OBJECTIVE_BOUNDS)["all"], held
    for name in ("max_pos_error_mm", "steady_pos_error_mm", "max_pressure_error_bar"):
        assert held[name] < twisting[name], name
    assert (rows["holding", "disturbance"]["deflection_mm"]
            < rows["twisting", "disturbance"]["deflection_mm"])
