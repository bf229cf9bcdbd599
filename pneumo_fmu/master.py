"""Master algorithm on fmpy: couples the three FMUs at the controller period Ts.

Coupling semantics (DESIGN.md): at each communication point t_k = t0 + k Ts,

- ``gauss-seidel`` (default): read the plant's and the trajectory's outputs (values at t_k),
  set them as the controller's inputs, step the controller (u_k), pass u_k to the plant, then
  step the plant and the trajectory to t_k + Ts: a zero-latency sampled controller with
  zero-order hold, the loop of the reference engine;
- ``jacobi``: step every FMU with the inputs of the previous exchange, then exchange the
  values (as libcosim and fmpy's SSP runner do): one sample of delay in the loop.

Row k of the recorded result holds the plant's and the trajectory's outputs at t_k and the
controller's outputs of sample k; the last row, at the stop time, repeats the controller's
last outputs. Every FMI status is checked; a Discard, Error or Fatal becomes a
:class:`CoSimulationError` naming the FMU, the function, the time and the status, with the
FMU's last log message. Every instance is freed, whatever happens.
"""

from __future__ import annotations

import ctypes
import shutil
import time as _time
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from .interface import CONNECTIONS, FMU_NAMES, TABLES, start_values
from .simulation import RESULT_FIELDS, RunResult, SimulationConfig, result_dtype

__all__ = ["COUPLINGS", "CoSimulationError", "CoupledSystem", "FmuInstance", "co_simulate"]

COUPLINGS = ("gauss-seidel", "jacobi")
STATUS_NAMES = ("ok", "warning", "discard", "error", "fatal", "pending")


class CoSimulationError(RuntimeError):
    """An FMU returned a status worse than warning, or could not be loaded."""


#: Log messages of the live instances, by instance name. fmpy's native logger proxy keeps one
#: global target, so all instances share one callback structure that dispatches by name.
_LOG_SINKS = {}
_CALLBACKS = []


def _shared_callbacks():
    if not _CALLBACKS:
        from fmpy import calloc, free
        from fmpy.fmi2 import (
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )
        from fmpy.logging import addLoggerProxy

        def logger(env, instance, status, category, message):
            name = instance.decode("utf-8", "replace") if instance else ""
            text = message.decode("utf-8", "replace") if message else ""
            _LOG_SINKS.get(name, []).append((int(status), text))

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(cb))
        _CALLBACKS.append((cb, logger))
    return _CALLBACKS[0][0]


def _bundled_guid(unzipdir):
    """GUID recorded by ``pneumo_fmu.build`` in the FMU's resources (None if absent)."""
    import json

    try:
        text = (Path(unzipdir) / "resources" / "bundle_manifest.json").read_text()
        return json.loads(text).get("guid")
    except (OSError, ValueError):
        return None


def _status_name(status):
    return STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else f"illegal ({status})"


