"""The FMUs' variable tables: one table per FMU, the codes of their choices, and the wiring.

Variable names are public (docs/interface.md, generated from these tables): tools and scripts
address them.
Each table row gives name, causality, variability, unit, description, start, min and max;
the pythonfmu registration (``fmu_support.register_table``), the modelDescription
post-processing (``build``) and the master's parameter mapping
(:mod:`pneumo_fmu.fmi.parameters`) all derive from these tables, so a variable is declared in
exactly one place.

Start values of parameters come from the library's dataclass defaults.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, fields
from typing import Any

from ..model.control import (
    ACCEL_ESTIMATORS,
    DIFFERENTIATORS,
    DISCRETIZATIONS,
    LAWS,
    OBSERVERS,
    PRESSURE_LAWS,
)
from ..model.params import (
    BENCH_RANGES,
    COMP_DELAY_MAX,
    EFFECT_RANGES,
    FRICTION_MODELS,
    INTEGER_GAIN_RANGES,
    SENSOR_RANGES,
    V0_MAX,
    BenchEffects,
    BenchParameters,
    ControllerGains,
    RealisticEffects,
    SensorParameters,
    equilibrium_p_N,
)
from ..model.reference import PRESSURE_REFERENCES, SCENARIOS, T_MOVE_MIN, TrajectoryParameters

__all__ = [
    "Var",
    "format_number",
    "PLANT_VARIABLES",
    "CONTROLLER_VARIABLES",
    "TRAJECTORY_VARIABLES",
    "TABLES",
    "CONNECTIONS",
    "DEFAULT_EXPERIMENTS",
    "FMU_NAMES",
    "FMI3_DIR",
    "GAUSS_SEIDEL_ORDER",
    "SERVO_NAME",
    "SERVO_VARIABLES",
    "SERVO_SOURCES",
    "ALL_FMU_NAMES",
    "VALVE_MODELS",
    "ENUMERATIONS",
    "DISPLAY_UNITS",
    "DEFAULT_DISPLAY_UNITS",
    "enumeration_type_name",
    "enumeration_items",
]

#: Codes of the ``valve_model`` parameter of the plant.
VALVE_MODELS = {"iso6358": 1, "affine": 2}
#: Codes of the ``scenario`` parameter of the trajectory generator.
SCENARIO_CODES = {name: i + 1 for i, name in enumerate(SCENARIOS)}
#: Codes of the ``accel`` parameter of the controller.
ACCEL_CODES = {name: i + 1 for i, name in enumerate(ACCEL_ESTIMATORS)}

FMU_NAMES = ("PneumaticPlant", "SlidingModeController", "ReferenceTrajectory")
#: The order in which a sequential (Gauss-Seidel) master steps the three FMUs so that it
#: reproduces :func:`pneumo_fmu.engines.master.co_simulate`'s ``gauss-seidel`` coupling: the
#: controller samples first, then the plant and the trajectory advance over the held sample.
GAUSS_SEIDEL_ORDER = ("SlidingModeController", "PneumaticPlant", "ReferenceTrajectory")
#: The closed loop as one FMU (``fmu_src/PneumaticServo.py``), for tools that import one FMU.
SERVO_NAME = "PneumaticServo"
#: Sub-folder of the FMU folder holding the FMI 3.0 variants of :data:`FMU_NAMES` (same file
#: names as their FMI 2.0 versions; docs/fmi3.md).
FMI3_DIR = "fmi3"
#: Every FMU ``pneumo-fmu build`` writes.
ALL_FMU_NAMES = (*FMU_NAMES, SERVO_NAME)
#: Codes of the ``plant`` parameter of the closed-loop FMU.
PLANT_CODES = {"realistic": 1, "ideal": 2}
#: Display units of the FMUs: ``{name: (unit, factor)}``, the value shown being
#: factor * value (FMI ``DisplayUnit``, offset 0).
DISPLAY_UNITS = {
    "bar": ("Pa", 1e-5),
    "bar/s": ("Pa/s", 1e-5),
    "mm": ("m", 1e3),
    "mm/s": ("m/s", 1e3),
    "g": ("kg", 1e3),
}
#: The display unit of every Real in a unit, unless its row says otherwise (``display_unit``):
#: pressures in bar, positions in mm, velocities in mm/s (a mass in kg stays in kg; the air
#: consumption ``m_air`` asks for g).
DEFAULT_DISPLAY_UNITS = {"Pa": "bar", "Pa/s": "bar/s", "m": "mm", "m/s": "mm/s"}


@dataclass(frozen=True)
class Var:
    """One FMI variable.

    Parameters
    ----------
    name : str
        FMI name (public).
    causality : {"parameter", "input", "output"}
    variability : {"fixed", "tunable", "continuous", "discrete"}
    unit : str
        SI unit ("1" for dimensionless Reals, "" for Integers).
    description : str
        Text without the unit; the unit is appended in brackets.
    start : float or int, optional
        Start value (parameters, inputs and exact outputs).
    min, max : float, optional
        Physical range written into the modelDescription.
    type : {"Real", "Integer"}
    initial : str, optional
        FMI ``initial`` attribute (None: ``exact`` for parameters, none for inputs,
        ``calculated`` for outputs, which the FMU computes during initialisation; their
        ``start`` is then only the value before initialisation).
    field : str, optional
        Name of the library field a parameter maps to (default: the FMI name).
    depends_on : tuple of str
        Outputs only: the inputs of the table this output depends on at the same
        communication point (direct feedthrough: setting the input changes the output
        before the next ``doStep``). Empty: none; the output after a step follows from the
        inputs held over that step through the FMU's state. It is written as the output's
        ``dependencies`` (FMI 2.0 ModelStructure, FMI 3.0 ``Output``) and checked against
        the slaves' behaviour by a test.
    display_unit : str, optional
        Reals only: name of the unit a tool shows the value in (a key of
        :data:`DISPLAY_UNITS` for this unit); None: :data:`DEFAULT_DISPLAY_UNITS` of the
        unit, "" for none.
    """

    name: str
    causality: str
    variability: str
    unit: str
    description: str
    start: Any = None
    min: float | None = None
    max: float | None = None
    type: str = "Real"
    initial: str | None = None
    field: str | None = None
    depends_on: tuple = ()
    display_unit: str | None = None

    @property
    def full_description(self):
        """Description with the unit in brackets."""
        unit = self.unit or "-"
        return f"{self.description} [{unit}]"

    @property
    def effective_initial(self):
        """The ``initial`` attribute written into the modelDescription (None for inputs)."""
        if self.initial:
            return self.initial
        return {"parameter": "exact", "output": "calculated"}.get(self.causality)

    @property
    def library_field(self):
        """The library dataclass field this parameter sets."""
        return self.field or self.name

    @property
    def effective_display_unit(self):
        """The ``displayUnit`` written into the modelDescription (None: none)."""
        if self.type != "Real":
            return None
        name = DEFAULT_DISPLAY_UNITS.get(self.unit) if self.display_unit is None \
            else self.display_unit
        if name and DISPLAY_UNITS.get(name, (None,))[0] != self.unit:
            raise ValueError(f"{self.name}: display unit {name!r} is not one of unit "
                             f"{self.unit!r} in DISPLAY_UNITS")
        return name or None


def _defaults(cls):
    return {f.name: f.default for f in fields(cls)}


_BENCH = _defaults(BenchParameters)
_BENCH_EFFECTS = _defaults(BenchEffects)
_EFFECTS = _defaults(RealisticEffects)
_SENSORS = _defaults(SensorParameters)
_GAINS = _defaults(ControllerGains)
_TRAJ = _defaults(TrajectoryParameters)
_INF = 1e300

#: Bench parameters: (name, unit, description); min and max from ``params.BENCH_RANGES``.
_BENCH_ROWS = (
    ("M", "kg", "Moving mass"),
    ("l", "m", "Stroke; end stops at +/- l/2"),
    ("S_P", "m2", "Piston area of chamber P"),
    ("S_N", "m2", "Piston area of chamber N (rod side)"),
    ("V_DP", "m3", "Dead volume of chamber P, piping included"),
    ("V_DN", "m3", "Dead volume of chamber N, piping included"),
    ("b", "N.s/m", "Viscous friction coefficient"),
    ("k", "1", "Polytropic constant"),
    ("r", "J/(kg.K)", "Gas constant of air"),
    ("T", "K", "Supply and chamber temperature"),
    ("p_s", "Pa", "Supply pressure (absolute), above p_atm"),
    ("p_atm", "Pa", "Atmospheric pressure (absolute)"),
    ("C_max", "m3/(s.Pa)", "ISO 6358 sonic conductance of a fully open valve path"),
    ("b_cr", "1", "ISO 6358 critical pressure ratio"),
    ("leak", "1", "Null leakage conductance as a fraction of C_max"),
    ("u_max", "V", "Valve input saturation"),
)


def _range(ranges, name):
    """(min, max) of a parameter's accepted range, as the modelDescription declares it."""
    low, high = ranges[name][:2]
    return low, high


