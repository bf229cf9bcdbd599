import numpy as np
import pytest

from pneumo_fmu.model.reference import TrajectoryParameters, reference, smootherstep

TRACKING = TrajectoryParameters()


@pytest.mark.parametrize("t", [0.5, 1.4, 2.0, 2.7, 4.0, 5.6, 6.0, 6.7, 9.6])
def test_derivatives_match_finite_differences(t):
    h = 1e-6
    r = np.array(reference(t, TRACKING))
    rp = np.array(reference(t + h, TRACKING))
    rm = np.array(reference(t - h, TRACKING))
    fd = (rp - rm) / (2 * h)
    scale = np.array([0.25, 0.3, 1.0, 5.0, 1e5, 1e5])
    # d(y_d)/dt = v_d, d(v_d)/dt = a_d, d(a_d)/dt = j_d, d(p_Pd)/dt = dp_Pd
    for i, j in [(0, 1), (1, 2), (2, 3), (4, 5)]:
        assert fd[i] == pytest.approx(r[j], abs=1e-6 * scale[j])


def test_position_is_c3_and_pressure_c1_at_the_junctions():
    d0 = TRACKING.t_dwell_lo / 2
    junctions = [d0, d0 + TRACKING.t_move, 5.25, 6.75]
    for t in junctions:
        lo = np.array(reference(t - 1e-9, TRACKING))
        hi = np.array(reference(t + 1e-9, TRACKING))
        assert np.allclose(lo[[0, 1, 2, 3]], hi[[0, 1, 2, 3]], atol=1e-6)
        assert np.allclose(lo[[4, 5]], hi[[4, 5]], atol=1e-2)


def test_levels_period_and_dwells():
    assert reference(0.0, TRACKING)[0] == -0.125
    assert reference(4.0, TRACKING)[0] == 0.125
    assert reference(4.0, TRACKING)[4] == 4e5
    assert reference(8.0 + 4.0, TRACKING) == reference(4.0, TRACKING)
    assert TRACKING.dwell_intervals(8.0) == [(0.0, 1.25), (2.75, 5.25), (6.75, 8.0)]
    for a, b in TRACKING.dwell_intervals(20.0):
        for t in np.linspace(a, b, 7):
            assert reference(t, TRACKING)[1] == 0.0


def test_smootherstep_end_derivatives_vanish():
    assert smootherstep(0.0) == (0.0, 0.0, 0.0, 0.0)
    assert smootherstep(1.0) == (1.0, 0.0, 0.0, 0.0)
    # near the ends s ~ 35 t^4, s' ~ 140 t^3, s'' ~ 420 t^2, s''' ~ 840 t: all vanish
    s = np.array(smootherstep(1e-4))
    assert np.all(np.abs(s) <= np.array([1e-14, 140e-12, 420e-8, 840e-4]))
    s = np.array(smootherstep(1 - 1e-4))
    assert np.all(np.abs(s - [1, 0, 0, 0]) <= np.array([1e-14, 140e-12, 420e-8, 840e-4]))


def test_convergence_reference_is_constant():
    tp = TrajectoryParameters(scenario="convergence")
    assert reference(1.7, tp) == (-0.125, 0.0, 0.0, 0.0, 3e5, 0.0)


def test_bad_trajectory_parameters():
    with pytest.raises(ValueError, match="parameter t_move = 0"):
        TrajectoryParameters(t_move=0)
    with pytest.raises(ValueError, match="scenario 'sine'"):
        TrajectoryParameters(scenario="sine")
