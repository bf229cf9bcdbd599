"""The ``bench`` plant: model (1) with the effects of a laboratory bench (docs/bench.md).

The bench plant keeps the realistic plant's structure (:mod:`pneumo_fmu.model.plant`: ISO 6358
valves, end stops, sensing chain) and adds, each switchable on its own:

- pneumatic lines between each servodistributor and its chamber: a node at the valve port
  holding the line's volume and the gas column of the tube (its inertia and its Darcy
  friction, laminar then Blasius) from the node to the chamber, whose lag is the wave's
  travel time L / c (no delay is added on top of it);
- a temperature per chamber and per line node, the energy equation of a perfect gas
  (gamma = 1.4) with heat exchange to the wall, instead of a fixed polytropic exponent;
- seal friction (:mod:`pneumo_fmu.model.friction`): LuGre (Canudas de Wit et al. 1995), a
  static Stribeck map or the elasto-plastic model (Dupont et al. 2002), with levels that may
  depend on the chamber pressures and the direction of motion;
- second-order spool dynamics and a hysteresis (play) on the spool command;
- a flow characteristic that differs per valve from the controller's fitted polynomial
  (conductance gain, critical pressure ratio, null offset, a null leakage that falls as the
  spool opens);
- supply pressure droop under flow (regulator and supply line, first order);
- one sample of computation delay of the control board.

State vector ``x`` (23 floats); entries 0-7 mean what they mean in the realistic plant:

====  ========  ======  ===============================================================
 i    name      unit    meaning
====  ========  ======  ===============================================================
 0    y         m       piston position, 0 at mid-stroke
 1    v         m/s     velocity
 2    p_P       Pa      pressure of chamber P (absolute)
 3    p_N       Pa      pressure of chamber N (absolute)
 4    m_air     kg      air mass drawn from the supply since t = 0
 5    x_P       V       spool position of valve P, as an equivalent voltage
 6    x_N       V       spool position of valve N
 7    v_f       m/s     analog differentiator + first-order low-pass of the position
 8    w_P       V/s     spool velocity of valve P (second-order spool)
 9    w_N       V/s     spool velocity of valve N
 10   T_P       K       gas temperature of chamber P, p_P V_P / (r m_P) (thermal model)
 11   T_N       K       gas temperature of chamber N
 12   z         m       bristle deflection (LuGre, elasto-plastic; 0 for the Stribeck map)
 13   p_sup     Pa      supply pressure at the servodistributors (droop model)
 14   m_exh     kg      air mass exhausted to the atmosphere since t = 0
 15   m_P       kg      air mass in chamber P
 16   m_N       kg      air mass in chamber N
 17   p_LP      Pa      pressure of the node of line P, at the valve port (lines)
 18   p_LN      Pa      pressure of the node of line N
 19   m_LP      kg      air mass in line P
 20   m_LN      kg      air mass in line N
 21   q_LP      kg/s    mass flow in line P, node to chamber
 22   q_LN      kg/s    mass flow in line N
====  ========  ======  ===============================================================

Air is conserved by construction: every volume (chamber, line node) integrates its mass
m' = sum of the flows in, with the same flows as its pressure, and m_air, m_exh integrate
the valves' supply and exhaust flows with the same RK4 stages, so that
m_air - m_exh - (m_held - m_held(0)) = 0 to rounding (m_held = m_P + m_N + m_LP + m_LN,
:func:`held_air`). With the thermal model the temperatures follow from p V = m r T.

Each volume (thermal model on; h_in = sum of T_up q over its flows, supply air at the
supply temperature T_w = bench.T, any other at its upstream volume's, q_net their sum)::

    dp/dt = (gamma r h_in - gamma p dV/dt + (gamma - 1) h A (T_w - T)) / V,  dm/dt = q_net

with A = 2 S + 4 V / D the wall area of a cylinder of bore D, pi d L that of a line; with
the thermal model off, dp/dt = (k r T q_net - k p dV/dt) / V. Line (area A_l, length L,
bore d; the valve is evaluated at the node pressure p_L)::

    dq/dt = A_l / L (p_L - p - dp_f(q)),  dp_f = 2 mu L q max(64, 0.316 Re^(3/4)) / (pi rho d^4)

with Re = 4 |q| / (pi d mu) and rho the mean density of node and chamber. The piping volume
is in the line nodes when the lines are on (V_DP, V_DN are then the cylinder's own dead
volumes), in V_DP, V_DN when they are off: it is counted once. LuGre::

    dz/dt = v - sigma0 |v| z / g(v),   g(v) = F_C + (F_S - F_C) exp(-(v / v_s)^2)
    F_f = sigma0 z + sigma1 dz/dt + sigma2 v

Spool: d2x/dt2 = omega^2 (w - x) - 2 zeta omega dx/dt, w the command after the play.
Supply: tau_s dp_sup/dt = p_s - R_s q_sup - p_sup. Valve leakage: each path leaks
C_max leak leak_i / (1 + leak_fall_i |x|) at the spool opening x (a fraction of its stroke).

The continuous part is integrated by classical RK4 with equal sub-steps over each segment
where the (delayed) command is constant, no longer than ``h_max`` nor than the stiffest mode
allows (:func:`bench_stiffness`, :meth:`BenchConstants.substep`); :func:`integrate_segment`
runs the compiled twin (``pneumo_fmu.model._benchc``) of :func:`integrate_segment_python`,
the definition, to the same doubles (a test).
"""