def _bench_params(prefix="", what="", variability="fixed"):
    return [
        Var(prefix + name, "parameter", variability, unit, what + desc, _BENCH[name],
            *_range(BENCH_RANGES, name), field=prefix + name)
        for name, unit, desc in _BENCH_ROWS
    ]


#: Parameters of the bench plant's effects (docs/bench.md), FMI name ``bench.<field>``:
#: (field, unit, description, min, max); Integer when the unit is "".
_BENCH_EFFECT_ROWS = (
    ("lines", "", "1 = pneumatic lines (node volume, gas column with Darcy friction), "
     "0 = none", 0, 1),
    ("line_L", "m", "Length of each line between servodistributor and chamber", 0.0, 1e3),
    ("line_d", "m", "Inner diameter of each line", 0.0, 1.0),
    ("thermal", "", "1 = chamber temperature states with wall heat exchange, 0 = polytropic",
     0, 1),
    ("h_wall", "W/(m2.K)", "Heat-transfer coefficient between gas and chamber wall", 0.0, 1e6),
    ("lugre", "", "1 = LuGre friction, 0 = regularised Coulomb + viscous (F_c, b_factor)", 0, 1),
    ("F_s", "N", "LuGre static (breakaway) friction force, >= bench.F_C", 0.0, 1e5),
    ("F_C", "N", "LuGre Coulomb friction force", 0.0, 1e5),
    ("v_s", "m/s", "LuGre Stribeck velocity", 0.0, 10.0),
    ("sigma0", "N/m", "LuGre bristle stiffness", 0.0, 1e9),
    ("sigma1", "N.s/m", "LuGre bristle damping", 0.0, 1e6),
    ("sigma2", "N.s/m", "LuGre viscous coefficient", 0.0, 1e6),
    ("spool_order", "", "Spool dynamics: 2 = second order, 1 = first-order lag tau_spool", 1, 2),
    ("f_spool", "Hz", "Spool natural frequency (valve bandwidth)", 0.0, 1e5),
    ("zeta_spool", "1", "Spool damping ratio", 0.0, 100.0),
    ("hysteresis", "1", "Width of the play on the spool command, fraction of u_max", 0.0, 1.0),
    ("gain_P", "1", "Conductance of valve P as a multiple of C_max", 0.0, 100.0),
    ("gain_N", "1", "Conductance of valve N as a multiple of C_max", 0.0, 100.0),
    ("b_cr_P", "1", "Critical pressure ratio of valve P", 0.0, 1.0),
    ("b_cr_N", "1", "Critical pressure ratio of valve N", 0.0, 1.0),
    ("offset_P", "1", "Null offset of spool P, fraction of its stroke", -1.0, 1.0),
    ("offset_N", "1", "Null offset of spool N, fraction of its stroke", -1.0, 1.0),
    ("leak_P", "1", "Null leakage of valve P as a multiple of leak", 0.0, 1e3),
    ("leak_N", "1", "Null leakage of valve N as a multiple of leak", 0.0, 1e3),
    ("leak_fall_P", "1", "Fall of valve P's leakage with opening x: leak / (1 + leak_fall |x|)",
     0.0, 1e6),
    ("leak_fall_N", "1", "Fall of valve N's leakage with opening x: leak / (1 + leak_fall |x|)",
     0.0, 1e6),
    ("R_s", "Pa.s/kg", "Supply droop: pressure lost per kg/s drawn (0: stiff supply)", 0.0,
     _INF),
    ("tau_s", "s", "Time constant of the supply pressure", 0.0, 1e3),
    ("comp_delay", "", "Computation delay of the control board, samples (0 or 1 on the bench, "
     "more for a drift study)", 0, COMP_DELAY_MAX),
    # friction (bench-friction)
    ("friction_model", "", "Friction structure when bench.lugre = 1: 1 = LuGre, 2 = static "
     "Stribeck map, 3 = elasto-plastic (Dupont et al.)", 1, len(FRICTION_MODELS)),
    ("friction_p", "m2", "Growth of the friction levels per Pa of mean chamber gauge pressure",
     0.0, 1.0),
    ("friction_dir", "1", "Direction asymmetry of the friction levels: x (1 + it) extending, "
     "x (1 - it) retracting", -1.0, 1.0),
    ("ep_ratio", "1", "Elasto-plastic breakaway deflection as a fraction of F_C / sigma0", 0.0,
     1.0),
    ("v_reg", "m/s", "Regularisation velocity of the static Stribeck map", 0.0, 10.0),
)


