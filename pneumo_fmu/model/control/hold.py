"""The rest hold: at rest, inside a band of the position error, the integral actions freeze.

On a bench whose friction has stiction (a breakaway force above the Coulomb force), any
integral action of the position loop (the integral term of a continuous law, the observer's
estimate d^ of the unmodelled acceleration) winds up while the rod sticks, until the force
breaks it away; the rod then slips past the target, sticks on the other side and the loop
hunts (a stick-slip limit cycle of millimetres in the dwells). The standard remedy of
pneumatic positioning is a dead band on the integral action: while the reference is at
rest and the error is inside a small band, the integrators stop, with a hysteresis so that
the band's edge does not chatter. :func:`rest_hold` decides it, sample by sample;
:class:`RestHoldState` holds its one state key for the controller.

While the hold is on, :class:`~pneumo_fmu.model.control.controller.SlidingModeController`
drops the position law's switching part (the integral term included, which stays frozen),
and the model observer keeps d^ (:func:`~.estimators.model_observer` with ``hold_d``); the
rest of the decoupling still acts, so u_N keeps the estimated acceleration at the
reference's (zero) with the force balance the observer estimated: it holds the force that
stopped the rod, neither winding up nor chasing the sensors' noise.
"""

from __future__ import annotations

__all__ = ["rest_hold", "RestHoldState"]


def rest_hold(held, e_y, v_d, band, release):
    """Whether the rest hold is on at this sample.

    The hold engages when the reference is at rest and the position error is inside the
    band, and lasts until the reference moves or the error leaves the wider release band:

        held_k = v_d == 0  and  (|e_y| < band  or  (held_(k-1) and |e_y| <= release))   (H1)

    Parameters
    ----------
    held : bool
        Whether the hold was on at the previous sample.
    e_y : float
        Position error y - y_d at this sample [m].
    v_d : float
        Desired velocity at this sample [m/s]; the hold is off whenever it is not 0.
    band : float
        ``hold_band`` [m] (0: never engages).
    release : float
        ``hold_release`` [m], > band.

    Returns
    -------
    bool

    Examples
    --------
    >>> rest_hold(False, 1e-4, 0.0, 3e-4, 9e-4)  # at rest, inside the band: engages
    True
    >>> rest_hold(True, 5e-4, 0.0, 3e-4, 9e-4)  # between the bands: stays as it was
    True
    >>> rest_hold(False, 5e-4, 0.0, 3e-4, 9e-4)
    False
    >>> rest_hold(True, 1e-3, 0.0, 3e-4, 9e-4)  # out of the release band
    False
    >>> rest_hold(True, 0.0, 0.01, 3e-4, 9e-4)  # the reference moves
    False
    """
    if v_d != 0.0:
        return False
    e = abs(e_y)
    return e < band or (held and e <= release)


class RestHoldState:
    """The rest hold of ``gains.hold_band`` and ``gains.hold_release``: whether it is on
    (state key ``held``), advanced once per sample by :func:`rest_hold`.

    Parameters
    ----------
    gains : ControllerGains
    """

    state_keys = ("held",)

    def __init__(self, gains):
        self.gains = gains
        self.reset()

    def reset(self):
        """Forget the past samples."""
        #: whether the hold is on
        self.held = False

    def set_gains(self, gains):
        """Read the bands from ``gains`` from the next sample on."""
        self.gains = gains

    def tick(self, e_y, v_d):
        """Whether the hold is on at this sample of position error ``e_y`` [m] and desired
        velocity ``v_d`` [m/s]."""
        g = self.gains
        self.held = g.hold_band > 0.0 and rest_hold(self.held, e_y, v_d, g.hold_band,
                                                    g.hold_release)
        return self.held

    def get_state(self):
        """The state key the hold owns, as plain data."""
        return {"held": bool(self.held)}

    def set_state(self, state):
        """Restore the key of :meth:`get_state` (parsed and checked by the controller)."""
        self.held = state["held"]