from __future__ import annotations

import math

from .friction import (
    FRICTION_MODELS,
    elastoplastic,
    friction_levels,
    lugre,
    stribeck_level,
    stribeck_map,
)
from .params import (
    RHO0,
    T0_ISO,
    BenchEffects,
    BenchParameters,
    RealisticEffects,
    SensorParameters,
)
from .plant import (
    DT_MAX,
    Plant,
    SensorChain,
    _checked_x0,
    _project,
    checked_load,
)
from .stiffness import (  # GAMMA, MU_AIR and bench_stiffness: re-exported
    GAMMA,
    H_MAX,
    H_MIN,
    LAMBDA_H_MAX,
    LAMBDA_STABLE,
    MU_AIR,
    OSCILLATORY_MODES,
    bench_stiffness,
)
from .valve import flow_factor

try:  # the compiled twin of integrate_segment_python (optional: built with the package)
    from . import _benchc
except ImportError:  # pragma: no cover - depends on the platform
    _benchc = None

__all__ = [
    "BENCH_STATE_NAMES",
    "BenchConstants",
    "bench_rhs",
    "bench_force",
    "bench_acceleration",
    "integrate_segment",
    "integrate_segment_python",
    "integrate_period_python",
    "initial_state",
    "held_air",
    "bench_stiffness",
    "play",
    "BenchPlant",
    "GAMMA",
    "MU_AIR",
]

BENCH_STATE_NAMES = ("y", "v", "p_P", "p_N", "m_air", "x_P", "x_N", "v_f", "w_P", "w_N",
                     "T_P", "T_N", "z", "p_sup",
                     "m_exh", "m_P", "m_N", "p_LP", "p_LN", "m_LP", "m_LN", "q_LP", "q_LN")
N_BENCH = len(BENCH_STATE_NAMES)

#: Names of the packed constants, in the order of the compiled twin's struct.
_PACKED = (
    "M", "half", "S_P", "S_N", "V_P0", "V_N0", "b", "F_c", "v_c", "F_ext", "krT", "k",
    "p_s", "p_atm", "T", "r", "c_leak", "c_open", "u_max", "inv_tau", "w_v",
    "order2", "w2", "zw2", "gain_P", "gain_N", "b_cr_P", "b_cr_N", "off_P", "off_N",
    "lines", "line_L", "line_d", "c_sound", "thermal", "gamma", "h_wall", "four_D_P",
    "four_D_N", "lugre", "F_s", "F_C", "v_s", "sigma0", "sigma1", "sigma2", "droop", "R_s",
    "inv_tau_s", "rs",
    # lines / air (bench-lines)
    "V_L", "line_AL", "line_kf", "line_re", "h_line", "leak_P", "leak_N", "fall_P", "fall_N",
    "h_const", "z_rate", "v_margin",
    # friction (bench-friction)
    "fric_model", "fric_pd", "friction_p", "friction_dir", "ep_ratio", "v_reg",
)