def _bench_effect_params():
    coded = {"friction_model": FRICTION_MODELS}  # str fields, as their codes
    return [
        Var("bench." + name, "parameter", "fixed", unit, desc,
            coded[name][_BENCH_EFFECTS[name]] if name in coded else _BENCH_EFFECTS[name], lo, hi,
            type="Integer" if unit == "" else "Real")
        for name, unit, desc, lo, hi in _BENCH_EFFECT_ROWS
    ]


_y_lim = 1.0  # [m] a generous physical range for positions
#: The external force on the rod, an input of the plant and of the closed loop (docs/fmus.md,
#: "Coupling a load").
_F_LOAD_INPUT = Var("F_load", "input", "continuous", "N", "External force on the rod, "
                    "positive in +y (a spring, a mass, a process force), held over the step",
                    0.0)
_p_lim = BENCH_RANGES["p_s"][1]  # [Pa] no pressure above the highest accepted supply

PLANT_VARIABLES = (
    *_bench_params(),
    Var("valve_model", "parameter", "fixed", "", "Flow model: 1 = ISO 6358 valve (realistic), "
        "2 = fitted affine model (2) of the controller (ideal)", VALVE_MODELS[_EFFECTS["valve"]],
        1, 2, type="Integer", field="valve"),
    Var("tau_spool", "parameter", "fixed", "s", "Spool time constant (0: no lag)",
        _EFFECTS["tau_spool"], *_range(EFFECT_RANGES, "tau_spool")),
    Var("F_c", "parameter", "fixed", "N", "Coulomb friction force", _EFFECTS["F_c"],
        *_range(EFFECT_RANGES, "F_c")),
    Var("v_c", "parameter", "fixed", "m/s", "Velocity scale of the regularised Coulomb friction",
        _EFFECTS["v_c"], *_range(EFFECT_RANGES, "v_c")),
    Var("b_factor", "parameter", "fixed", "1", "Viscous friction as a multiple of b",
        _EFFECTS["b_factor"], *_range(EFFECT_RANGES, "b_factor")),
    Var("bench_effects", "parameter", "fixed", "", "Plant fidelity bench: 1 = the bench "
        "plant with the bench.* effects (docs/bench.md), 0 = not (ideal or realistic)", 0, 0, 1,
        type="Integer"),
    *_bench_effect_params(),
    Var("sigma_y", "parameter", "fixed", "m", "Position sensor noise (standard deviation)",
        _SENSORS["sigma_y"], *_range(SENSOR_RANGES, "sigma_y")),
    Var("sigma_v", "parameter", "fixed", "m/s", "Velocity measurement noise", _SENSORS["sigma_v"],
        *_range(SENSOR_RANGES, "sigma_v")),
    Var("sigma_p", "parameter", "fixed", "Pa", "Pressure sensor noise", _SENSORS["sigma_p"],
        *_range(SENSOR_RANGES, "sigma_p")),
    Var("f_v", "parameter", "fixed", "Hz", "Cut-off of the velocity low-pass (0: true velocity)",
        _SENSORS["f_v"], *_range(SENSOR_RANGES, "f_v")),
    Var("adc_bits", "parameter", "fixed", "", "Converter resolution in bits (0: none)",
        _SENSORS["adc_bits"], *_range(SENSOR_RANGES, "adc_bits"), type="Integer"),
    Var("p_range", "parameter", "fixed", "Pa", "Span of the pressure converters, from 0",
        _SENSORS["p_range"], *_range(SENSOR_RANGES, "p_range")),
    Var("seed", "parameter", "fixed", "", "Seed of the sensor noise", _SENSORS["seed"],
        *_range(SENSOR_RANGES, "seed"), type="Integer"),
    # sensor errors (bench-friction)
    Var("lin_y", "parameter", "fixed", "1", "Potentiometer linearity error, fraction of the "
        "stroke", _SENSORS["lin_y"], *_range(SENSOR_RANGES, "lin_y")),
    *(Var(f"p_{kind}_{ch}", "parameter", "fixed", unit, f"{what} of pressure sensor {ch}",
          _SENSORS[f"p_{kind}_{ch}"], *_range(SENSOR_RANGES, f"p_{kind}_{ch}"))
      for ch in ("P", "N") for kind, unit, what in (("offset", "Pa", "Offset"),
                                                    ("gain", "1", "Gain error"))),
    Var("y0", "parameter", "fixed", "m", "Initial position", -0.125, -_y_lim, _y_lim),
    Var("v0", "parameter", "fixed", "m/s", "Initial velocity", 0.0, -V0_MAX, V0_MAX),
    Var("p_P0", "parameter", "fixed", "Pa", "Initial pressure of chamber P, at most p_s", 3e5,
        0.0, _p_lim),
    Var("p_N0", "parameter", "fixed", "Pa", "Initial pressure of chamber N, at most p_s",
        equilibrium_p_N(3e5, BenchParameters()), 0.0, _p_lim),
    Var("F_load_step", "parameter", "fixed", "N", "Load step opposing positive motion, from "
        "t_load_on to t_load_off (0: none); it adds to the input F_load", 0.0, -1e5, 1e5,
        field="F_load"),
    Var("t_load_on", "parameter", "fixed", "s", "Start of the load step", 0.0, 0.0, 1e6),
    Var("t_load_off", "parameter", "fixed", "s", "End of the load step", 0.0, 0.0, 1e6),
    Var("u_P", "input", "continuous", "V", "Voltage of servodistributor P, saturated to "
        "+/- u_max", 0.0),
    Var("u_N", "input", "continuous", "V", "Voltage of servodistributor N, saturated to "
        "+/- u_max", 0.0),
    _F_LOAD_INPUT,
    Var("y", "output", "continuous", "m", "Piston position (0 at mid-stroke)", -0.125,
        -_y_lim, _y_lim),
    Var("v", "output", "continuous", "m/s", "Piston velocity", 0.0),
    Var("a", "output", "continuous", "m/s2", "Piston acceleration", 0.0),
    Var("p_P", "output", "continuous", "Pa", "Pressure of chamber P (absolute)", 3e5, 0.0),
    Var("p_N", "output", "continuous", "Pa", "Pressure of chamber N (absolute)", 3e5, 0.0),
    Var("y_meas", "output", "continuous", "m", "Measured position (potentiometer, converter)",
        -0.125),
    Var("v_meas", "output", "continuous", "m/s", "Measured velocity (analog differentiation, "
        "low-pass)", 0.0),
    Var("p_P_meas", "output", "continuous", "Pa", "Measured pressure of chamber P", 3e5),
    Var("p_N_meas", "output", "continuous", "Pa", "Measured pressure of chamber N", 3e5),
    Var("m_air", "output", "continuous", "kg", "Air mass drawn from the supply since start",
        0.0, 0.0, display_unit="g"),
    Var("m_exh", "output", "continuous", "kg", "Air mass exhausted to the atmosphere since "
        "start", 0.0, 0.0, display_unit="g"),
    Var("m_held", "output", "continuous", "kg", "Air mass held in the chambers (and the "
        "bench's lines); m_air - m_exh - (m_held - m_held at start) = 0", 0.0, 0.0,
        display_unit="g"),
)

