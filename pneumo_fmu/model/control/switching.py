"""The switching parts w1 (position) and w2 (pressure) as objects, one per option.

Each law object is chosen once, at construction, from the law's name and the discretization
(:data:`~.options.LAWS`, :data:`~.options.PRESSURE_LAWS`, :data:`~.options.DISCRETIZATIONS`);
it derives its gains from the :class:`~pneumo_fmu.model.params.ControllerGains` it is given
and owns its integral term, if it has one, and that term's key of
:meth:`~.controller.SlidingModeController.get_state` (``state_keys``).
"""

from __future__ import annotations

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

__all__ = ["Twisting", "PrescribedConvergence", "ContinuousTwisting", "DiscontinuousIntegral",
           "SuperTwistingSigma", "FirstOrderPressure", "SuperTwistingPressure",
           "make_position_law", "make_pressure_law"]


class _PositionLaw:
    """A position law without state: w1 from (s1, s1') and the gains."""

    state_keys = ()
    #: whether the law needs the motion clock (its start-of-motion window)
    needs_clock = False

    def __init__(self, gains, implicit):
        self.implicit = implicit
        self.set_gains(gains)
        self.reset()

    def reset(self):
        """Forget the past samples."""

    def set_gains(self, gains):
        """Use ``gains`` from the next sample on."""
        self.gains = gains

    def commit(self, u_N, u_max):
        """Advance the law's state once the inputs are known (nothing to advance)."""

    def get_state(self):
        """The state keys the law owns (none)."""
        return {}

    def set_state(self, state):
        """Restore the keys of :meth:`get_state` (none)."""


class Twisting(_PositionLaw):
    """The twisting algorithm (34), explicit or implicit, with ``lambda_m``, ``lambda_M``."""

    def switch(self, s1, s1_dot, h, in_window=False):
        """w1 [m/s3] at this sample."""
        g = self.gains
        if self.implicit:
            return implicit_twisting(s1, s1_dot, g.lambda_m, g.lambda_M, h)
        return twisting(s1, s1_dot, g.lambda_m, g.lambda_M)


class PrescribedConvergence(_PositionLaw):
    """The prescribed convergence law (35)-(36), explicit or implicit, with ``alpha``, ``k``."""

    def switch(self, s1, s1_dot, h, in_window=False):
        """w1 [m/s3] at this sample."""
        g = self.gains
        if self.implicit:
            return implicit_prescribed_convergence(s1, s1_dot, g.alpha, g.k, h)
        return prescribed_convergence(s1, s1_dot, g.alpha, g.k)


class _ContinuousLaw(_PositionLaw):
    """A continuous position law: gains from ``gains.L_y`` (and ``L_y_start`` in the
    start-of-motion window), an integral term eta [m/s3] that does not wind up into a
    saturation of u_N."""

    state_keys = ("eta",)
    needs_clock = True

    @staticmethod
    def gains_of(L, gains):
        """The law's gains for the bound ``L`` [m/s4]."""
        raise NotImplementedError

    def reset(self):
        """Forget the past samples."""
        #: integral term eta [m/s3], and its next value
        self.eta = 0.0
        self._eta_next = 0.0

    def set_gains(self, gains):
        """Derive the law's gains from ``gains`` (both windows) from the next sample on."""
        position_gains = self.gains_of(gains.L_y, gains)
        start_gains = (position_gains if gains.L_y_start <= 0.0
                       else self.gains_of(gains.L_y_start, gains))
        self.gains = gains
        #: gains of the law, and those of its start-of-motion window (from L_y_start)
        self.position_gains, self.start_gains = position_gains, start_gains

    def switch(self, s1, s1_dot, h, in_window=False):
        """w1 [m/s3] at this sample; keeps the integral term's next value."""
        k = self.start_gains if in_window else self.position_gains
        w1, self._eta_next = self._law(s1, s1_dot, k, h)
        return w1

    def commit(self, u_N, u_max):
        """Advance the integral term, not further into a saturation of u_N.

        v1 enters u_N with the negative coefficient 1 / B12: a growing eta lowers u_N.
        """
        if abs(u_N) >= u_max and (self._eta_next - self.eta) * u_N < 0.0:
            return
        self.eta = self._eta_next

    def get_state(self):
        """The state keys the law owns, as plain data."""
        return {"eta": float(self.eta)}

    def set_state(self, state):
        """Restore the keys of :meth:`get_state` (parsed and checked by the controller)."""
        self.eta = state["eta"]