class FmuInstance:
    """One instance of a co-simulation FMU, addressed by variable name.

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file.
    instance_name : str
        Name of the instance (used in messages).
    expected_model : str, optional
        Model name the FMU must have (a wrong FMU is refused with a clear message).

    Notes
    -----
    Use as a context manager: the instance is terminated and freed, and its extraction
    folder removed, on exit. After a fatal status the instance is not freed: pythonfmu has
    already destroyed it, and freeing it again would crash the process.
    """

    def __init__(self, path, instance_name, expected_model=None):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.path = Path(path)
        self.name = instance_name
        self.log = []
        self._unzipdir = None
        self._fmu = None
        self._instantiated = False
        self._initialized = False
        self.fatal = False
        if not self.path.is_file():
            raise CoSimulationError(f"{instance_name}: FMU {self.path} does not exist")
        try:
            self._unzipdir = extract(str(self.path))
            self.md = read_model_description(self._unzipdir)
        except Exception as exc:  # a corrupt archive or XML: fmpy raises many types
            self._cleanup_dir()
            raise CoSimulationError(
                f"{instance_name}: {self.path} is not a valid FMU ({type(exc).__name__}: {exc})"
            ) from None
        if expected_model and self.md.modelName != expected_model:
            self._cleanup_dir()
            raise CoSimulationError(
                f"{instance_name}: {self.path} holds model {self.md.modelName!r}, "
                f"expected {expected_model!r}"
            )
        bundled_guid = _bundled_guid(self._unzipdir)
        if bundled_guid is not None and bundled_guid != self.md.guid:
            self._cleanup_dir()
            raise CoSimulationError(
                f"{instance_name}: {self.path} declares GUID {self.md.guid} but its binary and "
                f"resources were built as {bundled_guid}: a modelDescription from another build"
            )
        if self.md.coSimulation is None:
            self._cleanup_dir()
            raise CoSimulationError(f"{instance_name}: {self.path} has no co-simulation interface")
        self.variables = {v.name: v for v in self.md.modelVariables}
        try:
            self._fmu = FMU2Slave(
                guid=self.md.guid,
                unzipDirectory=self._unzipdir,
                modelIdentifier=self.md.coSimulation.modelIdentifier,
                instanceName=instance_name,
            )
            if instance_name in _LOG_SINKS:
                raise CoSimulationError(f"an instance named {instance_name!r} already exists")
            _LOG_SINKS[instance_name] = self.log
            self._fmu.instantiate(callbacks=_shared_callbacks(), loggingOn=True)
        except Exception as exc:
            self.close()
            raise CoSimulationError(
                f"{instance_name}: cannot instantiate {self.path}: {exc}{self._last_log()}"
            ) from None
        self._instantiated = True
        self.component = self._fmu.component
        self.dll = self._fmu.dll

    # -- logging and status ----
    def _last_log(self):
        for status, msg in reversed(self.log):
            if status >= 2 and msg:
                return ": " + " ".join(line.strip() for line in msg.strip().splitlines())
        return ""

    def check(self, status, function, t=None):
        """Raise :class:`CoSimulationError` if ``status`` is worse than warning."""
        if status > 1:
            if status >= 4:
                self.fatal = True
            when = "" if t is None else f" at t = {t:.6g} s"
            raise CoSimulationError(
                f"{self.name}: {function}{when} returned {_status_name(status)}{self._last_log()}"
            )

    def call_raw(self, function, *args):
        """Call an fmpy FMU2Slave method, turning a failing status into CoSimulationError."""
        from fmpy.fmi1 import FMICallException

        try:
            return getattr(self._fmu, function)(*args)
        except FMICallException as exc:
            self.check(exc.status, exc.function)

    # -- values by name ------------------------------------------------------------------------
    def vr(self, name):
        """Value reference of ``name``; a missing variable is a clear error."""
        try:
            return self.variables[name].valueReference
        except KeyError:
            raise CoSimulationError(
                f"{self.name}: {self.path.name} has no variable {name!r}"
            ) from None

    def set(self, values):
        """Set variables ``{name: value}`` (Real or Integer, by the modelDescription)."""
        for n in values:
            self.vr(n)  # a missing variable is a clear error
        reals = [(self.vr(n), float(v)) for n, v in values.items()
                 if self.variables[n].type == "Real"]
        ints = [(self.vr(n), int(v)) for n, v in values.items()
                if self.variables[n].type == "Integer"]
        if reals:
            self.call_raw("setReal", [r for r, _ in reals], [v for _, v in reals])
        if ints:
            self.call_raw("setInteger", [r for r, _ in ints], [v for _, v in ints])

    def get(self, names):
        """Values of Real variables, in order."""
        from fmpy.fmi2 import fmi2Real, fmi2ValueReference

        vrs = (fmi2ValueReference * len(names))(*[self.vr(n) for n in names])
        out = (fmi2Real * len(names))()
        self.check(self.dll.fmi2GetReal(self.component, vrs, len(names), out), "fmi2GetReal")
        return list(out)

    # -- life cycle ------------------------------------------------------------------------------
    def initialize(self, parameters, start_time=0.0, stop_time=None):
        """Set up the experiment, set the parameters and initialise."""
        self.call_raw("setupExperiment", None, start_time, stop_time)
        self.set(parameters)
        self.call_raw("enterInitializationMode")
        self.call_raw("exitInitializationMode")
        self._initialized = True

    def io(self, inputs, outputs):
        """Fast exchange arrays for the hot loop (see :class:`_IO`)."""
        return _IO(self, inputs, outputs)

    def _cleanup_dir(self):
        if self._unzipdir:
            shutil.rmtree(self._unzipdir, ignore_errors=True)
            self._unzipdir = None

    def close(self):
        """Terminate and free the instance and remove its extraction folder."""
        if _LOG_SINKS.get(self.name) is self.log:
            del _LOG_SINKS[self.name]
        try:
            if self._fmu is not None and self._instantiated and not self.fatal:
                try:
                    if self._initialized:
                        self._fmu.terminate()
                finally:
                    self._fmu.freeInstance()
            self._instantiated = False
        finally:
            self._cleanup_dir()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class _IO:
    """Value-reference and value arrays built once, and the raw FMI entry points."""

    def __init__(self, inst, inputs, outputs):
        from fmpy.fmi2 import fmi2Real, fmi2ValueReference

        self.inst = inst
        self.c = inst.component
        self.n_in, self.n_out = len(inputs), len(outputs)
        self.vr_in = (fmi2ValueReference * self.n_in)(*[inst.vr(n) for n in inputs])
        self.vr_out = (fmi2ValueReference * self.n_out)(*[inst.vr(n) for n in outputs])
        self.u = (fmi2Real * self.n_in)()
        self.y = (fmi2Real * self.n_out)()
        self._set = inst.dll.fmi2SetReal
        self._get = inst.dll.fmi2GetReal
        self._step = inst.dll.fmi2DoStep

    def set_inputs(self, values):
        self.u[:] = values
        status = self._set(self.c, self.vr_in, self.n_in, self.u)
        if status > 1:
            self.inst.check(status, "fmi2SetReal")

    def do_step(self, t, h):
        status = self._step(self.c, t, h, 1)
        if status > 1:
            self.inst.check(status, "fmi2DoStep", t)

    def outputs(self):
        status = self._get(self.c, self.vr_out, self.n_out, self.y)
        if status > 1:
            self.inst.check(status, "fmi2GetReal")
        return self.y[:]


