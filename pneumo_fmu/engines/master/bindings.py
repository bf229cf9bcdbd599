"""The raw FMI exchange of one instance's values through a shared buffer, value references
built once (:class:`_IO`, :class:`_IO3`), over the library's functions called with the GIL
held."""

from __future__ import annotations

import ctypes

from .errors import CoSimulationError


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
