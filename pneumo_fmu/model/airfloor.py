"""The air a pressure reference cannot save: the valves' leak, and the least air of a motion.

A three-way servodistributor (:mod:`pneumo_fmu.model.valve`) never closes: at zero opening
each path keeps the conductance ``leak C_max``. A chamber held at pressure p draws from the
supply at least

    q_hold(p) = max(q(c_l, p_s, p), q(c_l, p, p_atm)),   c_l = leak C_max                (A1)

below the null-equilibrium pressure p_0 (where both leak paths carry the same flow) the
supply path leaks q(c_l, p_s, p) and the exhaust must open to pass it; above p_0 the supply
path must open to feed the exhaust leak. With this valve both terms are choked or nearly
so over most of the range: q_hold is flat (choked supply) up to p = b_cr p_s, falls to its
minimum at p_0 and then rises with p (choked exhaust). It depends on the pressure level that
a reference holds, which a pressure reference that minimises air must account for.

While the chamber's air mass changes at the rate q_m it needs (model (3): q_m = (V p' / k +
p V') / (r T)), the supply flow is at least

    q_sup >= max(q(c_l, p_s, p), q_m + q(c_l, p, p_atm))                               (A2)

(the supply path never closes; what leaves by the exhaust is at least its leak), and a
three-way valve reaches that bound. :func:`air_floor` minimises the integral of (A2) over
both chambers along a desired motion, over every pressure trajectory p_P(t) that gives the
motion's force with p_N from (M1) of :func:`~pneumo_fmu.model.reference.min_air_pressure`:
a quasi-static lower bound on the air any pressure reference can use on that motion with
this valve (by dynamic programming on a pressure grid; the control's own activity and the
plant's lags only add to it).
"""

from __future__ import annotations

import math

import numpy as np

from .params import BenchParameters
from .reference import V_C_REF, TrajectoryParameters, _reference
from .valve import iso6358_flow_array as leak_flow

__all__ = ["holding_draw", "null_pressure", "air_floor"]


def holding_draw(p, bench=None):
    """Supply flow (A1) of one three-way valve holding its chamber at rest at ``p`` [kg/s].

    Parameters
    ----------
    p : array_like
        Chamber pressure [Pa], between p_atm and p_s.
    bench : BenchParameters, optional

    Examples
    --------
    >>> round(float(holding_draw(2e5)) * 1e3, 4)   # choked supply leak [g/s]
    0.4148
    """
    b = BenchParameters() if bench is None else bench
    c = b.leak * b.C_max
    return np.maximum(leak_flow(c, b.p_s, p, b.b_cr, b.T), leak_flow(c, p, b.p_atm, b.b_cr, b.T))


def null_pressure(bench=None):
    """Null-equilibrium pressure p_0 [Pa]: both leak paths of a valve carry the same flow.

    It minimises :func:`holding_draw`.

    >>> round(null_pressure() / 1e5, 2)
    5.3
    """
    b = BenchParameters() if bench is None else bench
    c = b.leak * b.C_max
    lo, hi = b.p_atm, b.p_s
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if leak_flow(c, b.p_s, mid, b.b_cr, b.T) > leak_flow(c, mid, b.p_atm, b.b_cr, b.T):
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def air_floor(tp=None, stop_time=8.0, bench=None, F_c=30.0, dt=0.02, p_lo=1.1e5, n_levels=141):
    """Least air (A2) any pressure reference can draw on a desired motion [kg], and its p_P.

    Dynamic programming over p_P on ``n_levels`` levels from ``p_lo`` to p_s, at steps of
    ``dt``; p_N follows from the force (M1) of the motion (nominal mass and viscous
    friction, Coulomb friction ``F_c`` regularised as in the minimum-air reference, F_ext);
    chamber N must stay between p_lo and p_s. The trajectory is periodic in the sense that it
    ends at the level it started from (the air stored at the start is not free).

    Parameters
    ----------
    tp : TrajectoryParameters, optional
        The motion (default: the tracking scenario).
    stop_time : float
        [s]; a whole number of ``dt``.
    bench : BenchParameters, optional
        The valve and cylinder (default: the representative bench).
    F_c : float
        Coulomb friction of the force budget [N].
    dt : float
        Time step [s].
    p_lo : float
        Lowest pressure of either chamber [Pa].
    n_levels : int
        Pressure levels of the grid.

    Returns
    -------
    tuple
        ``(air [kg], t [s], p_P [Pa], p_N [Pa])``: the floor, and the pressures that reach it.
    """
    b = BenchParameters() if bench is None else bench
    tp = TrajectoryParameters() if tp is None else tp
    n = int(round(stop_time / dt))
    t = np.arange(n + 1) * dt
    levels = np.linspace(p_lo, b.p_s, n_levels)
    c_l = b.leak * b.C_max
    rT = b.r * b.T

    def force(ts):
        y, v, a, j = _reference(ts, tp)[:4]
        th = math.tanh(v / V_C_REF)
        F = b.M * a + b.b * v + F_c * th + b.F_ext
        dF = b.M * j + b.b * a + F_c * (1.0 - th * th) * a / V_C_REF
        return y, v, F, dF

    def supply(p, dp, V, dV):
        q_m = (V * dp / b.k + p * dV) / rT
        return np.maximum(leak_flow(c_l, b.p_s, p, b.b_cr, b.T),
                          q_m + leak_flow(c_l, p, b.p_atm, b.b_cr, b.T))

    pj, pk = np.meshgrid(levels, levels, indexing="ij")  # from level j to level k
    # cost[s, k]: least air from start level s to level k at the current step
    cost = np.where(np.eye(n_levels, dtype=bool), 0.0, np.inf)
    back = np.empty((n, n_levels, n_levels), dtype=np.int32)
    for i in range(n):
        y, v, F, dF = force(t[i] + 0.5 * dt)
        p_P, dp_P = 0.5 * (pj + pk), (pk - pj) / dt
        p_N = (b.S_P * p_P - F) / b.S_N
        dp_N = (b.S_P * dp_P - dF) / b.S_N
        V_P, V_N = b.V_P0 + b.S_P * y, b.V_N0 - b.S_N * y
        step = dt * (supply(p_P, dp_P, V_P, b.S_P * v) + supply(
            np.clip(p_N, b.p_atm, b.p_s), dp_N, V_N, -b.S_N * v))
        step = np.where((p_N >= p_lo) & (p_N <= b.p_s), step, np.inf)
        total = cost[:, :, None] + step[None, :, :]          # [s, j, k]
        back[i] = np.argmin(total, axis=1)
        cost = np.take_along_axis(total, back[i][:, None, :], axis=1)[:, 0, :]
    periodic = np.diag(cost)
    s = int(np.argmin(periodic))
    path = [s]
    for i in range(n - 1, -1, -1):
        path.append(int(back[i, s, path[-1]]))
    p_P = levels[np.array(path[::-1])]
    p_N = np.array([(b.S_P * pp - force(ts)[2]) / b.S_N for pp, ts in zip(p_P, t, strict=True)])
    return float(periodic[s]), t, p_P, p_N
