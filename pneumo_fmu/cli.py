"""Command-line interface: ``pneumo-fmu simulate`` (more sub-commands in later versions).

Every error a user can cause (a bad option, a parameter out of range, an unwritable file)
ends with a one-line message on stderr and a non-zero exit status, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

__all__ = ["main", "build_parser"]

PROG = "pneumo-fmu"


class UsageError(Exception):
    """A bad command line (reported in one line, exit status 2)."""


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line, with no usage dump."""

    def error(self, message):
        raise UsageError(message)


def _key_values(text):
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    try:
        return key.strip(), float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"value of {key} is not a number: {value!r}") from None


def build_parser():
    """The argument parser of ``pneumo-fmu``."""
    from .control import ACCEL_ESTIMATORS, LAWS
    from .params import PLANT_FIDELITIES
    from .reference import SCENARIOS

    parser = _Parser(prog=PROG, description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    sim = sub.add_parser("simulate", help="run the closed loop and print its metrics")
    sim.add_argument("--engine", choices=("reference",), default="reference",
                     help="simulation engine (default: reference, the monolithic library loop)")
    sim.add_argument("--law", choices=tuple(LAWS), default="twisting",
                     help="position law: twisting (34) or prescribed convergence (35)-(36)")
    sim.add_argument("--scenario", choices=SCENARIOS, default="tracking")
    sim.add_argument("--plant", choices=PLANT_FIDELITIES, default="realistic",
                     help="plant fidelity (default: realistic)")
    sim.add_argument("--stop-time", type=float, default=None, metavar="S",
                     help="stop time [s] (default: 8 for tracking, 4 for convergence)")
    sim.add_argument("--step", type=float, default=1e-3, metavar="TS",
                     help="controller sampling period Ts [s] (default: 0.001)")
    sim.add_argument("--accel", choices=ACCEL_ESTIMATORS, default="differentiate",
                     help="acceleration estimate of the controller (default: differentiate)")
    sim.add_argument("--seed", type=int, default=None, help="sensor-noise seed (default: 0)")
    sim.add_argument("--plant-param", type=_key_values, action="append", default=None,
                     metavar="NAME=VALUE", help="change a bench parameter of the plant")
    sim.add_argument("--gain", type=_key_values, action="append", default=None,
                     metavar="NAME=VALUE", help="change a controller gain")
    sim.add_argument("--out", default=None, metavar="CSV", help="write the result as CSV")
    sim.add_argument("--plot", default=None, metavar="DIR", help="draw the figures into DIR")
    sim.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    sim.set_defaults(func=_cmd_simulate)
    return parser


def _config_from_args(args):
    from dataclasses import replace

    from .params import BenchParameters, ControllerGains, effects_for
    from .simulation import SimulationConfig

    bench = BenchParameters()
    if args.plant_param:
        bench = bench.replace(**dict(args.plant_param))
    gains = ControllerGains()
    if args.gain:
        gains = gains.replace(**dict(args.gain))
    sensors = None
    if args.seed is not None:
        sensors = replace(effects_for(args.plant)[1], seed=args.seed)
    return SimulationConfig(
        law=args.law, scenario=args.scenario, plant=args.plant, stop_time=args.stop_time,
        Ts=args.step, gains=gains, bench=bench, sensors=sensors, accel=args.accel,
    )


def _format_metrics(metrics):
    from .metrics import METRIC_UNITS

    lines = []
    for name, value in metrics.items():
        lines.append(f"  {name:<24s} {value:12.6g} {METRIC_UNITS.get(name, '')}")
    return "\n".join(lines)


def _cmd_simulate(args):
    from .simulation import simulate_reference

    config = _config_from_args(args)
    result = simulate_reference(config)
    metrics = result.metrics
    if args.out:
        from .results import write_csv

        write_csv(args.out, result.data)
    if args.plot:
        from .plots import plot_run

        plot_run(result.data, args.plot, title=f"{config.law}, {config.scenario}:")
    if args.json:
        clean = {k: (None if isinstance(v, float) and math.isnan(v) else v)
                 for k, v in metrics.items()}
        print(json.dumps(clean))
    else:
        print(
            f"{PROG} simulate: engine {args.engine}, law {config.law}, scenario "
            f"{config.scenario}, plant {config.plant}, {config.duration:g} s at "
            f"Ts = {config.Ts * 1e3:g} ms (wall time {result.wall_time:.2f} s)"
        )
        print(_format_metrics(metrics))
        if args.out:
            print(f"  results written to {args.out}")
        if args.plot:
            print(f"  figures written to {args.plot}/")
    return 0


def main(argv=None):
    """Entry point of ``pneumo-fmu``; returns the exit status.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default: ``sys.argv[1:]``).
    """
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except UsageError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except (ValueError, OSError) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
