"""Summary of sweep results: fraction of cases within bounds per law, robustness map, histograms.

Every number comes from the rows' metric columns (:mod:`pneumo_fmu.model.metrics`, computed once
per case by :func:`pneumo_fmu.studies.sweep.run_case`); nothing is recomputed here.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..model.metrics import (
    ACTIVITY_FRACTION,
    METRIC_UNITS,
    OBJECTIVE_BOUNDS,
    PAPER_FIGURES,
    POSITION_BOUND,
    TWISTING_BENCH_ACTIVITY,
    bounds_for,
    within_bounds,
)
from .sweep_store import (
    ID_COLUMNS,
    INFRASTRUCTURE,
    METRIC_COLUMNS,
    STATUS_COLUMNS,
    TIMING_COLUMNS,
)

__all__ = ["DEFAULT_BOUNDS", "default_bounds", "score_objective",
           "measure_twisting_bench_activity", "GROUP_COLUMNS",
           "BAND_PERCENTILES", "input_columns", "swept_columns", "summarize", "format_summary",
           "band", "format_band", "plot_band", "plot_report"]

#: The paper's result: 3 mm max position error (twisting law, experiment): the default bound
#: of a case on a plant other than the bench (:func:`default_bounds`).
DEFAULT_BOUNDS = dict(POSITION_BOUND)
#: Categorical inputs a summary is grouped by when they vary (the law first, then the preset).
GROUP_COLUMNS = ("law", "preset", "scenario", "fidelity", "coupling", "accel")
_NOT_INPUTS = {*ID_COLUMNS, *STATUS_COLUMNS, *METRIC_COLUMNS, *TIMING_COLUMNS}
#: Axis labels of the metrics, with their units.
METRIC_LABELS = {
    "max_pos_error_mm": "max position error |y - y_d| [mm]",
    "steady_pos_error_mm": "steady-state position error [mm]",
    "max_pressure_error_bar": "max pressure error |p_P - p_Pd| [bar]",
    "air_g": "air drawn from the supply [g]",
    "reaching_time_s": "reaching time [s]",
    "tv_uP_V_per_s": "total variation of u_P [V/s]",
    "tv_uN_V_per_s": "total variation of u_N [V/s]",
    "deflection_mm": "deflection under the load step [mm]",
}
_HIST_METRICS = ("max_pos_error_mm", "steady_pos_error_mm", "max_pressure_error_bar", "air_g",
                 "reaching_time_s")


def input_columns(table):
    """Names of the input columns of a results table (run settings and parameters)."""
    return [c for c in table.columns if c not in _NOT_INPUTS]


def swept_columns(table):
    """Numeric input columns that take more than one value (the robustness map's axes).

    Noise seeds (``*.seed``) vary but are not parameters, and are left out.
    """
    out = []
    for c in input_columns(table):
        col = table[c]
        if (c in GROUP_COLUMNS or c == "seed" or c.endswith(".seed") or col.dtype == object
                or str(col.dtype).startswith("str") or col.dtype == bool):
            continue
        if col.dropna().nunique() > 1:
            out.append(c)
    return out


def _group_columns(table):
    cols = [c for c in GROUP_COLUMNS if c in table.columns and table[c].nunique() > 1]
    if not cols and "law" in table.columns:
        cols = ["law"]
    return cols


def _groups(table):
    cols = _group_columns(table)
    if not cols:
        return [({}, table)]
    return [(dict(zip(cols, key if isinstance(key, tuple) else (key,), strict=True)), sub)
            for key, sub in table.groupby(cols, sort=True)]


def measure_twisting_bench_activity():
    """The valve activity of the paper's twisting law on the ``bench`` preset [V/s],
    measured: ``{"tv_uP_V_per_s", "tv_uN_V_per_s"}`` of the reference engine's 8 s tracking
    run (about 2 s), the figures
    :data:`~pneumo_fmu.model.metrics.TWISTING_BENCH_ACTIVITY` holds."""
    from ..engines.monolithic import simulate_reference
    from ..model.config import preset_config

    metrics = simulate_reference(preset_config("paper", plant="bench")).metrics
    return {k: metrics[k] for k in TWISTING_BENCH_ACTIVITY}


def _plant(table):
    """The plant of a group's cases: its ``fidelity`` when the sweep sets one (a group holds
    one, as the fidelity is a group column), else the runs' default, ``realistic``."""
    if "fidelity" in table.columns and len(table):
        values = table["fidelity"].dropna().unique()
        if len(values) == 1:
            return str(values[0])
        return "mixed"
    return "realistic"


