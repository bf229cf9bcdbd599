"""Master algorithm on fmpy: couples the three FMUs at the controller period Ts.

At each communication point t_k = t0 + k Ts (docs/design.md, "Coupling semantics"):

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
FMU's last log message. Every instance is released, whatever happens.

Loading is done once per process: each ``.fmu`` file is extracted, its modelDescription read
and checked and its library loaded the first time it is used, and the instances are kept
after a run (fmi2Reset) for the next run of the same file and instance name. The cache is
keyed by the file's path and identity (device, inode, size, modification and change times):
a file rebuilt or replaced at the same path is extracted, checked and loaded afresh. So the
fixed cost of a run, and the memory and the mappings of the process, stay flat over
thousands of runs (a library copy can never be unloaded: loading one per run grew both).

The loop itself runs in the compiled extension ``pneumo_fmu.engines._cosim`` where it was
built (the FMI functions called through their pointers, the record filled in place), and
through ctypes otherwise; both give the same doubles.

``fmi=3`` runs the FMI 3.0 variants (``<fmu_dir>/fmi3/``, docs/fmi3.md) through fmpy's
FMU3Slave with the same coupling, through the ctypes loop (the compiled loop calls FMI 2.0
functions): fmi3SetFloat64, fmi3GetFloat64 and fmi3DoStep in place of their FMI 2.0
counterparts, Int64 and Enumeration parameters by fmi3SetInt64.
"""

from __future__ import annotations

import atexit
import ctypes
import os
import shutil
import signal
import threading
import time as _time
from contextlib import ExitStack, contextmanager
from pathlib import Path

import numpy as np

from ..fmi.interface import CONNECTIONS, FMI3_DIR, FMU_NAMES, TABLES, start_values
from ..fmi.pythonfmu_exit import finalize_pythonfmu_libraries
from ..model.config import RESULT_FIELDS, RunResult, SimulationConfig, result_dtype

try:  # the compiled loop (optional: built with the package; ctypes otherwise)
    from . import _cosim
except ImportError:  # pragma: no cover - depends on the platform
    _cosim = None

__all__ = ["COUPLINGS", "CoSimulationError", "CoupledSystem", "FmuInstance", "co_simulate",
           "loaded_fmus", "native_loop_available"]

COUPLINGS = ("gauss-seidel", "jacobi")
#: FMI versions the master runs.
FMI_VERSIONS = (2, 3)
STATUS_NAMES = ("ok", "warning", "discard", "error", "fatal", "pending")


class CoSimulationError(RuntimeError):
    """An FMU returned a status worse than warning, or could not be loaded.

    ``infrastructure`` is true when the FMU could not be loaded or instantiated (a missing,
    corrupt or altered file, the loader, the disk): the run's inputs are not the cause.
    """

    def __init__(self, message, infrastructure=False):
        super().__init__(message)
        self.infrastructure = infrastructure


#: Log messages of the live instances, by instance name. fmpy's native logger proxy keeps one
#: global target, so all instances share one callback structure that dispatches by name.
_LOG_SINKS = {}
_CALLBACKS = []
#: Signals received during :func:`co_simulate` (see :func:`_watch_signals`).
_SIGNALS_SEEN = []
#: Guards the choice and registration of instance names (runs in several threads).
_NAMES_LOCK = threading.Lock()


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


atexit.register(finalize_pythonfmu_libraries)


def _fmi3_logger(instance_name):
    """fmi3LogMessageCallback of one instance name: FMI 3.0 passes the instance environment,
    not the name, and fmpy passes a null environment, so each name has its own callback (an
    idle instance is taken again by its name only, so it logs into the right sink)."""
    def log_message(env, status, category, message):
        text = message.decode("utf-8", "replace") if message else ""
        _LOG_SINKS.get(instance_name, []).append((int(status), text))

    return log_message


def _bundled_guid(unzipdir):
    """GUID recorded by ``pneumo_fmu.fmi.build`` in the FMU's resources (None if absent)."""
    import json

    try:
        text = (Path(unzipdir) / "resources" / "bundle_manifest.json").read_text()
        return json.loads(text).get("guid")
    except (OSError, ValueError):
        return None


def _status_name(status):
    return STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else f"illegal ({status})"


def _file_identity(path):
    """What tells two versions of a file at one path apart: (dev, inode, size, mtime, ctime)."""
    st = os.stat(path)
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)