#: Tunable Real parameters of the controller, (FMI name, library field, unit, description),
#: by meaning; their order in :data:`CONTROLLER_VARIABLES` is the FMUs' (value references).
#: The paper's gains (20), (33)-(36) and its differentiator's filter.
_PAPER_GAIN_ROWS = (
    ("lambda", "lambda_", "1/s", "Slope of s1 = lambda (y - y_d) + (v - v_d), eq. 20"),
    ("lambda_m", "lambda_m", "m/s3", "Twisting gain when s1 s1_dot <= 0, eq. 34"),
    ("lambda_M", "lambda_M", "m/s3", "Twisting gain when s1 s1_dot > 0, eq. 34"),
    ("alpha", "alpha", "m/s3", "Gain of the prescribed convergence law, eq. 35"),
    ("k", "k", "m^(1/2)/s^(3/2)", "Coefficient of g(s1) = -k |s1|^(1/2) sgn(s1), eq. 36"),
    ("C1", "C1", "Pa/s", "Bound on the pressure-loop perturbation, eq. 32"),
    ("k1", "k1", "Pa/s", "Margin of the pressure law v2 = -(C1 + k1) sgn(s2), eq. 33"),
    ("tau_a", "tau_a", "s", "Time constant of the filter on the differentiated velocity"),
)
#: The super-twisting pressure law's gains (S3).
_SUPER_TWISTING_PRESSURE_ROWS = (
    ("st_margin", "st_margin", "1", "Super-twisting integral gain k2 as a multiple of L_p (> 1)"),
    ("L_p", "L_p", "Pa/s2", "Bound on the derivative of the pressure-loop perturbation, from "
     "which the super-twisting gains follow"),
)
#: Levant's differentiator (its order, an Integer, follows these rows).
_LEVANT_ROWS = (
    ("L_a", "L_a", "m/s^(n+2)", "Filtering constant of Levant's differentiator of order n "
     "(diff_order) of the velocity"),
)
#: The continuous position laws' gains.
_CONTINUOUS_POSITION_ROWS = (
    ("L_y", "L_y", "m/s4", "Bound on the derivative of the position-loop perturbation, from "
     "which the gains of the continuous position laws follow"),
    ("c_sigma", "c_sigma", "1/s", "Slope c of sigma = s1' + c s1 of the super-twisting "
     "position law"),
)
#: The high-gain observer's bandwidths.
_OBSERVER_ROWS = (
    ("obs_omega", "obs_omega", "rad/s", "Bandwidth of the high-gain observer of position, "
     "velocity and unmodelled acceleration"),
    ("obs_lp", "obs_lp", "1/s", "Bandwidth of the observer's pressure correction"),
)
#: The observer's Coulomb friction and its feedforward.
_OBSERVER_FRICTION_ROWS = (
    ("obs_F_c", "obs_F_c", "N", "Nominal Coulomb friction in the observer's prediction "
     "(0: model (3) alone)"),
    ("obs_v_c", "obs_v_c", "m/s", "Velocity scale of the observer's friction "
     "F_c tanh(v / v_c)"),
    ("obs_F_ff", "obs_F_ff", "N", "Coulomb friction feedforward of the observer's prediction: "
     "F_ff tanh(v_d / v_ff) on the desired velocity while the reference moves, instead of "
     "the term on the estimate (0: none)"),
    ("obs_v_ff", "obs_v_ff", "m/s", "Velocity scale of the observer's friction feedforward"),
)
#: The observer's and the continuous laws' start of motion (obs_reset: a flag, 0 or 1).
_START_OF_MOTION_ROWS = (
    ("obs_reset", "obs_reset", "1", "1 = the observer's unmodelled acceleration restarts from 0 "
     "at each start of motion of the reference, 0 = never"),
    ("start_window", "start_window", "s", "Start-of-motion window: for this long after each "
     "start of motion of the reference the observer runs at obs_omega_start and the continuous "
     "position law at L_y_start (0: none)"),
    ("obs_omega_start", "obs_omega_start", "rad/s", "Observer bandwidth in the start-of-motion "
     "window (0: obs_omega)"),
    ("L_y_start", "L_y_start", "m/s4", "L_y of the continuous position law in the "
     "start-of-motion window (0: L_y)"),
)
#: The observer's LuGre friction model.
_LUGRE_ROWS = (
    ("lugre_sigma0", "lugre_sigma0", "N/m", "Bristle stiffness of the observer's LuGre "
     "friction model, which replaces the nominal viscous friction when > 0 (0: none)"),
    ("lugre_F_C", "lugre_F_C", "N", "Coulomb force of the observer's LuGre model"),
    ("lugre_F_s", "lugre_F_s", "N", "Breakaway force of the observer's LuGre model "
     "(>= lugre_F_C)"),
    ("lugre_v_s", "lugre_v_s", "m/s", "Stribeck velocity of the observer's LuGre model"),
    ("lugre_sigma1", "lugre_sigma1", "N.s/m", "Bristle damping of the observer's LuGre model"),
    ("lugre_sigma2", "lugre_sigma2", "N.s/m", "Viscous coefficient of the observer's LuGre "
     "model"),
)
#: The decoupling's allocation under saturation (a flag, 0 or 1).
_ALLOCATION_ROWS = (
    ("allocate", "allocate", "1", "1 = when u_N would saturate, u_P takes the rest of the "
     "position row and the pressure reference is given up, 0 = never"),
)
#: The rest hold (pneumo_fmu.model.control.hold).
_REST_HOLD_ROWS = (
    ("hold_band", "hold_band", "m", "Band of the rest hold: while the reference is at rest "
     "and |y - y_d| is inside it, the position law's switching part is dropped and its "
     "integral and the observer's d^ freeze (0: no hold)"),
    ("hold_release", "hold_release", "m", "Wider band that releases the rest hold when "
     "|y - y_d| leaves it (> hold_band)"),
)