def _outputs(name):
    return [v.name for v in TABLES[name] if v.causality == "output"]


class CoupledSystem:
    """The three FMUs instantiated, initialised and wired; stepped by :meth:`run`.

    Parameters
    ----------
    config : SimulationConfig, optional
    fmu_dir : str or Path
        Folder holding the three ``.fmu`` files.
    coupling : {"gauss-seidel", "jacobi"}
    record : sequence of str, optional
        Output variables to record (default: all of :data:`RESULT_FIELDS` but ``time``).
    fmus : dict, optional
        ``{FMU name: path}`` overriding the files in ``fmu_dir``.

    Notes
    -----
    Use as a context manager; every instance is freed on exit, whatever happened.
    """

    def __init__(self, config=None, fmu_dir="dist", coupling="gauss-seidel", record=None,
                 fmus=None):
        self.config = SimulationConfig() if config is None else config
        if coupling not in COUPLINGS:
            raise ValueError(f"coupling {coupling!r} is not one of {', '.join(COUPLINGS)}")
        self.coupling = coupling
        self.outputs = {name: _outputs(name) for name in FMU_NAMES}
        known = [n for name in FMU_NAMES for n in self.outputs[name]]
        self.record = [n for n in RESULT_FIELDS if n != "time"] if record is None else list(record)
        for n in self.record:
            if n not in known:
                raise ValueError(
                    f"cannot record {n!r}: not an output of the FMUs ({', '.join(known)})"
                )
        self.paths = {name: Path(fmu_dir) / f"{name}.fmu" for name in FMU_NAMES}
        self.paths.update(fmus or {})
        self.params = start_values(self.config)
        self.Ts = self.config.Ts
        self.t0 = 0.0
        self.t_stop = self.config.n_steps * self.config.Ts
        self._stack = ExitStack()
        self.inst = {}

    def __enter__(self):
        try:
            for name in FMU_NAMES:
                self.inst[name] = self._stack.enter_context(
                    FmuInstance(self.paths[name], name, name))
            self._wire()
            self.initialize()
        except BaseException:
            self._stack.close()
            raise
        return self

    def __exit__(self, *exc):
        self._stack.close()

    def _wire(self):
        out = self.outputs
        ctrl_in = [dst for (_, dst) in CONNECTIONS if dst[0] == "SlidingModeController"]
        plant_in = [dst for (_, dst) in CONNECTIONS if dst[0] == "PneumaticPlant"]
        self.io_p = self.inst["PneumaticPlant"].io([d[1] for d in plant_in], out["PneumaticPlant"])
        self.io_c = self.inst["SlidingModeController"].io(
            [d[1] for d in ctrl_in], out["SlidingModeController"])
        self.io_t = self.inst["ReferenceTrajectory"].io([], out["ReferenceTrajectory"])
        source = {dst: src for src, dst in CONNECTIONS}
        index = {(name, o): i for name in FMU_NAMES for i, o in enumerate(out[name])}
        # where each controller input comes from: (0 plant | 1 trajectory, index)
        order = {"PneumaticPlant": 0, "ReferenceTrajectory": 1}
        self._c_src = [(order[source[d][0]], index[source[d]]) for d in ctrl_in]
        self._p_src = [index[source[d]] for d in plant_in]
        # recorded columns: (0 plant | 1 trajectory | 2 controller, index)
        where = {**{n: (0, i) for i, n in enumerate(out["PneumaticPlant"])},
                 **{n: (1, i) for i, n in enumerate(out["ReferenceTrajectory"])},
                 **{n: (2, i) for i, n in enumerate(out["SlidingModeController"])}}
        self._cols = [where[n] for n in self.record]

    def initialize(self):
        """Set the parameters, initialise every FMU and make the first exchange."""
        for name in FMU_NAMES:
            self.inst[name].initialize(self.params[name], self.t0, self.t_stop)
        self.k = 0
        self._y_p, self._y_t = self.io_p.outputs(), self.io_t.outputs()
        self._y_c = self.io_c.outputs()
        if self.coupling == "jacobi":
            self._exchange()

    def _exchange(self):
        y_p, y_t = self._y_p, self._y_t
        self.io_c.set_inputs([(y_p, y_t)[s][i] for s, i in self._c_src])
        self.io_p.set_inputs([self._y_c[i] for i in self._p_src])

    def _row(self, t):
        srcs = (self._y_p, self._y_t, self._y_c)
        return [t] + [srcs[s][i] for s, i in self._cols]

    def run(self, n_steps):
        """Advance ``n_steps`` communication steps and return their rows (time first)."""
        Ts, t0 = self.Ts, self.t0
        rows = np.empty((n_steps, len(self.record) + 1))
        io_p, io_c, io_t = self.io_p, self.io_c, self.io_t
        c_src, p_src = self._c_src, self._p_src
        jacobi = self.coupling == "jacobi"
        for j in range(n_steps):
            t = t0 + self.k * Ts
            if jacobi:
                io_c.do_step(t, Ts)
                io_p.do_step(t, Ts)
                io_t.do_step(t, Ts)
                self._y_c = io_c.outputs()
                rows[j] = self._row(t)
                self._y_p, self._y_t = io_p.outputs(), io_t.outputs()
                self._exchange()
            else:
                y_p, y_t = self._y_p, self._y_t
                io_c.set_inputs([(y_p, y_t)[s][i] for s, i in c_src])
                io_c.do_step(t, Ts)
                self._y_c = y_c = io_c.outputs()
                rows[j] = self._row(t)
                io_p.set_inputs([y_c[i] for i in p_src])
                io_p.do_step(t, Ts)
                io_t.do_step(t, Ts)
                self._y_p, self._y_t = io_p.outputs(), io_t.outputs()
            self.k += 1
        return rows

    def final_row(self):
        """The row at the current time (no step): controller outputs of the last sample."""
        return np.array([self._row(self.t0 + self.k * self.Ts)])

    def get_state(self):
        """``fmi2GetFMUstate`` of each FMU, with the master's own exchange state."""
        states = {n: self.inst[n].call_raw("getFMUstate") for n in FMU_NAMES}
        return {"fmus": states, "k": self.k, "y": (self._y_p, self._y_t, self._y_c)}

    def set_state(self, state):
        """Restore a state returned by :meth:`get_state`."""
        for n in FMU_NAMES:
            self.inst[n].call_raw("setFMUstate", state["fmus"][n])
        self.k = state["k"]
        self._y_p, self._y_t, self._y_c = (list(y) for y in state["y"])
        if self.coupling == "jacobi":
            self._exchange()

    def free_state(self, state):
        """Release the FMU states of :meth:`get_state`."""
        for n in FMU_NAMES:
            self.inst[n].call_raw("freeFMUstate", state["fmus"][n])

    def reset(self):
        """``fmi2Reset`` every FMU, then initialise again with the same parameters."""
        for n in FMU_NAMES:
            self.inst[n].call_raw("reset")
        self.initialize()


def co_simulate(config=None, fmu_dir="dist", coupling="gauss-seidel", record=None, fmus=None):
    """Co-simulate the three FMUs from t = 0 to the configuration's stop time.

    Parameters
    ----------
    config : SimulationConfig, optional
        The run (its parameters are set into the FMUs).
    fmu_dir : str or Path
        Folder holding ``PneumaticPlant.fmu``, ``SlidingModeController.fmu`` and
        ``ReferenceTrajectory.fmu``.
    coupling : {"gauss-seidel", "jacobi"}
    record : sequence of str, optional
        Output variables to record (default: all of :data:`RESULT_FIELDS` but ``time``).
    fmus : dict, optional
        ``{FMU name: path}`` overriding the files in ``fmu_dir``.

    Returns
    -------
    RunResult
        ``data`` is a structured array with ``time`` first and the recorded variables.
    """
    start = _time.perf_counter()
    with CoupledSystem(config, fmu_dir, coupling, record, fmus) as system:
        rows = np.vstack([system.run(system.config.n_steps), system.final_row()])
    wall = _time.perf_counter() - start
    names = ["time", *system.record]
    data = np.ascontiguousarray(rows).view(result_dtype(names)).ravel()
    return RunResult(system.config, data, wall)
