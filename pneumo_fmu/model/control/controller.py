"""The sampled controller: :class:`SlidingModeController`, its options chosen once.

The position law, the pressure law and the estimators are objects
(:mod:`~pneumo_fmu.model.control.switching`, :mod:`~pneumo_fmu.model.control.estimation`)
chosen at construction; each owns its state and its part of :meth:`~SlidingModeController.
get_state`. :func:`twin_refusal` is the one place that decides whether the compiled twin of
the step can run a configuration.
"""

from __future__ import annotations

import copy

from ..params import ControllerGains, check_range
from .estimation import FilteredDifference, ModelObserver, MotionClock, make_differentiator
from .feedback import (
    ControllerModel,
    Phi_term,
    allocate_saturated,
    alpha_term,
    decouple,
    feedback_A,
)
from .hold import RestHoldState
from .options import OPTIONS
from .switching import (
    FirstOrderPressure,
    PrescribedConvergence,
    Twisting,
    make_position_law,
    make_pressure_law,
)

try:  # the compiled twin of SlidingModeController.step (optional: built with the package)
    from .. import _controlc
except ImportError:  # pragma: no cover - depends on the platform
    _controlc = None

__all__ = ["SlidingModeController", "twin_refusal"]

#: The keys of :meth:`SlidingModeController.get_state`, in their order (the serialised FMU
#: state); a key that no chosen part owns keeps the value it was reset or restored to.
STATE_KEYS = ("v_prev", "a_est", "started", "outputs", "z_st", "z_diff", "eta", "x_obs",
              "v_d_prev", "since_start", "u_pending", "z_fr", "F_fr", "dF_fr", "held")