def _tunable(*groups):
    """The tunable Real parameters of row groups (a flag's start value as 0.0 or 1.0)."""
    return [Var(name, "parameter", "tunable", unit, desc, float(_GAINS[fld]), 0.0, _INF,
                field=fld) for rows in groups for name, fld, unit, desc in rows]


CONTROLLER_VARIABLES = (
    Var("law", "parameter", "fixed", "", "Position law: 1 = twisting (34), 2 = prescribed "
        "convergence law (35)-(36), 3 = continuous twisting, 4 = discontinuous integral, "
        "5 = super-twisting on s1' + c_sigma s1", 1, 1, len(LAWS), type="Integer"),
    Var("accel", "parameter", "fixed", "", "Acceleration estimate: 1 = differentiate the "
        "measured velocity, 2 = nominal model F/M", 1, 1, 2, type="Integer"),
    Var("pressure_law", "parameter", "fixed", "", "Pressure law: 1 = first-order sliding mode "
        "(33), 2 = super-twisting", PRESSURE_LAWS["smc"], 1, 2, type="Integer"),
    Var("discretization", "parameter", "fixed", "", "Sampling of the sign functions: "
        "1 = explicit, 2 = implicit (backward Euler)", DISCRETIZATIONS["explicit"], 1, 2,
        type="Integer"),
    Var("equivalent_control", "parameter", "fixed", "", "1 = compensate the nominal alpha (23) "
        "and Phi (24), 0 = not (paper)", 0, 0, 1, type="Integer"),
    Var("differentiator", "parameter", "fixed", "", "Derivative of the measured velocity: "
        "1 = filtered difference, 2 = Levant's robust exact differentiator",
        DIFFERENTIATORS["difference"], 1, 2, type="Integer"),
    *_tunable(_PAPER_GAIN_ROWS, _SUPER_TWISTING_PRESSURE_ROWS, _LEVANT_ROWS),
    Var("diff_order", "parameter", "fixed", "", "Order of Levant's differentiator "
        "({} to {})".format(*INTEGER_GAIN_RANGES["diff_order"]),
        _GAINS["diff_order"], *INTEGER_GAIN_RANGES["diff_order"], type="Integer"),
    Var("observer", "parameter", "fixed", "", "State observer: 1 = none (the measurements), "
        "2 = high-gain observer on model (3) driven by the known inputs", OBSERVERS["none"], 1,
        len(OBSERVERS), type="Integer"),
    *_tunable(_CONTINUOUS_POSITION_ROWS, _OBSERVER_ROWS, _OBSERVER_FRICTION_ROWS,
              _START_OF_MOTION_ROWS, _LUGRE_ROWS, _ALLOCATION_ROWS, _REST_HOLD_ROWS),
    Var("obs_delay", "parameter", "fixed", "", "Samples by which the inputs reach the "
        "chambers late in the observer's prediction ({} to {})".format(
            *INTEGER_GAIN_RANGES["obs_delay"]), _GAINS["obs_delay"],
        *INTEGER_GAIN_RANGES["obs_delay"], type="Integer"),
    *_bench_params("nominal.", "Controller's nominal model: "),
    Var("y", "input", "continuous", "m", "Measured position", -0.125),
    Var("v", "input", "continuous", "m/s", "Measured velocity", 0.0),
    Var("p_P", "input", "continuous", "Pa", "Measured pressure of chamber P", 3e5),
    Var("p_N", "input", "continuous", "Pa", "Measured pressure of chamber N", 3e5),
    Var("y_d", "input", "continuous", "m", "Desired position", -0.125),
    Var("v_d", "input", "continuous", "m/s", "Desired velocity", 0.0),
    Var("a_d", "input", "continuous", "m/s2", "Desired acceleration", 0.0),
    Var("j_d", "input", "continuous", "m/s3", "Desired jerk", 0.0),
    Var("p_Pd", "input", "continuous", "Pa", "Desired pressure of chamber P", 3e5),
    Var("dp_Pd", "input", "continuous", "Pa/s", "Time derivative of p_Pd", 0.0),
    Var("u_P", "output", "discrete", "V", "Voltage of servodistributor P, held over the "
        "sample", 0.0),
    Var("u_N", "output", "discrete", "V", "Voltage of servodistributor N, held over the "
        "sample", 0.0),
    Var("s1", "output", "discrete", "m/s", "Position sliding variable, eq. 20", 0.0),
    Var("s1_dot", "output", "discrete", "m/s2", "Estimated time derivative of s1", 0.0),
    Var("s2", "output", "discrete", "Pa", "Pressure sliding variable p_P - p_Pd, eq. 20", 0.0),
    Var("a_est", "output", "discrete", "m/s2", "Estimated acceleration", 0.0),
)

