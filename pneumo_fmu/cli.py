"""Command-line interface: the ``pneumo-fmu`` command and its subcommands.

``pneumo-fmu COMMAND --help`` describes each, with examples (:data:`EXAMPLES`, also shown by
docs/cli.md). Every error a user can cause (a bad option, a parameter out of range, an
unwritable file) ends with a one-line message on stderr and a non-zero exit status, never a
traceback.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import signal
import sys
import time

from .cli_text import (  # EXAMPLES, gain_rows, plant_parameter_rows: re-exported
    DESCRIPTION,
    DESCRIPTIONS,
    EXAMPLES,
    JACOBI_NOTE,
    PROG,
    gain_rows,
    plant_parameter_rows,
)
from .cli_text import epilog as _epilog
from .cli_text import format_metrics as _format_metrics
from .cli_text import gain_names as _gain_names
from .cli_text import table as _table
from .cli_text import timing_line as _timing_line

__all__ = ["main", "build_parser"]


class UsageError(Exception):
    """A bad command line (reported in one line, exit status 2)."""


class _Formatter(argparse.HelpFormatter):
    """Help text wrapped to the terminal, but indented paragraphs (the examples) kept as
    written."""

    def _fill_text(self, text, width, indent):
        out = []
        for para in text.split("\n\n"):
            if para.startswith(" ") or "\n  " in para:
                out.append("\n".join(indent + line for line in para.splitlines()))
            else:
                out.append(super()._fill_text(para, width, indent))
        return "\n\n".join(out)


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line, with no usage dump."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", _Formatter)
        super().__init__(*args, **kwargs)

    def error(self, message):
        raise UsageError(message)


def _name_value(text):
    """``(NAME, VALUE text)`` of a NAME=VALUE option."""
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    return key.strip(), value


def _key_values(text):
    key, value = _name_value(text)
    try:
        return key, float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"value of {key} is not a number: {value!r}") from None


def _plant_key_values(text):
    """NAME=VALUE of ``--plant-param``: a number, or a word for a choice (e.g. a friction
    structure)."""
    key, value = _name_value(text)
    try:
        return key, float(value)
    except ValueError:
        return key, value.strip()


def build_parser():
    """The argument parser of ``pneumo-fmu``."""
    from . import __version__
    from .engines.couplings import COUPLINGS
    from .model.config import PRESETS
    from .model.params import PLANT_FIDELITIES
    from .model.reference import SCENARIOS
    from .studies.codec import OPTIONS

    first = (EXAMPLES["simulate"][0], EXAMPLES["gains"][0], EXAMPLES["compare"][0],
             EXAMPLES["sweep"][0])
    parser = _Parser(prog=PROG, description=DESCRIPTION, epilog="examples:\n\n" + "\n".join(
        f"  {cmd}\n      {what}" for cmd, what in first))
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser,
                                metavar="COMMAND", title="commands")

    build = sub.add_parser("build", help="build the FMUs (the three of the loop and the "
                           "closed loop PneumaticServo.fmu) and the SSP package")
    build.add_argument("--out", default="dist", metavar="DIR",
                       help="output folder (default: dist)")
    build.add_argument("--fmi", choices=("2", "3", "both"), default="both",
                       help="FMI version: 2 (the four FMUs and the SSP package in DIR), 3 (FMI "
                       "3.0 variants of the three of the loop in DIR/fmi3/, same file names) "
                       "or both (default: both)")
    build.add_argument("--cross-check", metavar="DIR", default=None,
                       help="also write the FMI cross-check layout of the FMUs into DIR "
                       "(fmus/<FMI>/cs/linux64/pneumo-fmu/<version>/<NAME>/)")
    build.set_defaults(func=_cmd_build)

    sim = sub.add_parser("simulate", help="run the closed loop and print its metrics")
    sim.add_argument("--engine", choices=("fmu", "reference", "libcosim", "ecos"),
                     default="fmu",
                     help="fmu: co-simulate the three FMUs with the fmpy master (default); "
                     "reference: the monolithic library loop; libcosim: the SSP package in "
                     "libcosim (needs the libcosim extra); ecos: the three FMUs in Vico's "
                     "ecos (needs the ecos extra)")
    sim.add_argument("--coupling", choices=COUPLINGS, default=None,
                     help="master algorithm of the fmu engine (default: gauss-seidel; "
                     "libcosim and ecos are always jacobi)")
    sim.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                     help="FMI version of the FMUs the fmu and ecos engines run: 2, or 3 "
                     "(the FMI 3.0 variants in FMU_DIR/fmi3/) (default: 2)")
    sim.add_argument("--isolated", action="store_true",
                     help="ecos engine: run each FMU in its own proxyfmu process")
    sim.add_argument("--fmu-dir", default="dist", metavar="DIR",
                     help="folder of the FMUs, built there when missing or out of date "
                     "(default: dist)")
    sim.add_argument("--preset", choices=tuple(PRESETS), default="paper",
                     help="named controller configuration (default: paper, the paper's laws); "
                     "low-chattering and continuous go beyond the paper; the options below "
                     "override it (`pneumo-fmu gains --preset NAME` shows its gains, "
                     "docs/controller.md what each does)")

    def preset_option(name, text):
        """``--NAME``: one of the preset options, None (the preset's) unless given."""
        sim.add_argument("--" + name.replace("_", "-"), choices=OPTIONS[name], default=None,
                         help=f"{text} (default: the preset's)")

    preset_option("law", "position law: twisting (34), prescribed convergence (35)-(36), or a "
                  "continuous law: continuous-twisting, discontinuous-integral, super-twisting "
                  "(on s1' + c s1)")
    preset_option("pressure_law", "pressure law: smc, the paper's first-order law (33), or "
                  "super-twisting")
    preset_option("discretization", "sampling of the sign functions: explicit (the paper's) or "
                  "implicit (backward Euler)")
    sim.add_argument("--equivalent-control", action=argparse.BooleanOptionalAction,
                     default=None, help="compensate the nominal alpha (23) and Phi (24) "
                     "(default: the preset's)")
    preset_option("differentiator", "derivative of the measured velocity: difference "
                  "(filtered, the paper's) or levant")
    preset_option("observer", "state observer: none (the measurements, the paper's) or "
                  "high-gain (on model (3), driven by the known inputs)")
    sim.add_argument("--scenario", choices=SCENARIOS, default="tracking",
                     help="reference: tracking (+/-125 mm moves and dwells), convergence, or "
                     "disturbance (tracking with a 50 N load step during the high dwell) "
                     "(default: tracking)")
    sim.add_argument("--pressure-reference", choices=OPTIONS["pressure_reference"], default=None,
                     help="pressure reference: paper (the profile between p_lo and p_hi, the "
                     "default) or min-air (the lowest pressures the motion allows)")
    sim.add_argument("--plant", choices=PLANT_FIDELITIES, default="realistic",
                     help="plant fidelity (default: realistic)")
    sim.add_argument("--stop-time", type=float, default=None, metavar="S",
                     help="stop time [s] (default: 8 for tracking, 4 for convergence)")
    sim.add_argument("--step", type=float, default=1e-3, metavar="TS",
                     help="controller sampling period Ts [s] (default: 0.001)")
    sim.add_argument("--accel", choices=OPTIONS["accel"], default=None,
                     help="acceleration estimate of the controller: differentiate the measured "
                     "velocity, or the nominal model (default: the preset's, differentiate)")
    sim.add_argument("--seed", type=int, default=None, help="sensor-noise seed (default: 0)")
    sim.add_argument("--plant-param", type=_plant_key_values, action="append", default=None,
                     metavar="NAME=VALUE", help="change a parameter of the plant only (the "
                     "controller keeps its nominal model), SI units, e.g. M=25 [kg] or "
                     "effects.F_c=40 [N]; repeat it for several; `pneumo-fmu plant-params` "
                     "lists the names, units, defaults and ranges")
    sim.add_argument("--reference-param", type=_key_values, action="append", default=None,
                     metavar="NAME=VALUE", help="change a parameter of the reference "
                     "trajectory (a trajectory-FMU parameter), SI units, e.g. p_margin=0 [Pa], "
                     "the minimum-air reference's margin; repeat it for several")
    sim.add_argument("--gain", type=_key_values, action="append", default=None,
                     metavar="NAME=VALUE", help="change a controller gain of the preset, SI "
                     "units, e.g. lambda=30 [1/s]; repeat it for several; `pneumo-fmu gains` "
                     "lists the names, units, values and meanings")
    sim.add_argument("--commission", action="store_true",
                     help="commission the controller on the plant first: a stroke test that "
                     "measures the supply pressure and the input delay, then one run in the "
                     "reference engine, from which the plant's friction is identified: its "
                     "Coulomb force goes into the observer's feedforward, with the measured delay "
                     "and no allocation; the fit and the commissioned gains are printed to "
                     "standard error, "
                     "an explicit --gain overrides them, and a fit that cannot be trusted exits "
                     "with status 1")
    sim.add_argument("--commission-force", action="store_true",
                     help="with --commission: keep the gains of a friction fit that cannot be "
                     "trusted (a parameter at a bound of its range, or a residual above the "
                     "threshold), with a warning, instead of exiting with status 1")
    sim.add_argument("--out", default=None, metavar="CSV",
                     help="write the result as CSV (SI units: m, m/s, Pa, kg, V), with its units "
                     "and column descriptions in a JSON sidecar beside it (run.csv: "
                     "run.units.json)")
    sim.add_argument("--units-in-header", action="store_true",
                     help="with --out: also name the columns with their units, \"y [m]\" "
                     "(pneumo_fmu.results.read_csv reads both forms)")
    sim.add_argument("--plot", default=None, metavar="DIR", help="draw the figures into DIR")
    sim.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    sim.set_defaults(func=_cmd_simulate)

    val = sub.add_parser("validate", help="check the FMUs and their results against the "
                         "committed reference results; exit status = number of problems")
    val.add_argument("--fmu-dir", default="dist", metavar="DIR",
                     help="folder of the FMUs (default: dist, built when missing)")
    val.add_argument("--reference-dir", default=None, metavar="DIR",
                     help="folder of the reference results (default: the ones installed with the "
                     "package, pneumo_fmu/fmi/reference)")
    val.add_argument("--junit", default=None, metavar="FILE",
                     help="also write a JUnit XML report, one test case per FMU check and "
                     "per reference comparison (for CI)")
    val.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                     help="check the FMI 2.0 FMUs of FMU_DIR, or the FMI 3.0 variants in "
                     "FMU_DIR/fmi3/ against the same reference results (default: 2)")
    val.set_defaults(func=_cmd_validate)

    from .fmi.hostenv import SHELLS

    env = sub.add_parser("env", help="print the environment a non-Python FMI host needs to run "
                         "the FMUs with this Python")
    env.add_argument("--shell", choices=SHELLS, default=None,
                     help="syntax of the lines (default: sh on Linux, cmd on Windows)")
    env.set_defaults(func=_cmd_env)

    ex = sub.add_parser("examples", help="copy the example sweep specs into a folder")
    ex.add_argument("dest", metavar="DIR", help="folder to copy them into (created)")
    ex.set_defaults(func=_cmd_examples)

    gains = sub.add_parser("gains", help="list the controller gains --gain changes")
    gains.add_argument("--preset", choices=tuple(PRESETS), default="paper",
                       help="show this preset's values (default: paper)")
    gains.set_defaults(func=_cmd_gains)

    from .studies.codec import PLANT_GROUPS

    pp = sub.add_parser("plant-params", help="list the plant parameters --plant-param changes")
    pp.add_argument("--group", choices=PLANT_GROUPS, default=None,
                    help="one group only (default: all)")
    pp.set_defaults(func=_cmd_plant_params)

    from .studies.bench_effects import add_bench_effects_command
    from .studies.compare import add_compare_command
    from .studies.sweep import add_sweep_commands

    add_compare_command(sub)
    add_sweep_commands(sub)
    add_bench_effects_command(sub)
    for name, command in sub.choices.items():
        if name in DESCRIPTIONS:
            command.description = DESCRIPTIONS[name]
        command.epilog = _epilog(name)
    return parser


