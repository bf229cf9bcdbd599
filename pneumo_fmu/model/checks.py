"""Validation of parameters: range checks with messages that name the parameter, and the
mixin of the validated frozen dataclasses."""

from __future__ import annotations

import math
from dataclasses import fields, replace

__all__ = ["check_range", "check_in", "Validated"]


def check_range(name, value, low=None, high=None, *, low_open=True, high_open=False):
    """Check that a parameter is a finite number within a range.

    Parameters
    ----------
    name : str
        Parameter name, used in the message.
    value : float
        Value to check.
    low, high : float or None
        Bounds of the allowed range (None: unbounded on that side).
    low_open, high_open : bool
        Whether the corresponding bound is excluded.

    Returns
    -------
    float
        ``value`` as a float.

    Raises
    ------
    ValueError
        If ``value`` is NaN, infinite or outside the range; the message names the
        parameter, its value and the allowed range.

    Examples
    --------
    >>> check_range("M", 17.0, 0.0)
    17.0
    >>> check_range("M", -1.0, 0.0)
    Traceback (most recent call last):
    ...
    ValueError: parameter M = -1.0 is outside the allowed range (0, inf)
    """
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"parameter {name} = {value!r} is not a number") from None
    lo_txt = "-inf" if low is None else (str(low) if isinstance(low, int) else f"{low:g}")
    hi_txt = "inf" if high is None else (str(high) if isinstance(high, int) else f"{high:g}")
    opening = "(" if low_open or low is None else "["
    closing = ")" if high_open or high is None else "]"
    rng = f"{opening}{lo_txt}, {hi_txt}{closing}"
    bad = not math.isfinite(x)
    if low is not None and (x <= low if low_open else x < low):
        bad = True
    if high is not None and (x >= high if high_open else x > high):
        bad = True
    if bad:
        raise ValueError(f"parameter {name} = {value!r} is outside the allowed range {rng}")
    return x


def check_in(name, value, ranges):
    """:func:`check_range` against ``ranges[name]``, a table ``{name: (low, high, low_open,
    high_open)}`` (as :data:`pneumo_fmu.model.params.BENCH_RANGES`)."""
    low, high, low_open, high_open = ranges[name]
    return check_range(name, value, low, high, low_open=low_open, high_open=high_open)


class Validated:
    """Mixin: ``replace`` returning a re-validated copy, and ``as_dict``."""

    def replace(self, **changes):
        """Return a validated copy with some fields changed."""
        names = {f.name for f in fields(self)}
        for key in changes:
            if key not in names:
                raise ValueError(
                    f"unknown parameter {key!r} for {type(self).__name__}; "
                    f"known: {', '.join(sorted(names))}"
                )
        return replace(self, **changes)

    def as_dict(self):
        """Return the parameters as a ``{name: float}`` dictionary."""
        return {f.name: getattr(self, f.name) for f in fields(self)}