def default_bounds(table, changes=None):
    """The bounds a group of cases is scored against.

    The whole objective (:data:`~pneumo_fmu.model.metrics.OBJECTIVE_BOUNDS`: position,
    pressure and the valve activity of u_P and u_N) for cases on the bench plant, the paper's
    3 mm position bound (:data:`DEFAULT_BOUNDS`) otherwise; ``changes`` ({metric: bound})
    replaces or adds bounds on top.

    Parameters
    ----------
    table : pandas.DataFrame
        The group's rows (with a ``fidelity`` column when the sweep sets the plant).
    changes : dict, optional
    """
    plant = _plant(table)
    bounds = bounds_for("realistic" if plant == "mixed" else plant)
    bounds.update(changes or {})
    return bounds


def _within(table, bounds):
    """``{metric: bool array}`` per bound and ``"all"``: the case ran and every bounded
    metric is finite and within its bound (:func:`~pneumo_fmu.model.metrics.within_bounds`)."""
    ok = np.array(table["status"] == "ok", dtype=bool)
    columns = {}
    for name in bounds:
        if name not in table.columns:
            raise ValueError(f"the results have no metric column {name!r}")
        columns[name] = table[name].to_numpy(dtype=float, na_value=np.nan)
    return {k: ok & v for k, v in within_bounds(columns, bounds).items()}


def score_objective(rows, plant, changes=None):
    """Score runs against the whole objective, as ``sweep-report`` does.

    Parameters
    ----------
    rows : sequence of mapping
        Metrics of each run (``{metric: value}``: a ``RunResult.metrics``, or a row of
        ``pneumo-fmu compare``).
    plant : str
        The plant they ran on: the bench is scored on the whole objective
        (:data:`~pneumo_fmu.model.metrics.OBJECTIVE_BOUNDS`), the others on 3 mm.
    changes : dict, optional
        Bounds replaced or added (``{metric: bound}``).

    Returns
    -------
    list of dict
        Per row: ``within`` (every bound met), ``within_<metric>`` per bound (bool), and
        ``bounds``.
    """
    bounds = bounds_for(plant)
    bounds.update(changes or {})
    out = []
    for row in rows:
        got = within_bounds({k: row.get(k, math.nan) for k in bounds}, bounds)
        out.append({"within": got.pop("all"), **{f"within_{k}": v for k, v in got.items()},
                    "bounds": bounds})
    return out


