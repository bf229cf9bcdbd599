"""Results of a sweep: a Parquet dataset written as results arrive.

Layout of a results folder, a Parquet dataset that ``pandas.read_parquet(RESULTS)`` or
``pyarrow.dataset.dataset(RESULTS)`` read as it is::

    RESULTS/
        _sweep.json                    the spec and the case count (rewritten on resume)
        part-000001-1a2b3c4d.parquet   rows, one file per flush, each written atomically
        .lock                          flock-ed by the sweep that writes (its pid)
    RESULTS.csv                        all rows so far (with ``csv=True``), beside the
                                       folder, rewritten atomically at each flush

A flush writes a temporary file and renames it into place, so a part is either complete or
absent: an interrupted sweep keeps every part it flushed, and the rows it had buffered are
flushed on the way out (``KeyboardInterrupt`` or any error). Only a hard kill loses the
buffer (at most ``flush_every`` rows or ``flush_seconds`` of results), which resume runs
again.
"""

from __future__ import annotations

import fcntl
import json
import os
import tempfile
import time
import uuid
from pathlib import Path

from ..model.metrics import METRIC_UNITS

__all__ = [
    "ID_COLUMNS",
    "STATUS_COLUMNS",
    "METRIC_COLUMNS",
    "TIMING_COLUMNS",
    "INFRASTRUCTURE",
    "row_schema",
    "ResultStore",
    "read_results",
    "results_case_ids",
]

#: Identity of a row.
ID_COLUMNS = ("case_id", "case_index")
#: ``status`` is ``"ok"``, ``"failed"`` (the case's result) or :data:`INFRASTRUCTURE`;
#: ``error`` is the failure's one-line message.
STATUS_COLUMNS = ("status", "error")
#: Status of a case that failed for infrastructure reasons (a worker, the loader, the disk):
#: not a result of the case; a resume runs it again, and its new row supersedes this one.
INFRASTRUCTURE = "infrastructure"
#: Columns every sweep's results have.
REQUIRED_COLUMNS = ("case_id", "status")
#: The metrics of docs/design.md (:data:`pneumo_fmu.model.metrics.METRIC_UNITS`), one column each.
METRIC_COLUMNS = tuple(METRIC_UNITS)
#: Where and how long a case ran: they differ between runs of the same case.
TIMING_COLUMNS = ("wall_time_s", "worker", "finished_at")

_PART_GLOB = "part-*.parquet"
META_FILE = "_sweep.json"
LOCK_FILE = ".lock"


def row_schema(input_keys):
    """The Arrow schema of a sweep's rows.

    Parameters
    ----------
    input_keys : list of (str, str)
        ``(name, kind)`` of the input columns, kind ``"float"``, ``"int"`` or ``"str"``.

    Returns
    -------
    pyarrow.Schema
        ``case_id``, ``case_index``, the inputs, ``status``, ``error``, the metrics
        (float64, null where a metric does not apply or the case failed), and the timing
        columns ``wall_time_s`` [s], ``worker`` (host:pid) and ``finished_at`` (ISO 8601 UTC).
    """
    import pyarrow as pa

    types = {"float": pa.float64(), "int": pa.int64(), "str": pa.string(), "bool": pa.bool_()}
    cols = [("case_id", pa.string()), ("case_index", pa.int64())]
    cols += [(name, types[kind]) for name, kind in input_keys]
    cols += [("status", pa.string()), ("error", pa.string())]
    cols += [(name, pa.float64()) for name in METRIC_COLUMNS]
    cols += [("wall_time_s", pa.float64()), ("worker", pa.string()),
             ("finished_at", pa.string())]
    return pa.schema(cols)


def _parts(folder):
    return sorted(Path(folder).glob(_PART_GLOB))


def _atomic_write(path, write):
    """Call ``write(tmp_path)`` then rename the temporary file onto ``path``."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _read_part(part, columns=None):
    """One Parquet part; a corrupt or empty one is an OSError naming it and the way out."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        return pq.read_table(part, columns=columns)
    except (pa.ArrowInvalid, OSError, KeyError) as exc:
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise OSError(f"{part} is not a readable results part ({text}): move it out of "
                      f"{Path(part).parent} and run the sweep again with --resume to "
                      "recompute its rows") from None


