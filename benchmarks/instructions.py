"""Instructions per step, which a load on the machine does not change:
``python benchmarks/instructions.py FMU_DIR [FMU_DIR ...]``.

Runs, under ``valgrind --tool=callgrind`` (one BLAS thread, so that no idle BLAS thread spins
into the count), a process that makes one warm-up run and then 1, or 3, whole runs of the 8 s
tracking case: the reference engine, then ``co_simulate`` on each FMU folder. The difference
of the two counts over the 2 extra runs and their 8000 steps is the cost of one step of a
whole call (the fixed cost of the call shared out); the ratio to the reference engine's is
the instruction count's counterpart of the benchmark's wall-time ratio. Needs valgrind; takes
about half a minute per process.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from pneumo_fmu.model.config import SimulationConfig

CHILD = r"""
import sys
from pneumo_fmu.engines.master import co_simulate
from pneumo_fmu.engines.monolithic import simulate_reference
from pneumo_fmu.model.config import SimulationConfig
config = SimulationConfig()
fmu_dir, runs = sys.argv[1], int(sys.argv[2])
run = (lambda: simulate_reference(config)) if fmu_dir == "-" else (
    lambda: co_simulate(config, fmu_dir))
for _ in range(1 + runs):  # the first one loads and warms the caches
    run()
"""


def instructions(fmu_dir, runs, tmp):
    out = Path(tmp) / f"callgrind.{os.getpid()}.{runs}"
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    done = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                           sys.executable, "-c", CHILD, str(fmu_dir), str(runs)],
                          capture_output=True, text=True, env=env, check=True)
    return int(re.search(r"Collected : (\d+)", done.stderr).group(1))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("fmu_dirs", nargs="+")
    args = parser.parse_args(argv)
    n = SimulationConfig().n_steps
    per_step = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in ["reference", *args.fmu_dirs]:
            target = "-" if name == "reference" else name
            per_step[name] = (instructions(target, 3, tmp) - instructions(target, 1, tmp)) / (
                2 * n)
    ref = per_step["reference"]
    print(f"instructions per step of a whole 8 s call (callgrind, {n} steps):")
    for name, count in per_step.items():
        print(f"  {name:<40}{count:10.0f}  / reference {count / ref:5.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
