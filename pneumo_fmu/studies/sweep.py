"""Parameter sweeps of the co-simulation on Dask: ``pneumo-fmu sweep`` and ``sweep-report``.

A sweep is described by a TOML spec (grid and/or seeded Monte Carlo over any parameter, see
:mod:`pneumo_fmu.studies.sweep_spec` and :func:`~pneumo_fmu.studies.sweep_spec.load_spec`);
each case is one independent co-simulation of the three FMUs (:func:`run_case`, in
:mod:`.sweep_run`).
:func:`run_sweep` builds the FMUs once on the client, starts a
:class:`distributed.LocalCluster` sized to the machine (worker processes with one thread
each: pythonfmu runs every FMU of a process in that process's interpreter) or connects to an
existing scheduler, and writes the rows as they arrive into a Parquet dataset
(:mod:`pneumo_fmu.studies.sweep_store`). Each case is identified by a hash of its inputs, so
``resume=True`` runs exactly the cases that have no row yet. A case that fails (invalid
parameters, an FMU error, a diverging run, a worker that died running it) becomes a row with
its error message; it never stops the sweep.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import logging
import math
import os
import sys
import time
import uuid
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path

from ..engines.master.errors import signals_held
from .sweep_run import (
    FmuBundle,
    _now,
    _one_line,
    _run_on_worker,
    failed_row,
    is_infrastructure_failure,
    run_case,
)
from .sweep_spec import (
    Case,
    SweepSpec,
    case_config,
    expand_cases,
    load_spec,
    parse_spec,
)
from .sweep_store import (
    INFRASTRUCTURE,
    METRIC_COLUMNS,
    TIMING_COLUMNS,
    ResultStore,
    read_results,
    row_schema,
)

__all__ = [
    "Case",
    "SweepSpec",
    "SweepSummary",
    "FmuBundle",
    "Progress",
    "load_spec",
    "parse_spec",
    "expand_cases",
    "case_config",
    "run_case",
    "failed_row",
    "is_infrastructure_failure",
    "run_sweep",
    "read_results",
    "machine_workers",
    "add_sweep_commands",
    "cmd_sweep",
    "cmd_sweep_report",
    "TIMING_COLUMNS",
]

#: Metrics that must be finite for a run to count as converged (``reaching_time_s`` is NaN
#: by definition when the position never settles).

def machine_workers():
    """Number of CPU cores this process may use (the default number of workers)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


class Progress:
    """A one-line progress bar: cases done, failed and remaining, rate and ETA.

    Parameters
    ----------
    total : int
        Cases of the sweep.
    done : int
        Cases already finished before this run (a resume).
    label : str
    stream : file, optional
        Default: ``sys.stderr``. On a terminal the line is redrawn in place; otherwise a line
        is printed at most every ``interval`` seconds and at the end.
    enabled : bool
    interval : float
        [s], for a non-terminal stream.
    """

    def __init__(self, total, done=0, label="sweep", stream=None, enabled=True, interval=30.0):
        self.total, self.done, self.failed = total, done, 0
        self.ran = 0
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.tty = enabled and hasattr(self.stream, "isatty") and self.stream.isatty()
        self.interval = interval
        self._start = time.monotonic()
        self._last = -math.inf

    def line(self):
        """The current progress line."""
        width = 24
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * int(round(width * frac))
        elapsed = time.monotonic() - self._start
        rate = self.ran / elapsed if elapsed > 0 else 0.0
        remaining = self.total - self.done
        eta = f"{remaining / rate:,.0f} s" if rate > 0 else "?"
        return (f"{self.label} [{bar:<{width}s}] {self.done}/{self.total} done "
                f"({self.failed} failed), {remaining} remaining, {rate:.2f} cases/s, ETA {eta}")

    def update(self, ok):
        """Count one finished case (``ok`` false: it failed) and redraw."""
        self.done += 1
        self.ran += 1
        self.failed += 0 if ok else 1
        self._draw()

    def _draw(self, final=False):
        if not self.enabled:
            return
        now = time.monotonic()
        if self.tty:
            self.stream.write("\r" + self.line() + ("\n" if final else ""))
            self.stream.flush()
        elif final or now - self._last >= self.interval:
            self._last = now
            print(self.line(), file=self.stream, flush=True)

    def start(self):
        """Draw the initial line."""
        self._draw()

    def close(self):
        """Draw the final line."""
        self._draw(final=True)


