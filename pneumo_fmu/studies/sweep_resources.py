"""Resources of one Dask worker over a long sweep (:func:`long_sweep`).

Before the FMUs were loaded once per process, each case added about 0.85 MiB and 18 memory
mappings to its worker, and a sweep died at about 3,600 cases (``vm.max_map_count``): this
module measures a worker's resident memory and mappings before and after a long sweep of
short cases. ``python benchmarks/long_sweep.py`` prints the 5,000-case figures; a test runs
400 cases.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

__all__ = ["long_sweep"]


def _worker_resources():
    """(RSS [MiB], mappings) of the calling process (run on the worker)."""
    with open("/proc/self/maps") as maps:
        n_maps = sum(1 for _ in maps)
    with open("/proc/self/status") as status:
        rss = next(int(line.split()[1]) / 1024 for line in status if line.startswith("VmRSS:"))
    return rss, n_maps


def _spec(n_cases, stop_time, name):
    from .sweep_spec import parse_spec

    return parse_spec({
        "sweep": {"name": name, "samples": n_cases, "seed": 7},
        "fixed": {"stop_time": stop_time},
        "random": {"gains.lambda": {"uniform": [15.0, 25.0]}},
    }, name=name)


def long_sweep(n_cases, stop_time=0.002, warmup=50, fmu_dir=None, out=None):
    """Run a long sweep of short cases in one Dask worker and measure the worker.

    Parameters
    ----------
    n_cases : int
        Cases of the measured sweep (each another position gain ``lambda``).
    stop_time : float
        Stop time of each case [s].
    warmup : int
        Cases run first, before the worker's resources are read.
    fmu_dir : str or Path, optional
        Folder of the FMUs (default: built into a temporary folder).
    out : str or Path, optional
        Folder of the measured sweep's results (default: a temporary folder).

    Returns
    -------
    dict
        ``cases``, ``ok``, ``failed``, ``infrastructure``, ``warm_up_ok``, ``wall_s`` [s],
        ``per_case_ms`` [ms], ``rss_before_MiB``, ``rss_after_MiB`` [MiB], ``maps_before``,
        ``maps_after``, ``rss_per_case_KiB`` [KiB] and ``maps_per_case``.
    """
    from distributed import Client

    from ..fmi.build import build_all
    from .sweep import local_cluster, run_sweep

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        fmu_dir = Path(fmu_dir) if fmu_dir else tmp / "fmus"
        build_all(fmu_dir, only_if_needed=True)
        cluster = local_cluster(1)
        try:
            client = Client(cluster)
            try:
                client.wait_for_workers(1)
                first = run_sweep(_spec(warmup, stop_time, "warm-up"), tmp / "warm-up",
                                  client=client, fmu_dir=fmu_dir, progress=False)
                (before,) = client.run(_worker_resources).values()
                start = time.perf_counter()
                summary = run_sweep(_spec(n_cases, stop_time, "long"), out or tmp / "long",
                                    client=client, fmu_dir=fmu_dir, progress=False)
                wall = time.perf_counter() - start
                (after,) = client.run(_worker_resources).values()
            finally:
                client.close()
        finally:
            cluster.close()
    return {
        "cases": summary.ran, "ok": summary.ok, "failed": summary.failed,
        "infrastructure": summary.infrastructure, "warm_up_ok": first.ok,
        "wall_s": wall, "per_case_ms": wall / max(summary.ran, 1) * 1e3,
        "rss_before_MiB": before[0], "rss_after_MiB": after[0],
        "maps_before": before[1], "maps_after": after[1],
        "rss_per_case_KiB": (after[0] - before[0]) * 1024 / max(summary.ran, 1),
        "maps_per_case": (after[1] - before[1]) / max(summary.ran, 1),
    }
