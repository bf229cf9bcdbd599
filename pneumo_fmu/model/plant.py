"""Electropneumatic plant, model (1) of the paper, with end stops and the realistic effects.

State vector ``x`` (10 floats):

====  ========  ======  ===============================================================
 i    name      unit    meaning
====  ========  ======  ===============================================================
 0    y         m       piston position, 0 at mid-stroke
 1    v         m/s     velocity
 2    p_P       Pa      pressure of chamber P (absolute)
 3    p_N       Pa      pressure of chamber N (absolute)
 4    m_air     kg      air mass drawn from the supply since t = 0
 5    x_P       V       spool position of valve P, as an equivalent voltage (lag state)
 6    x_N       V       spool position of valve N
 7    v_f       m/s     analog differentiator + first-order low-pass of the position
 8    m_exh     kg      air mass exhausted to the atmosphere since t = 0
 9    m_held    kg      air mass in the two chambers
====  ========  ======  ===============================================================

m_air, m_exh and m_held integrate the valves' supply flows, their exhaust flows and the net
flow into the chambers with the same RK4 stages as the pressures, so that
m_air - m_exh - (m_held - m_held(0)) = 0 to rounding; m_held(0) = (p_P V_P + p_N V_N) / (r T)
at t = 0. The chamber air follows the flows: with k = 1 it is p V / (r T) (to the
integrator's accuracy); with k > 1 the polytropic model does not carry the gas temperature,
and m_held is the air the flows put in.

Model (1)::

    dy/dt   = v
    dv/dt   = (S_P p_P - S_N p_N - b v - F_c tanh(v / v_c) - F_ext + F_load) / M
    dp_P/dt = k r T / V_P(y) (q_P - S_P p_P v / (r T))
    dp_N/dt = k r T / V_N(y) (q_N + S_N p_N v / (r T))

with V_P(y) = V_DP + S_P (l/2 + y), V_N(y) = V_DN + S_N (l/2 - y), F_ext = p_atm (S_P - S_N),
and F_load an external force on the rod, positive in +y, held over each control period (an
input of :meth:`Plant.step`, and the ``disturbance`` scenario's load step, which opposes +y:
:func:`load_step_force`). F_load enters the integrator through its constant F_ext only
(:func:`loaded_constants`: F_ext - F_load), so there is one force balance.
The flows q are those of the physical valve (:func:`pneumo_fmu.model.valve.valve_flow`) driven by
the lagged spool, or, for the ``ideal`` plant, the controller's affine model itself.

End stops at +/- l/2 are inelastic: the piston stops there, and a force pushing outwards
does not move it. Coulomb friction is regularised (tanh, velocity scale ``v_c``) so that the
right-hand side stays Lipschitz and a fixed-step Runge-Kutta scheme converges.
"""

from __future__ import annotations

import copy
import math

from .params import (  # equilibrium_p_N, V0_MAX: re-exported, defined beside the bench
    V0_MAX,
    BenchParameters,
    RealisticEffects,
    SensorParameters,
    check_range,
    equilibrium_p_N,
)
from .sensors import SensorChain, sensor_errors  # re-exported: the plant's sensing chain
from .stiffness import H_MAX, stiffness, substep  # re-exported
from .valve import fit_affine_model, iso6358_flow

try:  # the compiled twin of integrate_python (optional: built with the package)
    from . import _plantc
except ImportError:  # pragma: no cover - depends on the platform
    _plantc = None

__all__ = [
    "PlantConstants",
    "rhs",
    "core_rhs",
    "acceleration",
    "integrate",
    "integrate_python",
    "equilibrium_p_N",
    "SensorChain",
    "sensor_errors",
    "Plant",
    "STATE_NAMES",
    "stiffness",
    "substep",
    "load_step_force",
    "checked_load",
    "loaded_constants",
]

STATE_NAMES = ("y", "v", "p_P", "p_N", "m_air", "x_P", "x_N", "v_f", "m_exh", "m_held")