class ContinuousTwisting(_ContinuousLaw):
    """The continuous twisting algorithm (C1)-(C3)."""

    @staticmethod
    def gains_of(L, gains):
        return continuous_twisting_gains(L)

    def _law(self, s1, s1_dot, k, h):
        return continuous_twisting(s1, s1_dot, self.eta, k, h)


class DiscontinuousIntegral(_ContinuousLaw):
    """The discontinuous integral algorithm (C4)."""

    @staticmethod
    def gains_of(L, gains):
        return discontinuous_integral_gains(L)

    def _law(self, s1, s1_dot, k, h):
        return discontinuous_integral(s1, s1_dot, self.eta, k, h)


class SuperTwistingSigma(_ContinuousLaw):
    """The super-twisting algorithm on sigma = s1' + c s1 (C5), explicit or implicit."""

    @staticmethod
    def gains_of(L, gains):
        return super_twisting_gains(L, gains.st_margin)

    def _law(self, s1, s1_dot, k, h):
        law = implicit_super_twisting_sigma if self.implicit else super_twisting_sigma
        return law(s1, s1_dot, self.eta, self.gains.c_sigma, k, h)


_POSITION_LAWS = {"twisting": Twisting, "prescribed": PrescribedConvergence,
                  "continuous-twisting": ContinuousTwisting,
                  "discontinuous-integral": DiscontinuousIntegral,
                  "super-twisting": SuperTwistingSigma}


def make_position_law(law, gains, implicit):
    """The position law object of a :data:`~.options.LAWS` name."""
    return _POSITION_LAWS[law](gains, implicit)


class FirstOrderPressure:
    """The paper's first-order sliding mode on the pressure (33), explicit or implicit,
    with ``C1``, ``k1``; it has no state."""

    state_keys = ()

    def __init__(self, gains, implicit):
        self.implicit = implicit
        self.set_gains(gains)

    def reset(self):
        """Forget the past samples (nothing to forget)."""

    def set_gains(self, gains):
        """Use ``gains`` from the next sample on."""
        self.gains = gains

    def switch(self, s2, h):
        """``(w2 [Pa/s], z_next)`` at this sample (z_next: None, no integral term)."""
        g = self.gains
        if self.implicit:
            return implicit_pressure_law(s2, g.C1, g.k1, h), None
        return pressure_law(s2, g.C1, g.k1), None

    def commit(self, z_next, u_P, u_max):
        """Advance the law's state once u_P is known (nothing to advance)."""

    def get_state(self):
        """The state keys the law owns (none)."""
        return {}

    def set_state(self, state):
        """Restore the keys of :meth:`get_state` (none)."""


class SuperTwistingPressure:
    """The super-twisting algorithm on the pressure (S1)-(S2), explicit or implicit, with
    gains from ``gains.L_p`` and ``st_margin`` by (S3), and its integral term z [Pa/s]."""

    state_keys = ("z_st",)

    def __init__(self, gains, implicit):
        self.implicit = implicit
        self.set_gains(gains)
        self.reset()

    def reset(self):
        """Forget the past samples."""
        #: integral term z [Pa/s]
        self.z_st = 0.0

    def set_gains(self, gains):
        """Derive the gains (S3) from ``gains`` from the next sample on."""
        self.st_gains = super_twisting_gains(gains.L_p, gains.st_margin)
        self.gains = gains

    def switch(self, s2, h):
        """``(w2 [Pa/s], z_next [Pa/s])`` at this sample (pure in the law's state)."""
        k1s, k2s = self.st_gains
        if self.implicit:
            w2, z_next, _ = implicit_super_twisting(s2, self.z_st, k1s, k2s, h)
        else:
            w2, z_next = super_twisting(s2, self.z_st, k1s, k2s, h)
        return w2, z_next

    def commit(self, z_next, u_P, u_max):
        """Advance the integral term, not further into a saturation of u_P (anti-windup)."""
        if abs(u_P) >= u_max and (z_next - self.z_st) * u_P > 0.0:
            z_next = self.z_st
        self.z_st = z_next

    def get_state(self):
        """The state keys the law owns, as plain data."""
        return {"z_st": float(self.z_st)}

    def set_state(self, state):
        """Restore the keys of :meth:`get_state` (parsed and checked by the controller)."""
        self.z_st = state["z_st"]


_PRESSURE_LAWS = {"smc": FirstOrderPressure, "super-twisting": SuperTwistingPressure}


def make_pressure_law(pressure_law, gains, implicit):
    """The pressure law object of a :data:`~.options.PRESSURE_LAWS` name."""
    return _PRESSURE_LAWS[pressure_law](gains, implicit)
