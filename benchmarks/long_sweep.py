"""Resources of one Dask worker over a long sweep: ``python benchmarks/long_sweep.py``.

Runs ``--cases`` (default 5,000) short cases (``--stop-time``, default 2 ms, each one a
co-simulation of the three FMUs with another position gain) on a LocalCluster of one worker,
and prints the worker's resident memory and number of memory mappings (``/proc/self/maps``)
after a warm-up of 50 cases and at the end, per case, with the cases that failed. Before the
FMUs were loaded once per process, each case added about 0.85 MiB and 18 mappings, and the
sweep died at about 3,600 cases (``vm.max_map_count``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from pneumo_fmu.studies.sweep_resources import long_sweep


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=5000)
    parser.add_argument("--stop-time", type=float, default=0.002)
    parser.add_argument("--json", default=None, help="also write the figures as JSON")
    args = parser.parse_args(argv)
    r = long_sweep(args.cases, args.stop_time)
    print(f"long sweep in one Dask worker: {r['cases']} cases of {args.stop_time * 1e3:g} ms "
          f"({r['ok']} ok, {r['failed']} failed, {r['infrastructure']} infrastructure) in "
          f"{r['wall_s']:.1f} s, {r['per_case_ms']:.1f} ms per case; worker RSS "
          f"{r['rss_before_MiB']:.1f} -> {r['rss_after_MiB']:.1f} MiB "
          f"({r['rss_per_case_KiB']:+.3f} KiB per case), mappings {r['maps_before']} -> "
          f"{r['maps_after']} ({r['maps_per_case']:+.4f} per case)")
    if args.json:
        Path(args.json).write_text(json.dumps(r, indent=2) + "\n")
    return 0 if r["failed"] == r["infrastructure"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
