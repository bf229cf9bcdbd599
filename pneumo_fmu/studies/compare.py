"""Side-by-side comparison of the paper's laws and the options beyond the paper.

``pneumo-fmu compare`` runs each configuration of :data:`CONFIGURATIONS` on a plant (the
realistic one by default; ``--plant bench`` gives the bench rows of docs/bench.md) for each
scenario, prints one table (max, steady-state and RMS
position error, max pressure error, total variation of each input, air consumption, reaching
time), writes it as ``compare.csv`` and ``compare.md``, and draws, per scenario, the errors,
the controls and the amplitude spectrum of the inputs of every configuration side by side
(``compare_<scenario>.png``).

Every metric comes from :mod:`pneumo_fmu.model.metrics`.
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

__all__ = [
    "CONFIGURATIONS",
    "COLUMNS",
    "compare",
    "command_line",
    "format_table",
    "markdown_table",
    "add_compare_command",
]

#: ``(label, preset, options)`` of each row compared by default: a preset of
#: :data:`pneumo_fmu.model.config.PRESETS` and the options that override it (fields of
#: :data:`~pneumo_fmu.model.config.PRESET_OPTIONS`). The ``run with`` column of the table is
#: the ``pneumo-fmu simulate`` options that run the same configuration.
CONFIGURATIONS = (
    ("paper: twisting + SMC (33)", "paper", {}),
    ("paper: prescribed + SMC (33)", "paper", {"law": "prescribed"}),
    ("implicit twisting + implicit SMC", "paper", {"discretization": "implicit"}),
    ("implicit prescribed + implicit SMC", "paper",
     {"law": "prescribed", "discretization": "implicit"}),
    ("twisting + super-twisting", "paper", {"pressure_law": "super-twisting"}),
    ("low-chattering (explicit)", "low-chattering", {}),
    ("low-chattering (implicit)", "low-chattering", {"discretization": "implicit"}),
    ("continuous twisting + observer", "continuous", {"law": "continuous-twisting"}),
    ("discontinuous integral + observer", "continuous", {"law": "discontinuous-integral"}),
    ("continuous: super-twisting on sigma + observer", "continuous", {}),
    ("continuous (implicit)", "continuous", {"discretization": "implicit"}),
    ("continuous without observer", "continuous",
     {"observer": "none", "differentiator": "levant", "accel": "model"}),
    ("paper, min-air pressure", "paper", {"pressure_reference": "min-air"}),
    ("continuous, min-air pressure", "continuous", {"pressure_reference": "min-air"}),
)


def command_line(preset, options):
    """The ``pneumo-fmu simulate`` options of a configuration, as one string.

    >>> command_line("low-chattering", {"discretization": "implicit"})
    '--preset low-chattering --discretization implicit'
    >>> command_line("paper", {})
    '--preset paper'
    """
    from ..model.config import option_flag

    return " ".join([f"--preset {preset}", *(option_flag(k, v) for k, v in options.items())])


#: Columns of the table: (key, header, format).
COLUMNS = (
    ("scenario", "scenario", "{}"),
    ("configuration", "configuration", "{}"),
    ("run_with", "run with", "{}"),
    ("max_pos_error_mm", "max |e_y| [mm]", "{:.3f}"),
    ("steady_pos_error_mm", "steady |e_y| [mm]", "{:.3f}"),
    ("rms_pos_error_mm", "RMS e_y [mm]", "{:.3f}"),
    ("max_pressure_error_bar", "max |e_p| [bar]", "{:.4f}"),
    ("tv_uP_V_per_s", "TV u_P [V/s]", "{:.0f}"),
    ("tv_uN_V_per_s", "TV u_N [V/s]", "{:.0f}"),
    ("air_g", "air [g]", "{:.2f}"),
    ("reaching_time_s", "reaching [s]", "{:.3f}"),
    ("deflection_mm", "deflection [mm]", "{:.3f}"),
)


def _config(scenario, preset, options, plant="realistic", stop_time=None):
    from ..model.config import preset_config

    return preset_config(preset, scenario=scenario, plant=plant, stop_time=stop_time, **options)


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
        lines.append("  ".join(c.ljust(w) if i < 3 else c.rjust(w)
                               for i, (c, w) in enumerate(zip(line, widths, strict=True))))
        if n == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)


def markdown_table(rows):
    """The comparison table in Markdown."""
    head = "| " + " | ".join(h for _, h, _ in COLUMNS) + " |"
    rule = "|" + "|".join("---" if i < 3 else "---:" for i in range(len(COLUMNS))) + "|"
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


def plot_comparison(runs, outdir, scenario, plant="realistic"):
    """Draw the runs of one scenario side by side into ``compare_<scenario>.png``.

    Parameters
    ----------
    runs : list of (str, numpy structured array)
        Label and result of each configuration.
    outdir : str or Path
    scenario : str
    plant : str
        The plant fidelity, for the title.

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
    fig.suptitle(f"{plant} plant, {scenario} scenario: errors, inputs and their spectra",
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
    configs : sequence of (str, str, dict), optional
        Label, preset and overriding options of each configuration; default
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
    from ..engines.monolithic import simulate_reference
    from ..model.metrics import rms_position_error

    configs = CONFIGURATIONS if configs is None else tuple(configs)
    if engine not in ("reference", "fmu"):
        raise ValueError(f"engine {engine!r} is not one of reference, fmu")
    rows = []
    figures = []
    for scenario in scenarios:
        runs = []
        for label, preset, options in configs:
            config = _config(scenario, preset, options, plant, stop_time)
            if engine == "reference":
                result = simulate_reference(config)
            else:
                from ..engines.master import co_simulate

                result = co_simulate(config, fmu_dir, "gauss-seidel")
            row = {"scenario": scenario, "configuration": label,
                   "run_with": command_line(preset, options), **result.metrics,
                   "rms_pos_error_mm": rms_position_error(result.data)}
            rows.append(row)
            runs.append((label, result.data))
            if echo:
                echo(f"  ran {scenario:<11s} {label} ({result.wall_time:.2f} s)")
        if out is not None and plot:
            figures.append(plot_comparison(runs, out, scenario, plant))
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        _write_csv(out / "compare.csv", rows)
        (out / "compare.md").write_text(markdown_table(rows))
    return rows


def _cmd_compare(args):
    from ..model.reference import SCENARIOS

    scenarios = tuple(args.scenario) if args.scenario else tuple(
        s for s in SCENARIOS if args.plant != "bench" or s != "disturbance")
    if args.engine == "fmu":
        from ..fmi.build import ensure_fmus

        ensure_fmus(args.fmu_dir, echo=lambda line: print(line, file=sys.stderr))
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
    from ..model.params import PLANT_FIDELITIES
    from ..model.reference import SCENARIOS

    cmp = subparsers.add_parser(
        "compare", help="run the paper's laws and the options beyond the paper side by side")
    cmp.add_argument("--out", default="compare", metavar="DIR",
                     help="folder of compare.csv, compare.md and the figures (default: compare)")
    cmp.add_argument("--scenario", choices=SCENARIOS, action="append", default=None,
                     help="scenario to run (repeatable; default: all, but disturbance on the "
                          "bench plant, which does not model the load step)")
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
