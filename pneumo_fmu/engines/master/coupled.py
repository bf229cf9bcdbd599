"""The three FMUs coupled: :class:`CoupledSystem` (instantiated, initialised, wired and
stepped) and :func:`co_simulate` (one run from t = 0 to the stop time)."""

from __future__ import annotations

import ctypes
import time as _time
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from ...fmi.interface import CONNECTIONS, FMI3_DIR, FMU_NAMES, TABLES, start_values
from ...model.config import RESULT_FIELDS, RunResult, SimulationConfig, result_dtype
from ..couplings import COUPLINGS
from .errors import CoSimulationError, _watch_signals
from .instance import FmuInstance

try:  # the compiled loop (optional: built with the package; ctypes otherwise)
    from .. import _cosim
except ImportError:  # pragma: no cover - depends on the platform
    _cosim = None

__all__ = ["COUPLINGS", "CoupledSystem", "co_simulate", "native_loop_available"]

#: FMI versions the master runs.
FMI_VERSIONS = (2, 3)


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
            from ...results import CsvStream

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
