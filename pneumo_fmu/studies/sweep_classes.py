"""The classes of a sweep's rows by one input column, and the summary per class
(``pneumo-fmu sweep-report --per COLUMN[:N]``): a value per class of a categorical column,
equal bins of a numeric one. The counting is :func:`~.sweep_report.summarize`'s.
"""

from __future__ import annotations

import numpy as np

from .sweep_report import format_summary, input_columns, summarize

__all__ = ["DEFAULT_BINS", "MAX_CATEGORIES", "MAX_BINS", "parse_per", "classes",
           "summarize_per", "format_per"]

#: Bins of a numeric column that ``--per COLUMN`` cuts without ``:N`` (equal widths).
DEFAULT_BINS = 3
#: A numeric column of integers with at most this many values is a categorical one.
MAX_CATEGORIES = 12
#: The most bins ``--per COLUMN:N`` cuts.
MAX_BINS = 100


def parse_per(text):
    """``COLUMN`` or ``COLUMN:N`` of ``sweep-report --per``: ``(column, N or None)``.

    >>> parse_per("drift.p_s:3"), parse_per("bench_effects.friction_model")
    (('drift.p_s', 3), ('bench_effects.friction_model', None))
    """
    column, sep, n = text.rpartition(":")
    if not sep:
        return text, None
    try:
        bins = int(n)
    except ValueError:
        bins = 0
    if not column or not 1 <= bins <= MAX_BINS:
        raise ValueError(f"--per {text!r}: expected COLUMN or COLUMN:N with N an integer in "
                         f"[1, {MAX_BINS}] (N equal bins of a numeric column)")
    return column, bins


def _is_numeric(col):
    return (col.dtype != bool and col.dtype != object and not str(col.dtype).startswith("str")
            and np.issubdtype(col.dtype, np.number))


def _label(v):
    return f"{v:.4g}"


def classes(table, column, bins=None):
    """The classes of the rows by one input column, as ``sweep-report --per`` makes them.

    A string or boolean column, or an integer column of at most :data:`MAX_CATEGORIES`
    values, gives one class per value (``bins`` None); any other numeric column, or
    any numeric column with ``bins`` = N, is cut into N bins of equal width between its
    smallest and largest value (:data:`DEFAULT_BINS` without N), each ``[low, high)`` but
    the last, ``[low, high]``. Rows without a value are the class ``none``.

    Parameters
    ----------
    table : pandas.DataFrame
        Sweep results.
    column : str
        An input column of the results.
    bins : int, optional

    Returns
    -------
    list of (dict, numpy.ndarray)
        ``({"column", "class", and "low", "high" for a bin}, bool mask of its rows)``, in
        the order of the values or of the bins; an empty bin is kept (no rows).

    Raises
    ------
    ValueError
        A column the results do not have (the message lists the input columns), or bins
        of a column that is not numeric.
    """
    if column not in table.columns or column not in input_columns(table):
        raise ValueError(f"the results have no input column {column!r}; input columns: "
                         f"{', '.join(input_columns(table))}")
    col = table[column]
    missing = col.isna().to_numpy()
    numeric = _is_numeric(col)
    values = col[~missing]
    if bins is not None and not numeric:
        raise ValueError(f"--per {column}:{bins}: the column is not numeric (its classes are "
                         f"its values: --per {column})")
    integral = numeric and np.issubdtype(col.dtype, np.integer)
    out = []
    if bins is None and (not numeric or (integral and values.nunique() <= MAX_CATEGORIES)):
        for value in sorted(values.unique(), key=lambda v: (str(type(v)), v)):
            text = _label(value) if numeric else str(value)
            out.append(({"column": column, "class": text},
                        (col == value).to_numpy() & ~missing))
    else:
        n = DEFAULT_BINS if bins is None else bins
        x = col.to_numpy(dtype=float, na_value=np.nan)
        lo, hi = (float(np.nanmin(x)), float(np.nanmax(x))) if len(values) else (0.0, 0.0)
        edges = np.linspace(lo, hi, n + 1)
        for i in range(n):
            a, b = float(edges[i]), float(edges[i + 1])
            last = i == n - 1
            mask = ~missing & (x >= a) & ((x <= b) if last else (x < b))
            out.append(({"column": column,
                         "class": f"[{_label(a)}, {_label(b)}{']' if last else ')'}",
                         "low": a, "high": b}, mask))
    if missing.any():
        out.append(({"column": column, "class": "none"}, missing))
    return out


def summarize_per(table, column, bins=None, bounds=None, changes=None):
    """:func:`summarize` per class of one input column (:func:`classes`).

    Parameters
    ----------
    table : pandas.DataFrame
    column : str
    bins : int, optional
        Equal bins of a numeric column (see :func:`classes`).
    bounds, changes : dict, optional
        As :func:`summarize`.

    Returns
    -------
    list of dict
        Per class: ``column``, ``class`` (its value, or its bin ``[low, high)``, with
        ``low`` and ``high``), ``cases`` (rows of the class with a result), and ``groups``,
        :func:`summarize` of its rows (one per law, ...; empty for an empty class), whose
        ``group`` starts with ``{column: class}``.
    """
    out = []
    for info, mask in classes(table, column, bins):
        sub = table[mask]
        groups = summarize(sub, bounds, changes) if len(sub) else []
        for g in groups:
            g["group"] = {column: info["class"], **g["group"]}
        out.append({**info, "cases": sum(g["cases"] for g in groups), "groups": groups})
    return out


def format_per(per):
    """The summary of :func:`summarize_per` as text: the table of :func:`format_summary`
    for its groups (without the notes the whole summary printed above it), under a line
    naming the column; an empty class is listed as such."""
    column = per[0]["column"] if per else "?"
    lines = [f"  per {column}:"]
    groups = [g for c in per for g in c["groups"]]
    lines.append(format_summary(groups, notes=False))
    empty = [c["class"] for c in per if not c["groups"]]
    if empty:
        lines.append(f"  (no case in {', '.join(empty)})")
    return "\n".join(lines)