TRAJECTORY_VARIABLES = (
    Var("scenario", "parameter", "fixed", "", "1 = tracking (moves and dwells), "
        "2 = convergence (held at y_lo), 3 = disturbance (tracking; the plant's load step "
        "is its own parameters)", 1, 1, len(SCENARIOS), type="Integer"),
    Var("y_lo", "parameter", "fixed", "m", "Low position", _TRAJ["y_lo"], -_y_lim, _y_lim),
    Var("y_hi", "parameter", "fixed", "m", "High position", _TRAJ["y_hi"], -_y_lim, _y_lim),
    Var("t_move", "parameter", "fixed", "s", "Duration of a move (C3 polynomial)",
        _TRAJ["t_move"], T_MOVE_MIN, 1e6),
    Var("t_dwell_lo", "parameter", "fixed", "s", "Dwell at y_lo", _TRAJ["t_dwell_lo"], 0.0, 1e6),
    Var("t_dwell_hi", "parameter", "fixed", "s", "Dwell at y_hi", _TRAJ["t_dwell_hi"], 0.0, 1e6),
    Var("p_lo", "parameter", "fixed", "Pa", "Pressure level at y_lo", _TRAJ["p_lo"], 0.0, _p_lim),
    Var("p_hi", "parameter", "fixed", "Pa", "Pressure level at y_hi", _TRAJ["p_hi"], 0.0, _p_lim),
    Var("pressure_reference", "parameter", "fixed", "", "Pressure reference: 1 = the paper's "
        "profile (p_lo, p_hi), 2 = minimum air (lowest pressures that leave the motion's force "
        "within reach of both valves)", PRESSURE_REFERENCES["paper"], 1,
        len(PRESSURE_REFERENCES), type="Integer"),
    Var("p_min", "parameter", "fixed", "Pa", "Minimum-air reference: lowest chamber pressure",
        _TRAJ["p_min"], 0.0, _p_lim),
    Var("p_margin", "parameter", "fixed", "Pa", "Minimum-air reference: margin on both "
        "chambers", _TRAJ["p_margin"], 0.0, _p_lim),
    Var("F_c_ref", "parameter", "fixed", "N", "Minimum-air reference: Coulomb friction of the "
        "force budget", _TRAJ["F_c_ref"], 0.0, 1e5),
    Var("p_dwell", "parameter", "fixed", "Pa", "Minimum-air reference: floor of p_Pd at rest "
        "(0: none; the stiffness-aware variant)", _TRAJ["p_dwell"], 0.0, _p_lim),
    Var("y_d", "output", "continuous", "m", "Desired position", _TRAJ["y_lo"]),
    Var("v_d", "output", "continuous", "m/s", "Desired velocity", 0.0),
    Var("a_d", "output", "continuous", "m/s2", "Desired acceleration", 0.0),
    Var("j_d", "output", "continuous", "m/s3", "Desired jerk", 0.0),
    Var("p_Pd", "output", "continuous", "Pa", "Desired pressure of chamber P", _TRAJ["p_lo"]),
    Var("dp_Pd", "output", "continuous", "Pa/s", "Time derivative of p_Pd", 0.0),
)

