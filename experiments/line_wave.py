"""Does the bench plant count a pneumatic line's lag twice? ``python experiments/line_wave.py``.

Compares the bench's lumped line (one node, one gas column, and its delay
``BenchConstants.delay``) with the same line cut into N segments
(:mod:`pneumo_fmu.studies.line_wave`) on a step of valve P, piston held (mid-stroke, or at
the P end: the chamber's dead volume alone), stiff supply, over the documented line lengths
and bores. Printed per line (L, d) and scenario: the chamber pressure's onset (2 kPa, the
stroke test's detection level), delay to 10 %, rise to 90 % and overshoot of the step, for
the reference, the lumped line without any line delay, and with the transport delay L / c
(the variant with a delay is the same response that much later: the state before the step
is an equilibrium); the reference's air balance; its convergence in N and in the tolerance.

Scenarios: ``fill`` is the commissioning's stroke test (spool 0 -> 0.3 u_max, chamber to
supply), ``vent`` its reverse (0.3 u_max -> -0.3 u_max, chamber to exhaust).
"""

from __future__ import annotations

import argparse

import numpy as np

from pneumo_fmu.studies.line_wave import (
    Distributed,
    check_n1,
    constants,
    equilibrium,
    lumped_response,
    metrics,
    scenarios,
    shifted,
    t_end_for,
)

LENGTHS = (0.5, 1.5, 3.0)
BORES = (4e-3, 5.2e-3, 7e-3)


def _fmt(v, scale=1e3):
    return "   -  " if v is None else f"{v * scale:6.2f}"


def _diff(a, b):
    return None if a is None or b is None else a - b


def run(N, positions, names, lengths=LENGTHS, bores=BORES):
    """Print the comparison table; return its rows."""
    rows = []
    print(f"reference: N = {N} segments. Times in ms after the valve step; overshoot in %.")
    print("line          scenario  chamber | model     onset    t10    t90   over |"
          " err t10 err t90")
    for L in lengths:
        for d in bores:
            c = constants(L, d)
            for pos_name, y in positions.items():
                V_c = c.V_P0 + c.S_P * y
                for name, (s0, s1) in scenarios(c).items():
                    if name not in names:
                        continue
                    p0, p1 = equilibrium(s0, c), equilibrium(s1, c)
                    t_end = t_end_for(c, V_c, s0, s1)
                    t, p, bal = Distributed(c, N, V_c).response(s0, s1, t_end)
                    ref = metrics(t, p, p0, p1)
                    tl, pl = lumped_response(c, s0, s1, y, t_end)
                    lump = metrics(tl, pl, p0, p1)
                    row = {"L": L, "d": d, "chamber": pos_name, "scenario": name,
                           "reference": ref, "no delay": lump,
                           "delay L/c": shifted(lump, c.line_L / c.c_sound),
                           "balance": bal, "bench delay": c.delay}
                    rows.append(row)
                    head = f"{L:3.1f} m {d * 1e3:3.1f} mm  {name:8s}  {pos_name:7s}"
                    for model in ("reference", "no delay", "delay L/c"):
                        m = row[model]
                        err = ("" if model == "reference" else
                               f" {_fmt(_diff(m['t10'], ref['t10']))} "
                               f"{_fmt(_diff(m['t90'], ref['t90']))}")
                        print(f"{head} | {model:9s} {_fmt(m['onset'])} {_fmt(m['t10'])} "
                              f"{_fmt(m['t90'])} {m['overshoot']:6.2f} |{err}")
                        head = " " * len(head)
                    print(f"{'':28s}   air balance of the reference {bal:.1e}, "
                          f"L/c = {c.line_L / c.c_sound * 1e3:.2f} ms, "
                          f"the bench's line delay {c.delay * 1e3:.2f} ms")
    return rows


def summary(rows):
    """Mean and largest |error| of each lumped variant against the reference [ms]."""
    print("\n|error| against the reference, over every line and scenario [ms]:")
    for model in ("no delay", "delay L/c"):
        parts = []
        for key in ("onset", "t10", "t90"):
            e = [abs(r[model][key] - r["reference"][key]) * 1e3 for r in rows
                 if r[model][key] is not None and r["reference"][key] is not None]
            parts.append(f"{key} mean {np.mean(e):.2f} max {np.max(e):.2f}")
        o = [abs(r[model]["overshoot"] - r["reference"]["overshoot"]) for r in rows]
        print(f"  {model:9s}: " + ", ".join(parts) + f", overshoot mean {np.mean(o):.2f} "
              f"max {np.max(o):.2f} %")


def convergence(Ns, L=1.5, d=5.2e-3, name="fill", y=0.0):
    """The reference's metrics on the preset line for each N, and at N = Ns[-1] with a
    hundred times tighter tolerance."""
    c = constants(L, d)
    s0, s1 = scenarios(c)[name]
    p0, p1 = equilibrium(s0, c), equilibrium(s1, c)
    V_c = c.V_P0 + c.S_P * y
    t_end = t_end_for(c, V_c, s0, s1)
    print(f"\nconvergence, {L} m {d * 1e3} mm, {name}, y = {y} m (ms, %):")
    for N in Ns:
        model = Distributed(c, N, V_c)
        for rtol in ((1e-8, 1e-10) if N == Ns[-1] else (1e-8,)):
            t, p, bal = model.response(s0, s1, t_end, rtol=rtol)
            m = metrics(t, p, p0, p1)
            tag = f"N = {N:3d}, rtol {rtol:g}"
            print(f"  {tag:12s} onset {_fmt(m['onset'])} t10 {_fmt(m['t10'])} t90 "
                  f"{_fmt(m['t90'])} overshoot {m['overshoot']:.3f}  balance {bal:.1e}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--N", type=int, default=20, help="segments of the reference (>= 20)")
    ap.add_argument("--convergence", type=int, nargs="*", default=[20, 40, 80],
                    help="N of the convergence check (none: skip it)")
    ap.add_argument("--scenario", nargs="*", default=["fill", "vent"])
    ap.add_argument("--lengths", type=float, nargs="*", default=LENGTHS, help="line lengths [m]")
    ap.add_argument("--bores", type=float, nargs="*", default=BORES, help="line bores [m]")
    args = ap.parse_args(argv)
    c = constants(1.5, 5.2e-3)
    print(f"N = 1 against bench_rhs: largest relative difference {check_n1(c, 0.0):.1e}")
    half = c.bench.l / 2
    positions = {"mid": 0.0, "end": -half}
    rows = run(args.N, positions, args.scenario, args.lengths, args.bores)
    summary(rows)
    if args.convergence:
        convergence(args.convergence, y=-half)
    return rows


if __name__ == "__main__":
    main()