#: Pressure floor kept by the integrator [Pa] (never reached by the physics).
P_FLOOR = 1.0
#: Longest control period :meth:`Plant.step` integrates in one call [s] (10^5 sub-steps):
#: a longer one is refused rather than left to run for minutes without an interrupt.
DT_MAX = 10.0
#: States that must be strictly positive (pressures, temperatures) in a restored state.
_POSITIVE_STATES = frozenset({"p_P", "p_N", "T_P", "T_N", "p_sup", "m_P", "m_N", "p_LP", "p_LN"})


class PlantConstants:
    """Flat, precomputed constants of the plant's right-hand side (hot path).

    Parameters
    ----------
    bench : BenchParameters
    effects : RealisticEffects
    valve_model : AffineValveModel, optional
        Used when ``effects.valve == "affine"``; fitted from ``bench`` when omitted.
    f_v : float
        Cut-off of the velocity low-pass [Hz] (0: the filter state follows v exactly).
    """

    __slots__ = (
        "bench", "effects", "valve_model", "M", "half", "S_P", "S_N", "V_P0", "V_N0",
        "b", "F_c", "v_c", "F_ext", "krT", "k", "rT", "p_s", "p_atm", "b_cr", "T",
        "c_leak", "c_open", "u_max", "inv_tau", "w_v", "affine", "native",
    )

    def __init__(self, bench, effects, valve_model=None, f_v=0.0):
        self.bench = bench
        self.effects = effects
        self.affine = effects.valve == "affine"
        if self.affine and valve_model is None:
            valve_model = fit_affine_model(bench)
        self.valve_model = valve_model
        self.M = bench.M
        self.half = bench.l / 2
        self.S_P = bench.S_P
        self.S_N = bench.S_N
        self.V_P0 = bench.V_P0
        self.V_N0 = bench.V_N0
        self.b = bench.b * effects.b_factor
        self.F_c = effects.F_c
        self.v_c = effects.v_c
        self.F_ext = bench.F_ext
        self.k = bench.k
        self.rT = bench.r * bench.T
        self.krT = bench.k * self.rT
        self.p_s = bench.p_s
        self.p_atm = bench.p_atm
        self.b_cr = bench.b_cr
        self.T = bench.T
        self.c_leak = bench.C_max * bench.leak
        self.c_open = bench.C_max * (1.0 - bench.leak)
        self.u_max = bench.u_max
        self.inv_tau = 0.0 if effects.tau_spool == 0 else 1.0 / effects.tau_spool
        self.w_v = 2.0 * math.pi * f_v
        self.native = self.compiled() if _plantc is not None else None

    def compiled(self):
        """These constants packed for ``pneumo_fmu.model._plantc.integrate``."""
        values = tuple(float(getattr(self, name)) for name in (
            "M", "half", "S_P", "S_N", "V_P0", "V_N0", "b", "F_c", "v_c", "F_ext", "krT", "k",
            "p_s", "p_atm", "b_cr", "T", "c_leak", "c_open", "u_max", "inv_tau", "w_v"))
        vm = self.valve_model
        if vm is None:
            return _plantc.constants(False, values, 0.0, 1.0, (0.0,), (0.0,), (0.0,))
        return _plantc.constants(True, values, vm.p_lo, vm.p_hi, vm.phi, vm.psi_pos, vm.psi_neg)


def _flows(u, p, c):
    """(flow into the chamber, flow drawn from the supply) for one valve [kg/s]."""
    if c.affine:
        q = c.valve_model.flow(u, p)
        return q, (q if q > 0.0 else 0.0)
    x = u / c.u_max
    x = 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)
    c_sup = c.c_leak + c.c_open * (x if x > 0.0 else 0.0)
    c_exh = c.c_leak + c.c_open * (-x if x < 0.0 else 0.0)
    q_sup = iso6358_flow(c_sup, c.p_s, p, c.b_cr, c.T)
    return q_sup - iso6358_flow(c_exh, p, c.p_atm, c.b_cr, c.T), q_sup


