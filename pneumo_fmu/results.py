"""Result files: CSV in the FMI cross-check format, written atomically."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["write_csv", "read_csv", "CsvStream"]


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


class CsvStream:
    """Write result rows to CSV block by block (cross-check format), atomically.

    The rows go to a temporary file beside ``path``, renamed into place by :meth:`close`;
    if the writer is left through an exception (an interrupted run), the temporary file is
    removed and no file that looks complete is left behind.

    Parameters
    ----------
    path : str or Path
    names : sequence of str
        Column names, ``time`` first.

    Examples
    --------
    >>> import numpy as np, tempfile, os
    >>> out = os.path.join(tempfile.mkdtemp(), "r.csv")
    >>> with CsvStream(out, ["time", "y"]) as s:
    ...     s.write(np.array([[0.0, 1.5], [0.1, 2.0]]))
    >>> open(out).read().splitlines()
    ['"time","y"', '0,1.5', '0.1,2']
    """

    def __init__(self, path, names):
        if not names or names[0] != "time":
            raise ValueError("the first column of a result must be 'time'")
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd, self._tmp = tempfile.mkstemp(
                prefix=f".{self.path.name}.", suffix=".part", dir=self.path.parent)
        except OSError as exc:
            raise OSError(f"cannot write {self.path}: {exc.strerror or exc}") from None
        self._file = os.fdopen(fd, "w")
        self._file.write(",".join(f'"{n}"' for n in names) + "\n")
        self.rows = 0

    def write(self, rows):
        """Append a block of rows (2-D float array, time first)."""
        np.savetxt(self._file, rows, fmt="%.17g", delimiter=",")
        self.rows += len(rows)

    def close(self):
        """Finish the file and move it into place."""
        self._file.close()
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self._tmp, 0o666 & ~umask)
        os.replace(self._tmp, self.path)

    def abort(self):
        """Drop the partial file."""
        self._file.close()
        if os.path.exists(self._tmp):
            os.unlink(self._tmp)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
        else:
            self.abort()
