"""The controller's estimators as objects, one per option, each owning its state.

A differentiator (:data:`~.options.DIFFERENTIATORS`) gives the velocity and the acceleration
the laws use; the model observer (:data:`~.options.OBSERVERS` ``"high-gain"``) replaces them,
and the measurements, by its estimates; the motion clock counts the time since the last start
of motion for the observer and the continuous position laws. Each object holds the keys of
:meth:`~.controller.SlidingModeController.get_state` it owns (``state_keys``), reads its
gains from the :class:`~pneumo_fmu.model.params.ControllerGains` it was given, and computes
exactly what the controller computed before these objects existed.
"""

from __future__ import annotations

from .estimators import levant_differentiator, lugre_step, model_observer, observer_friction

__all__ = ["FRICTION_RATE_CUTOFF", "FilteredDifference", "LevantEstimator", "ModelObserver",
           "MotionClock", "make_differentiator"]


#: Cut-off of the first-order low-pass on the LuGre friction force's rate before it enters
#: the jerk feedforward [rad/s] (480 Hz, a third of the Nyquist frequency at Ts = 1 ms): it
#: takes out the sample-to-sample spikes of stiff bristles (sigma0 |v| / F_C reaches tens of
#: thousands of rad/s with a physical pre-sliding) and little of the rate a matching model
#: predicts; lower cut-offs lag the feedforward (docs/controller.md, "Commissioning").
FRICTION_RATE_CUTOFF = 3000.0


def _model_acceleration(p_P, p_N, v, cm):
    """The nominal acceleration F / M [m/s2] of model (3) from the measured states."""
    return (cm.S_P * p_P - cm.S_N * p_N - cm.b * v - cm.F_ext) / cm.M


class _Differentiator:
    """An estimator of the velocity and the acceleration from the measured velocity.

    Parameters
    ----------
    gains : ControllerGains
    model_accel : bool
        Use the nominal model's acceleration (``accel="model"``).
    """

    def __init__(self, gains, model_accel):
        self.gains = gains
        self.model_accel = model_accel
        self.reset()

    def set_gains(self, gains):
        """Read the gains from ``gains`` from the next sample on."""
        self.gains = gains


class FilteredDifference(_Differentiator):
    """The paper's acceleration estimate: the backward difference of the measured velocity,
    low-passed with ``gains.tau_a`` [s] (or, with ``model_accel``, the nominal F / M
    instead of differentiating)."""

    state_keys = ("v_prev", "a_est", "started")

    def reset(self):
        """Forget the past samples."""
        self.v_prev = 0.0
        self.a_est = 0.0
        self.started = False

    def estimate(self, y, v, p_P, p_N, h, cm):
        """``(v [m/s], a [m/s2])`` at this sample (v is the measured velocity)."""
        if self.model_accel:
            return v, _model_acceleration(p_P, p_N, v, cm)
        if not self.started:
            self.v_prev = v
            self.started = True
            return v, 0.0
        raw = (v - self.v_prev) / h
        self.v_prev = v
        tau = self.gains.tau_a
        # backward-Euler discretisation of tau da/dt = raw - a
        self.a_est += (raw - self.a_est) * h / (tau + h)
        return v, self.a_est

    def get_state(self):
        """The state keys this estimator owns, as plain data."""
        return {"v_prev": float(self.v_prev), "a_est": float(self.a_est),
                "started": bool(self.started)}

    def set_state(self, state):
        """Restore the keys of :meth:`get_state` (parsed and checked by the controller)."""
        self.v_prev, self.a_est, self.started = state["v_prev"], state["a_est"], state["started"]