class BenchConstants:
    """Flat, precomputed constants of the bench plant's right-hand side (hot path).

    Parameters
    ----------
    bench : BenchParameters
    effects : RealisticEffects
        Spool lag, Coulomb and viscous friction used where a bench effect is off.
    bench_effects : BenchEffects
    f_v : float
        Cut-off of the velocity low-pass [Hz].
    """

    def __init__(self, bench, effects, bench_effects, f_v=0.0):
        be = bench_effects
        self.bench, self.effects, self.bench_effects = bench, effects, be
        self.M = bench.M
        self.half = bench.l / 2
        self.S_P, self.S_N = bench.S_P, bench.S_N
        # the piping is counted once: in the line nodes when the lines are on (V_DP, V_DN are
        # then the cylinder's own dead volumes), in V_DP, V_DN when they are off
        self.V_P0 = bench.V_P0
        self.V_N0 = bench.V_N0
        self.b = bench.b * effects.b_factor
        self.F_c, self.v_c = effects.F_c, effects.v_c
        self.F_ext = bench.F_ext
        self.k = bench.k
        self.krT = bench.k * bench.r * bench.T
        self.p_s, self.p_atm, self.T, self.r = bench.p_s, bench.p_atm, bench.T, bench.r
        self.rs = RHO0 * math.sqrt(T0_ISO / bench.T)
        self.c_leak = bench.C_max * bench.leak
        self.c_open = bench.C_max * (1.0 - bench.leak)
        self.u_max = bench.u_max
        self.inv_tau = 0.0 if effects.tau_spool == 0 else 1.0 / effects.tau_spool
        self.w_v = 2.0 * math.pi * f_v
        self.order2 = 1.0 if be.spool_order == 2 else 0.0
        omega = 2.0 * math.pi * be.f_spool
        self.w2 = omega * omega
        self.zw2 = 2.0 * be.zeta_spool * omega
        self.gain_P, self.gain_N = be.gain_P, be.gain_N
        self.b_cr_P, self.b_cr_N = be.b_cr_P, be.b_cr_N
        self.off_P, self.off_N = be.offset_P, be.offset_N
        self.lines = 1.0 if be.lines else 0.0
        self.line_L, self.line_d = be.line_L, be.line_d
        self.gamma = GAMMA
        self.c_sound = math.sqrt(GAMMA * bench.r * bench.T)
        # no transport delay of the command: the wave's travel L / c is already the lag of
        # the line's node and gas column (experiments/line_wave.py: with L / c on top the
        # chamber responds L / c later than the same line cut into 20 segments)
        self.delay = 0.0
        self.thermal = 1.0 if be.thermal else 0.0
        self.h_wall = be.h_wall
        self.four_D_P = 4.0 / math.sqrt(4.0 * bench.S_P / math.pi)
        self.four_D_N = 4.0 / math.sqrt(4.0 * bench.S_P / math.pi)  # same barrel bore
        self.lugre = 1.0 if be.lugre else 0.0
        self.F_s, self.F_C, self.v_s = be.F_s, be.F_C, be.v_s
        self.sigma0, self.sigma1, self.sigma2 = be.sigma0, be.sigma1, be.sigma2
        self.droop = 1.0 if be.R_s > 0.0 else 0.0
        self.R_s = be.R_s
        self.inv_tau_s = 1.0 / be.tau_s
        # lines / air (bench-lines)
        area = math.pi / 4.0 * be.line_d**2
        self.V_L = area * be.line_L
        self.line_AL = area / be.line_L
        self.line_kf = 2.0 * MU_AIR * be.line_L / (math.pi * be.line_d**4)
        self.line_re = 4.0 / (math.pi * be.line_d * MU_AIR)
        self.h_line = be.h_wall * math.pi * be.line_d * be.line_L
        self.leak_P, self.leak_N = be.leak_P, be.leak_N
        self.fall_P, self.fall_N = be.leak_fall_P, be.leak_fall_N
        rates = bench_stiffness(bench, effects, be, f_v)
        self.rates = rates
        h = H_MAX
        for name, rate in rates.items():
            if name != "bristle" and rate > 0.0:
                h = min(h, (LAMBDA_H_MAX if name in OSCILLATORY_MODES else LAMBDA_STABLE) / rate)
        if h < H_MIN:
            name = max(rates, key=rates.get)
            raise ValueError(f"the bench plant's {name} mode, {rates[name]:.3g} 1/s, is too "
                             f"stiff to integrate (sub-steps below {H_MIN:g} s)")
        self.h_const = h
        self.z_rate = rates["bristle"]
        # the speed a piston may gain over one control period at most, 1 ms of the largest
        # acceleration (both chambers' forces at supply pressure and the breakaway force)
        self.v_margin = 1e-3 * ((bench.S_P + bench.S_N) * bench.p_s + be.F_s) / bench.M
        # friction (bench-friction)
        self.fric_model = float(FRICTION_MODELS[be.friction_model])
        self.fric_pd = 1.0 if (be.friction_p != 0.0 or be.friction_dir != 0.0) else 0.0
        self.friction_p, self.friction_dir = be.friction_p, be.friction_dir
        self.ep_ratio, self.v_reg = be.ep_ratio, be.v_reg
        self.native = self.compiled() if _benchc is not None else None

    def substep(self, v, span, h_max=H_MAX):
        """Number of RK4 sub-steps of a segment ``span`` [s] starting at speed ``v`` [m/s]
        (:func:`integrate_segment_python`'s step rule, see :func:`bench_stiffness`)."""
        h = h_max if h_max < self.h_const else self.h_const
        if self.z_rate:
            rate = self.z_rate * ((v if v > 0.0 else -v) + self.v_margin)
            if rate * h > LAMBDA_STABLE:
                h = LAMBDA_STABLE / rate
        n = math.ceil(span / h - 1e-9)
        return n if n > 1 else 1

    def compiled(self):
        """These constants packed for ``pneumo_fmu.model._benchc.integrate``."""
        return _benchc.constants(tuple(float(getattr(self, n)) for n in _PACKED))