def _check_columns(table, path):
    missing = [c for c in REQUIRED_COLUMNS if c not in table.column_names]
    if missing:
        raise OSError(f"{path} is not a sweep's results: it has no column "
                      f"{', '.join(missing)}")
    return table


def _latest_rows(table):
    """Keep the last row of each case: a rerun supersedes an infrastructure failure."""
    import pyarrow as pa

    if table.num_rows == 0 or "case_id" not in table.column_names:
        return table
    ids = table.column("case_id").to_pylist()
    last = {case: i for i, case in enumerate(ids)}
    if len(last) == len(ids):
        return table
    keep = sorted(last.values())
    return table.take(pa.array(keep, pa.int64()))


def _read_table(path):
    """All rows of a results folder, a Parquet file or a CSV file, as a pyarrow Table."""
    import pyarrow as pa

    path = Path(path)
    if path.is_dir():
        parts = _parts(path)
        if not parts:
            if (path / META_FILE).exists():
                return pa.table({"case_id": pa.array([], pa.string()),
                                 "status": pa.array([], pa.string())})
            raise OSError(f"{path} holds no sweep results (no {_PART_GLOB} files)")
        tables = [_check_columns(_read_part(p), p) for p in parts]
        return _latest_rows(pa.concat_tables(tables, promote_options="default"))
    if not path.exists():
        raise OSError(f"sweep results {path} do not exist")
    try:
        if path.suffix == ".csv":
            import pyarrow.csv as pcsv

            table = pcsv.read_csv(path)
        else:
            table = _read_part(path)
    except (pa.ArrowInvalid, OSError) as exc:
        raise OSError(f"cannot read sweep results {path}: {exc}") from None
    return _latest_rows(_check_columns(table, path))


def read_results(path):
    """Read sweep results into a pandas DataFrame, one row per finished case.

    Parameters
    ----------
    path : str or Path
        A results folder written by a sweep, one of its Parquet parts, or a CSV file.

    Returns
    -------
    pandas.DataFrame
        Columns: see :func:`row_schema`; rows in the order they were written.

    Raises
    ------
    OSError
        If there are no results there or they cannot be read.
    """
    return _read_table(path).to_pandas()


def results_case_ids(path):
    """``case_id`` of every row in a results folder, as a list (duplicates kept)."""
    ids = []
    for part in _parts(path):
        ids.extend(_read_part(part, ["case_id"]).column("case_id").to_pylist())
    return ids


def results_done(path):
    """``case_id`` of the cases with a result in a results folder (a set).

    A case whose last row is an infrastructure failure has no result: a resume runs it.
    """
    status = {}
    for part in _parts(path):
        t = _read_part(part, ["case_id", "status"])
        status.update(zip(t.column("case_id").to_pylist(), t.column("status").to_pylist(),
                          strict=True))
    return {case for case, st in status.items() if st != INFRASTRUCTURE}