class _LoadedFmu:
    """One ``.fmu`` file extracted, checked and its library loaded, once per process.

    Holds the idle instances of that file (instantiated, reset, by instance name) for the
    next run. Built by :func:`_load`; never by hand.
    """

    #: idle instances kept per file; more are freed
    MAX_IDLE = 8

    def __init__(self, path, identity, what):
        from fmpy import extract, read_model_description

        self.path = path
        self.identity = identity
        self.pid = os.getpid()  # a forked child must not remove its parent's extraction
        self.unzipdir = None
        self.stale = False
        self.live = 0
        self.idle = []  # [(instance name, FMU2Slave)], instantiated and reset
        self.io_functions = None  # fmi2SetReal/GetReal/DoStep through ctypes.PyDLL
        try:
            self.unzipdir = extract(str(path))
            self.md = read_model_description(self.unzipdir)
        except Exception as exc:  # a corrupt archive or XML: fmpy raises many types
            self.remove_dir()
            raise CoSimulationError(
                f"{what}: {path} is not a valid FMU ({type(exc).__name__}: {exc})",
                infrastructure=True) from None
        from ..fmi.build import check_extracted

        tampered = check_extracted(self.unzipdir)
        if tampered:
            self.remove_dir()
            raise CoSimulationError(f"{what}: {path} was altered since it was built, not "
                                    f"loaded: {tampered[0]}", infrastructure=True)
        bundled_guid = _bundled_guid(self.unzipdir)
        if bundled_guid is not None and bundled_guid != self.md.guid:
            self.remove_dir()
            raise CoSimulationError(
                f"{what}: {path} declares GUID {self.md.guid} but its binary and "
                f"resources were built as {bundled_guid}: a modelDescription from another build"
            )
        if self.md.coSimulation is None:
            self.remove_dir()
            raise CoSimulationError(f"{what}: {path} has no co-simulation interface")
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.fmi = 3 if self.md.fmiVersion.startswith("3") else 2

    def new_slave(self, instance_name):
        """A fresh fmpy FMU2Slave on this extraction (the library is loaded once: the loader
        counts references to the same file)."""
        if self.fmi == 3:
            from fmpy.fmi3 import FMU3Slave as FMUSlave
        else:
            from fmpy.fmi2 import FMU2Slave as FMUSlave

        return FMUSlave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                         modelIdentifier=self.md.coSimulation.modelIdentifier,
                         instanceName=instance_name)

    def take_idle(self, instance_name):
        for i, (name, slave) in enumerate(self.idle):
            if name == instance_name:
                del self.idle[i]
                return slave
        return None

    def remove_dir(self):
        if self.unzipdir and os.getpid() == self.pid:
            shutil.rmtree(self.unzipdir, ignore_errors=True)
        self.unzipdir = None


_LOADED = {}  # {resolved path: _LoadedFmu}
_LOADED_LOCK = threading.RLock()


def _load(path, what):
    """The :class:`_LoadedFmu` of ``path``, loaded now if it is new or has changed."""
    key = str(Path(path).resolve())
    try:
        identity = _file_identity(key)
    except OSError:
        raise CoSimulationError(f"{what}: FMU {path} does not exist",
                                infrastructure=True) from None
    with _LOADED_LOCK:
        loaded = _LOADED.get(key)
        if loaded is not None and loaded.identity == identity:
            return loaded
        if loaded is not None:  # rebuilt or replaced: never serve the old one
            del _LOADED[key]
            _retire(loaded)
        loaded = _LoadedFmu(Path(path), identity, what)
        _LOADED[key] = loaded
        return loaded


def _retire(loaded):
    """Forget a loaded FMU: free its idle instances; its folder goes with its last instance."""
    loaded.stale = True
    idle, loaded.idle = loaded.idle, []
    for _, slave in idle:
        _free_slave(slave)
    if loaded.live == 0:
        loaded.remove_dir()


def loaded_fmus():
    """``{path: number of idle instances}`` of the FMU files loaded in this process."""
    with _LOADED_LOCK:
        return {str(v.path): len(v.idle) for v in _LOADED.values()}


def _release_all():
    """At exit: remove the extraction folders (the libraries stay mapped until the end)."""
    with _LOADED_LOCK:
        for loaded in _LOADED.values():
            loaded.remove_dir()


atexit.register(_release_all)


