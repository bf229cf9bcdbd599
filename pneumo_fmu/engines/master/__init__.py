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

The master is one package, a module per concept: :mod:`.errors` (the error, the status names
and the interrupts), :mod:`.loading` (the per-process cache of loaded FMU files),
:mod:`.instance` (:class:`FmuInstance`, one FMU instance addressed by variable name),
:mod:`.bindings` (the raw exchange of an instance's values through a shared buffer) and
:mod:`.coupled` (:class:`CoupledSystem` and :func:`co_simulate`). This module re-exports
their public names.
"""

from .coupled import COUPLINGS, CoupledSystem, co_simulate, native_loop_available
from .errors import CoSimulationError
from .instance import FmuInstance
from .loading import loaded_fmus

__all__ = ["COUPLINGS", "CoSimulationError", "CoupledSystem", "FmuInstance", "co_simulate",
           "loaded_fmus", "native_loop_available"]
