"""Metrics of a run, one definition used by the CLI, the tests and the benchmarks.

See docs/design.md, "Metrics". Every function takes the structured result array of a run
(fields ``time``, ``y``, ``y_d``, ``p_P``, ``p_Pd``, ``u_P``, ``u_N``, ``m_air``).
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

__all__ = [
    "REACH_TOLERANCE",
    "METRIC_UNITS",
    "EXTRA_METRIC_UNITS",
    "PAPER_FIGURES",
    "TWISTING_BENCH_ACTIVITY",
    "ACTIVITY_FRACTION",
    "POSITION_BOUND",
    "OBJECTIVE_BOUNDS",
    "bounds_for",
    "within_bounds",
    "compute_metrics",
    "dwell_peak_to_peak",
    "reaching_time",
    "rms_position_error",
    "air_balance",
]

#: Band of the convergence metric [m].
REACH_TOLERANCE = 0.5e-3

#: Metric names and units, in the order they are printed.
METRIC_UNITS = {
    "max_pos_error_mm": "mm",
    "steady_pos_error_mm": "mm",
    "max_pressure_error_bar": "bar",
    "tv_uP_V_per_s": "V/s",
    "tv_uN_V_per_s": "V/s",
    "air_g": "g",
    "reaching_time_s": "s",
    "deflection_mm": "mm",
}

#: The paper's experimental figures (section IV), per law: the bench the ``bench`` plant
#: is calibrated against (docs/bench.md). The paper gives no steady-state error for the
#: prescribed law.
PAPER_FIGURES = {
    "twisting": {"max_pos_error_mm": 3.0, "steady_pos_error_mm": 0.23,
                 "max_pressure_error_bar": 0.06},
    "prescribed": {"max_pos_error_mm": 1.6, "max_pressure_error_bar": 0.06},
}

#: Valve activity of the paper's twisting law on the ``bench`` preset [V/s]: the total
#: variation per second of u_P and u_N of ``pneumo-fmu simulate --plant bench --preset paper
#: --engine reference`` (8 s tracking, sensor seed 0), as
#: :func:`pneumo_fmu.studies.sweep_report.measure_twisting_bench_activity` recomputes it (a
#: test checks the two agree: update these figures when the bench changes).
TWISTING_BENCH_ACTIVITY = MappingProxyType({"tv_uP_V_per_s": 170.956, "tv_uN_V_per_s": 1522.00})
#: The whole objective's valve-activity bound, as a fraction of :data:`TWISTING_BENCH_ACTIVITY`.
ACTIVITY_FRACTION = 0.1
#: The paper's position result, the bound of every sweep: max position error <= 3 mm.
POSITION_BOUND = MappingProxyType({"max_pos_error_mm": 3.0})
#: The paper's whole objective on the bench, the bounds a bench case must all meet: max
#: position error <= 3 mm and max pressure error <= 0.06 bar (the twisting law's figures,
#: :data:`PAPER_FIGURES`), and the total variation of u_P and u_N each at most one tenth of
#: the twisting law's on the bench preset (:data:`TWISTING_BENCH_ACTIVITY`): 17.10 and
#: 152.20 V/s.
OBJECTIVE_BOUNDS = MappingProxyType({
    "max_pos_error_mm": PAPER_FIGURES["twisting"]["max_pos_error_mm"],
    "max_pressure_error_bar": PAPER_FIGURES["twisting"]["max_pressure_error_bar"],
    **{k: ACTIVITY_FRACTION * v for k, v in TWISTING_BENCH_ACTIVITY.items()},
})


def bounds_for(plant):
    """The default bounds of a case on ``plant`` (a :data:`~.params.PLANT_FIDELITIES` name):
    the whole objective (:data:`OBJECTIVE_BOUNDS`) on the bench plant, the paper's position
    result (:data:`POSITION_BOUND`) on the others.

    >>> sorted(bounds_for("bench"))
    ['max_pos_error_mm', 'max_pressure_error_bar', 'tv_uN_V_per_s', 'tv_uP_V_per_s']
    >>> dict(bounds_for("realistic"))
    {'max_pos_error_mm': 3.0}
    """
    return dict(OBJECTIVE_BOUNDS if plant == "bench" else POSITION_BOUND)


def within_bounds(metrics, bounds):
    """Which bounds the metrics meet, each on its own and all together.

    A metric is within its bound when it is finite and at most the bound (NaN, a missing
    value, is never within).

    Parameters
    ----------
    metrics : mapping
        ``{metric name: value}``: a float per metric (one run, e.g. the ``metrics`` of a
        result or a row of ``pneumo-fmu compare``) or an array per metric (many runs, e.g.
        the columns of a sweep's results).
    bounds : mapping
        ``{metric name: upper bound}`` in the metric's unit (:data:`METRIC_UNITS`).

    Returns
    -------
    dict
        ``{metric name: bool}`` per bound (bool arrays for arrays) and ``"all"``: every
        bound met.

    Raises
    ------
    ValueError
        If a bounded metric is missing from ``metrics``.

    Examples
    --------
    >>> within_bounds({"max_pos_error_mm": 2.0, "tv_uN_V_per_s": 200.0},
    ...               {"max_pos_error_mm": 3.0, "tv_uN_V_per_s": 170.0})
    {'max_pos_error_mm': True, 'tv_uN_V_per_s': False, 'all': False}
    """
    out = {}
    scalar = True
    for name, limit in bounds.items():
        if name not in metrics:
            raise ValueError(f"the results have no metric column {name!r}")
        values = np.asarray(metrics[name], dtype=float)
        scalar = scalar and values.ndim == 0
        ok = np.isfinite(values) & (values <= limit)
        out[name] = bool(ok) if values.ndim == 0 else ok
    every = True
    for ok in out.values():
        every = every & ok
    out["all"] = bool(every) if scalar else np.asarray(every, dtype=bool)
    return out


#: Metrics computed on request only (not part of :func:`compute_metrics`), with their units.
EXTRA_METRIC_UNITS = {"rms_pos_error_mm": "mm"}


def reaching_time(t, err, tol=REACH_TOLERANCE):
    """First time after which ``|err|`` stays below ``tol``; NaN if it never settles.

    Parameters
    ----------
    t, err : array_like
        Time [s] and position error [m].
    tol : float
        Band [m].

    Examples
    --------
    >>> reaching_time([0, 1, 2, 3], [1.0, 0.0, 1.0, 0.0], tol=0.5)
    3.0
    """
    t = np.asarray(t, dtype=float)
    outside = np.flatnonzero(np.abs(np.asarray(err, dtype=float)) >= tol)
    if outside.size == 0:
        return float(t[0])
    last = outside[-1]
    return float("nan") if last == t.size - 1 else float(t[last + 1])


def _steady_window(t, a, b):
    """The samples of the second half of the dwell [a, b] [s], where a run is at rest."""
    return (t >= a + 0.5 * (b - a)) & (t <= b)


def dwell_peak_to_peak(data, dwell_intervals):
    """Peak-to-peak of the position error y - y_d over the second half of each dwell [mm].

    The window is that of ``steady_pos_error_mm`` (:func:`compute_metrics`); a stick-slip
    cycle at rest (hunting) shows as millimetres where a held rod shows its noise.

    Parameters
    ----------
    data : numpy structured array
        A run's data, with ``time`` [s], ``y`` and ``y_d`` [m].
    dwell_intervals : list of (float, float)
        Dwell intervals [s] of the reference (``TrajectoryParameters.dwell_intervals``).

    Returns
    -------
    list of float
        One value per dwell [mm] (NaN for a dwell without samples).

    Examples
    --------
    >>> import numpy as np
    >>> d = np.zeros(5, dtype=[("time", float), ("y", float), ("y_d", float)])
    >>> d["time"] = [0.0, 1.0, 2.0, 3.0, 4.0]; d["y"] = [0.0, 0.0, 1e-3, -1e-3, 0.0]
    >>> dwell_peak_to_peak(d, [(0.0, 4.0)])
    [2.0]
    """
    t, err = data["time"], data["y"] - data["y_d"]
    out = []
    for a, b in dwell_intervals:
        e = err[_steady_window(t, a, b)]
        out.append(float(e.max() - e.min()) * 1e3 if e.size else float("nan"))
    return out


def compute_metrics(data, dwell_intervals, scenario="tracking", load_window=None):
    """Compute the metrics of docs/design.md from a run.

    Parameters
    ----------
    data : numpy structured array
        Result of a run.
    dwell_intervals : list of (float, float)
        Dwell intervals [s] of the reference (see ``TrajectoryParameters.dwell_intervals``).
    scenario : {"tracking", "convergence", "disturbance"}
        ``reaching_time_s`` is added for the convergence scenario.
    load_window : (float, float), optional
        Interval [s] from a load step to the end of its dwell: ``deflection_mm``, the max
        |y - y_d| over it [mm], is added.

    Returns
    -------
    dict
        ``max_pos_error_mm``: max |y - y_d| [mm]; ``steady_pos_error_mm``: mean |y - y_d|
        over the last half of each dwell, worst dwell [mm]; ``max_pressure_error_bar``:
        max |p_P - p_Pd| [bar]; ``tv_uP_V_per_s``, ``tv_uN_V_per_s``: total variation of
        each input per second [V/s]; ``air_g``: air drawn from the supply [g];
        ``reaching_time_s`` (convergence only) [s].
    """
    t = np.asarray(data["time"], dtype=float)
    err = np.abs(np.asarray(data["y"]) - np.asarray(data["y_d"]))
    duration = t[-1] - t[0]
    if duration <= 0:
        raise ValueError("a run needs at least two samples to compute its metrics")
    steady = 0.0
    for a, b in dwell_intervals:
        mask = _steady_window(t, a, b)
        if mask.any():
            steady = max(steady, float(err[mask].mean()))
    out = {
        "max_pos_error_mm": float(err.max() * 1e3),
        "steady_pos_error_mm": steady * 1e3,
        "max_pressure_error_bar": float(np.abs(data["p_P"] - data["p_Pd"]).max() / 1e5),
        "tv_uP_V_per_s": float(np.abs(np.diff(data["u_P"])).sum() / duration),
        "tv_uN_V_per_s": float(np.abs(np.diff(data["u_N"])).sum() / duration),
        "air_g": float(data["m_air"][-1] * 1e3),
    }
    if load_window is not None:
        mask = (t >= load_window[0]) & (t <= load_window[1])
        out["deflection_mm"] = float(err[mask].max() * 1e3) if mask.any() else float("nan")
    if scenario == "convergence":
        out["reaching_time_s"] = reaching_time(t, np.asarray(data["y"]) - np.asarray(data["y_d"]))
    return out


def air_balance(data):
    """The air balance of a run: max |m_air - m_exh - (m_held - m_held(0))| over its samples,
    relative to the air drawn at the end, m_air(end) [-] (0 for a run that drew none).

    Examples
    --------
    >>> import numpy as np
    >>> d = np.array([(0.0, 0.0, 2.0), (3.0, 1.0, 4.0)],
    ...              dtype=[("m_air", float), ("m_exh", float), ("m_held", float)])
    >>> air_balance(d)
    0.0
    """
    m_air = np.asarray(data["m_air"], dtype=float)
    held = np.asarray(data["m_held"], dtype=float)
    residual = m_air - np.asarray(data["m_exh"], dtype=float) - (held - held[0])
    return float(np.max(np.abs(residual)) / m_air[-1]) if m_air[-1] > 0.0 else 0.0


def rms_position_error(data):
    """Root mean square of the position error over the run [mm].

    sqrt(mean((y - y_d)^2)) over the samples of the run (uniform sampling), in mm.

    Examples
    --------
    >>> import numpy as np
    >>> d = np.array([(0.0, 1e-3, 0.0), (1.0, -1e-3, 0.0)],
    ...              dtype=[("time", float), ("y", float), ("y_d", float)])
    >>> round(rms_position_error(d), 12)
    1.0
    """
    err = np.asarray(data["y"], dtype=float) - np.asarray(data["y_d"], dtype=float)
    return float(np.sqrt(np.mean(err * err)) * 1e3)