def summarize(table, bounds=None, changes=None):
    """Fraction of cases within bounds, per law (and per other varying run setting).

    Parameters
    ----------
    table : pandas.DataFrame
        Sweep results (:func:`pneumo_fmu.studies.sweep_store.read_results`).
    bounds : dict, optional
        ``{metric column: upper bound}`` in the metric's unit, for every group; default
        :func:`default_bounds` per group: the whole objective on the bench plant (max
        position error <= 3 mm, max pressure error <= 0.06 bar, total variation of u_P and
        u_N within one tenth of the twisting law's), the max position error <= 3 mm
        otherwise. A failed case is never within.
    changes : dict, optional
        Bounds replaced or added on top of the default ones (with ``bounds`` None).

    Returns
    -------
    list of dict
        One per group: ``group`` ({column: value}), ``cases`` (with a result), ``failed``,
        ``infrastructure`` (cases without a result: they failed for infrastructure reasons
        and are not among ``cases``), ``within`` (every bound met), ``fraction_within``
        (within / cases), ``bounds``, ``within_per_bound`` and ``fraction_per_bound``
        ({metric: count or fraction of the cases within that bound alone}), and
        ``max_pos_error_mm`` with the ``median``, ``p95`` and ``max`` over the cases that
        ran [mm].
    """
    if not len(table):
        raise ValueError("no case has a result: nothing to report (every case was skipped as "
                         "invalid, or none has finished yet)")
    out = []
    for group, whole in _groups(table):
        infra = whole["status"] == INFRASTRUCTURE  # not a result: left out of the fraction
        sub = whole[~infra]
        group_bounds = (default_bounds(sub, changes) if bounds is None else dict(bounds))
        within = _within(sub, group_bounds)
        every = within.pop("all")
        ran = sub[sub["status"] == "ok"]
        err = ran["max_pos_error_mm"].to_numpy(dtype=float) if len(ran) else np.array([])
        stats = ({"median": float(np.median(err)), "p95": float(np.percentile(err, 95)),
                  "max": float(np.max(err))} if err.size else
                 {"median": None, "p95": None, "max": None})
        out.append({
            "group": {k: str(v) for k, v in group.items()},
            "cases": int(len(sub)),
            "failed": int((sub["status"] != "ok").sum()),
            "infrastructure": int(infra.sum()),
            "within": int(every.sum()),
            "fraction_within": float(every.mean()) if len(sub) else math.nan,
            "bounds": group_bounds,
            "within_per_bound": {k: int(v.sum()) for k, v in within.items()},
            "fraction_per_bound": {k: (float(v.mean()) if len(sub) else math.nan)
                                   for k, v in within.items()},
            "max_pos_error_mm": stats,
        })
    return out


def _bounds_text(bounds):
    return " and ".join(f"{k} <= {v:.5g} {METRIC_UNITS.get(k, '')}".rstrip()
                        for k, v in bounds.items())


#: Short headers of the per-bound columns of :func:`format_summary`.
_SHORT = {"max_pos_error_mm": "pos", "steady_pos_error_mm": "steady",
          "max_pressure_error_bar": "press", "tv_uP_V_per_s": "TV u_P",
          "tv_uN_V_per_s": "TV u_N", "air_g": "air", "reaching_time_s": "reach",
          "deflection_mm": "defl"}


def format_summary(groups, notes=True):
    """The summary of :func:`summarize` as an indented text table: per group the fraction
    within every bound, then (with more than one bound) the fraction within each alone.
    ``notes`` False leaves out the lines around the table (the bounds, the valve-activity
    bound, the legend of the columns): a table under a summary that printed them."""
    if not groups:
        return "  no cases"
    texts = list(dict.fromkeys(_bounds_text(g["bounds"]) for g in groups))
    if len(texts) == 1:
        lines = [f"  within bounds: {texts[0]}"]
    else:
        lines = [f"  within bounds ({', '.join(g['group'].values()) or 'all'}): "
                 f"{_bounds_text(g['bounds'])}" for g in groups]
    if not notes and len(texts) == 1:
        lines = []
    names = list(dict.fromkeys(k for g in groups for k in g["bounds"]))
    each = names if len(names) > 1 else []
    extra = "".join(f" {_SHORT.get(k, k)[:8]:>8s}" for k in each)
    width = max([28, *(len(", ".join(g["group"].values())) for g in groups)])
    lines.append(f"  {'group':<{width}s} {'cases':>6s} {'failed':>6s} {'within':>6s} "
                 f"{'fraction':>9s}{extra}   max pos error [mm] median / p95 / max")
    for g in groups:
        name = ", ".join(g["group"].values()) or "all"
        s = g["max_pos_error_mm"]
        stats = ("-" if s["median"] is None else
                 f"{s['median']:.3g} / {s['p95']:.3g} / {s['max']:.3g}")
        per = g.get("fraction_per_bound", {})
        cells = "".join("        -" if k not in per or not np.isfinite(per[k])
                        else f" {100 * per[k]:7.1f}%" for k in each)
        lines.append(f"  {name:<{width}s} {g['cases']:6d} {g['failed']:6d} {g['within']:6d} "
                     f"{100 * g['fraction_within']:8.1f}%{cells}   {stats}")
    if not notes:
        return "\n".join(lines)
    if any(g["bounds"].get(k) == OBJECTIVE_BOUNDS[k] for g in groups
           for k in TWISTING_BENCH_ACTIVITY):
        lines.append("  valve-activity bound: " + ", ".join(
            f"{k} <= {OBJECTIVE_BOUNDS[k]:.2f} V/s" for k in TWISTING_BENCH_ACTIVITY)
            + f" ({ACTIVITY_FRACTION:g} x the paper's twisting law on the bench preset, "
            + " and ".join(f"{v:.1f}" for v in TWISTING_BENCH_ACTIVITY.values()) + " V/s)")
    if each:
        lines.append("  (" + ", ".join(f"{_SHORT.get(k, k)[:8]}: {k}" for k in each)
                     + ": the fraction within that bound alone)")
    infra = sum(g.get("infrastructure", 0) for g in groups)
    if infra:
        lines.append(f"  {infra} more case(s) have no result: they failed for infrastructure "
                     "reasons (rerun them with --resume)")
    return "\n".join(lines)