@dataclass
class SweepSummary:
    """What a call of :func:`run_sweep` did.

    Parameters
    ----------
    name : str
    out : Path
        Results folder.
    cases : int
        Cases of the spec (after invalid ones are skipped).
    previous : int
        Cases that already had a row (resume).
    ran, ok, failed, infrastructure : int
        Cases run by this call, of which ok, failed (a result of the case) and failed for
        infrastructure reasons (not a result: a worker, the loader, the disk; ``--resume``
        runs them again).
    skipped : int
        Invalid cases skipped (``invalid = "skip"``).
    duplicates : int
        Cases dropped as repeats of an earlier case.
    workers : int
        Workers of the cluster at the start.
    wall_time : float
        Wall time of the sweep proper, from the first submission to the last row [s].
    total_time : float
        Wall time of the call, FMU build and cluster start included [s].
    """

    name: str
    out: Path
    cases: int
    previous: int = 0
    ran: int = 0
    ok: int = 0
    failed: int = 0
    infrastructure: int = 0
    skipped: int = 0
    duplicates: int = 0
    workers: int = 0
    wall_time: float = 0.0
    total_time: float = 0.0

    @property
    def cases_per_s(self):
        """Cases run per second of :attr:`wall_time` [1/s]."""
        return self.ran / self.wall_time if self.wall_time > 0 else math.nan


def local_cluster(n_workers):
    """The :class:`distributed.LocalCluster` a sweep starts.

    ``n_workers`` processes with one thread each (pythonfmu runs all the FMUs of a process
    in its one interpreter). The workers' statistical profiler, which samples every thread's
    stack every 10 ms, is off: with one CPU-bound task per worker it cost about a third of
    the case time (measured); the nannies hand this configuration to the workers.
    """
    import dask
    from distributed import LocalCluster

    with dask.config.set({"distributed.worker.profile.enabled": False}):
        return LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                            dashboard_address=":0", silence_logs=logging.ERROR)


def _connect(stack, scheduler, n_workers):
    """A Client on the given scheduler or on a new LocalCluster; closed by ``stack``."""
    from distributed import Client

    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, ValueError) as exc:
            raise OSError(f"cannot connect to the Dask scheduler at {scheduler}: "
                          f"{_one_line(exc)}") from None
        stack.callback(client.close)
        if n_workers:
            client.wait_for_workers(n_workers, timeout=120)
        return client
    # held while it starts: a LocalCluster interrupted then leaves its nanny tasks and its
    # atexit hook with a half-made cluster (five tracebacks after "terminated")
    with signals_held():  # made whole, then closed like any other, or not at all
        cluster = local_cluster(n_workers or machine_workers())
        stack.callback(cluster.close)
    client = Client(cluster)
    stack.callback(client.close)
    if importlib.util.find_spec("bokeh") is not None:  # the dashboard needs bokeh
        print(f"Dask dashboard: {client.dashboard_link}", file=sys.stderr)
    return client


