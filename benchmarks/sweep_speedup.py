"""Speed-up of a sweep with the number of Dask workers, and the robustness result.

Runs the robustness example (``examples/robustness.toml``, 400 cases of the 8 s tracking
scenario) on a fresh :class:`distributed.LocalCluster` of 1 and then 2 worker processes,
prints the wall times, cases per second and the speed-up, checks that both runs give the
same rows, prints the fraction of cases within the paper's 3 mm per law, and writes it all
as JSON::

    PYTHONPATH=. python3 benchmarks/sweep_speedup.py                     # the full example
    PYTHONPATH=. python3 benchmarks/sweep_speedup.py --cases 40 --stop-time 2   # quicker

The sweep's wall time runs from the first submission to the last row (cluster start and FMU
build excluded, the same for every worker count); the time with them is reported too.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _load():
    return os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3


def _display_path(path):
    """``path`` relative to the repository when inside it (no machine's paths in results)."""
    path = Path(path).resolve()
    try:
        return path.relative_to(ROOT).as_posix()
    except ValueError:
        return str(path)


def measure(spec, n_workers, out, fmu_dir, max_cases):
    """Run the sweep on a new LocalCluster of ``n_workers``; return its summary."""
    from distributed import Client

    from pneumo_fmu.studies.sweep import local_cluster, run_sweep

    t0 = time.perf_counter()
    cluster = local_cluster(n_workers)
    try:
        client = Client(cluster)
        try:
            client.wait_for_workers(n_workers)
            start = time.perf_counter() - t0
            summary = run_sweep(spec, out, client=client, fmu_dir=fmu_dir,
                                max_cases=max_cases, progress=True)
        finally:
            client.close()
    finally:
        cluster.close()
    return summary, start


def main(argv=None):
    """Run the benchmark; returns the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", default=str(ROOT / "examples" / "robustness.toml"))
    parser.add_argument("--cases", type=int, default=None, metavar="N",
                        help="run only the first N cases of the spec (default: all)")
    parser.add_argument("--stop-time", type=float, default=None, metavar="S",
                        help="override the spec's stop time [s]")
    parser.add_argument("--workers", default="1,2", help="worker counts (default: 1,2)")
    parser.add_argument("--json", default=str(ROOT / "results" / "sweep_speedup.json"),
                        metavar="PATH", help="where to write the figures")
    parser.add_argument("--keep", default=None, metavar="DIR",
                        help="keep the results of each run in DIR/workers-N")
    args = parser.parse_args(argv)

    from pneumo_fmu.fmi.build import build_all
    from pneumo_fmu.studies.sweep import TIMING_COLUMNS, expand_cases, load_spec, read_results
    from pneumo_fmu.studies.sweep_report import format_summary, summarize

    spec = load_spec(args.spec)
    if args.stop_time is not None:
        spec = dataclasses.replace(spec, fixed={**spec.fixed, "stop_time": args.stop_time})
    n_cases = len(expand_cases(spec).cases)
    if args.cases:
        n_cases = min(n_cases, args.cases)
    counts = [int(x) for x in args.workers.split(",")]
    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="sweep-bench-"))
    fmu_dir = work / "fmus"
    build_all(fmu_dir, only_if_needed=True)
    load_before = _load()
    print(f"{spec.name}: {n_cases} cases, stop time {spec.fixed.get('stop_time', 'default')} s; "
          f"{os.cpu_count()} CPUs, load average {load_before[0]:.2f}", flush=True)
    runs, tables = [], {}
    for n in counts:
        out = work / f"workers-{n}"
        summary, start = measure(spec, n, out, fmu_dir, args.cases)
        tables[n] = (read_results(out).drop(columns=list(TIMING_COLUMNS))
                     .sort_values("case_id").reset_index(drop=True))
        runs.append({"workers": n, "cases": summary.ran, "failed": summary.failed,
                     "wall_time_s": summary.wall_time, "cases_per_s": summary.cases_per_s,
                     "cluster_start_s": start, "total_time_s": summary.total_time})
        print(f"  {n} worker(s): {summary.ran} cases in {summary.wall_time:.1f} s, "
              f"{summary.cases_per_s:.3f} cases/s ({summary.failed} failed; cluster start "
              f"{start:.1f} s)", flush=True)
    base = runs[0]
    for r in runs:
        r["speedup"] = base["wall_time_s"] / r["wall_time_s"]
    for r in runs[1:]:
        print(f"  speed-up {r['workers']} vs {base['workers']} worker(s): {r['speedup']:.2f}")
    ref = tables[counts[0]]
    identical = all(t.equals(ref) for t in tables.values())
    print(f"  same rows with every worker count: {'yes' if identical else 'NO'}")
    groups = summarize(read_results(work / f"workers-{counts[-1]}"))
    print(format_summary(groups))
    load_after = _load()
    result = {
        "spec": _display_path(args.spec), "cases": n_cases,
        "stop_time": spec.fixed.get("stop_time"),
        "cpus": os.cpu_count(), "platform": platform.platform(),
        "python": sys.version.split()[0], "load_average_before": load_before,
        "load_average_after": load_after, "runs": runs, "identical_rows": identical,
        "robustness": groups,
    }
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(result, indent=2, default=str) + "\n")
    print(f"  written to {args.json}")
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main())
