"""The floor of the FMU engine: ``python benchmarks/wrapper_floor.py [--steps 8000]``.

Builds, with pythonfmu's stock binary, a null FMU whose slave does nothing (``set_real``
returns, ``get_real`` returns a constant list, ``do_step`` returns True), instantiates it
three times with the value-reference counts of the real system (controller 10 inputs and
6 outputs, plant 2 and 10, trajectory 0 and 6) and drives the three through the master's
Gauss-Seidel loop: the compiled one (``pneumo_fmu.engines._cosim``) and the ctypes one.
The time per step is what eight FMI calls into pythonfmu FMUs cost with no slave work at
all: the least any engine built on these FMUs can add to the library's own work. Beside
it, in the same process and the same interleaved rounds, the reference engine's time per
step on the 8 s tracking run and the ratio a zero-overhead slave would give,
``(reference + floor) / reference``, and the project's FMUs through ``co_simulate`` with
what they cost above the reference and the floor (both whole calls, as the benchmark
counts them).
"""

from __future__ import annotations

import argparse
import ctypes
import hashlib
import json
import statistics
import sys
import tempfile
import textwrap
import time
import zipfile
from pathlib import Path

import numpy as np

from pneumo_fmu.engines import master
from pneumo_fmu.engines.master import FmuInstance, co_simulate, coupled
from pneumo_fmu.engines.monolithic import simulate_reference
from pneumo_fmu.fmi.build import build_all
from pneumo_fmu.model.config import SimulationConfig

NULL_SLAVE = textwrap.dedent('''
    from pythonfmu import Fmi2Causality, Fmi2Slave, Real


    class NullSlave(Fmi2Slave):
        """Ten Real inputs and ten Real outputs; does nothing."""

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            for i in range(10):
                setattr(self, f"in{i}", 0.0)
                setattr(self, f"out{i}", 0.0)
                self.register_variable(Real(f"in{i}", causality=Fmi2Causality.input))
                self.register_variable(Real(f"out{i}", causality=Fmi2Causality.output))
            self._values = [0.0] * 20

        def get_real(self, vrs):
            return self._values[:len(vrs)]

        def set_real(self, vrs, values):
            pass

        def do_step(self, current_time, step_size):
            return True
''')

#: (inputs, outputs) of the controller, the plant and the trajectory, as in CoupledSystem
COUNTS = {"ctrl": (10, 6), "plant": (2, 10), "traj": (0, 6)}


def build_null_fmu(out_dir):
    from pythonfmu.builder import FmuBuilder

    from pneumo_fmu.fmi.build import MANIFEST, normalize_zip

    script = Path(out_dir) / "NullSlave.py"
    script.write_text(NULL_SLAVE)
    fmu = Path(FmuBuilder.build_FMU(script, dest=out_dir))
    # the bundle manifest the master checks before it loads an FMU (file hashes)
    with zipfile.ZipFile(fmu) as z:
        files = {item.filename: hashlib.sha256(z.read(item.filename)).hexdigest()
                 for item in z.infolist() if not item.is_dir()
                 and item.filename != "modelDescription.xml"}
    normalize_zip(fmu, {MANIFEST: json.dumps({"slave_module": "NullSlave",
                                              "files": files}).encode()})
    return fmu


def _loop(fmu, n_steps, native):
    from fmpy.fmi2 import fmi2Real

    with FmuInstance(fmu, "null-ctrl") as c, FmuInstance(fmu, "null-plant") as p, \
            FmuInstance(fmu, "null-traj") as t:
        insts = {"ctrl": c, "plant": p, "traj": t}
        for inst in insts.values():
            inst.initialize({}, 0.0, None)
        buffer = (fmi2Real * 40)()
        ios = {}
        at = 0
        for key, (n_in, n_out) in COUNTS.items():
            ios[key] = insts[key].io([f"in{i}" for i in range(n_in)],
                                     [f"out{i}" for i in range(n_out)], buffer, 0, at)
            at += n_out
        record = np.empty((n_steps, 23))
        start = time.perf_counter()
        if native:
            loop = coupled._cosim.make((ios["ctrl"].native_spec(), ios["plant"].native_spec(),
                                        ios["traj"].native_spec()),
                                       ctypes.addressof(buffer), list(range(22)), False)
            coupled._cosim.run(loop, n_steps, 0, 0.0, 1e-3, record)
        else:
            io_c, io_p, io_t = ios["ctrl"], ios["plant"], ios["traj"]
            values = np.frombuffer(buffer, dtype=np.float64)
            for j in range(n_steps):
                tj = j * 1e-3
                io_c.set()
                io_c.do_step(tj, 1e-3)
                io_c.get()
                record[j, 1:] = values[:22]
                io_p.set()
                io_p.do_step(tj, 1e-3)
                io_t.do_step(tj, 1e-3)
                io_p.get()
                io_t.get()
        return (time.perf_counter() - start) / n_steps * 1e6


def _timed_per_step(fn, n_steps):
    start = time.perf_counter()
    fn()
    return (time.perf_counter() - start) / n_steps * 1e6


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=8000)
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args(argv)
    config = SimulationConfig()
    with tempfile.TemporaryDirectory() as tmp:
        fmu = build_null_fmu(tmp)
        # the whole call, as the benchmark counts it
        variants = {"reference": lambda: _timed_per_step(lambda: simulate_reference(config),
                                                         config.n_steps),
                    "null FMUs, ctypes loop": lambda: _loop(fmu, args.steps, False)}
        if master.native_loop_available():
            variants["null FMUs, compiled loop"] = lambda: _loop(fmu, args.steps, True)
        fmu_dir = Path(tmp) / "fmus"
        build_all(fmu_dir)
        # the project's FMUs: the whole co_simulate call, as the benchmark's ratio counts it
        variants["project FMUs, co_simulate"] = lambda: _timed_per_step(
            lambda: co_simulate(config, fmu_dir), config.n_steps)
        for fn in variants.values():
            fn()  # warm-up
        per_step = {name: [] for name in variants}
        for _ in range(args.runs):
            for name, fn in variants.items():
                per_step[name].append(fn())
    med = {name: statistics.median(v) for name, v in per_step.items()}
    print(f"median of {args.runs} interleaved rounds, us per step (8 FMI calls for the FMUs):")
    for name, value in med.items():
        print(f"  {name:<26}{value:8.2f}")
    floor = med.get("null FMUs, compiled loop", med["null FMUs, ctypes loop"])
    ref = med["reference"]
    print(f"a slave with no overhead at all: fmu / reference >= (reference + floor) / "
          f"reference = ({ref:.2f} + {floor:.2f}) / {ref:.2f} = {(ref + floor) / ref:.2f}")
    fmu_step = med["project FMUs, co_simulate"]
    print(f"the project's FMUs: fmu / reference = {fmu_step:.2f} / {ref:.2f} = "
          f"{fmu_step / ref:.2f}; above the reference and the floor: "
          f"{fmu_step - ref - floor:.2f} us per step (slave adapters, master, fixed cost)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