def run_sweep(spec, out, *, resume=False, scheduler=None, n_workers=None, fmu_dir="dist",
              csv=False, client=None, ship_fmus=None, max_cases=None, progress=True,
              on_row=None, flush_every=20, flush_seconds=10.0):
    """Run a sweep on Dask and write its rows into ``out`` as they arrive.

    Parameters
    ----------
    spec : SweepSpec, str or Path
        The spec, or its TOML file.
    out : str or Path
        Results folder (see :mod:`pneumo_fmu.studies.sweep_store`).
    resume : bool
        Continue the sweep whose rows are in ``out``: run only the cases without a row.
        Without it, a folder that already holds results is refused (FileExistsError).
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:8786``). Default: a new
        :class:`distributed.LocalCluster` of ``n_workers`` processes, 1 thread each.
    n_workers : int, optional
        Workers of the local cluster (default: :func:`machine_workers`); with
        ``scheduler``, wait until that many workers are connected.
    fmu_dir : str or Path
        Where the FMUs are built on the client (only if missing or out of date). Their
        content hashes are recorded in ``out/_sweep.json``; a resume with FMUs built from
        other sources is refused (ValueError), so a table never mixes two builds.
    csv : bool
        Also keep ``<out>.csv`` (beside the folder) up to date.
    client : distributed.Client, optional
        Use this client (and its cluster) as is; it is not closed.
    ship_fmus : bool, optional
        Send the FMUs to the workers as bytes (each machine keeps one copy in its temporary
        folder) instead of passing ``fmu_dir``. Default: only with ``scheduler``, whose
        workers may not see the client's disk.
    max_cases : int, optional
        Run only the first ``max_cases`` cases of the expansion.
    progress : bool
        Show the progress bar on stderr.
    on_row : callable, optional
        ``on_row(row)`` after each row is stored (a hook: raising KeyboardInterrupt there
        interrupts the sweep as Ctrl-C would).
    flush_every : int
        Write a Parquet part every this many rows ...
    flush_seconds : float
        ... or every this many seconds [s].

    Returns
    -------
    SweepSummary

    Raises
    ------
    ValueError, OSError
        Bad spec (every case invalid and skipped, too), unwritable or already used ``out``,
        unreachable scheduler.
    RuntimeError
        If the cluster is lost (the rows already received are kept; resume later).
    KeyboardInterrupt
        Re-raised after the received rows are written.
    """
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    t_call = time.perf_counter()
    spec = spec if isinstance(spec, SweepSpec) else load_spec(spec)

    def checking(done, total):
        print(f"sweep {spec.name}: checking the cases, {done} of {total}", file=sys.stderr,
              flush=True)

    expansion = expand_cases(spec, report=checking if progress else None)
    if not expansion.cases:  # every case skipped as invalid: a sweep of nothing is an error
        where = f"{spec.source}: " if spec.source else ""
        raise ValueError(f"{where}every one of the {len(expansion.skipped)} cases is invalid "
                         f"and skipped (invalid = \"skip\"), first: {expansion.skipped[0][1]}; "
                         "nothing to run")
    cases = expansion.cases if max_cases is None else expansion.cases[:max_cases]
    out = Path(out)
    from ..fmi.build import build_all, bundled_hash

    paths = build_all(fmu_dir, only_if_needed=True)  # once, on the client
    meta = {
        "name": spec.name, "source": spec.source, "spec": spec.as_dict(),
        "cases": len(cases), "skipped": len(expansion.skipped),
        "swept": spec.swept, "inputs": [k for k, _ in spec.input_keys()],
        "started_at": _now(), "fmus": {n: bundled_hash(p) for n, p in paths.items()},
    }
    summary = SweepSummary(spec.name, out, len(cases), skipped=len(expansion.skipped),
                           duplicates=expansion.duplicates)
    store = ResultStore(out, row_schema(spec.input_keys()), csv=csv, flush_every=flush_every,
                        flush_seconds=flush_seconds)
    done = store.open(meta, resume=resume)
    with ExitStack() as stack:
        stack.callback(store.close)
        todo = [c for c in cases if c.case_id not in done]
        summary.previous = len(cases) - len(todo)
        if not todo:
            if csv:
                store.write_csv()
            summary.total_time = time.perf_counter() - t_call
            return summary
        if client is None:
            client = _connect(stack, scheduler, n_workers)
        summary.workers = len(client.nthreads())
        if ship_fmus is None:
            ship_fmus = scheduler is not None
        if ship_fmus:
            fmus = client.scatter(FmuBundle.from_dir(fmu_dir), broadcast=True, hash=False)
        else:
            fmus = str(Path(fmu_dir).resolve())
        bar = Progress(len(cases), summary.previous, label=f"sweep {spec.name}",
                       enabled=progress)
        bar.start()
        stack.callback(bar.close)
        token = uuid.uuid4().hex[:8]
        t0 = time.perf_counter()
        futures = {}
        for case in todo:
            fut = client.submit(_run_on_worker, case, fmus, key=f"case-{case.case_id}-{token}",
                                pure=False)
            futures[fut.key] = (fut, case)
        stack.callback(lambda: client.cancel([f for f, _ in futures.values()]))
        stack.callback(store.flush)  # first thing on the way out, before any teardown
        for fut in as_completed([f for f, _ in futures.values()]):
            case = futures.pop(fut.key)[1]  # what is left in futures is cancelled on exit
            try:
                row = fut.result()
            except KilledWorker as exc:  # the case kept killing its worker (e.g. a crash)
                row = failed_row(case, f"worker died running this case: {_one_line(exc)}",
                                 INFRASTRUCTURE)
            except Exception as exc:
                raise RuntimeError(
                    f"a Dask task failed or the cluster was lost ({_one_line(exc)}); the "
                    f"{store.rows_written} rows received are kept in {out}: run again with "
                    f"--resume"
                ) from None
            fut.release()
            store.add(row)
            ok = row["status"] == "ok"
            summary.ran += 1
            summary.ok += ok
            summary.failed += row["status"] == "failed"
            summary.infrastructure += row["status"] == INFRASTRUCTURE
            bar.update(ok)
            if on_row is not None:
                on_row(row)
        summary.wall_time = time.perf_counter() - t0
    summary.total_time = time.perf_counter() - t_call
    return summary


