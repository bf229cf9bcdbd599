"""Plant FMU step time under several Pythons: ``python benchmarks/plant_step.py``.

Each interpreter (it needs fmpy and numpy; by default the venvs that tests/fmi/test_pythons.py
keeps under the temporary folder, one per CPython 3.10-3.13) loads ``PneumaticPlant.fmu``
with fmpy and times ``fmi2DoStep`` over 8000 steps of 1 ms with the valves driven by a
square wave, three times; the median per step is printed with whether the FMU loaded its
compiled core. The FMU is the same file for every interpreter.
"""

from __future__ import annotations

import argparse
import glob
import json
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = r'''
import json, statistics, sys, time
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
fmu = sys.argv[1]
unzipdir = extract(fmu)
md = read_model_description(unzipdir)
vr = {v.name: v.valueReference for v in md.modelVariables}
slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="plant")
slave.instantiate()
per_step = []
for run in range(3):
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    n, h = 8000, 1e-3
    start = time.perf_counter()
    for k in range(n):
        u = 3.0 if (k // 50) % 2 else -3.0
        slave.setReal([vr["u_P"], vr["u_N"]], [u, -u])
        slave.doStep(k * h, h)
    per_step.append((time.perf_counter() - start) / n * 1e6)
    slave.reset()
plants = [m for name, m in sys.modules.items() if name.endswith(".model.plant")]
print(json.dumps({"python": sys.version.split()[0], "us_per_step": statistics.median(per_step),
                  "compiled": [getattr(m, "_plantc", None) is not None for m in plants]}))
sys.stdout.flush()
import os
os._exit(0)  # pythonfmu 0.7.0's unload at exit is not clean: leave without it
'''


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--python", nargs="*", default=None, help="interpreters to measure "
                        "(default: the venvs of tests/fmi/test_pythons.py)")
    parser.add_argument("--fmu-dir", default=None, help="FMUs to use (default: build fresh)")
    args = parser.parse_args(argv)
    pythons = args.python or sorted(glob.glob(
        str(Path(tempfile.gettempdir()) / "pneumo-fmu-test-venvs" / "*" / "bin" / "python")))
    if not pythons:
        print("no interpreter: pass --python, or run tests/fmi/test_pythons.py first",
              file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        fmu_dir = Path(args.fmu_dir) if args.fmu_dir else Path(tmp) / "fmus"
        if not args.fmu_dir:
            from pneumo_fmu.fmi.build import build_fmu

            build_fmu("PneumaticPlant", fmu_dir)
        rows = []
        for python in pythons:
            out = subprocess.run([python, "-c", CHILD, str(fmu_dir / "PneumaticPlant.fmu")],
                                 capture_output=True, text=True, timeout=900)
            if out.returncode != 0:
                print(f"{python}: failed: {out.stderr.strip()[-500:]}", file=sys.stderr)
                continue
            rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    print("PneumaticPlant.fmu, fmi2DoStep of 1 ms, median of 3 x 8000 steps")
    print(f"{'Python':<10}{'us/step':>10}  compiled core")
    for r in rows:
        print(f"{r['python']:<10}{r['us_per_step']:>10.1f}  {all(r['compiled'])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