def _log_axis(values):
    v = values[np.isfinite(values) & (values > 0)]
    return v.size > 1 and v.max() / v.min() > 30


def _log_spaced(values):
    """Whether positive values spread over decades sit evenly on a log scale (geomspace)."""
    v = values[np.isfinite(values)]
    if v.size < 3 or (v <= 0).any() or v.max() / v.min() < 30:
        return False
    lo, hi, mid = np.log(v.min()), np.log(v.max()), np.log(np.median(v))
    return abs(mid - 0.5 * (lo + hi)) < 0.2 * (hi - lo)


def _plain_ticks(axis):
    """Tick labels like 0.3, 1, 3 on a log axis (no 3 x 10^0)."""
    import matplotlib.ticker as mticker

    axis.set_major_formatter(mticker.FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(mticker.FuncFormatter(
        lambda v, _: f"{v:g}" if f"{v:.0e}"[0] in "25" else ""))


def _is_grid(table, cols, max_side=40):
    """Whether two columns look like a grid: few values, most combinations present."""
    nx, ny = (table[c].nunique() for c in cols)
    pairs = len(table[list(cols)].drop_duplicates())
    return nx <= max_side and ny <= max_side and pairs >= 0.5 * nx * ny


#: Percentiles of the predictive band [%].
BAND_PERCENTILES = (5, 50, 95)


def _band_groups(table):
    """``(label, law, preset, cases that ran)`` per law, and per preset where the results
    hold more than one (``paper`` and ``low-chattering`` share the twisting law: pooled, one
    band would mix two controllers)."""
    if "law" not in table.columns:
        return []
    ran = table["status"] == "ok"
    split = "preset" in table.columns and table["preset"].nunique() > 1
    keys = (sorted(set(zip(table["law"], table["preset"], strict=True))) if split
            else [(law, None) for law in sorted(table["law"].unique())])
    out = []
    for law, preset in keys:
        mask = ran & (table["law"] == law)
        if preset is not None:
            mask &= table["preset"] == preset
        out.append((f"{law} ({preset})" if preset is not None else law, law, preset,
                    table[mask]))
    return out


def band(table, figures=None):
    """The predictive band of a sweep: percentiles of the paper's figures, per law (and per
    preset where the results hold more than one).

    Parameters
    ----------
    table : pandas.DataFrame
        Sweep results with a ``law`` column.
    figures : dict, optional
        ``{law: {metric: value}}``, default the paper's experimental figures
        (:data:`pneumo_fmu.model.metrics.PAPER_FIGURES`).

    Returns
    -------
    list of dict
        One per (group, metric) over the cases that ran: ``group`` (the law, or "law
        (preset)"), ``law``, ``preset`` (None unless the presets vary), ``metric``,
        ``cases``, ``p5``, ``p50``, ``p95`` (in the metric's unit), ``paper`` (the figure of
        the paper's experiment with that law; None if the paper gives none) and
        ``paper_rank``: the fraction of cases whose value is below the paper's figure (0:
        every case is above it, 1: every case is below it).
    """
    figures = PAPER_FIGURES if figures is None else figures
    out = []
    for label, law, preset, sub in _band_groups(table):
        for m in dict.fromkeys(k for f in figures.values() for k in f):
            if m not in sub.columns:
                continue
            v = sub[m].to_numpy(dtype=float, na_value=np.nan)
            v = v[np.isfinite(v)]
            paper = figures.get(law, {}).get(m)
            row = {"group": label, "law": law, "preset": preset, "metric": m,
                   "cases": int(v.size), "paper": paper,
                   "paper_rank": (float(np.mean(v < paper)) if paper is not None and v.size
                                  else None)}
            for q in BAND_PERCENTILES:
                row[f"p{q}"] = float(np.percentile(v, q)) if v.size else None
            out.append(row)
    return out


def format_band(rows):
    """The band of :func:`band` as an indented text table."""
    if not rows:
        return "  no band: the results have no law column or no case ran"
    cols = " / ".join(f"{q} %" for q in BAND_PERCENTILES)
    width = max(11, *(len(r["group"]) for r in rows))
    lines = [f"  predictive band ({cols} of the cases that ran) and the paper's experiment",
             f"  {'law':<{width}s} {'metric':<30s} {'cases':>5s} {'p5':>9s} {'p50':>9s} "
             f"{'p95':>9s} {'paper':>8s}  paper's place"]
    for r in rows:
        unit = METRIC_UNITS.get(r["metric"], "")
        vals = " ".join("        -" if r[f"p{q}"] is None else f"{r[f'p{q}']:9.3g}"
                        for q in BAND_PERCENTILES)
        if r["paper"] is None:
            paper, place = "       -", "(no figure in the paper)"
        else:
            paper = f"{r['paper']:8.3g}"
            rank = r["paper_rank"]
            inside = r["p5"] <= r["paper"] <= r["p95"]
            place = (f"{100 * rank:.0f} % of the cases below it, "
                     + ("inside the 5-95 % band" if inside else "OUTSIDE the 5-95 % band"))
        lines.append(f"  {r['group']:<{width}s} {r['metric'] + ' [' + unit + ']':<30s} "
                     f"{r['cases']:5d} {vals} {paper}  {place}")
    return "\n".join(lines)


def plot_band(table, outdir, figures=None):
    """Draw the predictive band against the paper's figures: ``band.png`` in ``outdir``.

    One panel per metric, logarithmic; per law (and preset, as in :func:`band`), every case
    (dot), the 5-95 % band (bar) with the median (line), and the paper's experimental figure
    (star).

    Returns
    -------
    Path
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = band(table, figures)
    metrics = list(dict.fromkeys(r["metric"] for r in rows))
    groups = {label: sub for label, _, _, sub in _band_groups(table)}
    laws = list(dict.fromkeys(r["group"] for r in rows))
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, max(1, len(metrics)), figsize=(4.4 * max(1, len(metrics)), 3.8),
                             squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, m in zip(axes.flat, metrics, strict=False):
        for i, law in enumerate(laws):
            r = next((r for r in rows if r["group"] == law and r["metric"] == m), None)
            if r is None or not r["cases"]:
                continue
            v = groups[law][m].to_numpy(dtype=float, na_value=np.nan)
            v = v[np.isfinite(v)]
            jitter = np.random.default_rng(0).uniform(-0.28, 0.28, v.size)
            ax.scatter(i + jitter, v, s=8, alpha=0.35, color=colours[i % len(colours)],
                       edgecolors="none", label="cases" if i == 0 else None)
            ax.vlines(i + 0.36, r["p5"], r["p95"], color=colours[i % len(colours)], lw=6,
                      label="5-95 % band" if i == 0 else None)
            ax.hlines(r["p50"], i - 0.3, i + 0.42, color="k", lw=1.5,
                      label="median" if i == 0 else None)
            if r["paper"] is not None:
                ax.plot(i, r["paper"], marker="*", ms=14, color="tab:red", ls="none",
                        label="paper (experiment)" if i == 0 else None)
        ax.set_yscale("log")
        _plain_ticks(ax.yaxis)
        ax.set_xticks(range(len(laws)), laws)
        ax.set_xlim(-0.6, len(laws) - 0.4)
        ax.set_ylabel(METRIC_LABELS.get(m, m))
        ax.grid(True, axis="y", alpha=0.4)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="upper center", ncol=len(handles), frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.9))
    path = outdir / "band.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_report(table, outdir, bounds=None):
    """Draw the robustness map and the histograms of a sweep as PNG files.

    Parameters
    ----------
    table : pandas.DataFrame
        Sweep results.
    outdir : str or Path
        Folder, created if missing.
    bounds : dict, optional
        As for :func:`summarize`; the max position error bound is drawn on the plots.

    Returns
    -------
    list of Path
        ``robustness_map.png``: max position error [mm] against each swept parameter, one
        panel per parameter, one colour per law, failed cases as crosses along the top;
        ``histograms.png``: histograms of the metrics per law; and, when exactly two
        parameters were swept on a grid, ``grid_map.png``: the max position error over
        that grid as colour, one panel per law.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    from ..plots import save_figure
    from .units import axis_label

    bounds = default_bounds(table) if bounds is None else dict(bounds)
    bound = bounds.get("max_pos_error_mm")
    outdir = Path(outdir)
    try:
        outdir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OSError(f"cannot create {outdir}: {exc.strerror or exc}") from None
    files = []

    def save(fig, name):
        files.append(save_figure(fig, outdir / name))

    groups = _groups(table)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    markers = "os^Dv<>"
    swept = swept_columns(table)
    err_all = table["max_pos_error_mm"].to_numpy(dtype=float, na_value=np.nan)
    finite = err_all[np.isfinite(err_all)]
    logy = _log_axis(np.append(finite, bound if bound else []))
    top = max([*finite, bound or 0.0, 1e-3]) * (2.0 if logy else 1.1)

    # robustness map
    axes_names = swept or ["case_index"]
    ncol = min(3, len(axes_names))
    nrow = math.ceil(len(axes_names) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.6 * ncol, 3.6 * nrow), squeeze=False)
    for ax, name in zip(axes.flat, axes_names, strict=False):
        for i, (group, sub) in enumerate(groups):
            label = ", ".join(map(str, group.values())) or "all"
            ok = (sub["status"] == "ok").to_numpy()
            x = sub[name].to_numpy(dtype=float) * axis_label(name)[1]  # Pa shown in bar
            y = sub["max_pos_error_mm"].to_numpy(dtype=float, na_value=np.nan)
            ax.scatter(x[ok], y[ok], s=14, alpha=0.7, color=colours[i % len(colours)],
                       marker=markers[i % len(markers)], label=label, edgecolors="none")
            if (~ok).any():
                ax.scatter(x[~ok], np.full((~ok).sum(), top), marker="x", color="k", s=22,
                           label="failed" if i == 0 else None)
        if bound:
            ax.axhline(bound, color="tab:red", ls="--", lw=1.2, label=f"bound {bound:g} mm")
        if logy:
            ax.set_yscale("log")
            _plain_ticks(ax.yaxis)
        x_all = table[name].to_numpy(dtype=float)
        if _log_spaced(x_all):
            ax.set_xscale("log")
            _plain_ticks(ax.xaxis)
        ax.set_xlabel(axis_label(name)[0], fontsize=9)
        ax.xaxis.set_major_locator(MaxNLocator(nbins=6))
        ax.set_ylabel("max position error [mm]")
        ax.grid(True, alpha=0.4, which="both" if logy else "major")
    for ax in list(axes.flat)[len(axes_names):]:
        ax.set_visible(False)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    unique = dict(zip(labels, handles, strict=True))
    fig.legend(unique.values(), unique.keys(), loc="upper center", ncol=len(unique),
               frameon=False, bbox_to_anchor=(0.5, 1.0),
               title="robustness map: max position error against the swept parameters")
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.55 / fig.get_figheight()))
    path = outdir / "robustness_map.png"
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    files.append(path)

    # histograms
    metrics = [m for m in _HIST_METRICS
               if m in table.columns and np.isfinite(table[m].to_numpy(dtype=float,
                                                                       na_value=np.nan)).any()]
    if metrics:
        ncol = min(3, len(metrics))
        nrow = math.ceil(len(metrics) / ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(4.6 * ncol, 3.4 * nrow), squeeze=False)
        for ax, m in zip(axes.flat, metrics, strict=False):
            values = table[m].to_numpy(dtype=float, na_value=np.nan)
            v = values[np.isfinite(values)]
            logx = _log_axis(v) and (v > 0).all()
            bins = (np.geomspace(v.min(), v.max(), 30) if logx else
                    np.linspace(v.min(), v.max() if v.max() > v.min() else v.min() + 1, 30))
            for i, (group, sub) in enumerate(groups):
                g = sub[m].to_numpy(dtype=float, na_value=np.nan)
                ax.hist(g[np.isfinite(g)], bins=bins, histtype="step", lw=1.6,
                        color=colours[i % len(colours)],
                        label=", ".join(map(str, group.values())) or "all")
            if m in bounds:
                ax.axvline(bounds[m], color="tab:red", ls="--", lw=1.2,
                           label=f"bound {bounds[m]:g} {METRIC_UNITS.get(m, '')}".rstrip())
            if logx:
                ax.set_xscale("log")
                _plain_ticks(ax.xaxis)
            ax.set_xlabel(METRIC_LABELS.get(m, m))
            ax.set_ylabel("cases")
            ax.yaxis.set_major_locator(MaxNLocator(integer=True))
            ax.grid(True, alpha=0.4)
            ax.legend(fontsize=8)
        for ax in list(axes.flat)[len(metrics):]:
            ax.set_visible(False)
        save(fig, "histograms.png")

    # a two-parameter grid as a colour map
    if len(swept) == 2 and _is_grid(table, swept):
        xs, ys = (np.sort(table[c].unique()) for c in swept)
        n = len(groups)
        fig, axes = plt.subplots(1, n, figsize=(5.2 * n, 4.2), squeeze=False)
        vmax = max(finite.max() if finite.size else 1.0, bound or 0.0)
        for ax, (group, sub) in zip(axes.flat, groups, strict=True):
            grid = np.full((len(ys), len(xs)), np.nan)
            for _, r in sub.iterrows():
                if r["status"] == "ok":
                    grid[np.searchsorted(ys, r[swept[1]]), np.searchsorted(xs, r[swept[0]])] = \
                        r["max_pos_error_mm"]
            cmap = plt.get_cmap("viridis").copy()
            cmap.set_bad("0.85")
            im = ax.imshow(grid, origin="lower", aspect="auto", cmap=cmap, vmin=0, vmax=vmax)
            ax.set_xticks(range(len(xs)), [f"{x * axis_label(swept[0])[1]:g}" for x in xs])
            ax.set_yticks(range(len(ys)), [f"{y * axis_label(swept[1])[1]:g}" for y in ys])
            for (j, i), val in np.ndenumerate(grid):
                text = "-" if not np.isfinite(val) else f"{val:.2g}"
                ax.text(i, j, text, ha="center", va="center", fontsize=8,
                        color="w" if np.isfinite(val) and val < 0.6 * vmax else "k")
            ax.set_xlabel(axis_label(swept[0])[0])
            ax.set_ylabel(axis_label(swept[1])[0])
            ax.set_title((", ".join(map(str, group.values())) or "all")
                         + " (grey: no row, or a failed case)", fontsize=10)
            fig.colorbar(im, ax=ax, label="max position error [mm]")
        save(fig, "grid_map.png")
    return files