# ----------------------------------------------------------------------------- CLI


def _positive(convert, what):
    """An argparse type: ``convert(text)`` if it is finite and above 0, else an error
    naming ``what`` and the text."""

    def parse(text):
        try:
            x = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if not (x > 0 and x != math.inf):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return x

    return parse


_positive_int = _positive(int, "a positive integer")
_positive_float = _positive(float, "a positive number")


def _metric_bound(text):
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or name not in METRIC_COLUMNS:
        raise argparse.ArgumentTypeError(
            f"expected METRIC=MAX with METRIC one of {', '.join(METRIC_COLUMNS)}, got {text!r}"
        )
    return name, _positive_float(value)


def _per_column(text):
    from .sweep_classes import parse_per

    try:
        return parse_per(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_sweep_commands(subparsers):
    """Register ``sweep`` and ``sweep-report`` on the CLI's subparsers.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        From ``parser.add_subparsers(...)``; each command's handler is set as ``func``
        (``func(args) -> exit status``).
    """
    from .sweep_classes import DEFAULT_BINS, MAX_CATEGORIES

    sw = subparsers.add_parser(
        "sweep", help="run a parameter sweep of the co-simulation on Dask",
        description="Run every case of a TOML sweep spec through the FMUs on a Dask cluster "
        "(default: a local cluster with one worker process per core) and write one row per "
        "case (inputs, metrics or error) as Parquet while the results arrive. Exit status 3 "
        "when cases failed for infrastructure reasons (run again with --resume).")
    sw.add_argument("spec", metavar="SPEC", help="sweep spec (TOML), or example:NAME for a "
                    "spec shipped with the package (pneumo-fmu examples DIR copies them)")
    sw.add_argument("--out", default=None, metavar="RESULTS",
                    help="results folder (default: results/sweep-<name of the sweep>)")
    sw.add_argument("--csv", action="store_true",
                    help="also write the rows as CSV, RESULTS.csv beside the folder")
    sw.add_argument("--resume", action="store_true",
                    help="continue the sweep in RESULTS: run only the cases without a row")
    sw.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="address of an existing Dask scheduler (default: start a local "
                    "cluster); the FMUs are sent to its workers")
    sw.add_argument("--workers", type=_positive_int, default=None, metavar="N",
                    help="workers of the local cluster (default: one per core); with "
                    "--scheduler, wait for N workers")
    sw.add_argument("--fmu-dir", default="dist", metavar="DIR",
                    help="folder of the FMUs, built there when missing or out of date "
                    "(default: dist)")
    sw.add_argument("--no-progress", action="store_true", help="do not show the progress bar")
    sw.set_defaults(func=cmd_sweep)

    rep = subparsers.add_parser(
        "sweep-report", help="summarise sweep results: fraction within bounds, plots",
        description="Print the fraction of cases within bounds per law and draw the "
        "robustness map and histograms. Exit status 3 when cases have no result (they "
        "failed for infrastructure reasons).")
    rep.add_argument("results", metavar="RESULTS",
                     help="results folder of a sweep (or a .parquet or .csv file)")
    rep.add_argument("--bound-mm", type=_positive_float, default=None, metavar="X",
                     help="bound on the max position error [mm] (default: 3, the paper's)")
    rep.add_argument("--bound", type=_metric_bound, action="append", default=None,
                     metavar="METRIC=MAX", help="an upper bound on a metric, added to or "
                     "replacing the default ones, e.g. max_pressure_error_bar=0.06 "
                     "(repeatable); the defaults: on the bench plant the whole objective "
                     "(3 mm, 0.06 bar and the valve activity of u_P and u_N at one tenth of "
                     "the twisting law's), on the others 3 mm")
    rep.add_argument("--plot", default=None, metavar="DIR", help="draw the figures into DIR")
    rep.add_argument("--band", action="store_true", help="also print the predictive band: "
                     "the 5, 50 and 95 %% values of the paper's figures per law (and preset, when "
                     "several) and where the "
                     "paper's experimental figure falls (with --plot: band.png)")
    rep.add_argument("--per", type=_per_column, action="append", default=None,
                     metavar="COLUMN[:N]", help="also print the fractions (every bound and "
                     "each alone) per class of an input column (repeatable): per value of a "
                     f"string column or of an integer column of at most {MAX_CATEGORIES} "
                     "values, else per N equal bins between its smallest and largest value "
                     f"(default N = {DEFAULT_BINS}), e.g. --per bench_effects.friction_model "
                     "--per drift.p_s:3")
    rep.add_argument("--json", action="store_true", help="print the summary as JSON")
    rep.set_defaults(func=cmd_sweep_report)


