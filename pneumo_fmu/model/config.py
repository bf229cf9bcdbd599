"""The run configuration, its named presets, and the result of a run.

:class:`SimulationConfig` holds everything that defines a closed-loop run (law, scenario,
plant fidelity, gains, true and nominal bench, controller options); every engine
(:mod:`pneumo_fmu.engines`) takes one and returns a :class:`RunResult`. :data:`PRESETS`
names the controller configurations a user selects with ``--preset``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from .benchplant import BenchPlant
from .control import (
    DIFFERENTIATORS,
    DISCRETIZATIONS,
    LAWS,
    OBSERVERS,
    PRESSURE_LAWS,
    ControllerModel,
    SlidingModeController,
)
from .metrics import compute_metrics
from .params import (
    BENCH_EFFECTS,
    PLANT_FIDELITIES,
    BenchEffects,
    BenchParameters,
    ControllerGains,
    RealisticEffects,
    SensorParameters,
    check_range,
    effects_for,
)
from .plant import Plant, equilibrium_p_N
from .reference import PRESSURE_REFERENCES, SCENARIOS, TrajectoryParameters, reference

__all__ = [
    "RESULT_FIELDS",
    "PLANT_OUTPUTS",
    "CONTROLLER_OUTPUTS",
    "TRAJECTORY_OUTPUTS",
    "SimulationConfig",
    "RunResult",
    "result_dtype",
    "Preset",
    "PRESETS",
    "PRESET_OPTIONS",
    "preset_config",
    "option_flag",
]

PLANT_OUTPUTS = (
    "y", "v", "a", "p_P", "p_N", "y_meas", "v_meas", "p_P_meas", "p_N_meas", "m_air",
    "m_exh", "m_held",
)
CONTROLLER_OUTPUTS = ("u_P", "u_N", "s1", "s1_dot", "s2", "a_est")
TRAJECTORY_OUTPUTS = ("y_d", "v_d", "a_d", "j_d", "p_Pd", "dp_Pd")
#: Columns of a run's result, ``time`` first.
RESULT_FIELDS = ("time",) + PLANT_OUTPUTS + CONTROLLER_OUTPUTS + TRAJECTORY_OUTPUTS

#: Default stop time of each scenario [s].
DEFAULT_STOP_TIME = {"tracking": 8.0, "convergence": 4.0, "disturbance": 8.0}
#: Load step of the ``disturbance`` scenario: (F_load [N], t_on [s], t_off [s]), during the
#: high dwell [2.75 s, 5.25 s] of the tracking reference.
LOAD_STEP = (50.0, 3.5, 5.0)
#: Window of the deflection metric of the ``disturbance`` scenario [s]: from the load step
#: to the end of the dwell.
LOAD_WINDOW = (3.5, 5.25)
#: Initial position of the convergence scenario, per law [m] (paper, figures 4 and 7).
CONVERGENCE_Y0 = {"twisting": 0.125, "prescribed": 0.140}


def _physical_memory():
    """Physical memory of this machine [byte] (16 GiB where it cannot be read)."""
    import os

    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, OSError, ValueError):
        return 16 * 2**30


def result_dtype(names=RESULT_FIELDS):
    """Structured dtype of a result: one float64 column per name."""
    return np.dtype([(n, np.float64) for n in names])


@dataclass(frozen=True)
class SimulationConfig:
    """Everything that defines a closed-loop run.

    Parameters
    ----------
    law : {"twisting", "prescribed"}
    scenario : {"tracking", "convergence"}
    plant : {"ideal", "realistic", "bench"}
        Plant fidelity (docs/design.md, "Plant fidelities"; docs/bench.md).
    stop_time : float, optional
        [s]; default 8 s for tracking, 4 s for convergence.
    Ts : float
        Controller sampling period [s], in (0, 0.1].
    gains : ControllerGains
    bench : BenchParameters
        The true plant's bench.
    nominal : BenchParameters
        The bench the controller believes.
    effects, sensors : optional
        Override the fidelity's plant effects and sensing chain.
    trajectory : TrajectoryParameters, optional
        Override the scenario's reference.
    accel : {"differentiate", "model"}
        Acceleration estimator of the controller.
    y0 : float, optional
        Initial position [m]; default: on the reference (tracking) or the paper's
        starting point (convergence).
    pressure_law : {"smc", "super-twisting"}
        Pressure law of the controller (default: the paper's first-order law (33)).
    discretization : {"explicit", "implicit"}
        Sampling of the controller's sign functions (default: explicit, the paper's).
    equivalent_control : bool
        Compensate the nominal alpha (23) and Phi (24) (default: False, the paper's).
    differentiator : {"difference", "levant"}
        Derivative of the measured velocity (default: filtered difference, the paper's).
    observer : {"none", "high-gain"}
        State observer on model (3) driven by the known inputs (default: none, the paper's).
    pressure_reference : {"paper", "min-air"}
        Pressure reference of the trajectory (default: the paper's profile); ignored when
        ``trajectory`` is given (its own field then applies).
    bench_effects : BenchEffects, optional
        Override the bench plant's effects (default: the ``bench`` preset,
        :data:`~pneumo_fmu.model.params.BENCH_EFFECTS`); used by ``plant="bench"`` only.
    """

    law: str = "twisting"
    scenario: str = "tracking"
    plant: str = "realistic"
    stop_time: float | None = None
    Ts: float = 1e-3
    gains: ControllerGains = field(default_factory=ControllerGains)
    bench: BenchParameters = field(default_factory=BenchParameters)
    nominal: BenchParameters = field(default_factory=BenchParameters)
    effects: RealisticEffects | None = None
    sensors: SensorParameters | None = None
    trajectory: TrajectoryParameters | None = None
    accel: str = "differentiate"
    y0: float | None = None
    pressure_law: str = "smc"
    discretization: str = "explicit"
    equivalent_control: bool = False
    differentiator: str = "difference"
    observer: str = "none"
    pressure_reference: str = "paper"
    bench_effects: BenchEffects | None = None

    def __post_init__(self):
        if self.law not in LAWS:
            raise ValueError(f"law {self.law!r} is not one of {', '.join(LAWS)}")
        for what, value, table in (("pressure law", self.pressure_law, PRESSURE_LAWS),
                                   ("discretization", self.discretization, DISCRETIZATIONS),
                                   ("differentiator", self.differentiator, DIFFERENTIATORS),
                                   ("observer", self.observer, OBSERVERS),
                                   ("pressure reference", self.pressure_reference,
                                    PRESSURE_REFERENCES)):
            if value not in table:
                raise ValueError(f"{what} {value!r} is not one of {', '.join(table)}")
        if self.scenario not in SCENARIOS:
            raise ValueError(f"scenario {self.scenario!r} is not one of {', '.join(SCENARIOS)}")
        if self.plant not in PLANT_FIDELITIES:
            raise ValueError(
                f"plant fidelity {self.plant!r} is not one of {', '.join(PLANT_FIDELITIES)}"
            )
        check_range("Ts", self.Ts, 0.0, 0.1)
        if self.stop_time is not None:
            check_range("stop_time", self.stop_time, 0.0, 1e6)
            if self.stop_time < 2 * self.Ts:
                raise ValueError(
                    f"parameter stop_time = {self.stop_time!r} must be at least two steps "
                    f"(2 Ts = {2 * self.Ts!r} s)"
                )
        n = round(self.duration / self.Ts)
        if abs(n * self.Ts - self.duration) > 1e-9 * self.duration:
            lo, hi = math.floor(self.duration / self.Ts), math.ceil(self.duration / self.Ts)
            raise ValueError(
                f"parameter stop_time = {self.duration!r} is not a whole number of steps "
                f"Ts = {self.Ts!r} s: the run would stop at {n * self.Ts:.12g} s (use "
                f"{lo * self.Ts:.12g} or {hi * self.Ts:.12g} s)"
            )

    def result_bytes(self, columns=None):
        """Memory that keeping the whole result of this run takes, about [byte].

        The engines hold the rows of every exchanged value and then the result, one float64
        per column and row (``columns`` recorded, time included); about three copies.
        """
        columns = len(RESULT_FIELDS) if columns is None else columns
        return 3 * 8 * (self.n_steps + 1) * columns

    def check_memory(self, columns=None, limit=None):
        """Refuse a run whose in-memory result would not fit.

        Parameters
        ----------
        columns : int, optional
            Recorded columns, time included (default: all of :data:`RESULT_FIELDS`).
        limit : float, optional
            [byte]; default: half of this machine's physical memory.

        Raises
        ------
        ValueError
            Naming the memory the run would need and how to run it instead (streamed).
        """
        need = self.result_bytes(columns)
        if limit is None:
            limit = _physical_memory() / 2
        if need > limit:
            raise ValueError(
                f"a {self.duration:g} s run at Ts = {self.Ts:g} s keeps {self.n_steps + 1} "
                f"rows: about {need / 2**30:.3g} GiB in memory, more than {limit / 2**30:.3g} "
                "GiB (half of this machine's memory); shorten stop_time, or stream the "
                "result to a file (co_simulate(..., stream=PATH))"
            )

    @property
    def duration(self):
        """Stop time [s]."""
        return DEFAULT_STOP_TIME[self.scenario] if self.stop_time is None else self.stop_time

    @property
    def n_steps(self):
        """Number of controller samples, round(stop_time / Ts)."""
        return int(round(self.duration / self.Ts))

    def plant_effects(self):
        """``(RealisticEffects, SensorParameters)`` of the plant."""
        effects, sensors = effects_for(self.plant)
        return (self.effects or effects), (self.sensors or sensors)

    def trajectory_params(self):
        """Reference-trajectory parameters of the scenario."""
        if self.trajectory is not None:
            return self.trajectory
        if self.pressure_reference != "paper":
            return TrajectoryParameters(scenario=self.scenario,
                                        pressure_reference=self.pressure_reference)
        return TrajectoryParameters(scenario=self.scenario)

    def load_step(self):
        """``(F_load, t_on, t_off)`` of the plant's load (None outside ``disturbance``)."""
        return LOAD_STEP if self.scenario == "disturbance" else None

    def initial_state(self):
        """``(y0, v0, p_P0, p_N0)``: at rest, p_P0 = p_Pd(0) and the balancing p_N0."""
        tp = self.trajectory_params()
        ref0 = reference(0.0, tp)
        if self.y0 is not None:
            y0 = self.y0
        elif self.scenario == "convergence":
            y0 = CONVERGENCE_Y0.get(self.law, CONVERGENCE_Y0["twisting"])
        else:
            y0 = ref0[0]
        p_P0 = ref0[4]
        return (y0, 0.0, p_P0, equilibrium_p_N(p_P0, self.bench))

    def controller_model(self):
        """The nominal :class:`ControllerModel` (valve polynomials fitted once)."""
        return ControllerModel(self.nominal)

    def make_plant(self, valve_model=None):
        """A :class:`Plant` for this run. ``valve_model`` is the ideal plant's flow model."""
        effects, sensors = self.plant_effects()
        if self.plant == "bench":
            return BenchPlant(self.bench, effects, sensors, self.initial_state(),
                              self.plant_bench_effects(), load=self.load_step())
        return Plant(self.bench, effects, sensors, self.initial_state(), valve_model,
                     load=self.load_step())

    def plant_bench_effects(self):
        """The bench plant's :class:`BenchEffects` (the preset unless overridden)."""
        return self.bench_effects or BENCH_EFFECTS

    def make_controller(self, model=None):
        """A :class:`SlidingModeController` for this run."""
        return SlidingModeController(
            self.law, self.gains, model or self.controller_model(), self.Ts, self.accel,
            pressure_law=self.pressure_law, discretization=self.discretization,
            equivalent_control=bool(self.equivalent_control), differentiator=self.differentiator,
            observer=self.observer,
        )


@dataclass
class RunResult:
    """Result of a run: the structured array, and its metrics (docs/design.md, "Metrics")."""

    config: SimulationConfig
    data: np.ndarray
    wall_time: float = math.nan

    @property
    def metrics(self):
        """Metrics of the run (see :func:`pneumo_fmu.model.metrics.compute_metrics`)."""
        tp = self.config.trajectory_params()
        window = LOAD_WINDOW if self.config.load_step() is not None else None
        return compute_metrics(self.data, tp.dwell_intervals(self.config.duration), tp.scenario,
                               load_window=window)


#: The controller options a preset sets, and that explicit options override
#: (``SimulationConfig`` fields).
PRESET_OPTIONS = ("law", "accel", "pressure_law", "discretization", "equivalent_control",
                  "differentiator", "observer")


@dataclass(frozen=True)
class Preset:
    """A named controller configuration (``pneumo-fmu simulate --preset NAME``).

    Parameters
    ----------
    name : str
    description : str
        One line, as ``pneumo-fmu compare`` and docs/controller.md show it.
    options : Mapping
        Values of :data:`PRESET_OPTIONS` fields of :class:`SimulationConfig`; the fields it
        leaves out keep their defaults (the paper's).
    gains : Mapping
        :class:`~pneumo_fmu.model.params.ControllerGains` fields that differ from the
        defaults.
    """

    name: str
    description: str
    options: MappingProxyType
    gains: MappingProxyType

    def controller_gains(self, **changes):
        """The preset's :class:`ControllerGains`, with ``changes`` on top (validated)."""
        return ControllerGains(**self.gains).replace(**changes)


def _preset(name, description, options=None, gains=None):
    options = dict(options or {})
    unknown = set(options) - set(PRESET_OPTIONS)
    if unknown:
        raise ValueError(f"preset {name!r}: {sorted(unknown)} are not preset options")
    return Preset(name, description, MappingProxyType(options), MappingProxyType(dict(gains or {})))


#: The options and gains of the preset ``continuous`` (``holding`` adds the rest hold to them).
_CONTINUOUS_OPTIONS = {"law": "super-twisting", "pressure_law": "super-twisting",
                       "equivalent_control": True, "observer": "high-gain"}
_CONTINUOUS_GAINS = {"lambda_": 60.0, "c_sigma": 60.0, "L_y": 70.0, "obs_omega": 80.0,
                     "obs_F_c": 0.0, "obs_v_c": 0.01, "obs_F_ff": 30.0, "obs_v_ff": 3e-3,
                     "start_window": 0.25, "obs_omega_start": 140.0, "L_y_start": 400.0,
                     "obs_delay": 3}


#: The named presets. ``paper`` is the paper's controller (the default of every entry point);
#: ``low-chattering`` is twisting with lower switching gains (the switching covers only the
#: residual left by the nominal equivalent control and Levant's estimate of the unmodelled
#: acceleration), the super-twisting pressure law, equivalent control and Levant's
#: differentiator with the nominal model as its known part. ``continuous`` is the continuous
#: position law of docs/controller.md; ``holding`` is ``continuous`` with the rest hold of
#: :mod:`pneumo_fmu.model.control.hold`.
PRESETS = MappingProxyType({p.name: p for p in (
    _preset("paper", "the paper: twisting (34) or prescribed law (35)-(36), SMC (33)"),
    _preset(
        "low-chattering",
        "twisting (lambda 15, lambda_m 20, lambda_M 60) + super-twisting pressure law, "
        "equivalent control, Levant differentiator on the nominal-model acceleration",
        {"law": "twisting", "pressure_law": "super-twisting", "equivalent_control": True,
         "differentiator": "levant", "accel": "model"},
        {"lambda_": 15.0, "lambda_m": 20.0, "lambda_M": 60.0},
    ),
    _preset(
        "continuous",
        "super-twisting on s1' + c s1 (lambda 60, c 60, L_y 70) + super-twisting pressure law, "
        "equivalent control, high-gain observer on model (3) (80 rad/s) with a 30 N Coulomb "
        "friction feedforward on the desired velocity (3 mm/s), none at rest, and the inputs "
        "3 samples late in its prediction; for 0.25 s after each start of motion the observer "
        "at 140 rad/s and L_y 400",
        _CONTINUOUS_OPTIONS, _CONTINUOUS_GAINS,
    ),
    _preset(
        "holding",
        "continuous with a rest hold: while the reference is at rest and the position error "
        "is within 1 mm, the position law's switching part is dropped and the integral "
        "actions (its integral term, the observer's d^) freeze, until the error leaves "
        "2 mm or the reference moves; a stiffer pressure law (L_p 1.4e5) on a slower "
        "pressure correction of the observer (obs_lp 85), and a sharper Coulomb "
        "feedforward (obs_v_ff 1 mm/s)",
        _CONTINUOUS_OPTIONS, {**_CONTINUOUS_GAINS, "hold_band": 1e-3, "hold_release": 2e-3,
                              "L_p": 1.4e5, "obs_lp": 85.0, "obs_v_ff": 1e-3},
    ),
)})


def preset_config(preset="paper", *, gains=None, **settings):
    """A :class:`SimulationConfig` from a preset, with explicit settings on top.

    Parameters
    ----------
    preset : str
        A name of :data:`PRESETS`.
    gains : dict or ControllerGains, optional
        A dict changes the preset's gains field by field (``{"lambda_M": 80.0}``); a
        :class:`ControllerGains` replaces them whole.
    **settings
        Any other :class:`SimulationConfig` field. A value of None leaves the preset's (or
        the default) value; a controller option given here overrides the preset's.

    Returns
    -------
    SimulationConfig

    Raises
    ------
    ValueError
        An unknown preset, or settings that the configuration refuses (the message names
        the setting and its allowed values).

    Examples
    --------
    >>> cfg = preset_config("low-chattering", discretization="implicit")
    >>> cfg.pressure_law, cfg.discretization, cfg.gains.lambda_m
    ('super-twisting', 'implicit', 20.0)
    """
    if preset not in PRESETS:
        raise ValueError(f"preset {preset!r} is not one of {', '.join(PRESETS)}")
    p = PRESETS[preset]
    kw = dict(p.options)
    kw.update({k: v for k, v in settings.items() if v is not None})
    if isinstance(gains, ControllerGains):
        kw["gains"] = gains
    else:
        kw["gains"] = p.controller_gains(**(gains or {}))
    return SimulationConfig(**kw)


def option_flag(name, value):
    """The command-line spelling of a :data:`PRESET_OPTIONS` setting.

    >>> option_flag("pressure_law", "super-twisting")
    '--pressure-law super-twisting'
    >>> option_flag("equivalent_control", False)
    '--no-equivalent-control'
    """
    flag = name.replace("_", "-")
    if isinstance(value, bool):
        return f"--{flag}" if value else f"--no-{flag}"
    return f"--{flag} {value}"
