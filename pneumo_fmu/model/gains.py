"""The controller's gains: one flat set of public names, in three groups by meaning.

:class:`ControllerGains` holds every number and flag the controller takes, by the flat names
the command line, the sweep specs and the FMU parameters use. :data:`GAIN_GROUPS` splits them
by meaning: the laws' gains (:class:`LawGains`: the paper's (20), (33)-(36) and those of the
continuous laws), the estimators' settings (:class:`EstimatorSettings`: the differentiators,
the observer and its start-of-motion window), the observer's friction model
(:class:`FrictionModel`: the Coulomb feedforward and the LuGre model) and the rest hold
(:class:`RestHold`: the band at rest where the integral actions freeze), plus the flag
``allocate`` of the decoupling. Each field and each check is defined once, here.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, make_dataclass
from types import MappingProxyType

from .checks import Validated, check_range

__all__ = ["INTEGER_GAIN_RANGES", "LUGRE_PRESET", "GAIN_GROUPS", "HOLD_BAND_MAX",
           "ControllerGains", "LawGains", "EstimatorSettings", "FrictionModel", "RestHold"]

#: The integer gains of :class:`ControllerGains` and their allowed ranges (bounds included):
#: ``{name: (low, high)}``.
INTEGER_GAIN_RANGES = MappingProxyType({"diff_order": (1, 5), "obs_delay": (0, 50)})


#: LuGre friction of the ``bench`` preset (Canudas de Wit et al. 1995): breakaway and Coulomb
#: forces [N], Stribeck velocity [m/s], bristle stiffness [N/m], damping and viscous
#: coefficients [N.s/m]; the defaults of BenchEffects and of the controller's friction model.
LUGRE_PRESET = MappingProxyType({"F_s": 90.0, "F_C": 42.0, "v_s": 0.048, "sigma0": 1600000.0,
                                 "sigma1": 17.0, "sigma2": 73.0})

#: Upper bound of the rest hold's bands ``hold_band`` and ``hold_release`` [m]: a tenth of the
#: tracking reference's 125 mm moves; a band wider than that is no rest hold.
HOLD_BAND_MAX = 0.0125


#: The fields of each group of :class:`ControllerGains`, by meaning (``allocate``, the
#: decoupling's flag, is in none).
GAIN_FIELDS = MappingProxyType({
    "laws": ("lambda_", "lambda_m", "lambda_M", "alpha", "k", "C1", "k1", "L_p", "st_margin",
             "L_y", "c_sigma", "L_y_start"),
    "estimators": ("tau_a", "L_a", "diff_order", "obs_omega", "obs_lp", "obs_reset",
                   "start_window", "obs_omega_start", "obs_delay"),
    "friction": ("obs_F_c", "obs_v_c", "obs_F_ff", "obs_v_ff", "lugre_sigma0", "lugre_F_C",
                 "lugre_F_s", "lugre_v_s", "lugre_sigma1", "lugre_sigma2"),
    "hold": ("hold_band", "hold_release"),
})


def _flag(obj, name):
    """Hold the flag ``name`` of ``obj`` as a bool; 0 and 1 (an FMU Real) are accepted."""
    value = getattr(obj, name)
    if value is True or value is False:
        return
    if isinstance(value, str) or value not in (0.0, 1.0):
        raise ValueError(f"parameter {name} = {value!r} is not 0 or 1")
    object.__setattr__(obj, name, bool(value))


def _check_laws(g):
    for name in ("lambda_", "lambda_m", "lambda_M", "alpha", "k"):
        check_range(name, getattr(g, name), 0.0)
    check_range("C1", g.C1, 0.0, low_open=False)
    check_range("k1", g.k1, 0.0)
    check_range("L_p", g.L_p, 0.0)
    check_range("st_margin", g.st_margin, 1.0)
    check_range("L_y", g.L_y, 0.0)
    check_range("c_sigma", g.c_sigma, 0.0)
    check_range("L_y_start", g.L_y_start, 0.0, low_open=False)
    if not g.lambda_M > g.lambda_m:
        raise ValueError(
            f"parameter lambda_M = {g.lambda_M!r} must exceed lambda_m = {g.lambda_m!r}"
        )


def _check_estimators(g):
    check_range("tau_a", g.tau_a, 0.0, low_open=False)
    check_range("L_a", g.L_a, 0.0)
    check_range("obs_omega", g.obs_omega, 0.0)
    check_range("obs_lp", g.obs_lp, 0.0)
    _flag(g, "obs_reset")
    check_range("start_window", g.start_window, 0.0, low_open=False)
    check_range("obs_omega_start", g.obs_omega_start, 0.0, low_open=False)
    for name, (low, high) in INTEGER_GAIN_RANGES.items():
        value = getattr(g, name)
        check_range(name, value, low, high, low_open=False)
        if value != int(value):
            raise ValueError(f"parameter {name} = {value!r} is not an integer in "
                             f"[{low}, {high}]")


def _check_friction(g):
    check_range("obs_F_c", g.obs_F_c, 0.0, low_open=False)
    check_range("obs_v_c", g.obs_v_c, 0.0)
    check_range("obs_F_ff", g.obs_F_ff, 0.0, low_open=False)
    check_range("obs_v_ff", g.obs_v_ff, 0.0)
    check_range("lugre_sigma0", g.lugre_sigma0, 0.0, low_open=False)
    check_range("lugre_F_C", g.lugre_F_C, 0.0)
    check_range("lugre_F_s", g.lugre_F_s, g.lugre_F_C, low_open=False)
    check_range("lugre_v_s", g.lugre_v_s, 0.0)
    check_range("lugre_sigma1", g.lugre_sigma1, 0.0, low_open=False)
    check_range("lugre_sigma2", g.lugre_sigma2, 0.0, low_open=False)


def _check_hold(g):
    check_range("hold_band", g.hold_band, 0.0, HOLD_BAND_MAX, low_open=False)
    check_range("hold_release", g.hold_release, 0.0, HOLD_BAND_MAX)
    if g.hold_band > 0.0 and not g.hold_release > g.hold_band:
        raise ValueError(f"parameter hold_release = {g.hold_release!r} must exceed "
                         f"hold_band = {g.hold_band!r} (the hysteresis of the rest hold)")


_CHECKS = {"laws": _check_laws, "estimators": _check_estimators, "friction": _check_friction,
           "hold": _check_hold}


@dataclass(frozen=True)
class ControllerGains(Validated):
    """Gains of the sliding-mode controller (paper, section III).

    Parameters
    ----------
    lambda_ : float
        Slope of the position sliding variable s1 = lambda (y - y_d) + (v - v_d) [1/s] (20).
    lambda_m, lambda_M : float
        Twisting gains (34) [m/s3], lambda_M > lambda_m > 0.
    alpha : float
        Gain of the prescribed convergence law (35) [m/s3].
    k : float
        Coefficient of g(s1) = -k |s1|^(1/2) sgn(s1) (36) [m^(1/2)/s^(3/2)].
    C1 : float
        Bound (32) on the pressure-loop perturbation [Pa/s].
    k1 : float
        Margin of the pressure law v2 = -(C1 + k1) sgn(s2) (33) [Pa/s].
    tau_a : float
        Time constant of the first-order filter on the differentiated velocity [s]
        (0: raw backward difference).
    L_p : float
        Bound on the time derivative of the pressure-loop perturbation [Pa/s2], from which
        the super-twisting gains follow (``control.super_twisting_gains``, condition S3).
    st_margin : float
        Ratio k2 / L_p of the super-twisting integral gain to that bound [-], > 1.
    L_a : float
        Filtering constant of Levant's differentiator of the measured velocity: Lipschitz
        constant of its highest estimated derivative [m/s^(n+2)] for order n (jerk rate
        for n = 2, jerk for n = 1).
    diff_order : int
        Order n of Levant's differentiator, in 1..5 (it estimates v, a, ..., v^(n)).
    L_y : float
        Bound on the time derivative of the perturbation of the position loop (29) [m/s4],
        from which the gains of the continuous position laws follow
        (``control.continuous_twisting_gains``, ``control.super_twisting_gains``).
    c_sigma : float
        Slope c of sigma = s1' + c s1 of the super-twisting position law [1/s].
    obs_omega : float
        Bandwidth of the high-gain observer of position, velocity and unmodelled
        acceleration [rad/s].
    obs_lp : float
        Bandwidth of the observer's pressure correction [1/s].
    obs_F_c : float
        Nominal Coulomb friction in the observer's prediction [N] (0: model (3) alone).
    obs_v_c : float
        Velocity scale of that friction's regularisation F_c tanh(v / v_c) [m/s].
    obs_F_ff : float
        Coulomb friction feedforward in the observer's prediction [N]: while the reference
        moves, obs_F_ff tanh(v_d / obs_v_ff) on the desired velocity v_d replaces the term on
        the estimated velocity; it vanishes at rest, where a friction with stiction is static
        and its sign unknown (0: none, the term on the estimate throughout).
    obs_v_ff : float
        Velocity scale of that feedforward [m/s].
    obs_reset : bool
        True (or 1): the observer's estimate d^ of the unmodelled acceleration restarts
        from 0 at each start of motion (the first sample where the desired velocity leaves
        0), where a friction with stiction, which d^ held at rest, reverses; False (or 0):
        never (default).
    start_window : float
        Length of the start-of-motion window [s]: for that long after each start of motion
        (the first sample where the desired velocity leaves 0) the observer runs at
        obs_omega_start and the continuous position law takes its gains from L_y_start
        (0: no window, default). The friction turns from static to sliding there, a step
        of unmodelled force that the bandwidth of the rest of the motion follows slowly.
    obs_omega_start : float
        Observer bandwidth inside that window [rad/s] (0: obs_omega).
    L_y_start : float
        L_y of the continuous position law inside that window [m/s4] (0: L_y).
    obs_delay : int
        Samples by which the inputs reach the chambers late in the observer's prediction, in
        0..50: the inputs sent are held back that many samples before they drive model (3)
        (the board's computation delay, the lines' transport delay and the spool's lag of
        a real bench; 0: at once, default) [-].
    lugre_sigma0 : float
        Bristle stiffness of a LuGre friction model in the observer [N/m] (0: none, default).
        When > 0 the observer's prediction and acceleration estimate use the force
        F^ = sigma0 z^ + sigma1 z^' + sigma2 v^ of a bristle state z^ driven by the estimated
        velocity, instead of the nominal viscous friction b v and of obs_F_c / obs_F_ff, and
        its rate F^' / M enters the jerk feedforward of (28). Its parameters are the
        bench's, identified (:func:`pneumo_fmu.studies.commission.identify_lugre`); the
        defaults are the ``bench`` preset's (:data:`LUGRE_PRESET`).
    lugre_F_C, lugre_F_s : float
        Coulomb and breakaway forces of that model [N], lugre_F_s >= lugre_F_C > 0.
    lugre_v_s : float
        Its Stribeck velocity [m/s].
    lugre_sigma1, lugre_sigma2 : float
        Its bristle damping and viscous coefficient [N.s/m].
    hold_band : float
        Band of the rest hold [m], in [0, 0.0125] (0: no hold, default). While the reference
        is at rest (desired velocity 0) and the measured position error |y - y_d| is inside
        it, the hold engages: the position law's switching part (its integral term
        included) is dropped and that integral frozen, and the observer's estimate d^ of the
        unmodelled acceleration is frozen, so that u_N keeps the force balance the observer
        estimated instead of winding up against stiction (the stick-slip hunting of a dwell)
        or chasing the sensors' noise (:mod:`pneumo_fmu.model.control.hold`).
    hold_release : float
        Wider band that releases the hold [m], in (hold_band, 0.0125] when hold_band > 0: the
        hold lasts until the error leaves it or the reference starts moving (the hysteresis
        keeps the hold from chattering on the edge of hold_band). Default 0.9 mm.
    allocate : bool
        True (or 1): when the position row of (27) asks u_N for more than its saturation, u_N stays
        saturated and u_P takes the rest of the row, giving up the pressure reference for as
        long; False (or 0): never (default).

    Notes
    -----
    The flat names are the public ones (``--gain NAME=V``, sweep keys ``gains.NAME``, FMU
    parameters): ``ControllerGains(**flat)`` and ``dataclasses.replace(gains, NAME=V)`` take
    them. The flags accept 0 and 1 (an FMU Real, a command-line value) and hold a bool. The
    four groups of :data:`GAIN_GROUPS` are views of the same fields: :attr:`laws`,
    :attr:`estimators`, :attr:`friction` and :attr:`hold` (validated dataclasses of their
    own), and :meth:`from_groups` builds the flat gains back from them.
    """

    lambda_: float = 20.0
    lambda_m: float = 40.0
    lambda_M: float = 150.0
    alpha: float = 120.0
    k: float = 10.0
    C1: float = 1.0e5
    k1: float = 1.0e5
    tau_a: float = 2e-3
    L_p: float = 1.0e5
    st_margin: float = 2.0
    L_a: float = 1.0e4
    diff_order: int = 2
    L_y: float = 2.0e3
    c_sigma: float = 20.0
    obs_omega: float = 150.0
    obs_lp: float = 100.0
    obs_F_c: float = 0.0
    obs_v_c: float = 0.01
    obs_F_ff: float = 0.0
    obs_v_ff: float = 0.01
    obs_reset: bool = False
    start_window: float = 0.0
    obs_omega_start: float = 0.0
    L_y_start: float = 0.0
    obs_delay: int = 0
    lugre_sigma0: float = 0.0
    lugre_F_C: float = LUGRE_PRESET["F_C"]
    lugre_F_s: float = LUGRE_PRESET["F_s"]
    lugre_v_s: float = LUGRE_PRESET["v_s"]
    lugre_sigma1: float = LUGRE_PRESET["sigma1"]
    lugre_sigma2: float = LUGRE_PRESET["sigma2"]
    hold_band: float = 0.0
    hold_release: float = 9e-4
    allocate: bool = False

    def __post_init__(self):
        for check in _CHECKS.values():
            check(self)
        _flag(self, "allocate")

    @property
    def laws(self):
        """The laws' gains, a :class:`LawGains`."""
        return self._group("laws")

    @property
    def estimators(self):
        """The estimators' settings, an :class:`EstimatorSettings`."""
        return self._group("estimators")

    @property
    def friction(self):
        """The observer's friction model, a :class:`FrictionModel`."""
        return self._group("friction")

    @property
    def hold(self):
        """The rest hold, a :class:`RestHold`."""
        return self._group("hold")

    def _group(self, name):
        return GAIN_GROUPS[name](**{f: getattr(self, f) for f in GAIN_FIELDS[name]})

    @classmethod
    def from_groups(cls, laws=None, estimators=None, friction=None, allocate=False, hold=None):
        """The flat gains of the groups (each None: its defaults) and the flag allocate.

        >>> g = ControllerGains.from_groups(laws=LawGains(lambda_=30.0), allocate=True)
        >>> g.lambda_, g.allocate, g.laws == LawGains(lambda_=30.0)
        (30.0, True, True)
        """
        flat = {"allocate": allocate}
        for group in (laws, estimators, friction, hold):
            if group is not None:
                flat.update(group.as_dict())
        return cls(**flat)