def acceleration(x, c):
    """dv/dt of model (1) at state ``x`` [m/s2], end stops included (as in :func:`core_rhs`)."""
    y, v = x[0], x[1]
    f = c.S_P * x[2] - c.S_N * x[3] - c.b * v - c.F_ext
    if c.F_c:
        f -= c.F_c * math.tanh(v / c.v_c)
    if (y >= c.half and v >= 0.0 and f > 0.0) or (y <= -c.half and v <= 0.0 and f < 0.0):
        return 0.0
    return f / c.M


def core_rhs(x, s_P, s_N, c):
    """Derivatives of y, v, p_P, p_N, m_air, v_f, m_exh and m_held for given spool positions.

    Parameters
    ----------
    x : sequence of float
        State (see the module table); the spool entries are not read.
    s_P, s_N : float
        Spool positions as equivalent voltages [V] (the inputs themselves when there is no
        spool lag).
    c : PlantConstants

    Returns
    -------
    tuple of float
        ``(dy, dv, dp_P, dp_N, dm_air, dv_f, dm_exh, dm_held)``.
    """
    y, v, p_P, p_N = x[0], x[1], x[2], x[3]
    q_P, sup_P = _flows(s_P, p_P, c)
    q_N, sup_N = _flows(s_N, p_N, c)
    acc = acceleration(x, c)
    V_P = c.V_P0 + c.S_P * y
    V_N = c.V_N0 - c.S_N * y
    dp_P = (c.krT * q_P - c.k * c.S_P * p_P * v) / V_P
    dp_N = (c.krT * q_N + c.k * c.S_N * p_N * v) / V_N
    dv_f = (v - x[7]) * c.w_v if c.w_v else 0.0
    return v, acc, dp_P, dp_N, sup_P + sup_N, dv_f, (sup_P - q_P) + (sup_N - q_N), q_P + q_N


def rhs(x, u_P, u_N, c):
    """Right-hand side dx/dt of the whole plant model for held valve voltages.

    The spool lag is the linear ODE tau dx_P/dt = sat(u_P) - x_P (and likewise for N). This
    form is the model's definition (and what a general-purpose solver integrates); the
    fixed-step :func:`integrate` solves the spool part exactly instead.

    Parameters
    ----------
    x : sequence of float
        State (see the module table).
    u_P, u_N : float
        Valve voltages [V], held over the control period (zero-order hold).
    c : PlantConstants

    Returns
    -------
    list of float
        dx/dt, same layout as ``x``.
    """
    if c.inv_tau:
        sat = c.u_max
        uP = sat if u_P > sat else (-sat if u_P < -sat else u_P)
        uN = sat if u_N > sat else (-sat if u_N < -sat else u_N)
        dxP = (uP - x[5]) * c.inv_tau
        dxN = (uN - x[6]) * c.inv_tau
        s_P, s_N = x[5], x[6]
    else:
        dxP = dxN = 0.0
        s_P, s_N = u_P, u_N
    dy, dv, dp_P, dp_N, dm, dv_f, dm_exh, dm_held = core_rhs(x, s_P, s_N, c)
    return [dy, dv, dp_P, dp_N, dm, dxP, dxN, dv_f, dm_exh, dm_held]


def _checked_x0(x0, bench, v_max=None, p_max=None):
    """The initial state ``(y0, v0, p_P0, p_N0)`` of a plant, as floats, range-checked.

    Parameters
    ----------
    x0 : sequence of 4 float or None
        Position [m], velocity [m/s], chamber pressures [Pa]; None: at rest at mid-stroke,
        p_P0 = 3e5 Pa and p_N0 at equilibrium.
    bench : BenchParameters
    v_max : float, optional
        Bound on the speed [m/s] (None: any finite velocity).
    p_max : float, optional
        Bound on the pressures [Pa] (None: any finite positive pressure).

    Raises
    ------
    ValueError
        If y0 is beyond the end stops or a value is outside its range.
    """
    if x0 is None:
        p_P0 = 3e5
        x0 = (0.0, 0.0, p_P0, equilibrium_p_N(p_P0, bench))
    half = bench.l / 2
    y0, v0, p_P0, p_N0 = (float(v) for v in x0)
    check_range("y0", y0, -half, half, low_open=False)
    check_range("v0", v0, None if v_max is None else -v_max, v_max, low_open=False)
    check_range("p_P0", p_P0, 0.0, p_max)
    check_range("p_N0", p_N0, 0.0, p_max)
    return y0, v0, p_P0, p_N0