def _iso(C, p_up, p_down, b_cr, rs):
    """ISO 6358 mass flow (:func:`pneumo_fmu.model.valve.iso6358_flow`) with its temperature
    factor rs = rho_0 sqrt(T_0 / T) given [kg/m3]."""
    if p_down > p_up:
        return -_iso(C, p_down, p_up, b_cr, rs)
    return C * p_up * rs * flow_factor(p_down / p_up, b_cr)


def _valve(s, off, gain, b_cr, leak, fall, p, rs_ch, p_sup, c):
    """(supply-path, exhaust-path) mass flows of one valve [kg/s], both >= 0 normally.

    The spool opening x = s / u_max + off, clipped to [-1, 1], opens one path by c_open |x|;
    each path also leaks ``c_leak leak / (1 + fall |x|)``: the null leakage of the valve
    (``leak`` times the bench's), largest at null and falling as the spool moves away from it
    (the sealing overlap lengthens; ``fall`` = 0: a constant leak, the realistic plant's).
    ``p`` is the pressure at the valve's outlet port and ``rs_ch`` the temperature factor of
    the gas there [kg/m3].
    """
    x = s / c.u_max + off
    x = 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)
    a = x if x > 0.0 else -x
    c_l = c.c_leak * leak / (1.0 + fall * a)
    c_sup = gain * (c_l + c.c_open * (x if x > 0.0 else 0.0))
    c_exh = gain * (c_l + c.c_open * (-x if x < 0.0 else 0.0))
    return _iso(c_sup, p_sup, p, b_cr, c.rs), _iso(c_exh, p, c.p_atm, b_cr, rs_ch)


def _tube(q, p_in, p_out, rho, c):
    """dq/dt of the mass flow q [kg/s] in a line from its inlet node (pressure p_in [Pa]) to
    its chamber (p_out [Pa]): the momentum of the gas column, A / L (p_in - p_out - dp_f),
    with the Darcy drop dp_f = 2 mu L q max(64, 0.316 Re^(3/4)) / (pi rho d^4) (laminar, then
    Blasius turbulent; Re = 4 |q| / (pi d mu)) at the mean density rho [kg/m3] [kg/s2]."""
    re = c.line_re * (q if q > 0.0 else -q)
    fre = 0.316 * math.sqrt(re * math.sqrt(re))  # 0.316 Re^(3/4), cheaper than a power
    fre = fre if fre > 64.0 else 64.0
    return c.line_AL * (p_in - p_out - c.line_kf * q * fre / rho)


def bench_force(v, z, p_P, p_N, c):
    """(friction force [N], dz/dt [m/s]) at velocity v, bristle deflection z and chamber
    pressures p_P, p_N [Pa] (:mod:`pneumo_fmu.model.friction`)."""
    if c.lugre:
        F_C, F_s = c.F_C, c.F_s
        if c.fric_pd:
            F_C, F_s = friction_levels(v, F_C, F_s, p_P, p_N, c.p_atm, c.friction_p,
                                       c.friction_dir)
        g = stribeck_level(v, F_C, F_s, c.v_s)
        if c.fric_model == 1.0:
            return lugre(v, z, g, c.sigma0, c.sigma1, c.sigma2)
        if c.fric_model == 2.0:
            return stribeck_map(v, g, c.sigma2, c.v_reg), 0.0
        return elastoplastic(v, z, g, F_C, c.ep_ratio, c.sigma0, c.sigma1, c.sigma2)
    f = c.b * v
    if c.F_c:
        f = f + c.F_c * math.tanh(v / c.v_c)
    return f, 0.0


