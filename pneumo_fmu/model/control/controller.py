"""The sampled controller: :class:`SlidingModeController` and the choice of its options."""

from __future__ import annotations

import copy

from ..params import ControllerGains, check_range
from .estimators import levant_differentiator, lugre_step, model_observer, observer_friction
from .feedback import (
    ControllerModel,
    Phi_term,
    allocate_saturated,
    alpha_term,
    decouple,
    feedback_A,
)
from .laws import (
    continuous_twisting,
    continuous_twisting_gains,
    discontinuous_integral,
    discontinuous_integral_gains,
    implicit_prescribed_convergence,
    implicit_pressure_law,
    implicit_super_twisting,
    implicit_super_twisting_sigma,
    implicit_twisting,
    prescribed_convergence,
    pressure_law,
    super_twisting,
    super_twisting_gains,
    super_twisting_sigma,
    twisting,
)
from .options import (
    ACCEL_ESTIMATORS,
    DIFFERENTIATORS,
    DISCRETIZATIONS,
    LAWS,
    OBSERVERS,
    PRESSURE_LAWS,
)

try:  # the compiled twin of SlidingModeController.step (optional: built with the package)
    from .. import _controlc
except ImportError:  # pragma: no cover - depends on the platform
    _controlc = None

__all__ = ["SlidingModeController"]