def _public_names(message):
    """A message with the library's field names (``lambda_``) replaced by the names the user
    types (``lambda``).

    >>> _public_names("parameter lambda_ = -5.0 is outside (0, inf); lambda_m = 1")
    'parameter lambda = -5.0 is outside (0, inf); lambda_m = 1'
    """
    import re

    from .studies.codec import FIELD_ALIASES

    for (_, public), field in FIELD_ALIASES.items():
        message = re.sub(rf"(?<!\w){re.escape(field)}(?!\w)", public, message)
    return message


def _plant_parameter_names():
    """The names ``--plant-param`` knows, group by group, for its error message."""
    from dataclasses import fields

    from .studies.codec import GROUPS, PLANT_GROUPS

    return "; ".join(f"{group}.({', '.join(f.name for f in fields(GROUPS[group]))})"
                     for group in PLANT_GROUPS)


def _plant_changes(pairs, plant):
    """Flat ``{group.field: value}`` of the ``--plant-param`` pairs (groups of
    :data:`~pneumo_fmu.studies.codec.PLANT_GROUPS`, names and kinds as in sweep specs); a
    ValueError names the parameter and what is allowed."""
    from .studies.codec import PLANT_GROUPS, plant_key

    changes = {}
    for name, value in pairs:
        found = plant_key(name)
        if found is None:
            raise ValueError(f"--plant-param {name}: no plant parameter of that name; "
                             f"known: {_plant_parameter_names()}")
        key, kind = found
        if key.partition(".")[0] not in PLANT_GROUPS:
            raise ValueError(f"--plant-param {name}: not a plant parameter; give "
                             f"{', '.join(g + '.NAME' for g in PLANT_GROUPS)}")
        if kind == "str":
            if not isinstance(value, str):
                raise ValueError(f"--plant-param {name}: a str parameter, not a number")
        elif isinstance(value, str):
            raise ValueError(f"--plant-param {name}: value {value!r} is not a number")
        elif kind == "int":
            if not value.is_integer():
                raise ValueError(f"--plant-param {name} = {value!r}: an integer is expected")
            value = int(value)
        elif kind != "float":
            raise ValueError(f"--plant-param {name}: a {kind} parameter, not a number")
        changes[key] = value
    if any(k.startswith("bench_effects.") for k in changes) and plant != "bench":
        raise ValueError(f"--plant-param bench_effects.*: the bench plant's effects apply "
                         f"with --plant bench only, not --plant {plant}")
    return changes