def bench_acceleration(x, c):
    """dv/dt of the bench plant at state ``x`` [m/s2], end stops included (as
    :func:`bench_rhs`, which it equals; it needs no valve flow)."""
    y, v = x[0], x[1]
    f_f, _ = bench_force(v, x[12], x[2], x[3], c)
    f = c.S_P * x[2] - c.S_N * x[3] - f_f - c.F_ext
    if (y >= c.half and v >= 0.0 and f > 0.0) or (y <= -c.half and v <= 0.0 and f < 0.0):
        return 0.0
    return f / c.M


def _chamber(p, T, h_in, q_net, V, dV, area, S, v, c):
    """dp/dt of one volume [Pa/s]: ``h_in`` = sum of T_upstream q over the flows into it
    [K.kg/s] (thermal model), ``q_net`` their sum [kg/s], V its volume [m3], dV/dt [m3/s];
    ``area`` = 4 / D (its wall area is 2 S + area V), S v its dV/dt again for the
    polytropic form."""
    if c.thermal:
        g = c.gamma
        h_a = c.h_wall * (2.0 * S + area * V)
        return (g * c.r * h_in - g * p * dV + (g - 1.0) * h_a * (c.T - T)) / V
    return (c.krT * q_net - c.k * S * p * v) / V


def _node(p, T, h_in, q_net, c):
    """dp/dt of a line node (fixed volume V_L, wall pi d L) [Pa/s], as :func:`_chamber`."""
    if c.thermal:
        g = c.gamma
        return (g * c.r * h_in + (g - 1.0) * c.h_line * (c.T - T)) / c.V_L
    return c.krT * q_net / c.V_L


def bench_rhs(x, w_P, w_N, c):
    """Right-hand side dx/dt of the bench plant for held spool commands.

    Parameters
    ----------
    x : sequence of float
        State (see the module table), 23 floats.
    w_P, w_N : float
        Spool commands after saturation and hysteresis [V].
    c : BenchConstants

    Returns
    -------
    list of float
        dx/dt, same layout as ``x``; the derivatives of the temperatures (entries 10, 11),
        which follow from p, V and m, are 0.
    """
    y, v, p_P, p_N = x[0], x[1], x[2], x[3]
    s_P, s_N = x[5], x[6]
    if c.order2:
        ds_P, ds_N = x[8], x[9]
        dw_P = c.w2 * (w_P - s_P) - c.zw2 * x[8]
        dw_N = c.w2 * (w_N - s_N) - c.zw2 * x[9]
    elif c.inv_tau:
        ds_P = (w_P - s_P) * c.inv_tau
        ds_N = (w_N - s_N) * c.inv_tau
        dw_P = dw_N = 0.0
    else:  # no spool dynamics: the spool is at its command
        s_P, s_N = w_P, w_N
        ds_P = ds_N = dw_P = dw_N = 0.0
    V_P = c.V_P0 + c.S_P * y
    V_N = c.V_N0 - c.S_N * y
    if c.thermal:  # the gas temperature of each volume, from p V = m r T
        T_P = p_P * V_P / (c.r * x[15])
        T_N = p_N * V_N / (c.r * x[16])
    else:
        T_P = T_N = c.T
    p_sup = x[13] if c.droop else c.p_s
    if c.lines:  # the valves feed the line nodes
        p_LP, p_LN = x[17], x[18]
        if c.thermal:
            T_LP = p_LP * c.V_L / (c.r * x[19])
            T_LN = p_LN * c.V_L / (c.r * x[20])
        else:
            T_LP = T_LN = c.T
    else:  # the valves feed the chambers
        p_LP, p_LN, T_LP, T_LN = p_P, p_N, T_P, T_N
    if c.thermal:
        rs_P = RHO0 * math.sqrt(T0_ISO / T_LP)
        rs_N = RHO0 * math.sqrt(T0_ISO / T_LN)
    else:
        rs_P = rs_N = c.rs
    sup_P, exh_P = _valve(s_P, c.off_P, c.gain_P, c.b_cr_P, c.leak_P, c.fall_P, p_LP, rs_P,
                          p_sup, c)
    sup_N, exh_N = _valve(s_N, c.off_N, c.gain_N, c.b_cr_N, c.leak_N, c.fall_N, p_LN, rs_N,
                          p_sup, c)
    f_f, dz = bench_force(v, x[12], p_P, p_N, c)
    f = c.S_P * p_P - c.S_N * p_N - f_f - c.F_ext
    acc = f / c.M
    if (y >= c.half and v >= 0.0 and f > 0.0) or (y <= -c.half and v <= 0.0 and f < 0.0):
        acc = 0.0
    # valve flows in the volume they feed: supply air at the supply temperature, exhaust
    # air at the volume's own
    q_vP = sup_P - exh_P
    q_vN = sup_N - exh_N
    h_vP = c.T * sup_P - T_LP * exh_P
    h_vN = c.T * sup_N - T_LN * exh_N
    if c.lines:
        q_P, q_N = x[21], x[22]  # line flows, node to chamber
        dq_P = _tube(q_P, p_LP, p_P, (p_LP + p_P) / (c.r * (T_LP + T_P)), c)
        dq_N = _tube(q_N, p_LN, p_N, (p_LN + p_N) / (c.r * (T_LN + T_N)), c)
        h_P = (T_LP if q_P > 0.0 else T_P) * q_P  # carried at the upstream temperature
        h_N = (T_LN if q_N > 0.0 else T_N) * q_N
        dp_LP = _node(p_LP, T_LP, h_vP - h_P, q_vP - q_P, c)
        dp_LN = _node(p_LN, T_LN, h_vN - h_N, q_vN - q_N, c)
        dm_LP = q_vP - q_P
        dm_LN = q_vN - q_N
    else:
        q_P, q_N, h_P, h_N = q_vP, q_vN, h_vP, h_vN
        dq_P = dq_N = dp_LP = dp_LN = dm_LP = dm_LN = 0.0
    dp_P = _chamber(p_P, T_P, h_P, q_P, V_P, c.S_P * v, c.four_D_P, c.S_P, v, c)
    dp_N = _chamber(p_N, T_N, h_N, q_N, V_N, -(c.S_N * v), c.four_D_N, c.S_N, -v, c)
    dv_f = (v - x[7]) * c.w_v if c.w_v else 0.0
    q_sup = sup_P + sup_N
    dp_sup = (c.p_s - c.R_s * q_sup - x[13]) * c.inv_tau_s if c.droop else 0.0
    return [v, acc, dp_P, dp_N, q_sup, ds_P, ds_N, dv_f, dw_P, dw_N, 0.0, 0.0, dz, dp_sup,
            exh_P + exh_N, q_P, q_N, dp_LP, dp_LN, dm_LP, dm_LN, dq_P, dq_N]


