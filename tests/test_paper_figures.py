"""The paper's laws within their bounds, measured through the CLI and the reference engine."""

import json

import numpy as np
import pytest

from pneumo_fmu.cli import main
from pneumo_fmu.engines.monolithic import simulate_reference
from pneumo_fmu.model.config import RESULT_FIELDS, SimulationConfig
from pneumo_fmu.model.metrics import compute_metrics, reaching_time


def _cli_metrics(capsys, *args):
    assert main(["simulate", "--engine", "reference", "--json", *args]) == 0
    return json.loads(capsys.readouterr().out)


def test_twisting_tracks_within_the_bounds(capsys):
    m = _cli_metrics(capsys, "--law", "twisting", "--scenario", "tracking", "--plant", "realistic")
    assert m["max_pos_error_mm"] <= 1.0
    assert m["steady_pos_error_mm"] <= 0.1
    assert m["max_pressure_error_bar"] <= 0.03
    assert set(m) == {"max_pos_error_mm", "steady_pos_error_mm", "max_pressure_error_bar",
                      "tv_uP_V_per_s", "tv_uN_V_per_s", "air_g"}


def test_prescribed_law_tracks_within_the_bounds(capsys):
    m = _cli_metrics(capsys, "--law", "prescribed", "--scenario", "tracking")
    assert m["max_pos_error_mm"] <= 1.0
    assert m["max_pressure_error_bar"] <= 0.03


@pytest.mark.parametrize("law", ["twisting", "prescribed"])
def test_convergence_within_two_seconds(capsys, law):
    m = _cli_metrics(capsys, "--law", law, "--scenario", "convergence")
    # reaching_time_s is the first time after which |y - y_d| stays below 0.5 mm up to
    # the end of the 4 s run
    assert m["reaching_time_s"] is not None
    assert m["reaching_time_s"] <= 2.0
    assert m["max_pos_error_mm"] >= 249.0  # it did start far away


@pytest.mark.parametrize("law", ["twisting", "prescribed"])
def test_sliding_accuracy_is_second_order_in_Ts(law):
    """Ideal plant, exact acceleration: in the sliding phase |s1| = O(Ts^2)."""
    steps = np.array([2e-3, 1e-3, 5e-4])
    peaks = []
    for Ts in steps:
        run = simulate_reference(SimulationConfig(
            law=law, plant="ideal", accel="model", Ts=Ts, stop_time=3.0))
        sliding = run.data["time"][:-1] > 0.2
        peaks.append(np.abs(run.data["s1"][:-1][sliding]).max())
    slope = np.polyfit(np.log(steps), np.log(peaks), 1)[0]
    assert slope >= 1.8, (peaks, slope)


def test_result_layout_and_time_grid():
    run = simulate_reference(SimulationConfig(stop_time=0.05))
    assert run.data.dtype.names == RESULT_FIELDS
    assert run.data.size == 51
    np.testing.assert_array_equal(run.data["time"], np.arange(51) * 1e-3)
    # the last row repeats the last sample's controller outputs (zero-order hold)
    assert run.data["u_P"][-1] == run.data["u_P"][-2]


def test_runs_are_reproducible():
    a = simulate_reference(SimulationConfig(stop_time=0.3)).data
    b = simulate_reference(SimulationConfig(stop_time=0.3)).data
    np.testing.assert_array_equal(a, b)


def test_metric_definitions_on_a_constructed_result():
    t = np.linspace(0.0, 2.0, 201)
    data = np.zeros(t.size, dtype=[(n, float) for n in
                                   ("time", "y", "y_d", "p_P", "p_Pd", "u_P", "u_N", "m_air")])
    data["time"] = t
    data["y"] = np.where(t < 1.0, 2e-3, 1e-4)
    data["p_P"] = 3.05e5
    data["p_Pd"] = 3.0e5
    data["u_P"] = np.where(np.arange(t.size) % 2, 1.0, -1.0)
    data["m_air"] = t * 1e-3
    m = compute_metrics(data, [(0.0, 2.0)], "convergence")
    assert m["max_pos_error_mm"] == pytest.approx(2.0)
    assert m["steady_pos_error_mm"] == pytest.approx(0.1)
    assert m["max_pressure_error_bar"] == pytest.approx(0.05)
    assert m["tv_uP_V_per_s"] == pytest.approx(200 * 2.0 / 2.0)
    assert m["tv_uN_V_per_s"] == 0.0
    assert m["air_g"] == pytest.approx(2.0)
    assert m["reaching_time_s"] == pytest.approx(1.0)
    assert np.isnan(reaching_time([0.0, 1.0], [0.0, 1.0]))
