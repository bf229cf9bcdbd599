"""One case of a sweep on a worker: :func:`run_case` runs it through the FMUs and returns its
row, whatever fails (:func:`failed_row`, :func:`is_infrastructure_failure`);
:class:`FmuBundle` ships the FMUs to workers that do not share the client's disk.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
import socket
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from .sweep_cases import Case, case_plan, drifted
from .sweep_store import INFRASTRUCTURE

__all__ = ["run_case", "failed_row", "is_infrastructure_failure", "FmuBundle"]

_FINITE_METRICS = ("max_pos_error_mm", "steady_pos_error_mm", "max_pressure_error_bar",
                   "tv_uP_V_per_s", "tv_uN_V_per_s", "air_g")


def _one_line(exc):
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")


def _now():
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="milliseconds")


def _as_case(case):
    return case if isinstance(case, Case) else Case.from_inputs(dict(case))


def _base_row(case):
    return {"case_id": case.case_id, "case_index": case.index, **case.inputs,
            "status": "failed", "error": None}


def failed_row(case, message, status="failed"):
    """The row of a case that could not run, with its error message."""
    row = _base_row(_as_case(case))
    row.update(status=status, error=message, wall_time_s=None, worker=None, finished_at=_now())
    return row


#: Messages of the system, not of a case: the loader, memory mappings, the disk.
_INFRASTRUCTURE_MESSAGES = ("No such file or directory", "cannot change memory protections",
                            "Cannot allocate memory", "cannot allocate memory",
                            "failed to map segment", "cannot open shared object",
                            "No space left on device", "Too many open files")


def is_infrastructure_failure(exc):
    """Whether an exception of :func:`run_case` is the machine's fault, not the case's.

    An OSError or MemoryError, an FMU that could not be loaded or instantiated
    (``CoSimulationError.infrastructure``), or a message of the loader or the disk.
    """
    if isinstance(exc, (OSError, MemoryError)) or getattr(exc, "infrastructure", False):
        return True
    text = str(exc)
    return any(m in text for m in _INFRASTRUCTURE_MESSAGES)


def run_case(case, fmu_dir):
    """Run one case through the FMUs and return its result row; never raises on a bad case.

    Parameters
    ----------
    case : Case or dict
        The case, or its inputs ``{parameter name: value}``.
    fmu_dir : str or Path
        Folder holding the three built FMUs.

    Returns
    -------
    dict
        ``case_id``, ``case_index``, the case's inputs, ``status`` (``"ok"`` or
        ``"failed"``), ``error`` (None, or ``"ExceptionType: message"``), the metrics of
        docs/design.md from :attr:`~pneumo_fmu.model.config.RunResult.metrics`, ``wall_time_s`` [s],
        ``worker`` (host:pid) and ``finished_at`` (ISO 8601, UTC). A run whose metrics are
        not finite (a diverging run) is ``"failed"`` with its metrics kept.
    """
    start = time.perf_counter()
    case = _as_case(case)
    row = _base_row(case)
    try:
        from ..engines.master import co_simulate

        config, coupling, drift = case_plan(case.inputs)
        if case.inputs.get("commission"):
            from .commission import commissioned

            config = commissioned(config)  # the friction identified from a first run
        # the plant drifts after commissioning; the controller keeps what it was given
        config = drifted(config, drift)
        metrics = co_simulate(config, fmu_dir, coupling).metrics
        row.update({k: float(v) for k, v in metrics.items()})
        bad = [k for k in _FINITE_METRICS if not math.isfinite(metrics.get(k, math.nan))]
        if bad:
            row["error"] = f"diverged: non-finite {', '.join(bad)}"
        else:
            row["status"] = "ok"
    except Exception as exc:  # a failing case is a row, whatever failed
        row["error"] = _one_line(exc)
        if is_infrastructure_failure(exc):  # not a result of the case: rerun by --resume
            row["status"] = INFRASTRUCTURE
    row.update(wall_time_s=time.perf_counter() - start,
               worker=f"{socket.gethostname()}:{os.getpid()}", finished_at=_now())
    return row


@dataclass(frozen=True)
class FmuBundle:
    """The three FMUs as bytes, shipped to workers that do not share the client's disk.

    Parameters
    ----------
    digest : str
        Hash of the contents (names the worker's local copy).
    files : dict
        ``{file name: bytes}``.
    """

    digest: str
    files: dict

    @classmethod
    def from_dir(cls, fmu_dir):
        """Read the ``.fmu`` files of a folder."""
        import hashlib

        files = {p.name: p.read_bytes() for p in sorted(Path(fmu_dir).glob("*.fmu"))}
        h = hashlib.sha256()
        for name, data in files.items():
            h.update(name.encode() + b"\0" + hashlib.sha256(data).digest())
        return cls(h.hexdigest()[:16], files)

    def materialise(self):
        """Write the FMUs once per machine into a temporary folder; return the folder."""
        folder = Path(tempfile.gettempdir()) / "pneumo-fmu-sweep" / self.digest
        if not all((folder / n).is_file() for n in self.files):
            folder.parent.mkdir(parents=True, exist_ok=True)
            staging = Path(tempfile.mkdtemp(prefix=f".{self.digest}.", dir=folder.parent))
            for name, data in self.files.items():
                (staging / name).write_bytes(data)
            try:
                os.replace(staging, folder)
            except OSError:  # another worker of this machine won the race
                import shutil

                shutil.rmtree(staging, ignore_errors=True)
        return str(folder)


def _run_on_worker(case, fmus):
    fmu_dir = fmus.materialise() if isinstance(fmus, FmuBundle) else fmus
    return run_case(case, fmu_dir)

