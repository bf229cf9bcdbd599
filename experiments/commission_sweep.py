"""The 200 uncertain benches commissioned: pass rate, valve activity and how well the
identification finds each bench's friction, in the reference engine.

Each draw of ``examples/bench-uncertainty-continuous.toml`` is commissioned
(``pneumo_fmu.studies.commission.commission_report``, forced: a stroke test, a first run of
the preset, the LuGre friction identified from it) and run again with the commissioned gains
and the measured supply. ``--gain NAME=V`` changes those gains after commissioning. The
whole objective over the draws: ``commission_objective.py``.

    python experiments/commission_sweep.py                                  # about 2.5 min
    python experiments/commission_sweep.py --gain obs_omega=70 --gain L_y=50
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing

import numpy as np
from sweep_floor import BOUND_MM, _cases

from pneumo_fmu.engines.monolithic import simulate_reference
from pneumo_fmu.studies.codec import gains_with
from pneumo_fmu.studies.commission import commission_report
from pneumo_fmu.studies.sweep_spec import case_config

IDENTIFIED = ("F_C", "F_s", "v_s", "sigma0")


def _run(args):
    inputs, changes = args
    config, _ = case_config(inputs)
    found = commission_report(config, force=True)
    gains = gains_with(found.gains, changes)
    metrics = simulate_reference(dataclasses.replace(config, gains=gains,
                                                     nominal=found.nominal)).metrics
    truth = config.plant_bench_effects()
    ratios = [found.fit.gains[f"lugre_{n}"] / getattr(truth, n) for n in IDENTIFIED]
    return metrics["max_pos_error_mm"], metrics["tv_uN_V_per_s"], *ratios


def _gain(text):
    name, _, value = text.partition("=")
    return name.strip(), float(value)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gain", type=_gain, action="append", default=[], metavar="NAME=V")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    changes = dict(args.gain)
    with multiprocessing.Pool(args.workers) as pool:
        r = np.array(pool.map(_run, [(c, changes) for c in _cases()]))
    error, tv, ratios = r[:, 0], r[:, 1], r[:, 2:]
    print(f"commissioned{' with ' + str(changes) if changes else ''}: "
          f"{100 * np.mean(error <= BOUND_MM):.1f} % within {BOUND_MM:g} mm "
          f"({int(np.sum(error <= BOUND_MM))} of {len(error)}), median {np.median(error):.3f} mm,"
          f" median TV u_N {np.median(tv):.0f} V/s")
    within = np.mean(np.abs(ratios - 1.0) <= 0.25, axis=0)
    print("identified within 25 % of the truth: " + ", ".join(
        f"{n} {100 * w:.0f} %" for n, w in zip(IDENTIFIED, within, strict=True)))


if __name__ == "__main__":
    main()
