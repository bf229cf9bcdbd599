"""A pneumatic line of the bench plant against the same line finely discretised.

The bench's line (:mod:`pneumo_fmu.model.benchplant`, docs/bench.md) is one node at the valve
port holding the line's volume and one gas column with its Darcy friction to the chamber.
:class:`Distributed` is the same line cut into N segments: N nodes of volume A L / N, each
followed by a gas column of length L / N with the same friction law (laminar, then Blasius,
at the mean density of its two ends) and the same energy equation (gamma = 1.4, heat exchange
to the wall over pi d L / N), ending at the same chamber; at N = 1 it is the bench's lumped
line (:func:`check_n1`). The wave's travel time is in its equations: no delay is added.

The experiment is a step of one valve (the bench preset's valve P) from one static
equilibrium to another, the piston held: :func:`lumped_response` runs the bench's own
``bench_rhs`` with the piston, the spools and the supply frozen, :meth:`Distributed.response`
the reference; :func:`metrics` reads the chamber pressure's onset, delay to 10 %, rise to
90 % and overshoot. ``experiments/line_wave.py`` prints the comparison over the documented
line lengths and bores.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.benchplant import (
    GAMMA,
    MU_AIR,
    BenchConstants,
    _chamber,
    _valve,
    bench_rhs,
    initial_state,
)
from ..model.params import (
    BENCH_EFFECTS,
    RHO0,
    T0_ISO,
    BenchParameters,
    RealisticEffects,
)

__all__ = ["ONSET", "STROKE", "constants", "valve_flow", "equilibrium", "scenarios",
           "lumped_response", "Distributed", "check_n1", "metrics", "shifted", "t_end_for"]

#: Detection level of the stroke test's onset [Pa] (its floor, 2 kPa).
ONSET = 2e3
#: The stroke test's spool opening, as a fraction of u_max [-].
STROKE = 0.3


def constants(L, d, bench=None):
    """The bench preset's :class:`BenchConstants` with lines of length L [m], bore d [m],
    no supply droop (the supply is held at p_s)."""
    bench = BenchParameters() if bench is None else bench
    be = BENCH_EFFECTS.replace(line_L=L, line_d=d, R_s=0.0)
    return BenchConstants(bench, RealisticEffects(), be)


def valve_flow(s, p, c):
    """Net mass flow of valve P into its port at pressure p [Pa], spool s [V], gas at the
    wall temperature [kg/s] (the bench's ``_valve``)."""
    sup, exh = _valve(s, c.off_P, c.gain_P, c.b_cr_P, c.leak_P, c.fall_P, p, c.rs, c.p_s, c)
    return sup - exh


def equilibrium(s, c):
    """Static pressure [Pa] of a closed volume fed by valve P at spool s [V]: the root of the
    net valve flow in (p_atm, p_s) (the line carries no flow at rest)."""
    lo, hi = c.p_atm * (1 + 1e-9), c.p_s * (1 - 1e-9)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if valve_flow(s, mid, c) > 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def scenarios(c):
    """``{name: (s0, s1)}``: spool before and after the step [V]. ``fill`` is the stroke
    test's step (null -> 0.3 u_max, chamber to supply), ``vent`` its reverse to the exhaust
    (0.3 u_max -> -0.3 u_max)."""
    return {"fill": (0.0, STROKE * c.u_max), "vent": (STROKE * c.u_max, -STROKE * c.u_max)}


# --- the lumped line: the bench's own right-hand side, piston and spools frozen -------------

def lumped_response(c, s0, s1, y, t_end, h=None):
    """Chamber P pressure [Pa] of the bench's lumped line after the spool step s0 -> s1 [V]
    at t = 0, piston held at y [m]: (t [s], p_P [Pa]) sampled every RK4 step.

    The state starts at the equilibrium of s0 (chamber, line node at the same pressure, no
    flow, gas at the wall temperature); ``bench_rhs`` runs with the piston's, the spools' and
    the supply's derivatives set to 0.
    """
    p0 = equilibrium(s0, c)
    x = initial_state((y, 0.0, p0, p0), c.bench, c)
    x[5] = s1  # the spool at its new command (second-order spool: x[5] is the spool)
    x[8] = 0.0
    h = c.h_const if h is None else h
    n = int(math.ceil(t_end / h))
    frozen = (0, 1, 5, 6, 8, 9, 13)

    def rhs(z):
        k = bench_rhs(z, s1, s1, c)
        for i in frozen:
            k[i] = 0.0
        return k

    rng = range(len(x))
    ts, ps = [0.0], [x[2]]
    for j in range(n):
        k1 = rhs(x)
        k2 = rhs([x[i] + 0.5 * h * k1[i] for i in rng])
        k3 = rhs([x[i] + 0.5 * h * k2[i] for i in rng])
        k4 = rhs([x[i] + h * k3[i] for i in rng])
        x = [x[i] + h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]) for i in rng]
        ts.append((j + 1) * h)
        ps.append(x[2])
    return np.array(ts), np.array(ps)