def _project(x, c):
    """Apply the end stops and the pressure floor in place."""
    y = x[0]
    if y > c.half:
        x[0] = c.half
        if x[1] > 0.0:
            x[1] = 0.0
    elif y < -c.half:
        x[0] = -c.half
        if x[1] < 0.0:
            x[1] = 0.0
    if x[2] < P_FLOOR:
        x[2] = P_FLOOR
    if x[3] < P_FLOOR:
        x[3] = P_FLOOR
    return x


def _rk4(x, spool, t, h, c):
    """One RK4 step of ``core_rhs`` from t to t + h; ``spool(t)`` gives (s_P, s_N)."""
    sP1, sN1 = spool(t)
    sP2, sN2 = spool(t + 0.5 * h)
    sP4, sN4 = spool(t + h)
    y, v, pP, pN, m, xP, xN, vf, m_exh, m_held = x
    k1 = core_rhs(x, sP1, sN1, c)
    hh = 0.5 * h
    x2 = (y + hh * k1[0], v + hh * k1[1], pP + hh * k1[2], pN + hh * k1[3], 0.0, 0.0, 0.0,
          vf + hh * k1[5])
    k2 = core_rhs(x2, sP2, sN2, c)
    x3 = (y + hh * k2[0], v + hh * k2[1], pP + hh * k2[2], pN + hh * k2[3], 0.0, 0.0, 0.0,
          vf + hh * k2[5])
    k3 = core_rhs(x3, sP2, sN2, c)
    x4 = (y + h * k3[0], v + h * k3[1], pP + h * k3[2], pN + h * k3[3], 0.0, 0.0, 0.0,
          vf + h * k3[5])
    k4 = core_rhs(x4, sP4, sN4, c)
    h6 = h / 6.0
    return _project([
        y + h6 * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0]),
        v + h6 * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1]),
        pP + h6 * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2]),
        pN + h6 * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3]),
        m + h6 * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4]),
        xP,
        xN,
        vf + h6 * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5]),
        m_exh + h6 * (k1[6] + 2.0 * (k2[6] + k3[6]) + k4[6]),
        m_held + h6 * (k1[7] + 2.0 * (k2[7] + k3[7]) + k4[7]),
    ], c)


def _zero_crossing(x0, u, tau, dt):
    """Time in (0, dt) where x0 + (u - x0)(1 - exp(-t / tau)) crosses zero, or None."""
    if x0 == 0.0 or u == 0.0 or (x0 > 0.0) == (u > 0.0):
        return None
    t = tau * math.log((u - x0) / u)
    return t if 0.0 < t < dt else None


def integrate(x, u_P, u_N, dt, c, h_max=H_MAX):
    """Integrate the plant over one control period ``dt`` with held inputs.

    Runs the compiled twin of :func:`integrate_python` (``pneumo_fmu.model._plantc``, the same
    arithmetic in the same order) when it is available, and :func:`integrate_python`
    otherwise; both give the same doubles (a test). See :func:`integrate_python`.
    """
    if not (dt >= 0.0 and dt / h_max <= 1e12):
        raise ValueError(f"cannot integrate dt = {dt!r} s in sub-steps of {h_max!r} s")
    if c.native is not None:
        return _plantc.integrate(x, u_P, u_N, dt, c.native, h_max)
    return integrate_python(x, u_P, u_N, dt, c, h_max)