def _free_slave(slave):
    """fmi2FreeInstance, then pythonfmu's interpreter hook, then release the library.

    pythonfmu 0.7.0's Linux library cannot really be unloaded (it exports STB_GNU_UNIQUE
    symbols), and its unload hook ``finalizePythonInterpreter`` then runs at process exit,
    after the C++ destructor of the object it resets: a use-after-free that can abort the
    process at exit. Calling the hook now is harmless in a Python host (it only releases
    pythonfmu's helper thread state, made again by the next instantiation) and leaves
    nothing for the exit to do.
    """
    try:
        if hasattr(slave, "fmi3FreeInstance"):
            slave.fmi3FreeInstance(slave.component)
        else:
            slave.fmi2FreeInstance(slave.component)
        try:
            hook = slave.dll.finalizePythonInterpreter
        except AttributeError:  # not a pythonfmu binary, or another version
            hook = None
        if hook is not None:
            hook.argtypes, hook.restype = [], None
            hook()
    finally:
        slave.freeLibrary()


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
    Use as a context manager: on exit the instance is terminated and reset (fmi2Reset), and
    kept, instantiated, for the next :class:`FmuInstance` of the same file and name; the
    file is extracted, checked and its library loaded once per process (see the module's
    notes). An instance whose reset fails is freed. After a fatal status no further call is
    made to the instance (FMI 2.0 forbids it) and it is neither freed nor kept: pythonfmu
    0.7.0 does not destroy it (it keeps answering), but it has released its Python slave
    already, and fmi2FreeInstance would release it a second time.

    ``unique=True`` gives the instance another name (``Name#2``, ...) when one of that name
    is alive (another run in another thread). ``fmi`` (2 or 3), when given, is the FMI
    version the file must have; FMI 3.0 files run through fmpy's FMU3Slave.
    """

    def __init__(self, path, instance_name, expected_model=None, unique=False, fmi=None):
        self.path = Path(path)
        self.name = instance_name
        self.log = []
        self._loaded = None
        self._unzipdir = None
        self._fmu = None
        self._instantiated = False
        self._initialized = False
        self.fatal = False
        if not self.path.is_file():
            raise CoSimulationError(f"{instance_name}: FMU {self.path} does not exist",
                                    infrastructure=True)
        with _LOADED_LOCK:
            loaded = _load(self.path, instance_name)
            if expected_model and loaded.md.modelName != expected_model:
                raise CoSimulationError(
                    f"{instance_name}: {self.path} holds model {loaded.md.modelName!r}, "
                    f"expected {expected_model!r}"
                )
            if fmi is not None and loaded.fmi != fmi:
                raise CoSimulationError(
                    f"{instance_name}: {self.path} is an FMI {loaded.md.fmiVersion} FMU, "
                    f"expected FMI {fmi}: FMI 3.0 variants are in the fmi3/ folder of "
                    "pneumo-fmu build (docs/fmi3.md)", infrastructure=True)
            with _NAMES_LOCK:
                if unique:  # another run (another thread) may use the plain name
                    n = 1
                    while instance_name in _LOG_SINKS:
                        n += 1
                        instance_name = f"{self.name}#{n}"
                    self.name = instance_name
                if instance_name in _LOG_SINKS:
                    raise CoSimulationError(f"an instance named {instance_name!r} already exists")
                _LOG_SINKS[instance_name] = self.log
            loaded.live += 1
            self._loaded = loaded
            self._unzipdir = loaded.unzipdir
            self._fmu = loaded.take_idle(instance_name)
        self.md = loaded.md
        self.variables = loaded.variables
        self.fmi = loaded.fmi
        if self._fmu is None:
            try:
                self._fmu = loaded.new_slave(instance_name)
                if self.fmi == 3:
                    self._fmu.instantiate(loggingOn=True,
                                          logMessage=_fmi3_logger(instance_name))
                else:
                    self._fmu.instantiate(callbacks=_shared_callbacks(), loggingOn=True)
            except Exception as exc:
                self.close()
                if _SIGNALS_SEEN or "KeyboardInterrupt" in f"{exc}{self._last_log()}":
                    # Ctrl-C landed in the slave's constructor (a slow start on a loaded
                    # machine): an interrupt, not a broken FMU
                    raise KeyboardInterrupt from None
                raise CoSimulationError(
                    f"{instance_name}: cannot instantiate {self.path}: {exc}{self._last_log()}",
                    infrastructure=True) from None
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
            if _SIGNALS_SEEN or "KeyboardInterrupt" in self._last_log():
                # Ctrl-C (or SIGTERM) ran its handler inside the FMU's Python callback,
                # which pythonfmu turned into a status: it is an interrupt, not an FMU error
                raise KeyboardInterrupt
            when = "" if t is None else f" at t = {t:.6g} s"
            raise CoSimulationError(
                f"{self.name}: {function}{when} returned {_status_name(status)}{self._last_log()}"
            )

    def call_raw(self, function, *args):
        """Call an fmpy FMU2Slave method, turning a failing status into CoSimulationError."""
        from fmpy.fmi1 import FMICallException

        if self.fatal:
            raise CoSimulationError(f"{self.name}: {function} not called: the instance "
                                    "returned fatal earlier (FMI 2.0 allows no further call)")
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
                 if self.variables[n].type in ("Real", "Float64")]
        ints = [(self.vr(n), int(v)) for n, v in values.items()
                if self.variables[n].type in ("Integer", "Int64", "Enumeration")]
        set_real, set_int = (("setFloat64", "setInt64") if self.fmi == 3
                             else ("setReal", "setInteger"))
        if reals:
            self.call_raw(set_real, [r for r, _ in reals], [v for _, v in reals])
        if ints:
            self.call_raw(set_int, [r for r, _ in ints], [v for _, v in ints])

    def get(self, names):
        """Values of Real variables, in order."""
        from fmpy.fmi2 import fmi2Real, fmi2ValueReference

        if self.fatal:
            raise CoSimulationError(f"{self.name}: fmi2GetReal not called: the instance "
                                    "returned fatal earlier (FMI 2.0 allows no further call)")
        vrs = (fmi2ValueReference * len(names))(*[self.vr(n) for n in names])
        out = (fmi2Real * len(names))()
        if self.fmi == 3:
            self.check(self.dll.fmi3GetFloat64(self.component, vrs, len(names), out,
                                               len(names)), "fmi3GetFloat64")
        else:
            self.check(self.dll.fmi2GetReal(self.component, vrs, len(names), out),
                       "fmi2GetReal")
        return list(out)

    # -- life cycle ------------------------------------------------------------------------------
    def initialize(self, parameters, start_time=0.0, stop_time=None):
        """Set up the experiment, set the parameters and initialise."""
        if self.fmi == 3:
            self.set(parameters)
            self.call_raw("enterInitializationMode", None, start_time, stop_time)
            self.call_raw("exitInitializationMode")
            self._initialized = True
            return
        self.call_raw("setupExperiment", None, start_time, stop_time)
        self.set(parameters)
        self.call_raw("enterInitializationMode")
        self.call_raw("exitInitializationMode")
        self._initialized = True

    def io(self, inputs, outputs, buffer=None, in_at=0, out_at=None):
        """Fast exchange with pre-built value references (see :class:`_IO`)."""
        return (_IO3 if self.fmi == 3 else _IO)(self, inputs, outputs, buffer, in_at, out_at)

    def io_functions(self):
        """fmi2SetReal, fmi2GetReal and fmi2DoStep of the library (or their FMI 3.0
        counterparts), GIL held (made once)."""
        loaded = self._loaded
        if loaded.io_functions is None:
            make = _gil_holding_functions3 if self.fmi == 3 else _gil_holding_functions
            loaded.io_functions = make(self.dll)
        return loaded.io_functions

    def close(self):
        """Terminate and reset the instance and keep it for the next run of this file.

        The instance is freed instead when it cannot be reset, when the file has been
        rebuilt meanwhile or when enough idle instances are kept; it is left alone after a
        fatal status (FMI 2.0 allows no further call; see the class notes).
        """
        from fmpy.fmi1 import FMICallException

        with _NAMES_LOCK:
            if _LOG_SINKS.get(self.name) is self.log:
                del _LOG_SINKS[self.name]
        fmu, loaded = self._fmu, self._loaded
        self._fmu = None
        self._loaded = None
        self._unzipdir = None
        if loaded is None:
            return
        keep = False
        try:
            if fmu is not None and self._instantiated and not self.fatal:
                try:
                    if self._initialized:
                        fmu.terminate()
                    fmu.reset()
                    keep = True
                except FMICallException as exc:
                    self.fatal = exc.status >= 4
            elif fmu is not None and not self._instantiated:
                fmu.freeLibrary()  # loaded, but fmi2Instantiate failed
                fmu = None
        finally:
            self._instantiated = self._initialized = False
            with _LOADED_LOCK:
                loaded.live -= 1
                if keep and not loaded.stale and len(loaded.idle) < loaded.MAX_IDLE:
                    loaded.idle.append((self.name, fmu))
                    fmu = None
                if loaded.stale and loaded.live == 0:
                    loaded.remove_dir()
            if fmu is not None and not self.fatal:
                _free_slave(fmu)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class _IO:
    """Raw FMI exchange of one instance with a shared buffer (value references built once).

    ``set()`` sends ``buffer[in_at:in_at + len(inputs)]`` to the inputs, ``get()`` writes the
    outputs into ``buffer[out_at:out_at + len(outputs)]``; with no buffer given, one is made
    for this instance alone (inputs first, then outputs).
    """

    def __init__(self, inst, inputs, outputs, buffer=None, in_at=0, out_at=None):
        from fmpy.fmi2 import fmi2Real, fmi2ValueReference

        self.inst = inst
        self.c = inst.component
        self.n_in, self.n_out = len(inputs), len(outputs)
        if buffer is None:
            buffer = (fmi2Real * (self.n_in + self.n_out))()
            in_at, out_at = 0, self.n_in
        self.buffer = buffer
        base = ctypes.addressof(buffer)
        size = ctypes.sizeof(fmi2Real)
        ptr = ctypes.POINTER(fmi2Real)
        self._in = ctypes.cast(base + in_at * size, ptr)
        self._out = ctypes.cast(base + out_at * size, ptr)
        self._in_at, self._out_at = in_at, out_at
        self.vr_in = (fmi2ValueReference * self.n_in)(*[inst.vr(n) for n in inputs])
        self.vr_out = (fmi2ValueReference * self.n_out)(*[inst.vr(n) for n in outputs])
        self._set, self._get, self._step = inst.io_functions()

    def set(self):
        status = self._set(self.c, self.vr_in, self.n_in, self._in)
        if status > 1:
            self.inst.check(status, "fmi2SetReal")

    def get(self):
        status = self._get(self.c, self.vr_out, self.n_out, self._out)
        if status > 1:
            self.inst.check(status, "fmi2GetReal")

    def do_step(self, t, h):
        status = self._step(self.c, t, h, 1)
        if status > 1:
            self.inst.check(status, "fmi2DoStep", t)

    def native_spec(self):
        """Addresses and counts of this exchange, for ``pneumo_fmu.engines._cosim.make``."""
        def address(obj):
            return ctypes.cast(obj, ctypes.c_void_p).value

        return (address(self._set), address(self._get), address(self._step),
                self.c if isinstance(self.c, int) else self.c.value,
                ctypes.addressof(self.vr_in), self.n_in, address(self._in),
                ctypes.addressof(self.vr_out), self.n_out, address(self._out))

    def outputs(self):
        """Fetch the outputs and return them as a list."""
        self.get()
        return self.buffer[self._out_at:self._out_at + self.n_out]


class _IO3(_IO):
    """:class:`_IO` over fmi3SetFloat64, fmi3GetFloat64 and fmi3DoStep (no compiled loop)."""

    def __init__(self, *args):
        super().__init__(*args)
        from fmpy.fmi3 import fmi3Boolean, fmi3Float64

        flags = [fmi3Boolean() for _ in range(3)]
        self._last = fmi3Float64()
        self._step_out = [ctypes.byref(f) for f in flags] + [ctypes.byref(self._last)]
        self._terminate = flags[1]

    def set(self):
        status = self._set(self.c, self.vr_in, self.n_in, self._in, self.n_in)
        if status > 1:
            self.inst.check(status, "fmi3SetFloat64")

    def get(self):
        status = self._get(self.c, self.vr_out, self.n_out, self._out, self.n_out)
        if status > 1:
            self.inst.check(status, "fmi3GetFloat64")

    def do_step(self, t, h):
        status = self._step(self.c, t, h, True, *self._step_out)
        if status > 1:
            self.inst.check(status, "fmi3DoStep", t)
        if self._terminate.value:
            raise CoSimulationError(f"{self.inst.name}: fmi3DoStep at t = {t:.6g} s asked "
                                    f"to terminate the simulation{self.inst._last_log()}")

    def native_spec(self):  # pragma: no cover - CoupledSystem never asks for FMI 3.0
        raise NotImplementedError("the compiled loop runs FMI 2.0 FMUs only")


def _gil_holding_functions3(dll):
    """fmi3SetFloat64, fmi3GetFloat64 and fmi3DoStep, GIL held (see
    :func:`_gil_holding_functions`)."""
    from fmpy.fmi3 import fmi3Boolean, fmi3Float64, fmi3Instance, fmi3Status, fmi3ValueReference

    lib = ctypes.PyDLL(dll._name)
    io = [fmi3Instance, ctypes.POINTER(fmi3ValueReference), ctypes.c_size_t,
          ctypes.POINTER(fmi3Float64), ctypes.c_size_t]
    flag = ctypes.POINTER(fmi3Boolean)
    functions = []
    for name, argtypes in (("fmi3SetFloat64", io), ("fmi3GetFloat64", io),
                           ("fmi3DoStep", [fmi3Instance, fmi3Float64, fmi3Float64, fmi3Boolean,
                                           flag, flag, flag, ctypes.POINTER(fmi3Float64)])):
        f = getattr(lib, name)
        f.argtypes, f.restype = argtypes, fmi3Status
        functions.append(f)
    return functions


def _gil_holding_functions(dll):
    """fmi2SetReal, fmi2GetReal and fmi2DoStep of a loaded FMU, called with the GIL held.

    fmpy loads the library with ctypes.CDLL, which releases the GIL around every call; a
    pythonfmu FMU takes it straight back to run its Python slave. With another Python thread
    in the process (a Dask worker's event loop, for one) each of the ~8 calls of a step then
    becomes a GIL hand-over. The same library opened as ctypes.PyDLL (the same handle: the
    loader counts references) keeps the GIL across the call, which is what the FMU needs.
    """
    from fmpy.fmi2 import fmi2Boolean, fmi2Component, fmi2Real, fmi2Status, fmi2ValueReference

    lib = ctypes.PyDLL(dll._name)
    real_io = [fmi2Component, ctypes.POINTER(fmi2ValueReference), ctypes.c_size_t,
               ctypes.POINTER(fmi2Real)]
    functions = []
    for name, argtypes in (("fmi2SetReal", real_io), ("fmi2GetReal", real_io),
                           ("fmi2DoStep", [fmi2Component, fmi2Real, fmi2Real, fmi2Boolean])):
        f = getattr(lib, name)
        f.argtypes, f.restype = argtypes, fmi2Status
        functions.append(f)
    return functions


def native_loop_available():
    """True when the compiled loop ``pneumo_fmu.engines._cosim`` was built."""
    return _cosim is not None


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
    native : bool, optional
        Step through the compiled loop (True), through ctypes (False), or the compiled loop
        where it was built (None, the default). Both give the same doubles.
    fmi : {2, 3}
        FMI version of the FMUs: 2.0 in ``fmu_dir``, 3.0 in ``fmu_dir/fmi3/`` (the ctypes
        loop; ``native=True`` is refused).

    Notes
    -----
    Use as a context manager; every instance is released on exit, whatever happened.
    """

    def __init__(self, config=None, fmu_dir="dist", coupling="gauss-seidel", record=None,
                 fmus=None, native=None, fmi=2):
        self.config = SimulationConfig() if config is None else config
        if coupling not in COUPLINGS:
            raise ValueError(f"coupling {coupling!r} is not one of {', '.join(COUPLINGS)}")
        if fmi not in FMI_VERSIONS:
            raise ValueError(f"fmi = {fmi!r} is not one of {', '.join(map(str, FMI_VERSIONS))}")
        if native and fmi == 3:
            raise ValueError("native=True: the compiled loop runs FMI 2.0 FMUs only; FMI 3.0 "
                             "runs through ctypes (native=False or None)")
        if native and _cosim is None:
            raise ValueError("native=True: the compiled loop pneumo_fmu.engines._cosim is not "
                             "built on this installation")
        self.fmi = fmi
        self.native = (_cosim is not None and fmi == 2) if native is None else bool(native)
        self.coupling = coupling
        self.outputs = {name: _outputs(name) for name in FMU_NAMES}
        known = [n for name in FMU_NAMES for n in self.outputs[name]]
        self.record = [n for n in RESULT_FIELDS if n != "time"] if record is None else list(record)
        for n in self.record:
            if n not in known:
                raise ValueError(
                    f"cannot record {n!r}: not an output of the FMUs ({', '.join(known)})"
                )
        folder = Path(fmu_dir) / FMI3_DIR if fmi == 3 else Path(fmu_dir)
        self.paths = {name: folder / f"{name}.fmu" for name in FMU_NAMES}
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
                    FmuInstance(self.paths[name], name, name, unique=True, fmi=self.fmi))
            self._wire()
            self.initialize()
        except BaseException:
            self._stack.close()
            raise
        return self

    def __exit__(self, *exc):
        self._stack.close()

    def _wire(self):
        """Lay every exchanged value out in one buffer, so the loop copies nothing.

        Layout: [plant outputs not read by the controller | plant outputs the controller
        reads | trajectory outputs | controller outputs read by the plant | other controller
        outputs]. The controller's inputs are then one contiguous slice, and so are the
        plant's; fmi2GetReal writes straight into the buffer and fmi2SetReal reads from it.
        """
        from fmpy.fmi2 import fmi2Real

        out = self.outputs
        ctrl_in = [dst for (_, dst) in CONNECTIONS if dst[0] == "SlidingModeController"]
        plant_in = [dst for (_, dst) in CONNECTIONS if dst[0] == "PneumaticPlant"]
        source = {dst: src for src, dst in CONNECTIONS}
        c_src = [source[d] for d in ctrl_in]
        p_src = [source[d] for d in plant_in]
        n_plant = sum(1 for s in c_src if s[0] == "PneumaticPlant")
        if [s[0] for s in c_src] != ["PneumaticPlant"] * n_plant + ["ReferenceTrajectory"] * (
                len(c_src) - n_plant) or {s[0] for s in p_src} != {"SlidingModeController"}:
            raise CoSimulationError("the wiring does not have the plant/controller/trajectory "
                                    "topology this master expects")
        meas = [s[1] for s in c_src[:n_plant]]
        traj = [s[1] for s in c_src[n_plant:]]
        if sorted(traj) != sorted(out["ReferenceTrajectory"]):
            raise CoSimulationError("every trajectory output must feed the controller")
        to_plant = [s[1] for s in p_src]
        layout = (
            [("PneumaticPlant", n) for n in out["PneumaticPlant"] if n not in meas]
            + [("PneumaticPlant", n) for n in meas]
            + [("ReferenceTrajectory", n) for n in traj]
            + [("SlidingModeController", n) for n in to_plant]
            + [("SlidingModeController", n) for n in out["SlidingModeController"]
               if n not in to_plant]
        )
        self.layout = layout
        self.buffer = (fmi2Real * len(layout))()
        self.values = np.frombuffer(self.buffer, dtype=np.float64)  # a view, no copy
        pos = {item: i for i, item in enumerate(layout)}
        n_p = len(out["PneumaticPlant"])
        n_t = len(traj)
        i_ctrl_in = n_p - n_plant
        i_ctrl_out = n_p + n_t
        self.io_p = self.inst["PneumaticPlant"].io(
            [d[1] for d in plant_in], [n for _, n in layout[:n_p]],
            self.buffer, i_ctrl_out, 0)
        self.io_t = self.inst["ReferenceTrajectory"].io([], traj, self.buffer, 0, n_p)
        self.io_c = self.inst["SlidingModeController"].io(
            [d[1] for d in ctrl_in], [n for _, n in layout[i_ctrl_out:]],
            self.buffer, i_ctrl_in, i_ctrl_out)
        where = {n: pos[(fmu, n)] for fmu, n in layout}
        self._cols = np.array([where[n] for n in self.record], dtype=np.intp)
        self._ios = (self.io_c, self.io_p, self.io_t)  # the order of the compiled loop
        self._loop = None
        if self.native:
            self._loop = _cosim.make(tuple(io.native_spec() for io in self._ios),
                                     ctypes.addressof(self.buffer), self._cols.tolist(),
                                     self.coupling == "jacobi")

    def initialize(self):
        """Set the parameters, initialise every FMU and make the first exchange."""
        for name in FMU_NAMES:
            self.inst[name].initialize(self.params[name], self.t0, self.t_stop)
        self.k = 0
        self.io_p.get()
        self.io_t.get()
        self.io_c.get()
        if self.coupling == "jacobi":
            self.io_c.set()
            self.io_p.set()

    def run(self, n_steps, out=None):
        """Advance ``n_steps`` communication steps.

        Parameters
        ----------
        n_steps : int
        out : numpy.ndarray, optional
            ``(n_steps, 1 + len(record))`` float array to fill (allocated if omitted), so a
            long run can be streamed in blocks without growing memory.

        Returns
        -------
        numpy.ndarray
            One row per step, time first, then the recorded variables.
        """
        if self._loop is not None:
            return self._run_native(n_steps, out)
        Ts, t0 = self.Ts, self.t0
        io_p, io_c, io_t = self.io_p, self.io_c, self.io_t
        c_set, c_step, c_get = io_c.set, io_c.do_step, io_c.get
        p_set, p_step, p_get = io_p.set, io_p.do_step, io_p.get
        t_step, t_get = io_t.do_step, io_t.get
        values = self.values
        buf = np.empty((n_steps, len(self.layout)))
        times = np.empty(n_steps)
        k0 = self.k
        if self.coupling == "jacobi":
            for j in range(n_steps):
                t = t0 + (k0 + j) * Ts
                times[j] = t
                c_step(t, Ts)
                p_step(t, Ts)
                t_step(t, Ts)
                c_get()
                buf[j] = values
                p_get()
                t_get()
                c_set()
                p_set()
        else:
            for j in range(n_steps):
                t = t0 + (k0 + j) * Ts
                times[j] = t
                c_set()
                c_step(t, Ts)
                c_get()
                buf[j] = values
                p_set()
                p_step(t, Ts)
                t_step(t, Ts)
                p_get()
                t_get()
        self.k = k0 + n_steps
        result = np.empty((n_steps, 1 + len(self._cols))) if out is None else out
        result[:, 0] = times
        result[:, 1:] = buf[:, self._cols]
        return result

    def _run_native(self, n_steps, out):
        width = 1 + len(self._cols)
        result = out
        if (out is None or out.dtype != np.float64 or out.shape != (n_steps, width)
                or not out.flags.c_contiguous or not out.flags.writeable):
            result = np.empty((n_steps, width))
        done, fmu, call, status = _cosim.run(self._loop, n_steps, self.k, self.t0, self.Ts,
                                             result)
        if fmu >= 0:
            t = self.t0 + (self.k + done) * self.Ts
            io = self._ios[fmu]
            name = ("fmi2SetReal", "fmi2GetReal", "fmi2DoStep")[call]
            io.inst.check(status, name, t if call == 2 else None)
        self.k += n_steps
        if out is not None and result is not out:
            out[...] = result
            return out
        return result

    def final_row(self):
        """The row at the current time (no step): controller outputs of the last sample."""
        row = np.empty((1, 1 + len(self._cols)))
        row[0, 0] = self.t0 + self.k * self.Ts
        row[0, 1:] = self.values[self._cols]
        return row

    def get_state(self):
        """``fmi2GetFMUstate`` (``fmi3GetFMUState``) of each FMU, with the master's own
        exchange state."""
        states = {n: self.inst[n].call_raw(self._state_call("get")) for n in FMU_NAMES}
        return {"fmus": states, "k": self.k, "values": self.values.copy()}

    def set_state(self, state):
        """Restore a state returned by :meth:`get_state`."""
        for n in FMU_NAMES:
            self.inst[n].call_raw(self._state_call("set"), state["fmus"][n])
        self.k = state["k"]
        self.values[:] = state["values"]
        if self.coupling == "jacobi":
            self.io_c.set()
            self.io_p.set()

    def free_state(self, state):
        """Release the FMU states of :meth:`get_state`."""
        for n in FMU_NAMES:
            self.inst[n].call_raw(self._state_call("free"), state["fmus"][n])

    def _state_call(self, verb):
        """fmpy's name of the FMU-state function ``verb`` (its case differs in FMI 3.0)."""
        return f"{verb}FMUState" if self.fmi == 3 else f"{verb}FMUstate"

    def reset(self):
        """``fmi2Reset`` every FMU, then initialise again with the same parameters."""
        for n in FMU_NAMES:
            self.inst[n].call_raw("reset")
        self.initialize()


@contextmanager
def _watch_signals():
    """Note SIGINT and SIGTERM before their handler runs (main thread only).

    The handler's KeyboardInterrupt is raised in whatever Python code runs when the signal
    arrives, often inside an FMU's callback, where pythonfmu turns it into an fmi2Fatal or
    fmi2Discard status (sometimes with no message at all). A failing status seen after such
    a signal is then reported as the interrupt it is.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}

    def noting(signum, frame):
        _SIGNALS_SEEN.append(signum)
        handler = previous.get(signum)
        if callable(handler):
            return handler(signum, frame)
        raise KeyboardInterrupt

    for signum in (signal.SIGINT, signal.SIGTERM):
        handler = signal.getsignal(signum)
        if signum == signal.SIGTERM and not callable(handler):
            continue  # SIGTERM keeps its default (it ends the process) unless handled
        previous[signum] = handler
        signal.signal(signum, noting)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        _SIGNALS_SEEN.clear()


def co_simulate(config=None, fmu_dir="dist", coupling="gauss-seidel", record=None, fmus=None,
                stream=None, block=10000, native=None, fmi=2):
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
    stream : str or Path, optional
        Write the rows to this CSV file block by block instead of keeping them: memory stays
        flat whatever the run's length (``data`` of the result is then None).
    block : int
        Rows per block when streaming.
    native : bool, optional
        The compiled loop (True), the ctypes loop (False) or the compiled one where it was
        built (None): see :class:`CoupledSystem`.
    fmi : {2, 3}
        Run the FMI 2.0 FMUs of ``fmu_dir`` or their FMI 3.0 variants in ``fmu_dir/fmi3/``.

    Returns
    -------
    RunResult
        ``data`` is a structured array with ``time`` first and the recorded variables.
    """
    with _watch_signals():
        return _co_simulate(config, fmu_dir, coupling, record, fmus, stream, block, native,
                            fmi)


def _co_simulate(config, fmu_dir, coupling, record, fmus, stream, block, native, fmi=2):
    start = _time.perf_counter()
    if stream is None:  # refused up front, not a MemoryError after the FMUs are loaded
        (SimulationConfig() if config is None else config).check_memory(
            1 + (len(RESULT_FIELDS) - 1 if record is None else len(record)))
    with CoupledSystem(config, fmu_dir, coupling, record, fmus, native, fmi) as system:
        names = ["time", *system.record]
        n = system.config.n_steps
        if stream is not None:
            from ..results import CsvStream

            with CsvStream(stream, names) as sink:
                buf = np.empty((block, len(names)))
                done = 0
                while done < n:
                    m = min(block, n - done)
                    sink.write(system.run(m, out=buf[:m]))
                    done += m
                sink.write(system.final_row())
            return RunResult(system.config, None, _time.perf_counter() - start)
        rows = np.vstack([system.run(n), system.final_row()])
    wall = _time.perf_counter() - start
    data = np.ascontiguousarray(rows).view(result_dtype(names)).ravel()
    return RunResult(system.config, data, wall)