# --- the distributed line: N nodes and N columns ------------------------------------------

class Distributed:
    """The bench's line of length L and bore d cut into N segments (reference model).

    Node i (volume A L / N, wall pi d L / N) is followed by column i (length L / N) to node
    i + 1; the last column ends in the chamber. Valve P feeds node 0. Each column:
    dq/dt = A / (L / N) (p_i - p_{i+1} - dp_f) with the bench's Darcy drop over L / N; each
    volume: the bench's energy equation, enthalpy carried at the upstream temperature.

    Parameters
    ----------
    c : BenchConstants
        The bench (its line's L and d, valve P, chamber P, wall temperature and h_wall).
    N : int
        Number of segments, >= 1.
    V_c : float
        Chamber volume [m3] (piston held).
    """

    def __init__(self, c, N, V_c):
        if N < 1:
            raise ValueError(f"N = {N!r} segments: must be >= 1")
        self.c, self.N, self.V_c = c, N, V_c
        L, d = c.line_L, c.line_d
        area = math.pi / 4.0 * d * d
        l_s = L / N
        self.V_s = area * l_s
        self.AL = area / l_s
        self.kf = 2.0 * MU_AIR * l_s / (math.pi * d**4)
        self.re = 4.0 / (math.pi * d * MU_AIR)
        self.h_s = c.h_wall * math.pi * d * l_s
        self.g, self.r, self.T_w = GAMMA, c.r, c.T

    def initial(self, p0):
        """State at rest at p0 [Pa]: [p (N), m (N), q (N), p_c, m_c, m_sup, m_exh]."""
        N, r, T = self.N, self.r, self.T_w
        return np.concatenate([np.full(N, p0), np.full(N, p0 * self.V_s / (r * T)),
                               np.zeros(N), [p0, p0 * self.V_c / (r * T), 0.0, 0.0]])

    def rhs(self, z, s):
        """dz/dt at spool s [V]."""
        N, c, g, r, T_w = self.N, self.c, self.g, self.r, self.T_w
        p, m, q = z[:N], z[N:2 * N], z[2 * N:3 * N]
        p_c, m_c = z[3 * N], z[3 * N + 1]
        T = p * self.V_s / (r * m)
        T_c = p_c * self.V_c / (r * m_c)
        rs0 = RHO0 * math.sqrt(T0_ISO / T[0])
        sup, exh = _valve(s, c.off_P, c.gain_P, c.b_cr_P, c.leak_P, c.fall_P, p[0], rs0,
                          c.p_s, c)
        p_n = np.append(p[1:], p_c)
        T_n = np.append(T[1:], T_c)
        rho = (p + p_n) / (r * (T + T_n))
        re = self.re * np.abs(q)
        fre = np.maximum(64.0, 0.316 * re**0.75)
        dq = self.AL * (p - p_n - self.kf * q * fre / rho)
        H = np.where(q > 0.0, T, T_n) * q
        h_in = np.empty(N)
        h_in[0] = c.T * sup - T[0] * exh
        h_in[1:] = H[:-1]
        h_in -= H
        q_in = np.empty(N)
        q_in[0] = sup - exh
        q_in[1:] = q[:-1]
        q_in -= q
        dp = (g * r * h_in + (g - 1.0) * self.h_s * (T_w - T)) / self.V_s
        dp_c = _chamber(p_c, T_c, H[-1], q[-1], self.V_c, 0.0, c.four_D_P, c.S_P, 0.0, c)
        return np.concatenate([dp, q_in, dq, [dp_c, q[-1], sup, exh]])

    def sparsity(self):
        """Which state each derivative depends on (a segment's node and column, {p_i, m_i,
        q_i}, on its neighbours'; the chamber is segment N; the valve's counters on node 0)."""
        N = self.N
        seg = np.concatenate([np.arange(N), np.arange(N), np.arange(N), [N, N, 0, 0]])
        near = np.abs(seg[:, None] - seg[None, :]) <= 1
        near[:, 3 * N + 2:] = False  # nothing depends on the counters
        return near.astype(int)

    def response(self, s0, s1, t_end, rtol=1e-8, dt=2e-5, method="Radau"):
        """(t [s], p_c [Pa], air balance [-]) after the spool step s0 -> s1 [V] at t = 0 from
        the equilibrium of s0, sampled every ``dt`` [s]; integrated by scipy's ``method`` (Radau
        with the Jacobian's sparsity by default) at the relative tolerance ``rtol`` (the
        valve makes the first node stiff as N grows). The
        balance is max |m_sup - m_exh - (m_held - m_held(0))| over the samples, relative to
        the air moved, max |m_held - m_held(0)|."""
        from scipy.integrate import solve_ivp

        z0 = self.initial(equilibrium(s0, self.c))
        N = self.N
        scale = np.concatenate([np.full(N, 1e5), np.full(N, abs(z0[N])), np.full(N, 1e-3),
                                [1e5, z0[3 * N + 1], z0[3 * N + 1], z0[3 * N + 1]]])
        t = np.arange(0.0, t_end + 0.5 * dt, dt)
        with np.errstate(over="ignore", invalid="ignore"):  # the counters' empty columns
            sol = solve_ivp(lambda _t, z: self.rhs(z, s1), (0.0, t[-1]), z0, method=method,
                            t_eval=t, rtol=rtol, atol=rtol * scale,
                            **({"jac_sparsity": self.sparsity()} if method != "LSODA" else {}))
        if not sol.success:
            raise RuntimeError(f"the distributed line did not integrate: {sol.message}")
        z = sol.y
        change = z[N:2 * N].sum(axis=0) + z[3 * N + 1] - (z0[N:2 * N].sum() + z0[3 * N + 1])
        balance = np.abs(z[3 * N + 2] - z[3 * N + 3] - change).max() / np.abs(change).max()
        return sol.t, z[3 * N], float(balance)