def integrate_python(x, u_P, u_N, dt, c, h_max=H_MAX):
    """Integrate the plant over one control period ``dt`` with held inputs (definition).

    The spool lag, linear with a constant input, is solved exactly; the rest of the state
    is integrated by classical RK4 with equal sub-steps no longer than ``h_max``. The period
    is first split where a spool crosses zero (the valve switches from its exhaust to its
    supply path there, a kink in the flow), so that each RK4 segment is smooth.

    Parameters
    ----------
    x : sequence of float
        State at the start of the period.
    u_P, u_N : float
        Held valve voltages [V].
    dt : float
        Period [s], > 0.
    c : PlantConstants
    h_max : float
        Largest sub-step [s].

    Returns
    -------
    list of float
        State at the end of the period.
    """
    x = list(x)
    if c.inv_tau:
        sat = c.u_max
        uP = sat if u_P > sat else (-sat if u_P < -sat else u_P)
        uN = sat if u_N > sat else (-sat if u_N < -sat else u_N)
        xP0, xN0, inv_tau = x[5], x[6], c.inv_tau
        exp = math.exp

        def spool(t):
            e = exp(-t * inv_tau)
            return uP + (xP0 - uP) * e, uN + (xN0 - uN) * e

        tau = 1.0 / inv_tau
        cuts = sorted(
            t for t in (_zero_crossing(xP0, uP, tau, dt), _zero_crossing(xN0, uN, tau, dt))
            if t is not None
        )
    else:
        def spool(t):
            return u_P, u_N

        cuts = []
    t0 = 0.0
    for t1 in cuts + [dt]:
        span = t1 - t0
        if span <= 0.0:
            continue
        n = max(1, math.ceil(span / h_max - 1e-9))
        h = span / n
        for i in range(n):
            x = _rk4(x, spool, t0 + i * h, h, c)
        t0 = t1
    x[5], x[6] = spool(dt)
    if not c.w_v:
        x[7] = x[1]
    return x


def load_step_force(t, load):
    """The force of a load step on the rod at time ``t``, positive in +y [N].

    Parameters
    ----------
    t : float
        Start of the control period [s].
    load : tuple of float or None
        ``(F_step [N], t_on [s], t_off [s])``: a force F_step opposing positive motion over
        the control periods that start in [t_on, t_off) (the ``disturbance`` scenario's
        :data:`~pneumo_fmu.model.config.LOAD_STEP`); None: no load.

    Returns
    -------
    float
        ``-F_step`` inside the window (1e-12 s of tolerance on the accumulated time), else 0.

    Examples
    --------
    >>> load_step_force(3.5, (50.0, 3.5, 5.0)), load_step_force(5.0, (50.0, 3.5, 5.0))
    (-50.0, 0.0)
    """
    if load is not None and load[1] <= t + 1e-12 < load[2]:
        return 0.0 - load[0]
    return 0.0


def checked_load(load):
    """A plant's load step, checked: the one check of every plant's ``load`` argument.

    Parameters
    ----------
    load : tuple of float or None
        ``(F_step [N], t_on [s], t_off [s])`` (:func:`load_step_force`).

    Returns
    -------
    tuple of float or None
        ``(F_step, t_on, t_off)`` as floats; None when ``load`` is None or F_step = 0.

    Raises
    ------
    ValueError
        If F_step is not finite, t_on < 0 or t_off <= t_on (one line naming the parameter,
        as the FMUs name it: F_load_step, t_load_on, t_load_off).

    Examples
    --------
    >>> checked_load((50, 3.5, 5)), checked_load((0.0, 1.0, 2.0))
    ((50.0, 3.5, 5.0), None)
    """
    if load is None or float(load[0]) == 0.0:
        return None
    F_step, t_on, t_off = (float(v) for v in load)
    check_range("F_load_step", F_step)
    check_range("t_load_on", t_on, 0.0, low_open=False)
    check_range("t_load_off", t_off, t_on)
    return (F_step, t_on, t_off)