def _group_class(name, doc):
    """A validated frozen dataclass of the fields ``GAIN_FIELDS[name]`` of ControllerGains,
    with their defaults and checks."""
    by_name = {f.name: f for f in fields(ControllerGains)}
    check = _CHECKS[name]
    cls = make_dataclass(
        {"laws": "LawGains", "estimators": "EstimatorSettings", "friction": "FrictionModel",
         "hold": "RestHold"}[name],
        [(n, by_name[n].type, field(default=by_name[n].default)) for n in GAIN_FIELDS[name]],
        bases=(Validated,), frozen=True, namespace={"__post_init__": lambda self: check(self)})
    cls.__module__ = __name__
    cls.__doc__ = (f"{doc}\n\n    Fields: {', '.join(GAIN_FIELDS[name])}, as documented in "
                   ":class:`ControllerGains`.\n    ")
    return cls


LawGains = _group_class("laws", "The laws' gains: the paper's (20), (33)-(36) and those of "
                                "the continuous laws.")
EstimatorSettings = _group_class("estimators", "The estimators' settings: the "
                                               "differentiators, the observer and its "
                                               "start-of-motion window.")
FrictionModel = _group_class("friction", "The observer's friction model: the Coulomb "
                                         "feedforward and the LuGre model.")
RestHold = _group_class("hold", "The rest hold: the band at rest inside which the position "
                                "law's switching part is dropped and the integral actions "
                                "freeze, and the wider band that releases it.")
#: The groups of :class:`ControllerGains` by name (the names of its properties).
GAIN_GROUPS = MappingProxyType({"laws": LawGains, "estimators": EstimatorSettings,
                                "friction": FrictionModel, "hold": RestHold})