def _config_from_args(args):
    """The configuration of ``simulate``'s options, through the parameter codec."""
    from .studies.codec import OPTIONS, config_from_flat

    flat = {"preset": args.preset, "scenario": args.scenario, "fidelity": args.plant,
            "stop_time": args.stop_time, "Ts": args.step,
            **{name: getattr(args, name) for name in OPTIONS},
            **_plant_changes(args.plant_param or (), args.plant),
            **{f"gains.{k}": v for k, v in _gain_changes(args).items()},
            **{f"trajectory.{k}": v for k, v in args.reference_param or ()}}
    if args.seed is not None:
        flat["sensors.seed"] = args.seed
    return config_from_flat(flat)[0]


def _cmd_build(args):
    from pathlib import Path

    from .fmi.build import build_all

    start = time.time_ns()
    if args.fmi == "both":
        built = [*build_all(args.out, fmi="3").values(), *build_all(args.out).values()]
    else:
        built = list(build_all(args.out, fmi=args.fmi).values())
    if args.cross_check:
        from .fmi.build import write_cross_check

        built += write_cross_check(args.out, args.cross_check, fmi=args.fmi)
    # every file the build wrote: the FMUs and what comes with them (the SSP packages)
    written = [p for p in sorted(Path(args.out).rglob("*"))
               if p.is_file() and p.stat().st_mtime_ns >= start - 2_000_000_000]
    for path in sorted({*built, *written}, key=lambda p: (len(p.parts), str(p))):
        print(f"wrote {path} ({path.stat().st_size / 1024:.0f} KiB)")
    return 0


