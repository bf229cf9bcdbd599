"""Side-by-side comparison of the paper's laws and the options beyond the paper.

``pneumo-fmu compare`` runs each configuration of :data:`CONFIGURATIONS` on the realistic
plant for the tracking and convergence scenarios, prints one table (max, steady-state and RMS
position error, max pressure error, total variation of each input, air consumption, reaching
time), writes it as ``compare.csv`` and ``compare.md``, and draws, per scenario, the errors,
the controls and the amplitude spectrum of the inputs of every configuration side by side
(``compare_<scenario>.png``).

Every metric comes from :mod:`pneumo_fmu.metrics`.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

__all__ = [
    "CONFIGURATIONS",
    "CHATTERING_FREE",
    "COLUMNS",
    "compare",
    "format_table",
    "markdown_table",
    "add_compare_command",
]

#: Gains of the chattering-free configuration: the switching gains cover only the residual
#: left by the nominal equivalent control and the differentiator's estimate of the unmodelled
#: acceleration (lambda 15 1/s, lambda_m 20 m/s3, lambda_M 60 m/s3; the other gains are the
#: defaults: L_p = 1e5 Pa/s2 for the super-twisting, L_a = 1e4 m/s4 and order 2 for the
#: differentiator).
CHATTERING_FREE_GAINS = {"lambda_": 15.0, "lambda_m": 20.0, "lambda_M": 60.0}

#: The chattering-free configuration: super-twisting pressure law, nominal equivalent
#: control, Levant's differentiator with the nominal model as the known part of v'.
CHATTERING_FREE = {
    "law": "twisting",
    "pressure_law": "super-twisting",
    "equivalent_control": True,
    "differentiator": "levant",
    "accel": "model",
    "gains": CHATTERING_FREE_GAINS,
}

#: ``(label, SimulationConfig keyword arguments)`` compared by default; ``gains`` is a dict
#: of :class:`ControllerGains` fields.
CONFIGURATIONS = (
    ("paper: twisting + SMC (33)", {"law": "twisting"}),
    ("paper: prescribed + SMC (33)", {"law": "prescribed"}),
    ("implicit twisting + implicit SMC", {"law": "twisting", "discretization": "implicit"}),
    ("implicit prescribed + implicit SMC", {"law": "prescribed", "discretization": "implicit"}),
    ("twisting + super-twisting", {"law": "twisting", "pressure_law": "super-twisting"}),
    ("low-chattering (explicit)", CHATTERING_FREE),
    ("low-chattering (implicit)", {**CHATTERING_FREE, "discretization": "implicit"}),
)

#: Columns of the table: (key, header, format).
COLUMNS = (
    ("scenario", "scenario", "{}"),
    ("configuration", "configuration", "{}"),
    ("max_pos_error_mm", "max |e_y| [mm]", "{:.3f}"),
    ("steady_pos_error_mm", "steady |e_y| [mm]", "{:.3f}"),
    ("rms_pos_error_mm", "RMS e_y [mm]", "{:.3f}"),
    ("max_pressure_error_bar", "max |e_p| [bar]", "{:.4f}"),
    ("tv_uP_V_per_s", "TV u_P [V/s]", "{:.0f}"),
    ("tv_uN_V_per_s", "TV u_N [V/s]", "{:.0f}"),
    ("air_g", "air [g]", "{:.2f}"),
    ("reaching_time_s", "reaching [s]", "{:.3f}"),
)


def _config(scenario, options, plant="realistic", stop_time=None, engine_kw=None):
    from .params import ControllerGains
    from .simulation import SimulationConfig

    kw = dict(options)
    gains = kw.pop("gains", None)
    if isinstance(gains, dict):
        gains = ControllerGains(**gains)
    if gains is not None:
        kw["gains"] = gains
    kw.update(engine_kw or {})
    return SimulationConfig(scenario=scenario, plant=plant, stop_time=stop_time, **kw)


def _cell(key, fmt, row):
    value = row.get(key)
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return fmt.format(value)


def format_table(rows):
    """The comparison table as aligned plain text (one line per run)."""
    cells = [[h for _, h, _ in COLUMNS]]
    cells += [[_cell(k, f, r) for k, _, f in COLUMNS] for r in rows]
    widths = [max(len(c[i]) for c in cells) for i in range(len(COLUMNS))]
    lines = []
    for n, line in enumerate(cells):
        lines.append("  ".join(c.ljust(w) if i < 2 else c.rjust(w)
                               for i, (c, w) in enumerate(zip(line, widths, strict=True))))
        if n == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)


def markdown_table(rows):
    """The comparison table in Markdown."""
    head = "| " + " | ".join(h for _, h, _ in COLUMNS) + " |"
    rule = "|" + "|".join("---" if i < 2 else "---:" for i in range(len(COLUMNS))) + "|"
    body = ["| " + " | ".join(_cell(k, f, r) for k, _, f in COLUMNS) + " |" for r in rows]
    return "\n".join([head, rule, *body]) + "\n"


def _write_csv(path, rows):
    keys = [k for k, _, _ in COLUMNS]
    tmp = Path(str(path) + ".tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(keys)
        for r in rows:
            w.writerow(["" if r.get(k) is None else r.get(k) for k in keys])
    tmp.replace(path)


def amplitude_spectrum(t, u):
    """One-sided amplitude spectrum of a uniformly sampled signal, mean removed, Hann window.

    Parameters
    ----------
    t, u : array_like
        Time [s] and signal [V].

    Returns
    -------
    tuple of numpy.ndarray
        ``(f [Hz], |U(f)| [V])``, the amplitude of each sinusoid (window-corrected).
    """
    import numpy as np

    t = np.asarray(t, dtype=float)
    u = np.asarray(u, dtype=float)
    dt = float(np.mean(np.diff(t)))
    win = np.hanning(u.size)
    spec = np.fft.rfft((u - u.mean()) * win)
    amp = 2.0 * np.abs(spec) / win.sum()
    return np.fft.rfftfreq(u.size, dt), amp


def plot_comparison(runs, outdir, scenario):
    """Draw the runs of one scenario side by side into ``compare_<scenario>.png``.

    Parameters
    ----------
    runs : list of (str, numpy structured array)
        Label and result of each configuration.
    outdir : str or Path
    scenario : str

    Returns
    -------
    Path
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(runs)
    fig, axes = plt.subplots(5, n, figsize=(3.1 * n, 12.5), sharex="row", sharey="row",
                             squeeze=False)
    for j, (label, d) in enumerate(runs):
        t = d["time"]
        col = axes[:, j]
        col[0].plot(t, (d["y"] - d["y_d"]) * 1e3, lw=0.6)
        col[0].set_title(label, fontsize=8.5)
        col[1].plot(t, (d["p_P"] - d["p_Pd"]) / 1e5, lw=0.6, color="C1")
        col[2].plot(t, d["u_P"], lw=0.4, color="C2")
        col[3].plot(t, d["u_N"], lw=0.4, color="C3")
        for name, color in (("u_P", "C2"), ("u_N", "C3")):
            f, amp = amplitude_spectrum(t, d[name])
            col[4].loglog(f[1:], amp[1:], lw=0.5, color=color, label=name, alpha=0.85)
        for ax in col:
            ax.grid(True, which="both", lw=0.3)
        col[3].set_xlabel("time [s]", fontsize=8)
        col[4].set_xlabel("frequency [Hz]", fontsize=8)
    axes[0, 0].set_ylabel("$y - y_d$ [mm]")
    axes[1, 0].set_ylabel("$p_P - p_{Pd}$ [bar]")
    axes[2, 0].set_ylabel("$u_P$ [V]")
    axes[3, 0].set_ylabel("$u_N$ [V]")
    axes[4, 0].set_ylabel("amplitude of $u$ [V]")
    axes[4, 0].legend(fontsize=8)
    axes[2, 0].set_ylim(-10.5, 10.5)
    axes[3, 0].set_ylim(-10.5, 10.5)
    if scenario == "convergence":
        axes[0, 0].set_yscale("symlog", linthresh=1.0)
    fig.suptitle(f"realistic plant, {scenario} scenario: errors, inputs and their spectra",
                 fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.98))
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    path = outdir / f"compare_{scenario}.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def compare(configs=None, scenarios=("tracking", "convergence"), *, engine="reference",
            fmu_dir="dist", plant="realistic", stop_time=None, out=None, plot=True,
            echo=None):
    """Run configurations on a plant and tabulate their metrics.

    Parameters
    ----------
    configs : sequence of (str, dict), optional
        Label and :class:`~pneumo_fmu.simulation.SimulationConfig` keyword arguments of each
        configuration (``gains`` may be a dict of gain fields); default
        :data:`CONFIGURATIONS`.
    scenarios : sequence of {"tracking", "convergence"}
    engine : {"reference", "fmu"}
        The monolithic library loop, or the three FMUs co-simulated by the fmpy master
        (Gauss-Seidel), from ``fmu_dir``.
    fmu_dir : str or Path
    plant : {"ideal", "realistic"}
    stop_time : float, optional
        [s]; default: the scenario's (8 s tracking, 4 s convergence).
    out : str or Path, optional
        Folder for ``compare.csv``, ``compare.md`` and the figures (none written if None).
    plot : bool
        Draw the figures (when ``out`` is given).
    echo : callable, optional
        Called with a progress line per run.

    Returns
    -------
    list of dict
        One row per (scenario, configuration): the keys of :data:`COLUMNS`.
    """
    from .metrics import rms_position_error
    from .simulation import simulate_reference

    configs = CONFIGURATIONS if configs is None else tuple(configs)
    if engine not in ("reference", "fmu"):
        raise ValueError(f"engine {engine!r} is not one of reference, fmu")
    rows = []
    figures = []
    for scenario in scenarios:
        runs = []
        for label, options in configs:
            config = _config(scenario, options, plant, stop_time)
            if engine == "reference":
                result = simulate_reference(config)
            else:
                from .master import co_simulate

                result = co_simulate(config, fmu_dir, "gauss-seidel")
            row = {"scenario": scenario, "configuration": label, **result.metrics,
                   "rms_pos_error_mm": rms_position_error(result.data)}
            rows.append(row)
            runs.append((label, result.data))
            if echo:
                echo(f"  ran {scenario:<11s} {label} ({result.wall_time:.2f} s)")
        if out is not None and plot:
            figures.append(plot_comparison(runs, out, scenario))
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        _write_csv(out / "compare.csv", rows)
        (out / "compare.md").write_text(markdown_table(rows))
    return rows