class LevantEstimator(_Differentiator):
    """Levant's robust exact differentiator (D1) of order ``gains.diff_order`` and filtering
    constant ``gains.L_a``: z_0 replaces the measured velocity, z_1 is the acceleration
    (plus the nominal F / M as the known part of v' with ``model_accel``; the order stays
    what it was at construction)."""

    state_keys = ("a_est", "started", "z_diff")

    def reset(self):
        """Forget the past samples."""
        self.a_est = 0.0
        self.started = False
        #: estimates z_0..z_n of the differentiator (v, a, ...)
        self.z_diff = [0.0] * (int(self.gains.diff_order) + 1)
        self.v_est = 0.0

    def estimate(self, y, v, p_P, p_N, h, cm):
        """``(v [m/s], a [m/s2])`` at this sample: the differentiator's z_0 and z_1."""
        known = 0.0
        if self.model_accel:
            known = _model_acceleration(p_P, p_N, v, cm)
        if not self.started:
            self.z_diff = [v] + [0.0] * (len(self.z_diff) - 1)
            self.started = True
        a = known + self.z_diff[1]
        self.v_est = self.z_diff[0]
        self.z_diff = levant_differentiator(self.z_diff, v, self.gains.L_a, h, known)
        self.a_est = a
        return self.v_est, a

    def get_state(self):
        """The state keys this estimator owns, as plain data."""
        return {"a_est": float(self.a_est), "started": bool(self.started),
                "z_diff": [float(v) for v in self.z_diff]}

    def set_state(self, state):
        """Restore the keys of :meth:`get_state` (parsed and checked by the controller)."""
        self.a_est, self.started, self.z_diff = state["a_est"], state["started"], state["z_diff"]


def make_differentiator(differentiator, gains, model_accel):
    """The estimator object of a :data:`~.options.DIFFERENTIATORS` name."""
    return {"difference": FilteredDifference, "levant": LevantEstimator}[differentiator](
        gains, model_accel)


class MotionClock:
    """Time since the last start of motion (the desired velocity leaving 0), and whether a
    sample lies in the start-of-motion window of ``gains.start_window`` [s]."""

    state_keys = ("v_d_prev", "since_start")

    def __init__(self, gains):
        self.gains = gains
        self.reset()

    def reset(self):
        """Forget the past samples."""
        #: desired velocity of the previous sample [m/s]
        self.v_d_prev = 0.0
        #: time since the last start of motion [s] (None before the first)
        self.since_start = None

    def set_gains(self, gains):
        """Read ``start_window`` from ``gains`` from the next sample on."""
        self.gains = gains

    def tick(self, v_d, h):
        """``(start, in_window)`` at this sample of desired velocity ``v_d`` [m/s], ``h`` [s]
        after the previous one."""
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

    def get_state(self):
        """The state keys the clock owns, as plain data."""
        return {"v_d_prev": float(self.v_d_prev),
                "since_start": None if self.since_start is None else float(self.since_start)}

    def set_state(self, state):
        """Restore the keys of :meth:`get_state` (parsed and checked by the controller)."""
        self.v_d_prev, self.since_start = state["v_d_prev"], state["since_start"]