def _ensure_fmus(fmu_dir, fmi=2):
    """Build the FMUs that are missing or out of date; returns what it did, for the timing
    line: ``"FMUs built"`` or ``"FMUs checked"``."""
    from .fmi.build import ensure_fmus

    said = []

    def echo(line):
        said.append(line)
        print(line, file=sys.stderr)

    ensure_fmus(fmu_dir, echo=echo, fmi=fmi)
    return "FMUs built" if said else "FMUs checked"


def _check_output_path(option, value):
    """Refuse an empty file name or a directory before the run, not after it."""
    from pathlib import Path

    if value is None:
        return
    if not value.strip():
        raise UsageError(f"{option}: empty file name")
    if Path(value).is_dir():
        raise UsageError(f"{option} {value} is a directory: give a CSV file name")


def _gain_changes(args):
    """``{gain name: value}`` of the --gain options (aliases resolved)."""
    from .model.params import INTEGER_GAIN_RANGES, ControllerGains
    from .studies.codec import FIELD_ALIASES

    gains = {FIELD_ALIASES.get(("gains", k), k): v for k, v in (args.gain or ())}
    known = {f.name for f in dataclasses.fields(ControllerGains)}
    for name in gains:
        if name not in known:
            raise ValueError(f"--gain {name}: unknown parameter {name!r}; known: "
                             f"{', '.join(_gain_names())}")
    for name in INTEGER_GAIN_RANGES:
        if name in gains and float(gains[name]).is_integer():
            gains[name] = int(gains[name])  # a non-integer is refused by the gains
    return gains


