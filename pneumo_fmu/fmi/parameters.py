"""The mapping between a :class:`~pneumo_fmu.model.config.SimulationConfig` and FMU parameters.

:func:`start_values` gives the parameter values of the three FMUs that reproduce a
configuration, :func:`servo_config` the configuration that the closed-loop FMU's parameters
stand for; ``build_plant``, ``build_controller``, ``controller_gains`` and ``build_trajectory``
make the library objects a slave runs from its parameters. The variables themselves are
declared in :mod:`pneumo_fmu.fmi.variables`.
"""

from __future__ import annotations

from dataclasses import fields

from ..model.control import (
    DIFFERENTIATORS,
    DISCRETIZATIONS,
    LAWS,
    OBSERVERS,
    PRESSURE_LAWS,
)
from ..model.params import (
    FRICTION_MODELS,
    BenchEffects,
    BenchParameters,
    ControllerGains,
    RealisticEffects,
    SensorParameters,
)
from ..model.reference import PRESSURE_REFERENCES, TrajectoryParameters
from .variables import (
    ACCEL_CODES,
    CONTROLLER_VARIABLES,
    DEFAULT_EXPERIMENTS,
    PLANT_CODES,
    PLANT_VARIABLES,
    SCENARIO_CODES,
    SERVO_NAME,
    SERVO_VARIABLES,
    TRAJECTORY_VARIABLES,
    VALVE_MODELS,
)

__all__ = [
    "start_values",
    "servo_config",
    "build_plant",
    "build_controller",
    "controller_gains",
    "build_trajectory",
]


def _params_of(table, sources, prefix=""):
    """{FMI name: value} for the parameters of ``table`` found in ``sources`` (dicts)."""
    out = {}
    for var in table:
        if var.causality != "parameter" or not var.name.startswith(prefix):
            continue
        for src in sources:
            if var.library_field in src:
                value = src[var.library_field]
                # a flag (bool) is a Real 0 or 1 in the FMU
                out[var.name] = float(value) if isinstance(value, bool) else value
                break
    return out


def start_values(config):
    """FMU parameter values that reproduce a :class:`SimulationConfig`.

    Parameters
    ----------
    config : pneumo_fmu.model.config.SimulationConfig

    Returns
    -------
    dict
        ``{fmu name: {variable name: value}}`` for the three FMUs.
    """
    effects, sensors = config.plant_effects()
    eff = effects.as_dict()
    eff["valve"] = VALVE_MODELS[effects.valve]
    y0, v0, p_P0, p_N0 = config.initial_state()
    plant = _params_of(PLANT_VARIABLES, [config.bench.as_dict(), eff, sensors.as_dict()])
    plant.update(y0=y0, v0=v0, p_P0=p_P0, p_N0=p_N0)
    load = config.load_step()
    if load is not None:
        plant.update(F_load_step=load[0], t_load_on=load[1], t_load_off=load[2])
    plant["bench_effects"] = int(config.plant == "bench")
    plant.update({"bench." + k: v for k, v in config.plant_bench_effects().as_dict().items()})
    plant["bench.friction_model"] = FRICTION_MODELS[plant["bench.friction_model"]]
    nominal = {"nominal." + k: v for k, v in config.nominal.as_dict().items()}
    ctrl = _params_of(CONTROLLER_VARIABLES, [config.gains.as_dict()])
    ctrl.update(nominal, law=LAWS[config.law], accel=ACCEL_CODES[config.accel],
                pressure_law=PRESSURE_LAWS[config.pressure_law],
                discretization=DISCRETIZATIONS[config.discretization],
                equivalent_control=int(bool(config.equivalent_control)),
                differentiator=DIFFERENTIATORS[config.differentiator],
                observer=OBSERVERS[config.observer])
    tp = config.trajectory_params().as_dict()
    tp["scenario"] = SCENARIO_CODES[tp["scenario"]]
    tp["pressure_reference"] = PRESSURE_REFERENCES[tp["pressure_reference"]]
    traj = _params_of(TRAJECTORY_VARIABLES, [tp])
    return {"PneumaticPlant": plant, "SlidingModeController": ctrl, "ReferenceTrajectory": traj}


def servo_config(params):
    """The :class:`SimulationConfig` that the closed-loop FMU's parameters stand for.

    Parameters
    ----------
    params : dict
        ``{FMI name: value}`` of :data:`SERVO_VARIABLES`' parameters (missing ones take
        their start value).

    Returns
    -------
    pneumo_fmu.model.config.SimulationConfig
        Stop time and period are the FMU's default experiment; its importer steps it.
    """
    from dataclasses import replace

    from ..model.config import SimulationConfig
    from ..model.params import effects_for

    p = {v.name: v.start for v in SERVO_VARIABLES if v.causality == "parameter"}
    unknown = sorted(set(params) - set(p))
    if unknown:
        raise ValueError(f"{SERVO_NAME} has no parameter {unknown[0]!r} ({', '.join(p)})")
    p.update(params)
    # the closed-loop FMU offers the codes its variable table declares, not every law
    declared = {v.name: range(int(v.min), int(v.max) + 1) for v in SERVO_VARIABLES
                if v.type == "Integer" and v.min is not None}
    laws = {c: n for c, n in _LAW_BY_CODE.items() if c in declared["law"]}
    scenarios = {c: n for c, n in _SCENARIO_BY_CODE.items() if c in declared["scenario"]}
    plant = _code({c: n for n, c in PLANT_CODES.items()}, p["plant"], "plant")
    sensors = replace(effects_for(plant)[1], seed=int(p["seed"]))
    return SimulationConfig(
        law=_code(laws, p["law"], "law"),
        scenario=_code(scenarios, p["scenario"], "scenario"),
        plant=plant,
        Ts=DEFAULT_EXPERIMENTS[SERVO_NAME]["stepSize"],
        bench=BenchParameters(M=float(p["M"])),
        sensors=sensors,
    )