class ModelObserver:
    """The high-gain observer on model (3) (:func:`~.estimators.model_observer`), driven by
    the inputs sent ``gains.obs_delay`` samples before, with the Coulomb feedforward of
    ``gains.obs_F_c``/``obs_F_ff`` or the LuGre model of ``gains.lugre_sigma0`` > 0.

    Parameters
    ----------
    gains : ControllerGains
    """

    state_keys = ("x_obs", "u_pending", "z_fr", "F_fr", "dF_fr")

    def __init__(self, gains):
        self.set_gains(gains)
        self.reset()

    @staticmethod
    def uses_lugre(gains):
        """Whether the observer runs the LuGre friction model with ``gains``."""
        return gains.lugre_sigma0 > 0.0

    def reset(self):
        """Forget the past samples."""
        #: estimate (y, v, d, p_P, p_N) (None before the first sample)
        self.x_obs = None
        #: inputs sent but not yet at the chambers in the prediction, oldest first
        self.u_pending = [(0.0, 0.0)] * int(self.gains.obs_delay)
        #: bristle state [m] and force [N] of the LuGre model, and the force's rate [N/s]
        #: low-passed at FRICTION_RATE_CUTOFF (the rate the jerk feedforward takes)
        self.z_fr = 0.0
        self.F_fr = 0.0
        self.dF_fr = 0.0

    def set_gains(self, gains):
        """Use ``gains`` from the next sample on (the delay stays)."""
        self.gains = gains
        #: True when the observer runs the LuGre friction model
        self.lugre = self.uses_lugre(gains)

    def observe(self, meas, h, v_d, start, in_window, u, cm, held=False):
        """Estimates ``(y, v, p_P, p_N, a)`` at this sample.

        Parameters
        ----------
        meas : sequence of float
            ``(y [m], v [m/s], p_P [Pa], p_N [Pa])``.
        h : float
            Time since the previous sample [s].
        v_d : float
            Desired velocity [m/s].
        start, in_window : bool
            From the :class:`MotionClock`.
        u : tuple of float
            ``(u_P, u_N)`` [V] sent at the previous sample.
        cm : ControllerModel
        held : bool
            The rest hold is on (:mod:`~pneumo_fmu.model.control.hold`): d^ keeps its value.
        """
        g = self.gains
        omega = g.obs_omega_start if in_window and g.obs_omega_start > 0.0 else g.obs_omega
        # sent at the last sample, held over the last period, but reaching the chambers
        # obs_delay samples later
        if self.u_pending:
            u, self.u_pending = self.u_pending[0], [*self.u_pending[1:], u]
        if self.x_obs is None:
            self.x_obs = [meas[0], 0.0, 0.0, meas[2], meas[3]]
        else:
            if g.obs_reset and start:
                # start of motion: the stiction that d^ held at rest reverses with the motion
                self.x_obs[2] = 0.0
            if self.lugre:  # the last sample's friction force held over the period, as a load
                self.x_obs = model_observer(self.x_obs, meas, u, h, cm, omega, g.obs_lp,
                                            F_load=self.F_fr, hold_d=held)
            else:
                self.x_obs = model_observer(self.x_obs, meas, u, h, cm,
                                            omega, g.obs_lp, g.obs_F_c, g.obs_v_c,
                                            g.obs_F_ff, v_d, g.obs_v_ff, hold_d=held)
        y, v, d, p_P, p_N = self.x_obs
        if self.lugre:
            self.z_fr, friction = lugre_step(self.z_fr, v, h, g.lugre_F_C, g.lugre_F_s,
                                             g.lugre_v_s, g.lugre_sigma0, g.lugre_sigma1,
                                             g.lugre_sigma2)
            rate = (friction - self.F_fr) / h
            # backward-Euler discretisation of dF' = wc (rate - dF)
            wh = FRICTION_RATE_CUTOFF * h
            self.F_fr, self.dF_fr = friction, self.dF_fr + (rate - self.dF_fr) * wh / (1.0 + wh)
        else:
            friction = cm.b * v
        a = (cm.S_P * p_P - cm.S_N * p_N - friction - cm.F_ext) / cm.M + d
        if not self.lugre and (g.obs_F_c > 0.0 or g.obs_F_ff > 0.0):
            a -= observer_friction(v, v_d, g.obs_F_c, g.obs_F_ff, g.obs_v_c, g.obs_v_ff) / cm.M
        return y, v, p_P, p_N, a

    def get_state(self):
        """The state keys the observer owns, as plain data."""
        return {
            "x_obs": None if self.x_obs is None else [float(v) for v in self.x_obs],
            "u_pending": [[float(u_P), float(u_N)] for u_P, u_N in self.u_pending],
            "z_fr": float(self.z_fr),
            "F_fr": float(self.F_fr),
            "dF_fr": float(self.dF_fr),
        }

    def set_state(self, state):
        """Restore the keys of :meth:`get_state` (parsed and checked by the controller)."""
        self.x_obs, self.u_pending = state["x_obs"], state["u_pending"]
        self.z_fr, self.F_fr, self.dF_fr = state["z_fr"], state["F_fr"], state["dF_fr"]
