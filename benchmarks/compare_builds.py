"""Two builds of the FMUs in one process: ``python benchmarks/compare_builds.py OLD NEW``.

``OLD`` and ``NEW`` are folders of FMUs (``pneumo-fmu build``), for instance those of an
earlier commit and of this one: each FMU bundles its own copy of the library under a name
unique to its content, so both load side by side and the master drives each. In ``--runs``
interleaved rounds (default 7), on the 8 s tracking run (or ``--stop-time``): the reference
engine, ``OLD``, ``NEW``, and ``NEW`` with its slaves' compiled methods switched off
(``pneumo_fmu.fmi._slavec``), each the whole ``co_simulate`` call; then the fixed cost of a
call (2-step runs) of each build. Prints the medians, the ratios to the reference engine and
whether the runs agree bit for bit.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time

import numpy as np

from pneumo_fmu.engines.master import co_simulate
from pneumo_fmu.engines.monolithic import simulate_reference
from pneumo_fmu.model.config import SimulationConfig


def _runtimes():
    """The slave runtimes bundled in the FMUs loaded so far, with their compiled module."""
    return [m for name, m in list(sys.modules.items())
            if name.endswith(".fmi.slave") and getattr(m, "_slavec", None) is not None]


def _timed(fn):
    start = time.perf_counter()
    out = fn()
    return time.perf_counter() - start, out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old")
    parser.add_argument("new")
    parser.add_argument("--runs", type=int, default=7)
    parser.add_argument("--stop-time", type=float, default=None)
    args = parser.parse_args(argv)
    config = SimulationConfig(stop_time=args.stop_time)
    setup = dataclasses.replace(config, stop_time=2 * config.Ts)
    co_simulate(config, args.old)
    before = {id(m) for m in _runtimes()}
    co_simulate(config, args.new)
    new_runtimes = [m for m in _runtimes() if id(m) not in before]
    saved = [m._slavec for m in new_runtimes]

    def compiled(on):
        for m, core in zip(new_runtimes, saved, strict=True):
            m._slavec = core if on else None

    variants = {"reference": (None, True), "old": (args.old, True), "new": (args.new, True),
                "new, Python slaves": (args.new, False)}
    walls = {name: [] for name in variants}
    data = {}
    try:
        for _ in range(args.runs):
            for name, (fmu_dir, on) in variants.items():
                if fmu_dir is None:
                    wall, _ = _timed(lambda: simulate_reference(config))
                else:
                    compiled(on)
                    co_simulate(setup, fmu_dir)  # a run's instances are made at its end
                    wall, result = _timed(lambda d=fmu_dir: co_simulate(config, d))
                    data[name] = result.data
                walls[name].append(wall)
        compiled(True)
        fixed = {}
        for name in ("reference", "old", "new"):
            fmu_dir = variants[name][0]
            fn = ((lambda: simulate_reference(setup)) if fmu_dir is None
                  else (lambda d=fmu_dir: co_simulate(setup, d)))
            fixed[name] = statistics.median(_timed(fn)[0] for _ in range(50))
    finally:
        compiled(True)
    n = config.n_steps
    ref = statistics.median(walls["reference"])
    print(f"median of {args.runs} interleaved rounds, {n} steps, whole calls:")
    for name, w in walls.items():
        m = statistics.median(w)
        print(f"  {name:<20}{m * 1e3:9.2f} ms{m / n * 1e6:8.2f} us/step  / reference "
              f"{m / ref:5.3f}")
    print("fixed cost of a call (2-step runs, median of 50): "
          + ", ".join(f"{name} {t * 1e3:.2f} ms" for name, t in fixed.items()))
    same = all(np.array_equal(data["new"][f], data[o][f])
               for o in ("old", "new, Python slaves") for f in data["new"].dtype.names)
    print(f"new, new with Python slaves and old bit for bit the same: {same}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