def integrate_segment(x, w_P, w_N, span, c, h_max=H_MAX):
    """Integrate the bench plant over ``span`` [s] with held spool commands.

    Runs the compiled twin of :func:`integrate_segment_python` when available (same doubles,
    a test), the Python definition otherwise.
    """
    if c.native is not None:
        return _benchc.integrate(x, w_P, w_N, span, c.native, h_max)
    return integrate_segment_python(x, w_P, w_N, span, c, h_max)


def integrate_period_python(x, first, second, c, h_max=H_MAX):
    """:func:`integrate_segment_python` over ``first`` (if its span is > 0), then ``second``."""
    if first[2] > 0.0:
        x = integrate_segment_python(x, first[0], first[1], first[2], c, h_max)
    return integrate_segment_python(x, second[0], second[1], second[2], c, h_max)


def integrate_segment_python(x, w_P, w_N, span, c, h_max=H_MAX):
    """Integrate the bench plant over ``span`` [s] with held spool commands (definition).

    Classical RK4 with ``n = ceil(span / h_max)`` equal sub-steps, end stops and pressure
    floors applied after each.

    Parameters
    ----------
    x : sequence of float
        State at the start (23 floats).
    w_P, w_N : float
        Spool commands [V].
    span : float
        Duration [s], > 0.
    c : BenchConstants
    h_max : float
        Largest sub-step [s].

    Returns
    -------
    list of float
        State at the end.
    """
    x = list(x)
    n = c.substep(x[1], span, h_max)
    h = span / n
    hh = 0.5 * h
    h6 = h / 6.0
    rng = range(N_BENCH)
    for _ in range(n):
        k1 = bench_rhs(x, w_P, w_N, c)
        x2 = [x[i] + hh * k1[i] for i in rng]
        k2 = bench_rhs(x2, w_P, w_N, c)
        x3 = [x[i] + hh * k2[i] for i in rng]
        k3 = bench_rhs(x3, w_P, w_N, c)
        x4 = [x[i] + h * k3[i] for i in rng]
        k4 = bench_rhs(x4, w_P, w_N, c)
        x = _project([x[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]) for i in rng], c)
        if c.thermal:
            x[10] = x[2] * (c.V_P0 + c.S_P * x[0]) / (c.r * x[15])
            x[11] = x[3] * (c.V_N0 - c.S_N * x[0]) / (c.r * x[16])
    if not c.order2 and not c.inv_tau:
        x[5], x[6] = w_P, w_N
    if not c.w_v:
        x[7] = x[1]
    return x