def check_n1(c, y):
    """Largest relative difference between the distributed rhs at N = 1 and the bench's
    ``bench_rhs`` (line P, chamber P) at a state with flow in the line [-]."""
    V_c = c.V_P0 + c.S_P * y
    model = Distributed(c, 1, V_c)
    s = STROKE * c.u_max
    x = initial_state((y, 0.0, 3.0e5, 3.0e5), c.bench, c)
    x[5] = s
    x[17], x[19], x[21] = 5.0e5, 5.0e5 * c.V_L / (c.r * 300.0), 4e-3  # node hotter, flowing
    x[15] = 3.0e5 * V_c / (c.r * 290.0)
    k = bench_rhs(x, s, s, c)
    z = np.array([x[17], x[19], x[21], x[2], x[15], 0.0, 0.0])
    kz = model.rhs(z, s)
    pairs = [(kz[0], k[17]), (kz[1], k[19]), (kz[2], k[21]), (kz[3], k[2]), (kz[4], k[15])]
    return max(abs(a - b) / max(abs(b), 1e-30) for a, b in pairs)


def metrics(t, p, p0, p1):
    """Onset (p - p0 >= 2 kPa in the step's direction), delay to 10 %, rise to 90 % [s]
    and overshoot [%] of the step p0 -> p1 [Pa]; None where not reached."""
    f = (p - p0) / (p1 - p0)

    def cross(level):
        idx = np.nonzero(f >= level)[0]
        if not len(idx):
            return None
        i = idx[0]
        if i == 0:
            return float(t[0])
        return float(t[i - 1] + (level - f[i - 1]) / (f[i] - f[i - 1]) * (t[i] - t[i - 1]))

    return {"onset": cross(ONSET / abs(p1 - p0)), "t10": cross(0.1), "t90": cross(0.9),
            "overshoot": max(0.0, float(f.max()) - 1.0) * 100.0}


def shifted(m, delay):
    """Metrics ``m`` of a response delayed by ``delay`` [s]."""
    return {k: (v + delay if v is not None and k != "overshoot" else v) for k, v in m.items()}


def t_end_for(c, V_c, s0, s1):
    """Simulated time [s]: three times a fill-time estimate of the chamber and line."""
    p0, p1 = equilibrium(s0, c), equilibrium(s1, c)
    q = abs(valve_flow(s1, p0, c))
    fill = (V_c + c.V_L) * abs(p1 - p0) / (GAMMA * c.r * c.T * q)
    return min(max(3.0 * fill, 0.05), 2.5)
