"""The metrics of a run that are plain functions of its data (pneumo_fmu.model.metrics)."""

import math

import numpy as np
import pytest

from pneumo_fmu.model.metrics import compute_metrics, dwell_peak_to_peak


def _run(y, t=None):
    t = np.arange(len(y), dtype=float) if t is None else np.asarray(t, dtype=float)
    d = np.zeros(len(y), dtype=[("time", float), ("y", float), ("y_d", float),
                                ("p_P", float), ("p_Pd", float), ("u_P", float),
                                ("u_N", float), ("m_air", float)])
    d["time"], d["y"] = t, y
    return d


@pytest.mark.parametrize(("y", "dwells", "expected"), [
    # the first half of the dwell is left out, as for the steady-state error
    ([5e-3, -5e-3, 1e-3, -1e-3, 0.0], [(0.0, 4.0)], [2.0]),
    ([0.0, 0.0, 0.0, 3e-3, 0.0, 0.0, 0.0, 0.0, -1e-3], [(0.0, 4.0), (4.0, 8.0)], [3.0, 1.0]),
])
def test_dwell_peak_to_peak_takes_the_second_half_of_each_dwell(y, dwells, expected):
    assert dwell_peak_to_peak(_run(y), dwells) == pytest.approx(expected)


def test_dwell_peak_to_peak_shares_the_steady_state_window():
    """A step in the first half of the dwell changes neither figure; one in the second, both."""
    early = _run([0.0, 4e-3, 0.0, 0.0, 0.0])
    late = _run([0.0, 0.0, 0.0, 4e-3, 0.0])
    dwells = [(0.0, 4.0)]
    for d, moved in ((early, False), (late, True)):
        steady = compute_metrics(d, dwells)["steady_pos_error_mm"]
        assert (dwell_peak_to_peak(d, dwells)[0] > 0.0) is moved
        assert (steady > 0.0) is moved


def test_a_dwell_without_samples_gives_nan():
    assert math.isnan(dwell_peak_to_peak(_run([0.0, 1e-3]), [(5.0, 6.0)])[0])