def _cmd_compare(args):
    from .reference import SCENARIOS

    scenarios = tuple(args.scenario) if args.scenario else SCENARIOS
    if args.engine == "fmu":
        from .cli import _ensure_fmus

        _ensure_fmus(args.fmu_dir)
    print(f"pneumo-fmu compare: engine {args.engine}, plant {args.plant}, "
          f"scenarios {', '.join(scenarios)}")
    rows = compare(scenarios=scenarios, engine=args.engine, fmu_dir=args.fmu_dir,
                   plant=args.plant, stop_time=args.stop_time, out=args.out,
                   plot=not args.no_plot)
    print(format_table(rows))
    if args.out:
        print(f"  table written to {args.out}/compare.csv and {args.out}/compare.md")
        if not args.no_plot:
            print(f"  figures written to {args.out}/compare_<scenario>.png")
    return 0


def add_compare_command(subparsers):
    """Register ``compare`` on the CLI's subparsers (``argparse`` sub-parser action).

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The result of ``parser.add_subparsers(...)`` of :func:`pneumo_fmu.cli.build_parser`.

    Returns
    -------
    argparse.ArgumentParser
        The ``compare`` parser.
    """
    from .params import PLANT_FIDELITIES
    from .reference import SCENARIOS

    cmp = subparsers.add_parser(
        "compare", help="run the paper's laws and the options beyond the paper side by side")
    cmp.add_argument("--out", default="compare", metavar="DIR",
                     help="folder of compare.csv, compare.md and the figures (default: compare)")
    cmp.add_argument("--scenario", choices=SCENARIOS, action="append", default=None,
                     help="scenario to run (repeatable; default: all)")
    cmp.add_argument("--engine", choices=("reference", "fmu"), default="reference",
                     help="reference: the monolithic library loop (default); fmu: the FMUs")
    cmp.add_argument("--fmu-dir", default="dist", metavar="DIR",
                     help="folder of the FMUs for --engine fmu (default: dist)")
    cmp.add_argument("--plant", choices=PLANT_FIDELITIES, default="realistic",
                     help="plant fidelity (default: realistic)")
    cmp.add_argument("--stop-time", type=float, default=None, metavar="S",
                     help="stop time [s] (default: 8 for tracking, 4 for convergence)")
    cmp.add_argument("--no-plot", action="store_true", help="do not draw the figures")
    cmp.set_defaults(func=_cmd_compare)
    return cmp
