"""Monolithic reference simulation of the sampled loop, and the run configuration.

The loop is the one of DESIGN's coupling semantics (Gauss-Seidel): at t_k = t0 + k Ts the
controller samples the sensors and the reference, computes u_k, and the plant integrates
over [t_k, t_k + Ts) with u_k held (zero-order hold). Row k of the result holds the plant
and reference at t_k and the controller's outputs of sample k; the last row, at the stop
time, repeats the last sample's controller outputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .control import (
    DIFFERENTIATORS,
    DISCRETIZATIONS,
    LAWS,
    PRESSURE_LAWS,
    ControllerModel,
    SlidingModeController,
)
from .metrics import compute_metrics
from .params import (
    PLANT_FIDELITIES,
    BenchParameters,
    ControllerGains,
    RealisticEffects,
    SensorParameters,
    check_range,
    effects_for,
)
from .plant import Plant, equilibrium_p_N
from .reference import SCENARIOS, TrajectoryParameters, reference

__all__ = [
    "RESULT_FIELDS",
    "PLANT_OUTPUTS",
    "CONTROLLER_OUTPUTS",
    "TRAJECTORY_OUTPUTS",
    "SimulationConfig",
    "RunResult",
    "simulate_reference",
    "result_dtype",
]

PLANT_OUTPUTS = (
    "y", "v", "a", "p_P", "p_N", "y_meas", "v_meas", "p_P_meas", "p_N_meas", "m_air",
)
CONTROLLER_OUTPUTS = ("u_P", "u_N", "s1", "s1_dot", "s2", "a_est")
TRAJECTORY_OUTPUTS = ("y_d", "v_d", "a_d", "j_d", "p_Pd", "dp_Pd")
#: Columns of a run's result, ``time`` first.
RESULT_FIELDS = ("time",) + PLANT_OUTPUTS + CONTROLLER_OUTPUTS + TRAJECTORY_OUTPUTS

#: Default stop time of each scenario [s].
DEFAULT_STOP_TIME = {"tracking": 8.0, "convergence": 4.0}
#: Initial position of the convergence scenario, per law [m] (paper, figures 4 and 7).
CONVERGENCE_Y0 = {"twisting": 0.125, "prescribed": 0.140}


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
    plant : {"ideal", "realistic"}
        Plant fidelity (DESIGN, "Plant fidelity").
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

    def __post_init__(self):
        if self.law not in LAWS:
            raise ValueError(f"law {self.law!r} is not one of {', '.join(LAWS)}")
        for what, value, table in (("pressure law", self.pressure_law, PRESSURE_LAWS),
                                   ("discretization", self.discretization, DISCRETIZATIONS),
                                   ("differentiator", self.differentiator, DIFFERENTIATORS)):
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
        return TrajectoryParameters(scenario=self.scenario)

    def initial_state(self):
        """``(y0, v0, p_P0, p_N0)``: at rest, p_P0 = p_Pd(0) and the balancing p_N0."""
        tp = self.trajectory_params()
        ref0 = reference(0.0, tp)
        if self.y0 is not None:
            y0 = self.y0
        elif self.scenario == "convergence":
            y0 = CONVERGENCE_Y0[self.law]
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
        return Plant(self.bench, effects, sensors, self.initial_state(), valve_model)

    def make_controller(self, model=None):
        """A :class:`SlidingModeController` for this run."""
        return SlidingModeController(
            self.law, self.gains, model or self.controller_model(), self.Ts, self.accel,
            pressure_law=self.pressure_law, discretization=self.discretization,
            equivalent_control=bool(self.equivalent_control), differentiator=self.differentiator,
        )


@dataclass
class RunResult:
    """Result of a run: the structured array, and the metrics of DESIGN."""

    config: SimulationConfig
    data: np.ndarray
    wall_time: float = math.nan

    @property
    def metrics(self):
        """Metrics of the run (see :func:`pneumo_fmu.metrics.compute_metrics`)."""
        tp = self.config.trajectory_params()
        return compute_metrics(self.data, tp.dwell_intervals(self.config.duration), tp.scenario)


def simulate_reference(config=None):
    """Run the sampled closed loop without FMUs.

    Parameters
    ----------
    config : SimulationConfig, optional

    Returns
    -------
    RunResult
    """
    import time

    config = SimulationConfig() if config is None else config
    start = time.perf_counter()
    model = config.controller_model()
    # The ideal plant fits the same affine model (2) from its own bench, as its FMU does.
    plant = config.make_plant()
    ctrl = config.make_controller(model)
    tp = config.trajectory_params()
    Ts, n = config.Ts, config.n_steps
    out = np.empty((n + 1, len(RESULT_FIELDS)))
    u = ctrl.outputs
    for k in range(n + 1):
        t = k * Ts
        # the time at which the trajectory FMU evaluates row k: t_(k-1) + Ts
        ref = reference((k - 1) * Ts + Ts if k else 0.0, tp)
        if k < n:
            u = ctrl.step(plant.measured, ref)
        x = plant.x
        out[k] = (t, x[0], x[1], plant.acceleration, x[2], x[3], *plant.measured, x[4], *u, *ref)
        if k < n:
            plant.step(u[0], u[1], Ts)
    data = np.ascontiguousarray(out).view(result_dtype()).ravel()
    return RunResult(config, data, time.perf_counter() - start)