def _cmd_simulate(args):
    _check_output_path("--out", args.out)
    if args.plot is not None and not args.plot.strip():
        raise UsageError("--plot: empty folder name")
    config = _config_from_args(args)
    jacobi_only = ("libcosim", "ecos")
    if args.engine != "fmu" and args.coupling is not None and not (
            args.engine in jacobi_only and args.coupling == "jacobi"):
        raise UsageError(f"--coupling {args.coupling} does not apply to the {args.engine} "
                         "engine" + (" (its fixed-step algorithm is jacobi)"
                                     if args.engine in jacobi_only else ""))
    if args.fmi == 3 and args.engine not in ("fmu", "ecos"):
        raise UsageError(f"--fmi 3 applies to the fmu and ecos engines, not {args.engine}"
                         + (" (libcosim imports FMI 1.0 and 2.0 only)"
                            if args.engine == "libcosim" else ""))
    if args.isolated and args.engine != "ecos":
        raise UsageError(f"--isolated applies to the ecos engine, not {args.engine}")
    coupling = args.coupling or ("jacobi" if args.engine in jacobi_only else "gauss-seidel")
    if args.commission_force and not args.commission:
        raise UsageError("--commission-force applies with --commission only")
    if args.engine in jacobi_only:
        from .extras import require

        require(args.engine, f"simulate --engine {args.engine}")
    if args.commission:
        from .studies.commission import COMMISSIONED_GAINS, CommissioningError, commission_report

        try:
            found = commission_report(config, force=args.commission_force)
        except CommissioningError:
            raise  # one line, exit status 1
        except ValueError as exc:
            raise UsageError(f"--commission: {exc}") from None
        config = dataclasses.replace(config, gains=found.gains, nominal=found.nominal)
        print(f"commissioning: {found.summary()}", file=sys.stderr)
        for problem in found.problems:
            print(f"{PROG}: warning: commissioning: {problem}; the gains are kept "
                  "(--commission-force)", file=sys.stderr)
        # an explicit --gain wins over the commissioned value
        from .studies.codec import gains_with

        config = dataclasses.replace(config, gains=gains_with(config.gains, _gain_changes(args)))
        print("commissioned gains: " + " ".join(
            f"--gain {n}={getattr(config.gains, n):.6g}" for n in COMMISSIONED_GAINS),
            file=sys.stderr)
    timing = {}  # the one-off costs of this process, apart from the run's wall time
    clock = time.perf_counter
    if args.engine == "reference":
        from .engines.monolithic import simulate_reference

        result = simulate_reference(config)
    elif args.engine == "libcosim":
        from pathlib import Path

        from .engines.libcosim import simulate_libcosim
        from .fmi.build import SSP_NAME

        start = clock()
        done = _ensure_fmus(args.fmu_dir)
        timing[done] = clock() - start
        result = simulate_libcosim(config, Path(args.fmu_dir) / SSP_NAME)
    elif args.engine == "ecos":
        from .engines.ecos import simulate_ecos

        start = clock()
        done = _ensure_fmus(args.fmu_dir, args.fmi)
        timing[done] = clock() - start
        result = simulate_ecos(config, args.fmu_dir, isolated=args.isolated, fmi=args.fmi)
    else:
        from .engines.master import CoupledSystem, co_simulate

        start = clock()
        done = _ensure_fmus(args.fmu_dir, args.fmi)
        timing[done] = clock() - start
        # load (extract, check, instantiate) the FMUs once, so that the run's wall time is
        # the run's: the master keeps the instances for the next run of the process
        start = clock()
        with CoupledSystem(config, args.fmu_dir, coupling, fmi=args.fmi):
            pass
        timing["FMUs loaded"] = clock() - start
        result = co_simulate(config, args.fmu_dir, coupling, fmi=args.fmi)
    metrics = result.metrics
    if args.out is not None:
        from .results import write_csv, write_units

        write_csv(args.out, result.data, units_in_header=args.units_in_header)
        sidecar = write_units(args.out, result.data.dtype.names, about={
            "engine": args.engine, "coupling": None if args.engine == "reference" else coupling,
            "preset": args.preset, "law": config.law, "scenario": config.scenario,
            "plant": config.plant, "stop_time_s": config.duration, "Ts_s": config.Ts})
    if args.json:
        clean = {k: (None if isinstance(v, float) and math.isnan(v) else v)
                 for k, v in metrics.items()}
        print(json.dumps(clean))
    else:
        engine = args.engine if args.engine == "reference" else f"{args.engine} ({coupling})"
        if args.fmi == 3:
            engine += ", FMI 3.0"
        if args.isolated:
            engine += ", isolated"
        print(
            f"{PROG} simulate: engine {engine}, preset {args.preset}, law {config.law}, "
            f"scenario {config.scenario}, plant {config.plant}, {config.duration:g} s at "
            f"Ts = {config.Ts * 1e3:g} ms"
        )
        print("  " + _timing_line(result.wall_time, timing, loads_in_run=args.engine in
                                  jacobi_only))
        if coupling == "jacobi" and args.engine != "reference":
            print(f"  {JACOBI_NOTE}")
        print(_format_metrics(metrics, config))
        if args.out:
            print(f"  results written to {args.out} (SI units; units and descriptions in "
                  f"{sidecar})")
    if args.plot:
        # last: without the plot extra, the CSV and the metrics are written all the same
        from .extras import require

        require("plot", "simulate --plot")
        from .plots import plot_run

        files = plot_run(result.data, args.plot, title=_run_title(args, config, coupling),
                         lam=config.gains.lambda_)
        if not args.json:
            print(f"  figures written to {args.plot}/: {', '.join(f.name for f in files)}")
    return 0