#: Outputs of the closed loop: (name, FMU and output it is taken from).
SERVO_SOURCES = (
    ("y", ("PneumaticPlant", "y")),
    ("v", ("PneumaticPlant", "v")),
    ("p_P", ("PneumaticPlant", "p_P")),
    ("p_N", ("PneumaticPlant", "p_N")),
    ("y_d", ("ReferenceTrajectory", "y_d")),
    ("p_Pd", ("ReferenceTrajectory", "p_Pd")),
    ("u_P", ("SlidingModeController", "u_P")),
    ("u_N", ("SlidingModeController", "u_N")),
    ("s1", ("SlidingModeController", "s1")),
    ("s2", ("SlidingModeController", "s2")),
    ("m_air", ("PneumaticPlant", "m_air")),
    ("m_exh", ("PneumaticPlant", "m_exh")),
    ("m_held", ("PneumaticPlant", "m_held")),
)


def _servo_output(name, source):
    fmu, var = source
    table = {"PneumaticPlant": PLANT_VARIABLES, "SlidingModeController": CONTROLLER_VARIABLES,
             "ReferenceTrajectory": TRAJECTORY_VARIABLES}[fmu]
    v = next(v for v in table if v.name == var)
    return Var(name, "output", v.variability, v.unit, f"{v.description} ({fmu}.{var})",
               v.start, v.min, v.max, display_unit=v.display_unit)