_BENCH_FIELDS = tuple(f.name for f in fields(BenchParameters))
_BENCH_EFFECT_FIELDS = tuple(f.name for f in fields(BenchEffects))
_VALVE_BY_CODE = {code: name for name, code in VALVE_MODELS.items()}
_SCENARIO_BY_CODE = {code: name for name, code in SCENARIO_CODES.items()}
_LAW_BY_CODE = {code: name for name, code in LAWS.items()}
_ACCEL_BY_CODE = {code: name for name, code in ACCEL_CODES.items()}
_PRESSURE_BY_CODE = {code: name for name, code in PRESSURE_LAWS.items()}
_DISCRETIZATION_BY_CODE = {code: name for name, code in DISCRETIZATIONS.items()}
_DIFFERENTIATOR_BY_CODE = {code: name for name, code in DIFFERENTIATORS.items()}
_OBSERVER_BY_CODE = {code: name for name, code in OBSERVERS.items()}
_PRESSURE_REFERENCE_BY_CODE = {code: name for name, code in PRESSURE_REFERENCES.items()}
_BOOL_BY_CODE = {0: False, 1: True}
_FRICTION_BY_CODE = {code: name for name, code in FRICTION_MODELS.items()}


def _pick(params, cls):
    return cls(**{f.name: params[f.name] for f in fields(cls) if f.name in params})


def _code(table, value, name):
    try:
        return table[int(value)]
    except (KeyError, ValueError):
        allowed = ", ".join(f"{k} ({v})" for k, v in table.items())
        raise ValueError(f"parameter {name} = {value!r} is not one of {allowed}") from None


def build_plant(params):
    """A :class:`pneumo_fmu.model.plant.Plant` from the PneumaticPlant parameters.

    Parameters
    ----------
    params : dict
        ``{library field: value}`` (see :data:`PLANT_VARIABLES`).
    """
    from ..model.plant import Plant

    bench = _pick(params, BenchParameters)
    effects = _pick({**params, "valve": _code(_VALVE_BY_CODE, params["valve"], "valve_model")},
                    RealisticEffects)
    sensors = _pick(params, SensorParameters)
    x0 = (params["y0"], params["v0"], params["p_P0"], params["p_N0"])
    load = (params.get("F_load", 0.0), params.get("t_load_on", 0.0),
            params.get("t_load_off", 0.0))
    if _code(_BOOL_BY_CODE, params.get("bench_effects", 0), "bench_effects"):
        try:
            values = {f: params["bench." + f] for f in _BENCH_EFFECT_FIELDS}
            values["friction_model"] = _code(_FRICTION_BY_CODE, values["friction_model"],
                                             "friction_model")
            bench_effects = BenchEffects(**values)
        except ValueError as exc:
            raise ValueError(str(exc).replace("parameter ", "parameter bench.", 1)) from None
        # imported by the plant's slave script when it loads (see fmu_src/PneumaticPlant.py),
        # so this finds it in sys.modules
        from ..model.benchplant import BenchPlant

        return BenchPlant(bench, effects, sensors, x0, bench_effects, load=load)
    return Plant(bench, effects, sensors, x0, load=load)


def build_controller(params, Ts):
    """A :class:`pneumo_fmu.model.control.SlidingModeController` from its FMU's parameters.

    Parameters
    ----------
    params : dict
        ``{library field: value}`` of SlidingModeController (nominal bench under ``nominal.``).
    Ts : float
        Nominal sampling period [s] (the differentiator uses each actual step).
    """
    from ..model.control import ControllerModel, SlidingModeController

    try:
        nominal = BenchParameters(**{f: params["nominal." + f] for f in _BENCH_FIELDS})
    except ValueError as exc:
        raise ValueError(str(exc).replace("parameter ", "parameter nominal.", 1)) from None
    return SlidingModeController(
        law=_code(_LAW_BY_CODE, params["law"], "law"),
        gains=_pick(params, ControllerGains),
        model=ControllerModel(nominal),
        Ts=Ts,
        accel=_code(_ACCEL_BY_CODE, params["accel"], "accel"),
        pressure_law=_code(_PRESSURE_BY_CODE, params.get("pressure_law", 1), "pressure_law"),
        discretization=_code(_DISCRETIZATION_BY_CODE, params.get("discretization", 1),
                             "discretization"),
        equivalent_control=_code(_BOOL_BY_CODE, params.get("equivalent_control", 0),
                                 "equivalent_control"),
        differentiator=_code(_DIFFERENTIATOR_BY_CODE, params.get("differentiator", 1),
                             "differentiator"),
        observer=_code(_OBSERVER_BY_CODE, params.get("observer", 1), "observer"),
    )


def controller_gains(params):
    """:class:`ControllerGains` from SlidingModeController parameters (validated).

    Parameters
    ----------
    params : dict
        ``{library field: value}``.
    """
    return _pick(params, ControllerGains)


def build_trajectory(params):
    """:class:`TrajectoryParameters` from the ReferenceTrajectory parameters."""
    return _pick(
        {**params, "scenario": _code(_SCENARIO_BY_CODE, params["scenario"], "scenario"),
         "pressure_reference": _code(_PRESSURE_REFERENCE_BY_CODE,
                                     params.get("pressure_reference", 1),
                                     "pressure_reference")},
        TrajectoryParameters,
    )