def _run_title(args, config, coupling):
    """``twisting law, preset paper, realistic plant, tracking scenario`` (and the engine if
    not the FMUs with Gauss-Seidel)."""
    text = (f"{config.law} law, preset {args.preset}, {config.plant} plant, "
            f"{config.scenario} scenario")
    if args.engine != "fmu" or coupling != "gauss-seidel":
        text += f" ({args.engine}" + ("" if args.engine == "reference" else f", {coupling}") + ")"
    return text


def _cmd_examples(args):
    from .studies.examples import copy_examples

    for path in copy_examples(args.dest):
        print(f"wrote {path}")
    print(f"run one with: {PROG} sweep {args.dest.rstrip('/')}/robustness.toml "
          f"(or {PROG} sweep example:robustness)")
    return 0


def _cmd_gains(args):
    print(f"controller gains of preset {args.preset} (--gain NAME=VALUE, repeatable):")
    print(_table(("name", "unit", args.preset, "meaning"), gain_rows(args.preset)))
    return 0


def _cmd_plant_params(args):
    print("plant parameters (--plant-param NAME=VALUE, repeatable; the group may be left out "
          "where the name is unique; bench_effects.* with --plant bench only):")
    print(_table(("name", "unit", "default", "range", "meaning"),
                 plant_parameter_rows(args.group)))
    return 0


