"""Result files: CSV in the FMI cross-check format, written atomically."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["write_csv", "read_csv"]


def write_csv(path, data):
    """Write a structured result array as CSV (FMI cross-check format, ``time`` first).

    The file is written with :func:`fmpy.util.write_csv` to a temporary file in the same
    folder and renamed into place, so an interrupted run never leaves a truncated file
    under the final name.

    Parameters
    ----------
    path : str or Path
        Output file.
    data : numpy structured array
        Result with ``time`` as its first field.
    """
    from fmpy.util import write_csv as fmpy_write_csv

    if data.dtype.names is None or data.dtype.names[0] != "time":
        raise ValueError("a result must be a structured array whose first field is 'time'")
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    except OSError as exc:
        raise OSError(f"cannot write {path}: {exc.strerror or exc}") from None
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private; give it the usual mode
    try:
        fmpy_write_csv(tmp, data)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def read_csv(path):
    """Read a CSV result written by :func:`write_csv` into a structured array."""
    from fmpy.util import read_csv as fmpy_read_csv

    return np.asarray(fmpy_read_csv(str(path)))
