"""Bench parameters, plant-fidelity effects and controller gains.

One place for every number of the bench (docs/design.md, "The bench"):
frozen dataclasses validated on construction. A bad value raises :class:`ValueError`
naming the parameter, its value and the allowed range.

Units are SI throughout; pressures are absolute [Pa].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .checks import Validated as _Validated
from .checks import check_in, check_range
from .friction import BRISTLE_MODELS, FRICTION_MODELS, presliding, sigma1_bound
from .gains import INTEGER_GAIN_RANGES, LUGRE_PRESET, ControllerGains  # (re-exported)

__all__ = [
    "BenchParameters",
    "RealisticEffects",
    "BenchEffects",
    "BENCH_EFFECT_RANGES",
    "COMP_DELAY_MAX",
    "BENCH_EFFECTS",
    "NEUTRAL_BENCH_EFFECTS",
    "BENCH_EFFECT_GROUPS",
    "bench_effect_alone",
    "random_bench_effects",
    "SensorParameters",
    "ControllerGains",
    "INTEGER_GAIN_RANGES",
    "IDEAL_EFFECTS",
    "REALISTIC_EFFECTS",
    "effects_for",
    "check_range",
    "equilibrium_p_N",
    "check_in",
    "BENCH_RANGES",
    "EFFECT_RANGES",
    "SENSOR_RANGES",
    "SENSOR_ERROR_RANGES",
    "PRESLIDING_RANGE",
    "FRICTION_MODELS",
    "LUGRE_PRESET",
    "SEED_MAX",
    "V0_MAX",
]

#: Normal density of air at 293.15 K and 1 bar used by ISO 6358 [kg/m3].
RHO0 = 1.185
#: Reference temperature of ISO 6358 [K].
T0_ISO = 293.15
#: Largest sensor-noise seed, 2^31 - 1: the range of an FMI 2.0 Integer (32-bit signed).
SEED_MAX = 2**31 - 1
#: Largest initial speed accepted [m/s].
V0_MAX = 100.0


#: Accepted range of each bench parameter: (low, high, low_open, high_open), SI units. The
#: bounds keep the plant where its fixed-step integrator is valid and its physics meaningful
#: (docs/design.md, "Accepted parameter ranges"); the FMUs declare the same min and max
#: (``pneumo_fmu.fmi.variables`` reads them from here). Bounds that depend on other
#: parameters (p_s > p_atm, initial pressures <= p_s, the stiffness of friction and
#: pressures against the integration sub-step) are checked where both are known.
BENCH_RANGES = {
    "M": (0.1, 1e4, False, False),
    "l": (1e-3, 10.0, False, False),
    "S_P": (1e-6, 1.0, False, False),
    "S_N": (1e-6, 1.0, False, False),
    "V_DP": (1e-6, 1.0, False, False),
    "V_DN": (1e-6, 1.0, False, False),
    "b": (0.0, 1e5, False, False),
    "k": (1.0, 1.4, False, False),
    "r": (50.0, 5000.0, False, False),
    "T": (200.0, 400.0, False, False),
    "p_s": (1e4, 1e7, True, False),
    "p_atm": (1e4, 2e5, False, False),
    "C_max": (1e-12, 1e-6, False, False),
    "b_cr": (0.0, 0.9, True, False),
    "leak": (0.0, 1.0, False, True),
    "u_max": (1e-3, 1e3, False, False),
}
#: Accepted range of each plant effect (as :data:`BENCH_RANGES`).
EFFECT_RANGES = {
    "tau_spool": (0.0, 1.0, False, False),
    "F_c": (0.0, 1e4, False, False),
    "v_c": (1e-6, 10.0, False, False),
    "b_factor": (0.0, 1e3, False, False),
}
#: Accepted range of each sensing-chain parameter (as :data:`BENCH_RANGES`).
SENSOR_RANGES = {
    "sigma_y": (0.0, 1.0, False, False),
    "sigma_v": (0.0, 10.0, False, False),
    "sigma_p": (0.0, 1e6, False, False),
    "f_v": (0.0, 1e4, False, False),
    "adc_bits": (0, 32, False, False),
    "p_range": (1e4, 1e7, False, False),
    "seed": (0, SEED_MAX, False, False),
    "lin_y": (0.0, 0.1, False, False),
    "p_offset_P": (-1e6, 1e6, False, False),
    "p_offset_N": (-1e6, 1e6, False, False),
    "p_gain_P": (-0.5, 0.5, False, False),
    "p_gain_N": (-0.5, 0.5, False, False),
}
#: Documented range of each error of the sensing chain (docs/bench.md gives the source of
#: each): ``{name: (low, high, unit)}``; 0 in every plant unless set.
SENSOR_ERROR_RANGES = {
    "lin_y": (0.0, 1e-3, "1"),
    "p_offset_P": (-5e3, 5e3, "Pa"),
    "p_offset_N": (-5e3, 5e3, "Pa"),
    "p_gain_P": (-0.005, 0.005, "1"),
    "p_gain_N": (-0.005, 0.005, "1"),
}


@dataclass(frozen=True)
class BenchParameters(_Validated):
    """Electropneumatic bench: cylinder, load, gas and servodistributor valves.

    Parameters
    ----------
    M : float
        Moving mass [kg].
    l : float
        Stroke [m]; y = 0 at mid-stroke, end stops at +/- l/2.
    S_P, S_N : float
        Piston areas on the P (cap) and N (rod) side [m2].
    V_DP, V_DN : float
        Dead volumes at each end, piping included [m3].
    b : float
        Viscous friction coefficient [N.s/m].
    k : float
        Polytropic constant [-], in [1, 1.4].
    r : float
        Gas constant of air per unit mass [J/(kg.K)].
    T : float
        Supply (and chamber) temperature [K].
    p_s, p_atm : float
        Supply and atmospheric pressures, absolute [Pa]; p_s > p_atm.
    C_max : float
        ISO 6358 sonic conductance of a fully open valve path [m3/(s.Pa)].
    b_cr : float
        ISO 6358 critical pressure ratio [-], in (0, 0.9].

    Notes
    -----
    Every field has an accepted range, :data:`BENCH_RANGES`; p_s must also exceed p_atm.
    leak : float
        Null leakage: conductance of each path at zero opening, as a fraction of C_max [-].
    u_max : float
        Valve input saturation [V]; the valve opening is u / u_max.
    """

    M: float = 17.0
    l: float = 0.5  # noqa: E741 - the paper's symbol for the stroke
    S_P: float = math.pi * 0.025**2
    S_N: float = math.pi * (0.025**2 - 0.010**2)
    V_DP: float = 5e-5
    V_DN: float = 5e-5
    b: float = 20.0
    k: float = 1.2
    r: float = 287.0
    T: float = 293.15
    p_s: float = 7e5
    p_atm: float = 1.013e5
    C_max: float = 2.5e-8
    b_cr: float = 0.3
    leak: float = 0.02
    u_max: float = 10.0

    def __post_init__(self):
        for name in BENCH_RANGES:
            if name != "p_s":
                check_in(name, getattr(self, name), BENCH_RANGES)
        check_range("p_s", self.p_s, self.p_atm, BENCH_RANGES["p_s"][1])

    @property
    def F_ext(self):
        """External force of the atmosphere on the rod, p_atm (S_P - S_N) [N]."""
        return self.p_atm * (self.S_P - self.S_N)

    @property
    def V_P0(self):
        """Volume of chamber P at y = 0, V_DP + S_P l/2 [m3]."""
        return self.V_DP + self.S_P * self.l / 2

    @property
    def V_N0(self):
        """Volume of chamber N at y = 0, V_DN + S_N l/2 [m3]."""
        return self.V_DN + self.S_N * self.l / 2


@dataclass(frozen=True)
class RealisticEffects(_Validated):
    """Effects of the ``realistic`` plant that the controller's model does not have.

    Parameters
    ----------
    tau_spool : float
        First-order time constant of each valve spool [s] (0: no lag).
    F_c : float
        Coulomb friction force [N].
    v_c : float
        Velocity scale of the regularised Coulomb friction F_c tanh(v / v_c) [m/s].
    b_factor : float
        Viscous friction of the plant as a multiple of the controller's nominal b [-].
    valve : str
        Flow model of the plant: ``"iso6358"`` (physical valve) or ``"affine"`` (the fitted
        polynomials the controller uses).
    """

    tau_spool: float = 2e-3
    F_c: float = 30.0
    v_c: float = 1e-3
    b_factor: float = 2.0
    valve: str = "iso6358"

    def __post_init__(self):
        for name in EFFECT_RANGES:
            check_in(name, getattr(self, name), EFFECT_RANGES)
        if self.valve not in ("iso6358", "affine"):
            raise ValueError(f"valve model {self.valve!r} is not one of 'iso6358', 'affine'")


@dataclass(frozen=True)
class SensorParameters(_Validated):
    """Sensing chain of the bench (docs/design.md, "Plant fidelities").

    Parameters
    ----------
    sigma_y : float
        Potentiometer noise, standard deviation [m].
    sigma_v : float
        Velocity noise after analog differentiation [m/s].
    sigma_p : float
        Pressure sensor noise [Pa].
    f_v : float
        Cut-off of the first-order low-pass on the differentiated position [Hz]
        (0: no filter, the true velocity is measured).
    adc_bits : int
        Converter resolution [bit] (0: no quantisation).
    p_range : float
        Span of the pressure converters, 0 to p_range [Pa], in [1e4, 1e7] (0.1 to 100 bar).
    seed : int
        Seed of the noise generator, an integer in [0, 2^31 - 1] (the FMU's declared range:
        an FMI Integer is 32 bits, so a larger seed would be aliased).
    lin_y : float
        Linearity error of the potentiometer, as a fraction of the stroke [-]: the measured
        position is y + lin_y l sin(2 pi (y / l + 1/2)), exact at both ends and mid-stroke.
    p_offset_P, p_offset_N : float
        Offset of each pressure sensor [Pa].
    p_gain_P, p_gain_N : float
        Gain error of each pressure sensor [-]: it reads (1 + gain) p + offset.

    Notes
    -----
    The errors are 0 in every plant unless set; their documented ranges are
    :data:`SENSOR_ERROR_RANGES`.
    """

    sigma_y: float = 10e-6
    sigma_v: float = 2e-3
    sigma_p: float = 500.0
    f_v: float = 150.0
    adc_bits: int = 16
    p_range: float = 10e5
    seed: int = 0
    lin_y: float = 0.0
    p_offset_P: float = 0.0
    p_offset_N: float = 0.0
    p_gain_P: float = 0.0
    p_gain_N: float = 0.0

    def __post_init__(self):
        for name in SENSOR_RANGES:
            check_in(name, getattr(self, name), SENSOR_RANGES)
        if isinstance(self.seed, bool) or self.seed != int(self.seed):
            raise ValueError(f"parameter seed = {self.seed!r} is not an integer in "
                             f"[0, {SEED_MAX}]")

    @property
    def noiseless(self):
        """True if the chain adds no noise, no quantisation and no filter."""
        return (
            self.sigma_y == 0 and self.sigma_v == 0 and self.sigma_p == 0
            and self.f_v == 0 and self.adc_bits == 0
        )


#: Ideal plant: the controller's affine flow model, viscous friction only, no sensor effects.
IDEAL_EFFECTS = RealisticEffects(tau_spool=0.0, F_c=0.0, b_factor=1.0, valve="affine")
#: Realistic plant (default): ISO 6358 valve, spool lag, Coulomb friction, 2 x viscous.
REALISTIC_EFFECTS = RealisticEffects()
#: Perfect sensors, used with the ideal plant.
IDEAL_SENSORS = SensorParameters(
    sigma_y=0.0, sigma_v=0.0, sigma_p=0.0, f_v=0.0, adc_bits=0
)

PLANT_FIDELITIES = ("ideal", "realistic", "bench")


def effects_for(fidelity):
    """Return ``(RealisticEffects, SensorParameters)`` for a plant fidelity name.

    Parameters
    ----------
    fidelity : {"ideal", "realistic", "bench"}
        The bench plant uses the realistic effects where one of its own is switched off,
        and the realistic sensing chain.
    """
    if fidelity == "ideal":
        return IDEAL_EFFECTS, IDEAL_SENSORS
    if fidelity in ("realistic", "bench"):
        return REALISTIC_EFFECTS, SensorParameters()
    raise ValueError(f"plant fidelity {fidelity!r} is not one of {', '.join(PLANT_FIDELITIES)}")


def equilibrium_p_N(p_P, bench):
    """Pressure of chamber N that balances ``p_P`` at rest [Pa]: S_P p_P - S_N p_N = F_ext."""
    return (bench.S_P * p_P - bench.F_ext) / bench.S_N
#: Documented range of each real-valued bench effect parameter (docs/bench.md gives the
#: source of each): ``{name: (low, high, unit)}``. The ``bench`` preset lies inside every
#: one (a test), and examples/bench-uncertainty.toml samples them.
BENCH_EFFECT_RANGES = {
    "line_L": (0.5, 3.0, "m"),
    "line_d": (4e-3, 7e-3, "m"),
    "h_wall": (10.0, 60.0, "W/(m2.K)"),
    "F_s": (60.0, 100.0, "N"),
    "F_C": (30.0, 60.0, "N"),
    "v_s": (5e-3, 5e-2, "m/s"),
    "sigma0": (5e5, 6e6, "N/m"),
    "sigma1": (0.0, 17.0, "N.s/m"),
    "sigma2": (40.0, 150.0, "N.s/m"),
    # friction (bench-friction)
    "friction_p": (0.0, 5e-5, "m2"),
    "friction_dir": (-0.15, 0.15, "1"),
    "ep_ratio": (0.5, 0.9, "1"),
    "v_reg": (1e-3, 5e-3, "m/s"),
    "f_spool": (50.0, 150.0, "Hz"),
    "zeta_spool": (0.5, 1.0, "1"),
    "hysteresis": (0.0, 0.01, "1"),
    "gain_P": (0.85, 1.15, "1"),
    "gain_N": (0.85, 1.15, "1"),
    "b_cr_P": (0.2, 0.45, "1"),
    "b_cr_N": (0.2, 0.45, "1"),
    "offset_P": (-0.03, 0.03, "1"),
    "offset_N": (-0.03, 0.03, "1"),
    "R_s": (0.0, 4e6, "Pa.s/kg"),
    "tau_s": (5e-3, 5e-2, "s"),
    "leak_P": (0.5, 2.0, "1"),
    "leak_N": (0.5, 2.0, "1"),
    "leak_fall_P": (5.0, 50.0, "1"),
    "leak_fall_N": (5.0, 50.0, "1"),
}


@dataclass(frozen=True)
class BenchEffects(_Validated):
    """Effects of the ``bench`` plant (docs/bench.md), each with a switch or a neutral value.

    The defaults are the ``bench`` preset, every value inside :data:`BENCH_EFFECT_RANGES`. A value
    outside the physically admissible range is refused (``ValueError`` naming it and the
    range); a value outside the documented range is allowed (a study may want it).

    Parameters
    ----------
    lines : int
        1: pneumatic lines between valves and chambers (a node with the line's volume at the
        valve, the gas column with its Darcy friction to the chamber, whose lag is the
        wave's travel time); 0: none.
    line_L, line_d : float
        Length [m] and inner diameter [m] of each line.
    thermal : int
        1: chamber temperature states with wall heat exchange (gamma = 1.4); 0: the
        polytropic model with the bench's k.
    h_wall : float
        Heat-transfer coefficient between the gas and the chamber wall [W/(m2.K)].
    lugre : int
        1: the bench's seal friction, of the structure ``friction_model``; 0: the realistic
        plant's regularised Coulomb + viscous friction.
    friction_model : str
        Structure of the seal friction (:data:`FRICTION_MODELS`): ``"lugre"`` (default),
        ``"stribeck"`` (static map, no state) or ``"elastoplastic"`` (Dupont et al. 2002).
    F_s, F_C : float
        Static (breakaway) and Coulomb friction forces [N], F_s >= F_C > 0, at atmospheric
        pressure in both chambers.
    v_s : float
        Stribeck velocity [m/s].
    sigma0, sigma1, sigma2 : float
        Bristle stiffness [N/m], bristle damping [N.s/m], viscous coefficient [N.s/m]. With
        a bristle state (``lugre``, ``elastoplastic``) the pre-sliding displacement
        F_s / sigma0 must lie in :data:`PRESLIDING_RANGE` and sigma1 below the dissipativity
        bound sigma2 F_C / (F_s - F_C); a value outside is refused.
    friction_p : float
        Growth of both friction levels with the mean gauge pressure of the chambers
        [N/Pa = m2] (0: none).
    friction_dir : float
        Direction asymmetry of the levels [-], in (-1, 1): times (1 + friction_dir) when
        extending, (1 - friction_dir) when retracting (0: none).
    ep_ratio : float
        Elasto-plastic model: breakaway deflection z_ba as a fraction of F_C / sigma0 [-],
        in (0, 1).
    v_reg : float
        Stribeck map: regularisation velocity of its sign function [m/s].
    spool_order : int
        2: second-order spool (f_spool, zeta_spool); 1: the realistic first-order lag.
    f_spool : float
        Spool natural frequency (valve bandwidth) [Hz].
    zeta_spool : float
        Spool damping ratio [-].
    hysteresis : float
        Width of the play on the spool command, as a fraction of u_max [-].
    gain_P, gain_N : float
        Conductance of each valve as a multiple of C_max [-].
    b_cr_P, b_cr_N : float
        Critical pressure ratio of each valve [-].
    offset_P, offset_N : float
        Null offset of each spool, as a fraction of its stroke [-].
    leak_P, leak_N : float
        Null leakage of each valve as a multiple of the bench's ``leak`` [-].
    leak_fall_P, leak_fall_N : float
        How fast each valve's leakage falls as its spool opens [-]: a path leaks
        leak / (1 + leak_fall |x|) at the opening x (a fraction of the stroke); 0: a constant
        leak, the realistic plant's.
    R_s : float
        Static droop of the regulator and supply line: pressure lost per kg/s drawn
        [Pa.s/kg] (0: a stiff supply).
    tau_s : float
        Time constant of the supply pressure [s].
    comp_delay : int
        Computation delay of the control board in samples: 0 or 1 on the bench
        (docs/bench.md), accepted up to :data:`COMP_DELAY_MAX` (a sweep's delay
        drift, docs/sweeps.md).
    """

    lines: int = 1
    line_L: float = 1.3
    line_d: float = 0.0063
    thermal: int = 1
    h_wall: float = 59.0
    lugre: int = 1
    F_s: float = LUGRE_PRESET["F_s"]
    F_C: float = LUGRE_PRESET["F_C"]
    v_s: float = LUGRE_PRESET["v_s"]
    sigma0: float = LUGRE_PRESET["sigma0"]
    sigma1: float = LUGRE_PRESET["sigma1"]
    sigma2: float = LUGRE_PRESET["sigma2"]
    friction_model: str = "lugre"
    friction_p: float = 0.0
    friction_dir: float = 0.0
    ep_ratio: float = 0.8
    v_reg: float = 2e-3
    spool_order: int = 2
    f_spool: float = 120.0
    zeta_spool: float = 0.65
    hysteresis: float = 0.0072
    gain_P: float = 0.91
    gain_N: float = 0.91
    b_cr_P: float = 0.38
    b_cr_N: float = 0.36
    offset_P: float = -0.0085
    offset_N: float = 0.0025
    leak_P: float = 1.5
    leak_N: float = 1.7
    leak_fall_P: float = 47.0
    leak_fall_N: float = 41.0
    R_s: float = 3900000.0
    tau_s: float = 0.049
    comp_delay: int = 1

    def __post_init__(self):
        for name in ("lines", "thermal", "lugre"):
            _check_int(name, getattr(self, name), (0, 1))
        _check_int("comp_delay", self.comp_delay, tuple(range(COMP_DELAY_MAX + 1)))
        _check_int("spool_order", self.spool_order, (1, 2))
        for name in ("line_L", "line_d", "v_s", "f_spool", "zeta_spool", "tau_s", "F_C"):
            check_range(name, getattr(self, name), 0.0)
        for name in ("h_wall", "sigma0", "sigma1", "sigma2", "R_s", "leak_P", "leak_N",
                     "leak_fall_P", "leak_fall_N"):
            check_range(name, getattr(self, name), 0.0, low_open=False)
        check_range("F_s", self.F_s, self.F_C, low_open=False)
        check_range("hysteresis", self.hysteresis, 0.0, 1.0, low_open=False, high_open=True)
        for name in ("gain_P", "gain_N"):
            check_range(name, getattr(self, name), 0.0)
        for name in ("b_cr_P", "b_cr_N"):
            check_range(name, getattr(self, name), 0.0, 1.0, high_open=True)
        for name in ("offset_P", "offset_N"):
            check_range(name, getattr(self, name), -1.0, 1.0, high_open=True)
        self._check_friction()

    def _check_friction(self):
        if self.friction_model not in FRICTION_MODELS:
            raise ValueError(f"parameter friction_model = {self.friction_model!r} is not one "
                             f"of {', '.join(FRICTION_MODELS)}")
        check_range("friction_p", self.friction_p, 0.0, low_open=False)
        check_range("friction_dir", self.friction_dir, -1.0, 1.0, high_open=True)
        check_range("ep_ratio", self.ep_ratio, 0.0, 1.0, high_open=True)
        check_range("v_reg", self.v_reg, 0.0)
        if not self.lugre or self.friction_model not in BRISTLE_MODELS:
            return
        lo, hi = PRESLIDING_RANGE
        x = presliding(self.F_s, self.sigma0)
        if not lo <= x <= hi:
            raise ValueError(
                f"parameter sigma0 = {self.sigma0!r} is outside the allowed range "
                f"[{self.F_s / hi:g}, {self.F_s / lo:g}] N/m: the pre-sliding displacement "
                f"F_s / sigma0 = {x * 1e6:.4g} um must be in [{lo * 1e6:g}, {hi * 1e6:g}] um")
        bound = sigma1_bound(self.F_C, self.F_s, self.sigma2)
        if not self.sigma1 < bound:
            raise ValueError(
                f"parameter sigma1 = {self.sigma1!r} is outside the allowed range [0, "
                f"{bound:.6g}) N.s/m: the dissipativity bound sigma2 F_C / (F_s - F_C)")

    def outside_ranges(self):
        """Names of the parameters outside their documented range (:data:`BENCH_EFFECT_RANGES`)."""
        return [name for name, (lo, hi, _) in BENCH_EFFECT_RANGES.items()
                if not lo <= getattr(self, name) <= hi]


#: The longest computation delay of the board a bench plant accepts [samples]: the bench's is
#: 0 or 1 (docs/bench.md); a sweep's delay drift (docs/sweeps.md) goes further.
COMP_DELAY_MAX = 4

#: Allowed range of the pre-sliding displacement F_s / sigma0 of the bristle models [m]
#: (docs/bench.md): a bench whose sigma0 gives one outside is refused.
PRESLIDING_RANGE = (1e-5, 2e-4)


def _check_int(name, value, allowed):
    if value not in allowed or float(value) != int(value):
        raise ValueError(f"parameter {name} = {value!r} is not one of "
                         f"{', '.join(str(a) for a in allowed)}")


#: The ``bench`` preset: every effect on, values inside the documented ranges.
BENCH_EFFECTS = BenchEffects()
#: Every bench effect off (or neutral): the realistic plant through the bench integrator.
NEUTRAL_BENCH_EFFECTS = BenchEffects(
    lines=0, thermal=0, lugre=0, spool_order=1, hysteresis=0.0, gain_P=1.0, gain_N=1.0,
    b_cr_P=BenchParameters.b_cr, b_cr_N=BenchParameters.b_cr, offset_P=0.0, offset_N=0.0,
    leak_P=1.0, leak_N=1.0, leak_fall_P=0.0, leak_fall_N=0.0, R_s=0.0, comp_delay=0,
)

#: The bench plant's effects, each as the :class:`BenchEffects` fields it sets (docs/bench.md);
#: an effect "alone" is :data:`NEUTRAL_BENCH_EFFECTS` with these fields from the preset.
BENCH_EFFECT_GROUPS = {
    "lines": ("lines", "line_L", "line_d"),
    "thermal": ("thermal", "h_wall"),
    "friction": ("lugre", "F_s", "F_C", "v_s", "sigma0", "sigma1", "sigma2", "friction_model",
                 "friction_p", "friction_dir", "ep_ratio", "v_reg"),
    "spool": ("spool_order", "f_spool", "zeta_spool", "hysteresis"),
    "valves": ("gain_P", "gain_N", "b_cr_P", "b_cr_N", "offset_P", "offset_N", "leak_P",
               "leak_N", "leak_fall_P", "leak_fall_N"),
    "supply": ("R_s", "tau_s"),
    "delay": ("comp_delay",),
}


def random_bench_effects(n, seed=23):
    """``n`` bench effects drawn inside :data:`BENCH_EFFECT_RANGES` (uniform, sigma0
    log-uniform, as examples/bench-uncertainty.toml samples them; F_s raised to F_C where a
    draw puts it below), each with a random board delay: a list of :class:`BenchEffects`."""
    import random

    rng = random.Random(seed)
    out = []
    for _ in range(n):
        draw = {}
        for name, (lo, hi, _) in BENCH_EFFECT_RANGES.items():
            draw[name] = (math.exp(rng.uniform(math.log(lo), math.log(hi))) if name == "sigma0"
                          else rng.uniform(lo, hi))
        draw["F_s"] = max(draw["F_s"], draw["F_C"])
        out.append(BENCH_EFFECTS.replace(comp_delay=rng.choice([0, 1]), **draw))
    return out


def bench_effect_alone(name, preset=None):
    """:data:`NEUTRAL_BENCH_EFFECTS` with the effect ``name`` taken from ``preset``.

    Parameters
    ----------
    name : str
        A key of :data:`BENCH_EFFECT_GROUPS`.
    preset : BenchEffects, optional
        Default :data:`BENCH_EFFECTS`.
    """
    if name not in BENCH_EFFECT_GROUPS:
        raise ValueError(f"bench effect {name!r} is not one of {', '.join(BENCH_EFFECT_GROUPS)}")
    preset = BENCH_EFFECTS if preset is None else preset
    return NEUTRAL_BENCH_EFFECTS.replace(
        **{f: getattr(preset, f) for f in BENCH_EFFECT_GROUPS[name]})