def initial_state(x0, bench, c):
    """The bench plant's 23 states at t = 0 from ``(y0, v0, p_P0, p_N0)``: spools at 0, gas
    at the bench's temperature, the supply at p_s, each line at its chamber's pressure with
    no flow (unused, and empty, without the lines), the masses from p V = m r T."""
    y0, v0, p_P0, p_N0 = x0
    T, r = bench.T, bench.r
    m_P = p_P0 * (c.V_P0 + c.S_P * y0) / (r * T)
    m_N = p_N0 * (c.V_N0 - c.S_N * y0) / (r * T)
    V_L = c.V_L if c.lines else 0.0
    return [y0, v0, p_P0, p_N0, 0.0, 0.0, 0.0, v0, 0.0, 0.0, T, T, 0.0, bench.p_s,
            0.0, m_P, m_N, p_P0, p_N0, p_P0 * V_L / (r * T), p_N0 * V_L / (r * T), 0.0, 0.0]


def held_air(x, c):
    """Air held in the chambers and the lines [kg] (the sum of their mass states)."""
    return x[15] + x[16] + x[19] + x[20]


def play(w, u, half_width):
    """Play (backlash) hysteresis: the output follows ``u`` only beyond +/- half_width.

    >>> play(0.0, 0.04, 0.05), play(0.0, 0.3, 0.05)
    (0.0, 0.25)
    """
    if u > w + half_width:
        return u - half_width
    if u < w - half_width:
        return u + half_width
    return w