class SlidingModeController:
    """Sampled sliding-mode position and pressure controller (paper, section III).

    Parameters
    ----------
    law : {"twisting", "prescribed", "continuous-twisting", "discontinuous-integral", \
"super-twisting"}
        Position law: twisting (34), the prescribed convergence law (35)-(36), or a
        continuous law (:data:`~pneumo_fmu.model.control.options.CONTINUOUS_LAWS`).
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
    observer : {"none", "high-gain"}
        State observer: none (the measurements, the paper's) or the high-gain observer on
        model (3) (:class:`~pneumo_fmu.model.control.estimation.ModelObserver`).
    compiled : bool, optional
        The compiled twin of :meth:`step`: None (default) runs it where
        :func:`twin_refusal` accepts the configuration and the twin is built; True requires
        it and raises ``ValueError`` with the reason where it cannot run; False never runs it.

    Attributes
    ----------
    position, pressure : object
        The position and pressure law objects (:mod:`~pneumo_fmu.model.control.switching`).
    accel_estimator : FilteredDifference or LevantEstimator
        The velocity differentiator.
    state_observer : ModelObserver or None
        The model observer (None without one).
    clock : MotionClock or None
        The start-of-motion clock, where the observer or a continuous law needs it.
    rest_hold : RestHoldState
        The rest hold of ``gains.hold_band`` (:mod:`~pneumo_fmu.model.control.hold`): off
        while hold_band is 0.

    Notes
    -----
    :meth:`step` is the controller's whole sampled behaviour: given the samples at t_k it
    returns u_k, held by the plant over [t_k, t_k + Ts). The defaults are the paper's
    controller, computed exactly as before these options existed.

    The compiled twin ``pneumo_fmu.model._controlc`` covers the paper's options only
    (either paper law, either acceleration estimator, the first-order pressure law, explicit
    sampling, no equivalent control, no observer, no allocation, no rest hold): the ``paper``
    preset, not
    ``low-chattering`` nor ``continuous``. It gives the same doubles, bit for bit (a test),
    about six times faster a sample. ``native`` holds its constants (None: every step runs
    the Python definition, which stays the reference). The twin declines any sample it
    could compute otherwise than Python (a non-float input, a zero divisor), and that
    sample runs in Python.
    """

    def __init__(self, law="twisting", gains=None, model=None, Ts=1e-3, accel="differentiate",
                 pressure_law="smc", discretization="explicit", equivalent_control=False,
                 differentiator="difference", observer="none", compiled=None):
        for what, value in (("law", law), ("acceleration estimator", accel),
                            ("pressure law", pressure_law), ("discretization", discretization),
                            ("differentiator", differentiator), ("observer", observer)):
            if value not in OPTIONS[what]:
                raise ValueError(f"{what} {value!r} is not one of {', '.join(OPTIONS[what])}")
        if not isinstance(equivalent_control, bool):
            raise ValueError(f"equivalent_control = {equivalent_control!r} is not a bool")
        if not (compiled is None or isinstance(compiled, bool)):
            raise ValueError(f"compiled = {compiled!r} is not None, True or False")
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
        self.compiled = compiled
        implicit = discretization == "implicit"
        g = self.gains
        self.position = make_position_law(law, g, implicit)
        self.pressure = make_pressure_law(pressure_law, g, implicit)
        self.accel_estimator = make_differentiator(differentiator, g, accel == "model")
        self.state_observer = None if observer == "none" else ModelObserver(g)
        needs_clock = self.state_observer is not None or self.position.needs_clock
        self.clock = MotionClock(g) if needs_clock else None
        self.rest_hold = RestHoldState(g)
        self._parts = [p for p in (self.position, self.pressure, self.accel_estimator,
                                   self.clock, self.state_observer, self.rest_hold)
                       if p is not None]
        self._derive()
        #: True when every option is the paper's (the default)
        self.paper = twin_refusal(self, options_only=True) is None
        self.reset()

    def _derive(self):
        """What follows from the gains: the friction model and the twin's constants."""
        #: True when the observer runs the LuGre friction model of ``gains.lugre_sigma0``
        self.lugre = self.state_observer is not None and self.state_observer.lugre
        self.model = _friction_model(self.nominal_model, self.lugre)
        self.native = self._compiled()

    def _compiled(self):
        """Constants of the compiled twin of :meth:`step`, or None where it does not run."""
        if self.compiled is False:
            return None
        refusal = twin_refusal(self)
        if refusal is not None:
            if self.compiled:
                raise ValueError(f"compiled=True: the compiled twin of the controller step "
                                 f"cannot run this configuration: {refusal}")
            return None
        g, cm = self.gains, self.model
        vm = cm.valve
        return _controlc.constants(self.law == "prescribed", self.accel == "model",
                                   _twin_gains(g), _twin_model(cm),
                                   (vm.p_lo, vm.p_hi, vm.psi_floor, vm.psi_pos, vm.psi_neg))

    def reset(self):
        """Forget the past samples."""
        self.outputs = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        for part in self._parts:
            part.reset()
        #: the state keys no chosen part owns, as they were reset or restored
        self._carried = {
            "v_prev": 0.0, "a_est": 0.0, "started": False, "z_st": 0.0,
            "z_diff": [0.0] * (int(self.gains.diff_order) + 1), "eta": 0.0, "x_obs": None,
            "v_d_prev": 0.0, "since_start": None,
            "u_pending": [[0.0, 0.0]] * int(self.gains.obs_delay), "z_fr": 0.0, "F_fr": 0.0,
            "dF_fr": 0.0, "held": False,
        }
        for part in self._parts:
            for key in part.state_keys:
                self._carried.pop(key, None)

    def get_state(self):
        """Internal state as JSON-serialisable plain data."""
        state = {"outputs": [float(v) for v in self.outputs], **_plain(self._carried)}
        for part in self._parts:
            state.update(part.get_state())
        return {key: state[key] for key in STATE_KEYS}

    def set_state(self, state):
        """Restore a state returned by :meth:`get_state` (nothing changes if it is invalid)."""
        parsed = _parse_state(state, self.get_state()["z_diff"], self.gains)
        self.outputs = parsed.pop("outputs")
        for part in self._parts:
            part.set_state({key: parsed.pop(key) for key in part.state_keys})
        self._carried = {key: parsed[key] for key in self._carried}

    def set_gains(self, gains):
        """Use other gains from the next sample on (tunable gains); the state is kept.

        Every quantity derived from the gains is derived again, by each part: the
        super-twisting gains, those of a continuous position law and the compiled twin's
        constants.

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
        if self.compiled:
            refusal = twin_refusal(self, gains=gains)
            if refusal is not None:
                raise ValueError(f"compiled=True: the compiled twin of the controller step "
                                 f"cannot run these gains: {refusal}")
        for part in self._parts:  # the laws first: they derive their gains before keeping any
            part.set_gains(gains)
        self.gains = gains
        self._derive()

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
            est = self.accel_estimator
            done = _controlc.step(self.native, meas, ref, h, est.v_prev, est.a_est,
                                  est.started)
            if done is not None:
                self.outputs, est.v_prev, est.a_est, est.started = done
                return self.outputs
        y, v, p_P, p_N = meas[0], meas[1], meas[2], meas[3]
        g = self.gains
        cm = self.model
        v, a = self.accel_estimator.estimate(y, v, p_P, p_N, h, cm)
        in_window = False
        if self.clock is not None:
            start, in_window = self.clock.tick(ref[1], h)
        held = self.rest_hold.tick(y - ref[0], ref[1])
        observer = self.state_observer
        if observer is not None:
            y, v, p_P, p_N, a = observer.observe(meas, h, ref[1], start, in_window,
                                                 self.outputs[:2], cm, held)
        lam = g.lambda_
        s1 = lam * (y - ref[0]) + (v - ref[1])
        s1_dot = lam * (v - ref[1]) + (a - ref[2])
        s2 = p_P - ref[4]
        w1, w2, z_next = self.switching_parts(s1, s1_dot, s2, h, in_window)
        if held:  # the rest hold: no switching, the integral term frozen (not committed)
            w1 = 0.0
        if self.equivalent_control:
            w1 -= alpha_term(y, v, p_P, p_N, cm)
            w2 -= Phi_term(y, p_P, cm)
        A1, A2 = feedback_A(y, v, a, p_P, p_N, ref, lam, cm)
        if self.lugre:
            # the friction's rate, which the jerk of y'' carries, low-passed
            A1 += observer.dF_fr / cm.M
        u_P, u_N = decouple(A1 + w1, A2 + w2, y, p_P, p_N, cm)
        if g.allocate:
            u_P, u_N = allocate_saturated(A1 + w1, u_P, u_N, y, p_P, p_N, cm)
        u_max = cm.u_max
        self.pressure.commit(z_next, u_P, u_max)
        if not held:
            self.position.commit(u_N, u_max)
        u_P = u_max if u_P > u_max else (-u_max if u_P < -u_max else u_P)
        u_N = u_max if u_N > u_max else (-u_max if u_N < -u_max else u_N)
        self.outputs = (u_P, u_N, s1, s1_dot, s2, a)
        return self.outputs

    def switching_parts(self, s1, s1_dot, s2, h, in_window=False):
        """Switching parts ``(w1 [m/s3], w2 [Pa/s], z_next)`` of the chosen laws.

        ``z_next`` is the pressure law's integral term for the next sample [Pa/s] (None
        for the first-order law, which has none), before its anti-windup. ``in_window``:
        the sample is in the start-of-motion window, where a continuous position law takes
        the gains of ``L_y_start``.
        """
        w1 = self.position.switch(s1, s1_dot, h, in_window)
        w2, z_next = self.pressure.switch(s2, h)
        return w1, w2, z_next


def twin_refusal(controller, gains=None, options_only=False):
    """Why the compiled twin cannot run a controller's configuration (None: it can).

    The one place that decides it: the twin computes the paper's step only (the twisting or
    prescribed law and the first-order pressure law, explicit, the filtered difference or
    the model's acceleration, no equivalent control, no observer, no allocation, no rest
    hold), in doubles.

    Parameters
    ----------
    controller : SlidingModeController
    gains : ControllerGains, optional
        Gains to check instead of the controller's.
    options_only : bool
        Look at the options alone (default: also at the gains' allocation, whether the twin
        is built and whether the numbers are plain floats).

    Returns
    -------
    str or None
    """
    c, g = controller, controller.gains if gains is None else gains
    if not isinstance(c.position, (Twisting, PrescribedConvergence)):
        return f"law {c.law!r} (the twin has the twisting and prescribed laws)"
    if not isinstance(c.pressure, FirstOrderPressure):
        return f"pressure law {c.pressure_law!r} (the twin has 'smc')"
    if c.discretization != "explicit":
        return f"discretization {c.discretization!r} (the twin is explicit)"
    if not isinstance(c.accel_estimator, FilteredDifference):
        return f"differentiator {c.differentiator!r} (the twin has 'difference')"
    if c.state_observer is not None:
        return f"observer {c.observer!r} (the twin has none)"
    if c.equivalent_control:
        return "equivalent control (the twin has none)"
    if options_only:
        return None
    if g.allocate:
        return "allocate (the twin has no allocation)"
    if g.hold_band > 0.0:
        return "hold_band (the twin has no rest hold)"
    if _controlc is None:
        return "pneumo_fmu.model._controlc is not built"
    cm = c.model
    vm = cm.valve
    numbers = (_twin_gains(g) + _twin_model(cm) + (vm.p_lo, vm.p_hi, vm.psi_floor)
               + tuple(vm.psi_pos) + tuple(vm.psi_neg))
    if not all(type(x) is float for x in numbers):
        return "a gain or model number that is not a float (the twin computes in doubles)"
    if len(vm.psi_pos) != len(vm.psi_neg) or not 1 <= len(vm.psi_pos) <= 16:
        return "a valve polynomial the twin cannot hold (1 to 16 coefficients each side)"
    return None


def _twin_gains(g):
    return (g.lambda_, g.lambda_m, g.lambda_M, g.alpha, g.k, g.C1, g.k1, g.tau_a)


def _twin_model(cm):
    return (cm.M, cm.b, cm.S_P, cm.S_N, cm.V_P0, cm.V_N0, cm.krT, cm.k, cm.F_ext, cm.u_max)


def _plain(carried):
    """The carried state keys as JSON-serialisable plain data."""
    out = dict(carried)
    if "u_pending" in out:
        out["u_pending"] = [[float(u_P), float(u_N)] for u_P, u_N in out["u_pending"]]
    if "z_diff" in out:
        out["z_diff"] = [float(v) for v in out["z_diff"]]
    return out


def _parse_state(state, z_diff_now, gains):
    """Every key of a :meth:`SlidingModeController.get_state` state, parsed and checked
    (``z_diff_now``: the differentiator's estimates where the state has none)."""
    v_prev = float(state["v_prev"])
    a_est = float(state["a_est"])
    started = bool(state["started"])
    outputs = tuple(float(v) for v in state["outputs"])
    z_st = float(state.get("z_st", 0.0))
    z_diff = [float(v) for v in state.get("z_diff", z_diff_now)]
    eta = float(state.get("eta", 0.0))
    x_obs = state.get("x_obs")
    x_obs = None if x_obs is None else [float(v) for v in x_obs]
    v_d_prev = float(state.get("v_d_prev", 0.0))
    since_start = state.get("since_start")
    since_start = None if since_start is None else float(since_start)
    u_pending = [(float(u_P), float(u_N)) for u_P, u_N in state.get("u_pending", ())]
    z_fr, F_fr = float(state.get("z_fr", 0.0)), float(state.get("F_fr", 0.0))
    dF_fr = float(state.get("dF_fr", 0.0))
    held = state.get("held", False)
    if held is not True and held is not False:
        raise ValueError(f"controller state: held = {held!r} is not a bool")
    if len(u_pending) != int(gains.obs_delay):
        raise ValueError(f"controller state: {len(u_pending)} pending inputs, the "
                         f"observer's delay is {int(gains.obs_delay)} samples")
    if len(outputs) != 6 or len(z_diff) != int(gains.diff_order) + 1:
        raise ValueError("controller state: wrong number of outputs or differentiator "
                         "estimates")
    if x_obs is not None and len(x_obs) != 5:
        raise ValueError("controller state: wrong number of observer states")
    return {"v_prev": v_prev, "a_est": a_est, "started": started, "outputs": outputs,
            "z_st": z_st, "z_diff": z_diff, "eta": eta, "x_obs": x_obs, "v_d_prev": v_d_prev,
            "since_start": since_start, "u_pending": u_pending, "z_fr": z_fr, "F_fr": F_fr,
            "dF_fr": dF_fr, "held": held}


def _friction_model(model, lugre):
    """The model the controller uses: ``model`` without its viscous friction b v when the
    observer's LuGre model (whose sigma2 v holds it) is on."""
    if lugre and model.b != 0.0:
        model = copy.copy(model)
        model.b = 0.0
    return model