class SlidingModeController:
    """Sampled sliding-mode position and pressure controller (paper, section III).

    Parameters
    ----------
    law : {"twisting", "prescribed"}
        Position law: twisting (34) or the prescribed convergence law (35)-(36).
    gains : ControllerGains, optional
    model : ControllerModel, optional
        The nominal model the controller believes.
    Ts : float
        Sampling period [s].
    accel : {"differentiate", "model"}
        Acceleration estimate: derivative of the measured velocity (by ``differentiator``),
        or the nominal model F / M from the measured states. The model-based estimate is
        exact on the ideal plant but biased by any unmodelled force (Coulomb friction, mass
        error); with ``differentiator="levant"`` the differentiator estimates that bias
        (the model is the known part of v', as in the sliding-mode observer of Davila,
        Fridman and Levant 2005, IEEE TAC 50(11)).
    pressure_law : {"smc", "super-twisting"}
        First-order sliding mode (33) (the paper's) or the super-twisting algorithm (S1),
        a continuous control with gains from ``gains.L_p`` by (S3).
    discretization : {"explicit", "implicit"}
        Sampling of the sign functions of every law: explicit (the paper's) or implicit,
        backward Euler (I1)-(I9).
    equivalent_control : bool
        Add the nominal equivalent control: v1 = -alpha_nom + w1, v2 = -Phi_nom + w2 with
        alpha (23) and Phi (24) of the fitted model, so that the switching parts w1, w2
        only cover the residual alpha - alpha_nom, Phi - Phi_nom.
    differentiator : {"difference", "levant"}
        Derivative of the measured velocity: backward difference low-passed with
        ``gains.tau_a`` (the paper's), or Levant's robust exact differentiator (D1) of
        order ``gains.diff_order`` and filtering constant ``gains.L_a``, whose estimate
        z_0 of the velocity then replaces the measured velocity in s1, s1' and the
        feedback (z_1 is the acceleration).

    Notes
    -----
    :meth:`step` is the controller's whole sampled behaviour: given the samples at t_k it
    returns u_k, held by the plant over [t_k, t_k + Ts). The defaults are the paper's
    controller, computed exactly as before these options existed.

    With the paper's options (either law, either acceleration estimator), :meth:`step`
    runs the compiled twin ``pneumo_fmu.model._controlc`` where it was built: the same
    doubles, bit for bit (a test), about three times faster. ``native`` holds its constants
    (None: every step runs the Python definition, which stays the reference; set it to None
    to force that). The twin declines any sample it could compute otherwise than Python
    (a non-float input, a zero divisor), and that sample runs in Python.
    """

    def __init__(self, law="twisting", gains=None, model=None, Ts=1e-3, accel="differentiate",
                 pressure_law="smc", discretization="explicit", equivalent_control=False,
                 differentiator="difference", observer="none"):
        if law not in LAWS:
            raise ValueError(f"law {law!r} is not one of {', '.join(LAWS)}")
        if accel not in ACCEL_ESTIMATORS:
            raise ValueError(
                f"acceleration estimator {accel!r} is not one of {', '.join(ACCEL_ESTIMATORS)}"
            )
        _check_option("pressure law", pressure_law, PRESSURE_LAWS)
        _check_option("discretization", discretization, DISCRETIZATIONS)
        _check_option("differentiator", differentiator, DIFFERENTIATORS)
        _check_option("observer", observer, OBSERVERS)
        if not isinstance(equivalent_control, bool):
            raise ValueError(f"equivalent_control = {equivalent_control!r} is not a bool")
        self.law = law
        self.gains = ControllerGains() if gains is None else gains
        #: the nominal model given; :attr:`model` is the one the controller uses (without
        #: its viscous friction when the LuGre model of ``gains.lugre_sigma0`` holds it)
        self.nominal_model = ControllerModel() if model is None else model
        self.Ts = check_range("Ts", Ts, 0.0, 0.1)
        self.accel = accel
        self.pressure_law = pressure_law
        self.discretization = discretization
        self.equivalent_control = equivalent_control
        self.differentiator = differentiator
        self.observer = observer
        #: True when the observer runs the LuGre friction model of ``gains.lugre_sigma0``
        self.lugre = observer != "none" and self.gains.lugre_sigma0 > 0.0
        self.model = _friction_model(self.nominal_model, self.lugre)
        self.st_gains = super_twisting_gains(self.gains.L_p, self.gains.st_margin)
        #: gains of the continuous position law (None for the paper's laws), and those of
        #: its start-of-motion window (from L_y_start)
        self.position_gains = _position_gains(law, self.gains)
        self.start_gains = _start_gains(law, self.gains, self.position_gains)
        #: True when every option is the paper's (the default)
        self.paper = (pressure_law == "smc" and discretization == "explicit"
                      and not equivalent_control and differentiator == "difference")
        #: the paper's laws with the measurements as they are (no continuous law, no observer)
        self.paper = self.paper and law in ("twisting", "prescribed") and observer == "none"
        self.native = self._compiled()
        self.reset()

    def _compiled(self):
        """Constants of the compiled twin of :meth:`step`, or None where it does not apply."""
        if _controlc is None or not self.paper or self.gains.allocate:
            return None  # (the twin has no allocation)
        g, cm = self.gains, self.model
        vm = cm.valve
        gains = (g.lambda_, g.lambda_m, g.lambda_M, g.alpha, g.k, g.C1, g.k1, g.tau_a)
        model = (cm.M, cm.b, cm.S_P, cm.S_N, cm.V_P0, cm.V_N0, cm.krT, cm.k, cm.F_ext,
                 cm.u_max)
        valve = (vm.p_lo, vm.p_hi, vm.psi_floor)
        numbers = gains + model + valve + tuple(vm.psi_pos) + tuple(vm.psi_neg)
        if (not all(type(x) is float for x in numbers) or len(vm.psi_pos) != len(vm.psi_neg)
                or not 1 <= len(vm.psi_pos) <= 16):
            return None  # the twin computes in doubles only
        return _controlc.constants(self.law == "prescribed", self.accel == "model", gains,
                                   model, (*valve, vm.psi_pos, vm.psi_neg))

    def reset(self):
        """Forget the past samples."""
        self.v_prev = 0.0
        self.a_est = 0.0
        self.started = False
        self.outputs = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        #: integral term z of the super-twisting pressure law [Pa/s]
        self.z_st = 0.0
        #: estimates z_0..z_n of Levant's differentiator (v, a, ...)
        self.z_diff = [0.0] * (int(self.gains.diff_order) + 1)
        self.v_est = 0.0
        #: integral term eta of the continuous position laws [m/s3], and its next value
        self.eta = 0.0
        self._eta_next = 0.0
        #: estimate (y, v, d, p_P, p_N) of the model observer (None before the first sample)
        self.x_obs = None
        #: desired velocity of the previous sample [m/s] (the observer's start of motion)
        self.v_d_prev = 0.0
        #: time since the last start of motion [s] (None before the first)
        self.since_start = None
        #: inputs issued but not yet at the chambers in the observer's prediction, oldest
        #: first (``gains.obs_delay`` of them)
        self.u_pending = [(0.0, 0.0)] * int(self.gains.obs_delay)
        #: bristle state [m] and force [N] of the observer's LuGre model (lugre_sigma0 > 0),
        #: and the force's rate over the last sample [N/s]
        self.z_fr = 0.0
        self.F_fr = 0.0
        self.dF_fr = 0.0

    def get_state(self):
        """Internal state as JSON-serialisable plain data."""
        return {
            "v_prev": float(self.v_prev),
            "a_est": float(self.a_est),
            "started": bool(self.started),
            "outputs": [float(v) for v in self.outputs],
            "z_st": float(self.z_st),
            "z_diff": [float(v) for v in self.z_diff],
            "eta": float(self.eta),
            "x_obs": None if self.x_obs is None else [float(v) for v in self.x_obs],
            "v_d_prev": float(self.v_d_prev),
            "since_start": None if self.since_start is None else float(self.since_start),
            "u_pending": [[float(u_P), float(u_N)] for u_P, u_N in self.u_pending],
            "z_fr": float(self.z_fr),
            "F_fr": float(self.F_fr),
        }

    def set_state(self, state):
        """Restore a state returned by :meth:`get_state` (nothing changes if it is invalid)."""
        v_prev = float(state["v_prev"])
        a_est = float(state["a_est"])
        started = bool(state["started"])
        outputs = tuple(float(v) for v in state["outputs"])
        z_st = float(state.get("z_st", 0.0))
        z_diff = [float(v) for v in state.get("z_diff", self.z_diff)]
        eta = float(state.get("eta", 0.0))
        x_obs = state.get("x_obs")
        x_obs = None if x_obs is None else [float(v) for v in x_obs]
        v_d_prev = float(state.get("v_d_prev", 0.0))
        since_start = state.get("since_start")
        since_start = None if since_start is None else float(since_start)
        u_pending = [(float(u_P), float(u_N)) for u_P, u_N in state.get("u_pending", ())]
        z_fr, F_fr = float(state.get("z_fr", 0.0)), float(state.get("F_fr", 0.0))
        if len(u_pending) != int(self.gains.obs_delay):
            raise ValueError(f"controller state: {len(u_pending)} pending inputs, the "
                             f"observer's delay is {int(self.gains.obs_delay)} samples")
        if len(outputs) != 6 or len(z_diff) != int(self.gains.diff_order) + 1:
            raise ValueError("controller state: wrong number of outputs or differentiator "
                             "estimates")
        if x_obs is not None and len(x_obs) != 5:
            raise ValueError("controller state: wrong number of observer states")
        self.v_prev, self.a_est, self.started, self.outputs = v_prev, a_est, started, outputs
        self.z_st, self.z_diff, self.eta, self.x_obs = z_st, z_diff, eta, x_obs
        self.v_d_prev, self.since_start, self.u_pending = v_d_prev, since_start, u_pending
        self.z_fr, self.F_fr = z_fr, F_fr

    def set_gains(self, gains):
        """Use other gains from the next sample on (tunable gains); the state is kept.

        Every quantity derived from the gains is derived again: the super-twisting gains,
        those of a continuous position law and the compiled twin's constants.

        Parameters
        ----------
        gains : ControllerGains
            Validated already; its ``diff_order`` must be the running one (the
            differentiator's state has that many estimates).
        """
        if int(gains.diff_order) != int(self.gains.diff_order):
            raise ValueError(f"parameter diff_order = {gains.diff_order!r} cannot change "
                             f"while running (it is {self.gains.diff_order!r})")
        if int(gains.obs_delay) != int(self.gains.obs_delay):
            raise ValueError(f"parameter obs_delay = {gains.obs_delay!r} cannot change "
                             f"while running (it is {self.gains.obs_delay!r})")
        position_gains = _position_gains(self.law, gains)
        start_gains = _start_gains(self.law, gains, position_gains)
        self.st_gains = super_twisting_gains(gains.L_p, gains.st_margin)
        self.gains = gains
        self.lugre = self.observer != "none" and gains.lugre_sigma0 > 0.0
        self.model = _friction_model(self.nominal_model, self.lugre)
        self.position_gains, self.start_gains = position_gains, start_gains
        self.native = self._compiled()

    def _estimate_acceleration(self, y, v, p_P, p_N, dt):
        cm = self.model
        if self.differentiator == "levant":
            known = 0.0
            if self.accel == "model":
                known = (cm.S_P * p_P - cm.S_N * p_N - cm.b * v - cm.F_ext) / cm.M
            if not self.started:
                self.z_diff = [v] + [0.0] * (len(self.z_diff) - 1)
                self.started = True
            a = known + self.z_diff[1]
            self.v_est = self.z_diff[0]
            self.z_diff = levant_differentiator(self.z_diff, v, self.gains.L_a, dt, known)
            self.a_est = a
            return a
        if self.accel == "model":
            return (cm.S_P * p_P - cm.S_N * p_N - cm.b * v - cm.F_ext) / cm.M
        if not self.started:
            self.v_prev = v
            self.started = True
            return 0.0
        raw = (v - self.v_prev) / dt
        self.v_prev = v
        tau = self.gains.tau_a
        # backward-Euler discretisation of tau da/dt = raw - a
        self.a_est += (raw - self.a_est) * dt / (tau + dt)
        return self.a_est

    def step(self, meas, ref, dt=None):
        """Compute the control for one sample.

        Parameters
        ----------
        meas : sequence of float
            Measured ``(y [m], v [m/s], p_P [Pa], p_N [Pa])`` at t_k.
        ref : sequence of float
            ``(y_d, v_d, a_d, j_d, p_Pd, dp_Pd)`` at t_k.
        dt : float, optional
            Time since the previous sample [s] (default: ``Ts``), used by the velocity
            differentiator; also the hold period of the implicit laws' prediction.

        Returns
        -------
        tuple of float
            ``(u_P [V], u_N [V], s1 [m/s], s1_dot [m/s2], s2 [Pa], a_est [m/s2])``.
        """
        h = self.Ts if dt is None else dt
        if self.native is not None:
            done = _controlc.step(self.native, meas, ref, h, self.v_prev, self.a_est,
                                  self.started)
            if done is not None:
                self.outputs, self.v_prev, self.a_est, self.started = done
                return self.outputs
        y, v, p_P, p_N = meas[0], meas[1], meas[2], meas[3]
        g = self.gains
        cm = self.model
        a = self._estimate_acceleration(y, v, p_P, p_N, h)
        if self.differentiator == "levant":
            v = self.v_est  # the differentiator's z_0: the velocity, filtered
        in_window = False
        if self.observer != "none" or self.position_gains is not None:
            start, in_window = self._motion_clock(ref[1], h)
        if self.observer != "none":
            y, v, p_P, p_N, a = self._observe(meas, h, ref[1], start, in_window)
        lam = g.lambda_
        s1 = lam * (y - ref[0]) + (v - ref[1])
        s1_dot = lam * (v - ref[1]) + (a - ref[2])
        s2 = p_P - ref[4]
        w1, w2, z_next = self.switching_parts(s1, s1_dot, s2, h, in_window)
        if self.equivalent_control:
            w1 -= alpha_term(y, v, p_P, p_N, cm)
            w2 -= Phi_term(y, p_P, cm)
        A1, A2 = feedback_A(y, v, a, p_P, p_N, ref, lam, cm)
        if self.lugre:
            A1 += self.dF_fr / cm.M  # the friction's rate, which the jerk of y'' carries
        u_P, u_N = decouple(A1 + w1, A2 + w2, y, p_P, p_N, cm)
        if g.allocate:
            u_P, u_N = allocate_saturated(A1 + w1, u_P, u_N, y, p_P, p_N, cm)
        u_max = cm.u_max
        if self.pressure_law == "super-twisting" and abs(u_P) >= u_max and (
                (z_next - self.z_st) * u_P > 0.0):
            z_next = self.z_st  # anti-windup: no integration further into the saturation
        self.z_st = z_next
        if self.position_gains is not None:
            self._commit_eta(u_N, u_max)
        u_P = u_max if u_P > u_max else (-u_max if u_P < -u_max else u_P)
        u_N = u_max if u_N > u_max else (-u_max if u_N < -u_max else u_N)
        self.outputs = (u_P, u_N, s1, s1_dot, s2, a)
        return self.outputs

    def switching_parts(self, s1, s1_dot, s2, h, in_window=False):
        """Switching parts ``(w1 [m/s3], w2 [Pa/s], z_next [Pa/s])`` of the selected laws.

        Pure in the controller's state: ``z_next`` is the super-twisting integral term for
        the next sample (unchanged with the first-order pressure law). ``in_window``: the
        sample is in the start-of-motion window, where a continuous position law takes the
        gains of ``L_y_start``.
        """
        g = self.gains
        implicit = self.discretization == "implicit"
        if self.position_gains is not None:
            w1 = self._continuous_position(s1, s1_dot, h, implicit, in_window)
        elif self.law == "twisting":
            w1 = (implicit_twisting(s1, s1_dot, g.lambda_m, g.lambda_M, h) if implicit
                  else twisting(s1, s1_dot, g.lambda_m, g.lambda_M))
        else:
            w1 = (implicit_prescribed_convergence(s1, s1_dot, g.alpha, g.k, h) if implicit
                  else prescribed_convergence(s1, s1_dot, g.alpha, g.k))
        z_next = self.z_st
        if self.pressure_law == "smc":
            w2 = implicit_pressure_law(s2, g.C1, g.k1, h) if implicit else pressure_law(
                s2, g.C1, g.k1)
        else:
            k1s, k2s = self.st_gains
            if implicit:
                w2, z_next, _ = implicit_super_twisting(s2, self.z_st, k1s, k2s, h)
            else:
                w2, z_next = super_twisting(s2, self.z_st, k1s, k2s, h)
        return w1, w2, z_next

    def _motion_clock(self, v_d, h):
        """``(start, in_window)`` at this sample: a start of motion (v_d leaves 0), and
        whether the sample lies in the start-of-motion window of ``gains.start_window``."""
        start = self.v_d_prev == 0.0 and v_d != 0.0
        self.v_d_prev = v_d
        if start:
            self.since_start = 0.0
        elif self.since_start is not None:
            self.since_start += h
        # half a sample of slack: a window of n periods holds n samples whatever the rounding
        in_window = (self.since_start is not None
                     and self.since_start + 0.5 * h < self.gains.start_window)
        return start, in_window

    def _observe(self, meas, h, v_d, start=False, in_window=False):
        """Estimates ``(y, v, p_P, p_N, a)`` of the model observer at this sample."""
        cm, g = self.model, self.gains
        omega = g.obs_omega_start if in_window and g.obs_omega_start > 0.0 else g.obs_omega
        u = self.outputs[:2]  # issued at the last sample, held over the last period
        if self.u_pending:  # ... but reaching the chambers obs_delay samples later
            u, self.u_pending = self.u_pending[0], [*self.u_pending[1:], u]
        if self.x_obs is None:
            self.x_obs = [meas[0], 0.0, 0.0, meas[2], meas[3]]
        else:
            if g.obs_reset and start:
                # start of motion: the stiction that d^ held at rest reverses with the motion
                self.x_obs[2] = 0.0
            if self.lugre:  # the last sample's friction force held over the period, as a load
                self.x_obs = model_observer(self.x_obs, meas, u, h, cm, omega, g.obs_lp,
                                            F_load=self.F_fr)
            else:
                self.x_obs = model_observer(self.x_obs, meas, u, h, cm,
                                            omega, g.obs_lp, g.obs_F_c, g.obs_v_c,
                                            g.obs_F_ff, v_d, g.obs_v_ff)
        y, v, d, p_P, p_N = self.x_obs
        if self.lugre:
            self.z_fr, friction = lugre_step(self.z_fr, v, h, g.lugre_F_C, g.lugre_F_s,
                                             g.lugre_v_s, g.lugre_sigma0, g.lugre_sigma1,
                                             g.lugre_sigma2)
            self.F_fr, self.dF_fr = friction, (friction - self.F_fr) / h
        else:
            friction = cm.b * v
        a = (cm.S_P * p_P - cm.S_N * p_N - friction - cm.F_ext) / cm.M + d
        if not self.lugre and (g.obs_F_c > 0.0 or g.obs_F_ff > 0.0):
            a -= observer_friction(v, v_d, g.obs_F_c, g.obs_F_ff, g.obs_v_c, g.obs_v_ff) / cm.M
        return y, v, p_P, p_N, a

    def _continuous_position(self, s1, s1_dot, h, implicit, in_window=False):
        """v1 of a continuous position law; keeps its integral term's next value."""
        k = self.start_gains if in_window else self.position_gains
        if self.law == "continuous-twisting":
            w1, self._eta_next = continuous_twisting(s1, s1_dot, self.eta, k, h)
        elif self.law == "discontinuous-integral":
            w1, self._eta_next = discontinuous_integral(s1, s1_dot, self.eta, k, h)
        else:
            law = implicit_super_twisting_sigma if implicit else super_twisting_sigma
            w1, self._eta_next = law(s1, s1_dot, self.eta, self.gains.c_sigma, k, h)
        return w1

    def _commit_eta(self, u_N, u_max):
        """Advance the position law's integral term, not further into a saturation of u_N.

        v1 enters u_N with the negative coefficient 1 / B12: a growing eta lowers u_N.
        """
        if abs(u_N) >= u_max and (self._eta_next - self.eta) * u_N < 0.0:
            return
        self.eta = self._eta_next


def _friction_model(model, lugre):
    """The model the controller uses: ``model`` without its viscous friction b v when the
    observer's LuGre model (whose sigma2 v holds it) is on."""
    if lugre and model.b != 0.0:
        model = copy.copy(model)
        model.b = 0.0
    return model


def _position_gains(law, gains):
    """Gains of a continuous position law from ``gains.L_y`` (None for the paper's laws)."""
    if law == "continuous-twisting":
        return continuous_twisting_gains(gains.L_y)
    if law == "discontinuous-integral":
        return discontinuous_integral_gains(gains.L_y)
    if law == "super-twisting":
        return super_twisting_gains(gains.L_y, gains.st_margin)
    return None


def _start_gains(law, gains, position_gains):
    """Gains of a continuous position law in the start-of-motion window (from
    ``gains.L_y_start``; ``position_gains`` where it is 0 or the law is the paper's)."""
    if position_gains is None or gains.L_y_start <= 0.0:
        return position_gains
    return _position_gains(law, gains.replace(L_y=gains.L_y_start))


def _check_option(what, value, table):
    if value not in table:
        raise ValueError(f"{what} {value!r} is not one of {', '.join(table)}")