def cmd_sweep(args):
    """Handler of ``pneumo-fmu sweep``; returns the exit status (0 once the sweep is done)."""
    from ..extras import require

    require("sweep", "sweep")
    from .examples import resolve_spec
    from .sweep_report import format_summary, summarize

    spec = load_spec(resolve_spec(args.spec))
    out = Path(args.out) if args.out else Path("results") / f"sweep-{spec.name}"
    summary = run_sweep(spec, out, resume=args.resume, scheduler=args.scheduler,
                        n_workers=args.workers, fmu_dir=args.fmu_dir, csv=args.csv,
                        progress=not args.no_progress)
    extra = []
    if summary.skipped:
        extra.append(f"{summary.skipped} invalid skipped")
    if summary.duplicates:
        extra.append(f"{summary.duplicates} duplicates dropped")
    print(f"sweep {spec.name}: {summary.cases} cases ({', '.join(extra) or 'none skipped'}); "
          f"{summary.previous} already done, {summary.ran} run now: {summary.ok} ok, "
          f"{summary.failed} failed"
          + (f", {summary.infrastructure} not run (infrastructure)"
             if summary.infrastructure else ""))
    if summary.ran:
        print(f"  {summary.workers} workers, {summary.wall_time:.1f} s "
              f"({summary.cases_per_s:.2f} cases/s; {summary.total_time:.1f} s with the "
              f"build and the cluster start)")
    csv_path = out.with_name(out.name + ".csv")
    print(f"  results in {out}/" + (f" and {csv_path}" if args.csv else ""))
    table = read_results(out)
    if len(table):
        print(format_summary(summarize(table)))
    return _infrastructure_status(table, out)


#: Exit status of ``sweep`` and ``sweep-report`` when cases failed for infrastructure reasons.
EXIT_INFRASTRUCTURE = 3


def _infrastructure_status(table, out):
    """Exit status: :data:`EXIT_INFRASTRUCTURE` (with a message) if cases did not run."""
    n = int((table["status"] == INFRASTRUCTURE).sum()) if len(table) else 0
    if not n:
        return 0
    print(f"pneumo-fmu: {n} case(s) failed for infrastructure reasons (a worker, the loader or "
          f"the disk), not counted above: run `pneumo-fmu sweep SPEC --out {out} --resume` "
          "to run them again", file=sys.stderr)
    return EXIT_INFRASTRUCTURE


def cmd_sweep_report(args):
    """Handler of ``pneumo-fmu sweep-report``; returns the exit status."""
    from ..extras import require

    require("sweep", "sweep-report")
    from .sweep_classes import format_per, summarize_per
    from .sweep_report import (
        band,
        format_band,
        format_summary,
        plot_band,
        plot_report,
        summarize,
    )

    changes = {} if args.bound_mm is None else {"max_pos_error_mm": args.bound_mm}
    changes.update(dict(args.bound or []))
    table = read_results(args.results)
    try:
        groups = summarize(table, changes=changes)
        per = {column: summarize_per(table, column, bins, changes=changes)
               for column, bins in (args.per or [])}
    except ValueError as exc:  # no row, a bound or a class on a column the results lack
        raise ValueError(f"{args.results}: {exc}") from None
    rows = band(table) if args.band else None
    if args.json:
        out = {"summary": groups} if rows is not None or per else groups
        if per:
            out["per"] = per
        if rows is not None:
            out["band"] = rows
        print(json.dumps(out, indent=2, allow_nan=False, default=str))
    else:
        print(f"{args.results}: {len(table)} cases")
        print(format_summary(groups))
        for classes in per.values():
            print(format_per(classes))
        if rows is not None:
            print(format_band(rows))
    if args.plot:
        require("plot", "sweep-report --plot")  # after the summary, which needs no figure
        files = plot_report(table, args.plot, groups[0]["bounds"] if groups else None)
        if rows is not None:
            files.append(plot_band(table, args.plot))
        if not args.json:
            print("  figures: " + ", ".join(str(f) for f in files))
    return _infrastructure_status(table, args.results)