class ResultStore:
    """Append-only writer of a sweep's results folder.

    Parameters
    ----------
    folder : str or Path
        Results folder (created if missing).
    schema : pyarrow.Schema
        From :func:`row_schema`.
    csv : bool
        Also keep ``<folder>.csv`` up to date (rewritten atomically at each flush).
    flush_every : int
        Write a part after this many buffered rows.
    flush_seconds : float
        ... or when the oldest buffered row is this old [s].

    Notes
    -----
    Use as a context manager: :meth:`open` on entry, :meth:`close` (flush and release the
    lock) on exit, whatever happened.
    """

    def __init__(self, folder, schema, csv=False, flush_every=20, flush_seconds=10.0):
        self.folder = Path(folder)
        self.schema = schema
        self.csv = csv
        self.flush_every = max(1, int(flush_every))
        self.flush_seconds = float(flush_seconds)
        self._buffer = []
        self._since = None
        self._lock_fd = None
        self.rows_written = 0

    def open(self, meta, resume=False):
        """Create or reopen the folder, take its lock and write ``_sweep.json``.

        Parameters
        ----------
        meta : dict
            JSON-serialisable description of the sweep.
        resume : bool
            Continue a sweep whose results are already there; without it a folder that
            already holds results is refused.

        Returns
        -------
        set of str
            ``case_id`` of the rows already there.

        Raises
        ------
        FileExistsError
            If the folder holds results and ``resume`` is false, or another live sweep
            holds its lock.
        ValueError
            On resume, if ``meta["fmus"]`` differs from the FMU hashes the rows were
            computed with.
        OSError
            If the folder cannot be created or written.
        """
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OSError(f"cannot create results folder {self.folder}: "
                          f"{exc.strerror or exc}") from None
        self._lock()
        try:
            rows = results_case_ids(self.folder)
            done = results_done(self.folder)
            if rows and not resume:
                raise FileExistsError(
                    f"{self.folder} already holds results of {len(set(rows))} cases: pass "
                    f"--resume (resume=True) to run only the missing ones, or choose another "
                    f"--out"
                )
            old = self.read_meta()
            if rows and "spec" in old and "spec" in meta:
                new = json.loads(json.dumps(meta["spec"]))
                if old["spec"] != new:
                    changed = sorted(k for k in set(old["spec"]) | set(new)
                                     if old["spec"].get(k) != new.get(k))
                    raise ValueError(
                        f"{self.folder} holds results of another spec (changed: "
                        f"{', '.join(changed)}): resume with the spec it started with, or "
                        "choose another --out"
                    )
            if rows and old.get("fmus") and meta.get("fmus") and old["fmus"] != meta["fmus"]:
                raise ValueError(
                    f"{self.folder} holds results computed with other FMUs (their sources "
                    f"changed since): resume with the FMUs it started with, or choose another "
                    f"--out"
                )
            _atomic_write(self.folder / META_FILE,
                          lambda p: Path(p).write_text(json.dumps(meta, indent=2) + "\n"))
        except BaseException:
            self._unlock()
            raise
        return done

    def read_meta(self):
        """The folder's ``_sweep.json`` as a dict ({} if there is none or it is unreadable)."""
        try:
            return json.loads((self.folder / META_FILE).read_text())
        except (OSError, ValueError):
            return {}

    def _lock(self):
        """Take the folder's lock: an exclusive ``flock`` on its lock file, held while open.

        The kernel drops the lock when its holder exits, however it exits, so a lock file
        left by a dead sweep is free without anyone deleting it, and no two processes can
        both hold it (the pid in the file is for the message only).
        """
        path = self.folder / LOCK_FILE
        try:
            fd = os.open(path, os.O_CREAT | os.O_RDWR, 0o644)
        except OSError as exc:
            raise OSError(f"cannot write into {self.folder}: {exc.strerror or exc}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            try:
                pid = os.read(fd, 32).decode("ascii", "replace").strip()
            finally:
                os.close(fd)
            holder = f" (pid {pid})" if pid.isdigit() else ""
            raise FileExistsError(
                f"another sweep{holder} is writing {self.folder}; wait for it to finish"
            ) from None
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode("ascii"))
        self._lock_fd = fd

    def _unlock(self):
        if self._lock_fd is not None:
            fd, self._lock_fd = self._lock_fd, None
            os.ftruncate(fd, 0)
            os.close(fd)  # closing the last descriptor releases the flock

    def add(self, row):
        """Buffer one row; write a part if the buffer is full or old enough."""
        if not self._buffer:
            self._since = time.monotonic()
        self._buffer.append(row)
        if (len(self._buffer) >= self.flush_every
                or time.monotonic() - self._since >= self.flush_seconds):
            self.flush()

    def flush(self):
        """Write the buffered rows as a new part (atomically), then refresh the CSV."""
        if not self._buffer:
            return
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pylist(self._buffer, schema=self.schema)
        n = len(_parts(self.folder)) + 1
        name = f"part-{n:06d}-{uuid.uuid4().hex[:8]}.parquet"
        _atomic_write(self.folder / name, lambda p: pq.write_table(table, p))
        self.rows_written += len(self._buffer)
        self._buffer = []
        if self.csv:
            self.write_csv()

    @property
    def csv_path(self):
        """The CSV copy of the rows, beside the folder: ``<folder>.csv``."""
        return self.folder.with_name(self.folder.name + ".csv")

    def write_csv(self):
        """Rewrite ``<folder>.csv`` from every part (atomically)."""
        import pyarrow.csv as pcsv

        if not _parts(self.folder):
            return
        table = _read_table(self.folder)
        _atomic_write(self.csv_path, lambda p: pcsv.write_csv(table, p))

    def close(self):
        """Flush and release the lock."""
        try:
            self.flush()
        finally:
            self._unlock()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