SERVO_VARIABLES = (
    Var("law", "parameter", "fixed", "", "Position law: 1 = twisting (34), 2 = prescribed "
        "convergence law (35)-(36)", 1, 1, 2, type="Integer"),
    Var("scenario", "parameter", "fixed", "", "1 = tracking (moves and dwells), "
        "2 = convergence (held at y_lo)", 1, 1, 2, type="Integer"),
    Var("plant", "parameter", "fixed", "", "Plant fidelity: 1 = realistic (ISO 6358 valves, "
        "friction, spool lag, sensing chain), 2 = ideal (the controller's model)",
        PLANT_CODES["realistic"], 1, 2, type="Integer"),
    Var("M", "parameter", "fixed", "kg", "Moving mass of the true plant (the controller keeps "
        "its nominal mass)", _BENCH["M"], 0.0, _INF),
    Var("seed", "parameter", "fixed", "", "Seed of the sensor noise", _SENSORS["seed"], 0,
        2**31 - 1, type="Integer"),
    _F_LOAD_INPUT,
    *(_servo_output(name, source) for name, source in SERVO_SOURCES),
)

TABLES = {
    "PneumaticPlant": PLANT_VARIABLES,
    "SlidingModeController": CONTROLLER_VARIABLES,
    "ReferenceTrajectory": TRAJECTORY_VARIABLES,
    SERVO_NAME: SERVO_VARIABLES,
}

#: Integer parameters of the FMUs whose values are codes of named choices:
#: ``{FMI name: {item: code}}``. The FMUs declare them as Enumerations of these items (FMI
#: 2.0: a SimpleType of TypeDefinitions; FMI 3.0: an EnumerationType), set and read as
#: Integers of the same codes and ranges.
ENUMERATIONS = {
    "valve_model": VALVE_MODELS,
    "law": LAWS,
    "accel": ACCEL_CODES,
    "pressure_law": PRESSURE_LAWS,
    "discretization": DISCRETIZATIONS,
    "differentiator": DIFFERENTIATORS,
    "observer": OBSERVERS,
    "scenario": SCENARIO_CODES,
    "pressure_reference": PRESSURE_REFERENCES,
    "plant": PLANT_CODES,
    "bench.friction_model": FRICTION_MODELS,
}



def format_number(value):
    """A table cell for a start value or bound: ``""`` for None, an int as is, a float to 6
    significant digits, and an unbounded one (|value| >= 1e299) as an em dash."""
    if value is None:
        return ""
    if isinstance(value, int):
        return str(value)
    value = float(value)
    if abs(value) >= 1e299:
        return "—"  # unbounded
    return f"{value:.6g}"

def enumeration_type_name(var_name):
    """Name of the enumeration type of an enumerated variable: ``valve_model`` ->
    ``ValveModel`` (FMI 2.0 SimpleType, FMI 3.0 EnumerationType)."""
    return "".join(part.capitalize() for part in re.split(r"[._]", var_name))


def enumeration_items(var):
    """``{item: code}`` of an enumerated table row: the codes of :data:`ENUMERATIONS` within
    the row's [min, max] (the closed-loop FMU offers two of the controller's laws)."""
    codes = ENUMERATIONS[var.name]
    low = min(codes.values()) if var.min is None else var.min
    high = max(codes.values()) if var.max is None else var.max
    return {item: code for item, code in sorted(codes.items(), key=lambda kv: kv[1])
            if low <= code <= high}

#: Wiring of the coupling (docs/design.md, "Coupling semantics"):
#: (from FMU, output) -> (to FMU, input).
CONNECTIONS = (
    (("PneumaticPlant", "y_meas"), ("SlidingModeController", "y")),
    (("PneumaticPlant", "v_meas"), ("SlidingModeController", "v")),
    (("PneumaticPlant", "p_P_meas"), ("SlidingModeController", "p_P")),
    (("PneumaticPlant", "p_N_meas"), ("SlidingModeController", "p_N")),
    *((("ReferenceTrajectory", n), ("SlidingModeController", n))
      for n in ("y_d", "v_d", "a_d", "j_d", "p_Pd", "dp_Pd")),
    (("SlidingModeController", "u_P"), ("PneumaticPlant", "u_P")),
    (("SlidingModeController", "u_N"), ("PneumaticPlant", "u_N")),
)

#: Default experiment of each FMU used alone.
DEFAULT_EXPERIMENTS = {
    "PneumaticPlant": {"startTime": 0.0, "stopTime": 1.0, "stepSize": 1e-3},
    "SlidingModeController": {"startTime": 0.0, "stopTime": 1.0, "stepSize": 1e-3},
    "ReferenceTrajectory": {"startTime": 0.0, "stopTime": 8.0, "stepSize": 1e-3},
    SERVO_NAME: {"startTime": 0.0, "stopTime": 8.0, "stepSize": 1e-3},
}