def loaded_constants(const, F_load):
    """A copy of the plant constants ``const`` with an external force ``F_load`` on the rod.

    The one place where a load enters the force balance: F_ext becomes F_ext - F_load, so
    dv/dt = (S_P p_P - S_N p_N - friction - F_ext + F_load) / M, and the compiled constants
    are packed again.

    Parameters
    ----------
    const : PlantConstants or pneumo_fmu.model.benchplant.BenchConstants
        Constants without load (not changed).
    F_load : float
        Force on the rod, positive in +y [N].

    Returns
    -------
    PlantConstants or BenchConstants
        ``const`` itself when F_load is 0.
    """
    if F_load == 0.0:
        return const
    out = copy.copy(const)
    out.F_ext = const.F_ext - F_load
    if const.native is not None:
        out.native = out.compiled()
    return out


class Plant:
    """Stateful plant: integrates model (1) over control periods and measures it.

    Parameters
    ----------
    bench : BenchParameters, optional
    effects : RealisticEffects, optional
        Defaults to the realistic plant.
    sensors : SensorParameters, optional
    x0 : tuple of float, optional
        Initial ``(y0, v0, p_P0, p_N0)``; default: mid-stroke at rest, p_P0 = 3 bar and
        the balancing p_N0.
    valve_model : AffineValveModel, optional
        Affine model for the ideal plant (fitted from ``bench`` when omitted).
    load : tuple of float, optional
        ``(F_step [N], t_on [s], t_off [s])``: a load step, a force F_step opposing positive
        motion over the control periods that start in [t_on, t_off) (:func:`load_step_force`);
        none when omitted or F_step = 0. It adds to the ``F_load`` of :meth:`step`.

    Attributes
    ----------
    x : list of float
        Current state.
    measured : tuple of float
        Last measured ``(y, v, p_P, p_N)``.
    F_load : float
        The input ``F_load`` of the last :meth:`step`, positive in +y [N] (0 before any).
    """

    def __init__(self, bench=None, effects=None, sensors=None, x0=None, valve_model=None,
                 load=None):
        self.bench = BenchParameters() if bench is None else bench
        self.effects = RealisticEffects() if effects is None else effects
        self.sensors = SensorParameters() if sensors is None else sensors
        self.const = PlantConstants(self.bench, self.effects, valve_model, self.sensors.f_v)
        # a chamber fed by the supply does not start above it (its air would flow back)
        x0 = _checked_x0(x0, self.bench, V0_MAX, self.bench.p_s)
        #: RK4 sub-step [s]: H_MAX, or shorter for a stiff plant
        self.h_max = substep(self.bench, self.effects, self.sensors)
        self.x0 = x0
        self.chain = SensorChain(self.sensors, self.bench.l)
        self.load = checked_load(load)
        self._loaded_F = 0.0  # the force of the loaded constants kept (0: none yet)
        self._loaded = self.const
        self.reset()

    def reset(self):
        """Return to the initial state and restart the noise sequence."""
        y0, v0, p_P0, p_N0 = self.x0
        c = self.const
        m_held = (p_P0 * (c.V_P0 + c.S_P * y0) + p_N0 * (c.V_N0 - c.S_N * y0)) / c.rT
        self.x = [y0, v0, p_P0, p_N0, 0.0, 0.0, 0.0, v0, 0.0, m_held]
        self.time = 0.0
        self.F_load = 0.0
        self._F_held = 0.0  # the whole external force of the last step [N], +y
        self.chain.reset()
        self.measured = self.chain.measure(self.x)

    def constants(self, F_load=0.0):
        """The integrator's constants with the external force ``F_load`` [N], +y, on the
        rod: :attr:`const` for 0, else :func:`loaded_constants` (packed again only when the
        force changes)."""
        if F_load == 0.0:
            return self.const
        if F_load != self._loaded_F:
            self._loaded = loaded_constants(self.const, F_load)
            self._loaded_F = F_load
        return self._loaded

    def _force(self, F_load, t):
        """The whole external force [N], +y, over the period starting at ``t``: the input
        ``F_load`` and the load step (:func:`load_step_force`)."""
        if not math.isfinite(F_load):
            raise ValueError(f"input F_load = {F_load!r} N is not finite")
        if self.load is None:
            return F_load
        return F_load + load_step_force(t, self.load)

    def step(self, u_P, u_N, dt, F_load=0.0):
        """Advance by ``dt`` [s], in (0, :data:`DT_MAX`], with held voltages [V] and a held
        external force ``F_load`` [N] on the rod, positive in +y, then sample the sensors."""
        if not 0.0 < dt <= DT_MAX:
            raise ValueError(f"plant step dt = {dt!r} s is outside (0, {DT_MAX:g}] s: split it "
                             "into shorter communication steps")
        force = self._force(F_load, self.time)
        self.x = integrate(self.x, u_P, u_N, dt, self.constants(force), self.h_max)
        self.time += dt
        self.F_load, self._F_held = F_load, force
        self.measured = self.chain.measure(self.x)
        return self.x

    @property
    def air(self):
        """``(m_exh, m_held)`` [kg]: the air exhausted to the atmosphere since t = 0, and the
        air held in the chambers now."""
        return self.x[8], self.x[9]

    @property
    def acceleration(self):
        """Acceleration of the current state [m/s2] (end stops included), under the external
        force held over the last step (as an FMU gives it: the force of the next step is
        not known yet; 0 before any step)."""
        return acceleration(self.x, self.constants(self._F_held))

    def get_state(self):
        """Complete internal state as JSON-serialisable plain data."""
        return {
            "x": [float(v) for v in self.x],
            "time": float(self.time),
            "measured": [float(v) for v in self.measured],
            "rng": self.chain.get_state(),
            "F_load": float(self.F_load),
            "F_held": float(self._F_held),
        }

    #: names of the states of :attr:`x`, in order
    state_names = STATE_NAMES

    def _state_limits(self):
        """``{state: (low, high)}`` of a physical state (None: unbounded)."""
        half = self.bench.l / 2
        u_max = self.bench.u_max
        return {"y": (-half, half), "p_P": (0.0, None), "p_N": (0.0, None),
                "m_air": (0.0, None), "x_P": (-u_max, u_max), "x_N": (-u_max, u_max),
                "m_exh": (0.0, None), "m_held": (0.0, None)}

    def set_state(self, state):
        """Restore a state returned by :meth:`get_state`.

        Raises
        ------
        ValueError
            If the state is not physical for this plant (position beyond the end stops, a
            pressure not positive, air mass negative, a spool beyond u_max, a non-finite
            value); nothing is changed then.
        """
        x = [float(v) for v in state["x"]]
        time = float(state["time"])
        measured = tuple(float(v) for v in state["measured"])
        F_load = float(state.get("F_load", 0.0))
        F_held = float(state.get("F_held", F_load))
        names = self.state_names
        if len(x) != len(names) or len(measured) != 4:
            raise ValueError(f"plant state must hold {len(names)} states and 4 measurements")
        limits = self._state_limits()
        for name, value in zip(names, x, strict=True):
            lo, hi = limits.get(name, (None, None))
            try:
                check_range(name, value, lo, hi, low_open=name in _POSITIVE_STATES)
            except ValueError as exc:
                raise ValueError(str(exc).replace("parameter ", "state ", 1)) from None
        if not all(math.isfinite(v) for v in (time, *measured, F_load, F_held)) or time < 0.0:
            raise ValueError("plant state: time, measured values or F_load not finite")
        chain = SensorChain(self.sensors, self.bench.l)
        chain.set_state(state["rng"])
        self.x, self.time, self.measured, self.chain = x, time, measured, chain
        self.F_load, self._F_held = F_load, F_held