def _cmd_env(args):
    from .fmi.hostenv import env_lines

    print("\n".join(env_lines(args.shell)))
    return 0


def _cmd_validate(args):
    from pathlib import Path

    from .fmi.interface import FMI3_DIR
    from .fmi.validation import check_reference_dir, validate_in_child, write_junit

    if args.reference_dir is not None:
        check_reference_dir(args.reference_dir)
    folder = Path(args.fmu_dir) / FMI3_DIR if args.fmi == 3 else Path(args.fmu_dir)
    if not any(folder.glob("*.fmu")):
        _ensure_fmus(args.fmu_dir, args.fmi)
    # in a child process: an FMU that crashes or exits ends the checks, not this process
    cases = []
    problems = validate_in_child(args.fmu_dir, args.reference_dir, echo=print, cases=cases,
                                 fmi=args.fmi)
    if args.junit:
        print(f"JUnit report written to {write_junit(cases, args.junit)}")
    print(f"{len(problems)} problem(s)")
    for p in problems:
        print(f"  {p}")
    return min(len(problems), 255)


#: The signal that interrupted the command, if any (SIGTERM is turned into an interrupt).
_SIGNALLED = []


def _on_sigterm(signum, frame):
    _SIGNALLED.append(signum)
    raise KeyboardInterrupt  # unwinds through every ``finally``: no partial file is left


def _catch_sigterm():
    """Make SIGTERM unwind like Ctrl-C (main thread only); return the previous handler."""
    import threading

    _SIGNALLED.clear()
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _on_sigterm)


def _restore_sigterm(previous):
    if previous is not None:
        signal.signal(signal.SIGTERM, previous)


def main(argv=None):
    """Entry point of ``pneumo-fmu``; returns the exit status.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default: ``sys.argv[1:]``).
    """
    previous = _catch_sigterm()
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except UsageError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as exc:
        # an optional dependency imported deep inside a command: name the extra to install
        from .extras import extra_of_module, install_hint

        extra = extra_of_module(exc.name)
        hint = (f"it is in the {extra} extra: {install_hint(extra)}" if extra
                else "reinstall pneumo-fmu")
        print(f"{PROG}: error: no module named {exc.name!r}; {hint}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # the reader went away (| head): nothing more to say
        import os

        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - replaces the closed pipe
        return 1
    except (ValueError, OSError, RuntimeError) as exc:
        print(f"{PROG}: error: {_public_names(str(exc))}", file=sys.stderr)
        return 1
    except MemoryError:
        print(f"{PROG}: error: out of memory (shorten --stop-time)", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        signum = _SIGNALLED[0] if _SIGNALLED else signal.SIGINT
        print(f"{PROG}: {'terminated' if signum == signal.SIGTERM else 'interrupted'}",
              file=sys.stderr)
        return 128 + int(signum)
    finally:
        _restore_sigterm(previous)


if __name__ == "__main__":
    sys.exit(main())
