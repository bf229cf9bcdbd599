"""What each compiled twin saves on a user's run: ``python benchmarks/compiled_twins.py``.

A compiled twin stays in the package only where it pays at least 1.25x on a run a user
makes. This script copies the package once per variant into a temporary folder, each copy
without one compiled twin (``fmi/_slavec``: the slaves' do_step, get_real and set_real;
``model/_plantc``: the realistic plant's integrator; ``model/_benchc``: the bench plant's),
builds its FMUs (an FMU bundles the compiled module only where the package has it), and
times the 8 s tracking run of the paper's twisting law, ``pneumo-fmu simulate``'s default:
through the FMU engine (Gauss-Seidel) and the reference engine, on the realistic and the
bench plant. Each timing is the second of two runs in one process (the run, not the load of
the FMUs nor the imports), as wall time and as the process's CPU time (the steadier figure
on a shared machine: the FMUs run in the master's process). The cases are interleaved over
``--rounds`` rounds and the median per case is printed with the ratio to the full package.
About five minutes on two cores for three rounds; ``--only "no _slavec"`` times that variant
and the full package only.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: variant -> the compiled module it lacks (None: the package as built)
VARIANTS = {"full": None, "no _slavec": "fmi/_slavec", "no _plantc": "model/_plantc",
            "no _benchc": "model/_benchc"}
#: (variant, engine, plant), in the order of a round
CASES = [
    ("full", "fmu", "realistic"), ("no _slavec", "fmu", "realistic"),
    ("no _plantc", "fmu", "realistic"),
    ("full", "fmu", "bench"), ("no _slavec", "fmu", "bench"), ("no _benchc", "fmu", "bench"),
    ("full", "reference", "realistic"), ("no _plantc", "reference", "realistic"),
    ("full", "reference", "bench"), ("no _benchc", "reference", "bench"),
]

CHILD = r'''
import sys, time
from pneumo_fmu.model.config import SimulationConfig
engine, plant, fmu_dir = sys.argv[1:4]
config = SimulationConfig(law="twisting", scenario="tracking", plant=plant, stop_time=8.0)
if engine == "fmu":
    from pneumo_fmu.engines.master import co_simulate
    run = lambda: co_simulate(config, fmu_dir=fmu_dir)
else:
    from pneumo_fmu.engines.monolithic import simulate_reference
    run = lambda: simulate_reference(config)
run()
wall, cpu = time.perf_counter(), time.process_time()
run()
print(time.perf_counter() - wall, time.process_time() - cpu)
'''


def _variant(tmp, name, missing):
    """A copy of the package and its slave scripts without the compiled module ``missing``."""
    root = tmp / name.replace(" ", "")
    shutil.copytree(ROOT / "pneumo_fmu", root / "pneumo_fmu",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(ROOT / "fmu_src", root / "fmu_src",
                    ignore=shutil.ignore_patterns("__pycache__"))
    if missing is not None:
        found = list((root / "pneumo_fmu").glob(f"{missing}.*.so"))
        if not found:
            sys.exit(f"{missing} is not built: python setup.py build_ext --inplace")
        for so in found:
            so.unlink()
    return root


def _python(root, *args):
    env = {"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"}
    out = subprocess.run([sys.executable, *args], env=env, capture_output=True, text=True,
                         cwd=root, check=False)
    if out.returncode:
        sys.exit(out.stderr)
    return out.stdout


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--only", choices=[v for v in VARIANTS if VARIANTS[v]],
                        help="time this variant and the full package only")
    args = parser.parse_args(argv)
    # the variant's cases, and the full package's on the same engine and plant
    chosen = {c[1:] for c in CASES if c[0] == args.only}
    cases = [c for c in CASES if args.only is None or c[0] in (args.only, "full")
             and c[1:] in chosen]
    variants = {v: m for v, m in VARIANTS.items() if any(c[0] == v for c in cases)}
    times = {case: [] for case in cases}
    with tempfile.TemporaryDirectory(prefix="pneumo_twins_") as tmp:
        roots = {name: _variant(Path(tmp), name, missing) for name, missing in variants.items()}
        for root in roots.values():
            _python(root, "-c", "from pneumo_fmu.fmi.build import build_all; "
                    "build_all('fmus', fmi='2')")
        for _ in range(args.rounds):
            for case in cases:
                variant, engine, plant = case
                root = roots[variant]
                out = _python(root, "-c", CHILD, engine, plant, str(root / "fmus"))
                times[case].append(tuple(float(v) for v in out.split()))
    print(f"8 s tracking, twisting; median of {args.rounds} interleaved runs; wall and CPU [s]")
    print(f"{'engine':<10} {'plant':<10} {'variant':<11} {'wall':>6} {'vs full':>7} "
          f"{'CPU':>6} {'vs full':>7}  wall runs")
    for case in cases:
        variant, engine, plant = case
        wall, cpu = (statistics.median(t[i] for t in times[case]) for i in (0, 1))
        full = times[("full", engine, plant)]
        full_wall, full_cpu = (statistics.median(t[i] for t in full) for i in (0, 1))
        runs = " ".join(f"{t[0]:.3f}" for t in times[case])
        print(f"{engine:<10} {plant:<10} {variant:<11} {wall:6.3f} {wall / full_wall:6.2f}x "
              f"{cpu:6.3f} {cpu / full_cpu:6.2f}x  {runs}")


if __name__ == "__main__":
    main()