class BenchPlant(Plant):
    """Stateful bench plant: the effects of docs/bench.md over control periods.

    The command path of each valve is: the board's computation delay (0 or 1 period; a
    fraction of a period in ``const.delay``, 0 on this bench, would split the period in two
    segments with constant command), saturation to +/- u_max, the play hysteresis, then the
    spool.
    Commands before t = 0 are 0 V. The delays count in periods of the current ``dt`` (the
    communication step is assumed constant).

    Parameters
    ----------
    bench : BenchParameters, optional
    effects : RealisticEffects, optional
        What the bench uses where one of its effects is switched off.
    sensors : SensorParameters, optional
    x0 : tuple of float, optional
        Initial ``(y0, v0, p_P0, p_N0)``.
    bench_effects : BenchEffects, optional
    load : tuple of float, optional
        ``(F_step [N], t_on [s], t_off [s])``: the load step of
        :class:`~pneumo_fmu.model.plant.Plant` (checked by
        :func:`~pneumo_fmu.model.plant.checked_load`); it adds to the ``F_load`` of
        :meth:`step`.
    """

    def __init__(self, bench=None, effects=None, sensors=None, x0=None, bench_effects=None,
                 load=None):
        self.bench = BenchParameters() if bench is None else bench
        self.effects = RealisticEffects() if effects is None else effects
        self.sensors = SensorParameters() if sensors is None else sensors
        self.bench_effects = BenchEffects() if bench_effects is None else bench_effects
        self.const = BenchConstants(self.bench, self.effects, self.bench_effects,
                                    self.sensors.f_v)
        self.x0 = _checked_x0(x0, self.bench)
        self.chain = SensorChain(self.sensors, self.bench.l)
        self.load = checked_load(load)
        self._loaded_F = 0.0
        self._loaded = self.const
        self.reset()

    def reset(self):
        """Return to the initial state and restart the noise sequence."""
        self.x = initial_state(self.x0, self.bench, self.const)
        self.time = 0.0
        self.F_load = self._F_held = 0.0
        self.history = []  # the last commands (u_P, u_N), newest last
        self.hyst = [0.0, 0.0]  # outputs of the play operators [V]
        self._dt = None  # the step the delay split below was computed for
        self._half_width = 0.5 * self.bench_effects.hysteresis * self.const.u_max
        self.chain.reset()
        self.measured = self.chain.measure(self.x)

    def _split(self, dt):
        """(whole periods m, fraction) of the total command delay for a step ``dt``."""
        delay = self.const.delay / dt + self.bench_effects.comp_delay
        m = int(math.floor(delay + 1e-12))
        frac = delay - m
        return m, (0.0 if frac < 1e-12 else frac)

    def _held(self, lag):
        """The spool commands of the command ``lag`` periods old: saturated, then the play
        (its state advances)."""
        h = self.history
        u_P, u_N = h[-1 - lag] if lag < len(h) else (0.0, 0.0)
        sat, hw = self.const.u_max, self._half_width
        w_P, w_N = self.hyst
        u_P = sat if u_P > sat else (-sat if u_P < -sat else u_P)
        u_N = sat if u_N > sat else (-sat if u_N < -sat else u_N)
        if u_P > w_P + hw:
            w_P = u_P - hw
        elif u_P < w_P - hw:
            w_P = u_P + hw
        if u_N > w_N + hw:
            w_N = u_N - hw
        elif u_N < w_N - hw:
            w_N = u_N + hw
        self.hyst = [w_P, w_N]
        return w_P, w_N

    def step(self, u_P, u_N, dt, F_load=0.0):
        """Advance by ``dt`` [s], in (0, :data:`~pneumo_fmu.model.plant.DT_MAX`], with the
        board's voltages [V] and a held external force ``F_load`` [N] on the rod, positive
        in +y (:func:`~pneumo_fmu.model.plant.loaded_constants`), then sample the sensors."""
        if not 0.0 < dt <= DT_MAX:
            raise ValueError(f"plant step dt = {dt!r} s is outside (0, {DT_MAX:g}] s: split it "
                             "into shorter communication steps")
        if dt != self._dt:
            self._dt = dt
            self._m, self._frac = self._split(dt)
        m, frac = self._m, self._frac
        history = self.history
        history.append((float(u_P), float(u_N)))
        if len(history) > m + 2:
            del history[: len(history) - (m + 2)]
        force = self._force(F_load, self.time)
        c = self.constants(force)
        if frac > 0.0:
            span = frac * dt
            a_P, a_N = self._held(m + 1)
        else:
            span = a_P = a_N = 0.0
        b_P, b_N = self._held(m)
        if c.native is not None:
            self.x = _benchc.period(self.x, a_P, a_N, span, b_P, b_N, dt - span, c.native,
                                    H_MAX)
        else:
            self.x = integrate_period_python(self.x, (a_P, a_N, span), (b_P, b_N, dt - span),
                                             c)
        self.time += dt
        self.F_load, self._F_held = F_load, force
        self.measured = self.chain.measure(self.x)
        return self.x

    @property
    def acceleration(self):
        """Acceleration of the current state [m/s2] (end stops included), under the external
        force held over the last step."""
        return bench_acceleration(self.x, self.constants(self._F_held))

    @property
    def air(self):
        """``(m_exh, m_held)`` [kg]: the air exhausted to the atmosphere since t = 0, and the
        air held in the chambers and the lines now."""
        x = self.x
        return x[14], held_air(x, self.const)

    def get_state(self):
        """Complete internal state as JSON-serialisable plain data."""
        state = super().get_state()
        state["history"] = [[float(a), float(b)] for a, b in self.history]
        state["hyst"] = [float(v) for v in self.hyst]
        return state

    state_names = BENCH_STATE_NAMES

    def _state_limits(self):
        limits = super()._state_limits()
        # a second-order spool may overshoot its command: bound it at twice the stroke
        u_max = self.bench.u_max
        limits.update(x_P=(-2 * u_max, 2 * u_max), x_N=(-2 * u_max, 2 * u_max),
                      T_P=(0.0, None), T_N=(0.0, None), p_sup=(0.0, None),
                      m_exh=(0.0, None), m_P=(0.0, None), m_N=(0.0, None), p_LP=(0.0, None),
                      p_LN=(0.0, None), m_LP=(0.0, None), m_LN=(0.0, None))
        return limits

    def set_state(self, state):
        """Restore a state returned by :meth:`get_state` (nothing changes if it is invalid)."""
        history = [(float(a), float(b)) for a, b in state["history"]]
        hyst = [float(v) for v in state["hyst"]]
        if not all(math.isfinite(v) for pair in history for v in pair) or not all(
                math.isfinite(v) for v in hyst) or len(hyst) != len(self.hyst):
            raise ValueError("bench plant state: delay line or hysteresis not finite, or of "
                             "the wrong size")
        super().set_state(state)
        self.history, self.hyst = history, hyst
