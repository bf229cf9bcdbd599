"""Pareto front of the continuous configurations tried: TV u_N against max position error and
TV u_P against max pressure error, realistic plant, 8 s tracking run, reference engine.

    python experiments/pareto_continuous.py [OUT.png]

Prints one line per configuration and the non-dominated points, and draws the two fronts
(default docs/figures/pareto_continuous.png).
"""

from __future__ import annotations

import itertools
import sys

#: The variants were tried before the preset had its start-of-motion window and its
#: observer input delay: both off in each of them, so that they stay what was measured.
_BEFORE = {"start_window": 0.0, "obs_delay": 0}


def configurations():
    """``(label, preset, options, gains)`` of every configuration tried."""
    out = [("paper", "paper", {}, {}), ("low-chattering", "low-chattering", {}, {}),
           ("continuous (the preset)", "continuous", {}, {}),
           ("continuous before its window and delay", "continuous", {},
            {"L_y": 100.0, **_BEFORE})]
    for law, L in itertools.product(("continuous-twisting", "discontinuous-integral"),
                                    (30.0, 100.0, 300.0, 1000.0)):
        out.append((f"{law} L_y={L:g}", "continuous", {"law": law}, {"L_y": L, **_BEFORE}))
    for L, lc, om, F_c in itertools.product((100.0, 300.0, 800.0), (30.0, 60.0),
                                            (60.0, 80.0, 120.0), (0.0, 30.0)):
        out.append((f"super-twisting L_y={L:g} lambda=c={lc:g} w={om:g} F_c={F_c:g}",
                    "continuous", {}, {"L_y": L, "c_sigma": lc, "lambda_": lc, "obs_omega": om,
                                       "obs_F_c": F_c, **_BEFORE}))
    for L in (100.0, 300.0, 800.0):
        out.append((f"super-twisting L_y={L:g} no observer", "continuous",
                    {"observer": "none", "differentiator": "levant", "accel": "model"},
                    {"L_y": L, **_BEFORE}))
    return out


def pareto(points):
    """Indices of the non-dominated points of ``[(x, y), ...]`` (both minimised)."""
    return [i for i, (x, y) in enumerate(points)
            if not any(a <= x and b <= y and (a, b) != (x, y) for a, b in points)]


def main(argv=None):
    from pneumo_fmu.engines.monolithic import simulate_reference
    from pneumo_fmu.studies.codec import config_from_flat

    argv = sys.argv[1:] if argv is None else argv
    out = argv[0] if argv else "docs/figures/pareto_continuous.png"
    rows = []
    for label, preset, options, gains in configurations():
        flat = {"preset": preset, **options, **{f"gains.{k}": v for k, v in gains.items()}}
        m = simulate_reference(config_from_flat(flat)[0]).metrics
        rows.append((label, m))
        print(f"{label:58s} e_y {m['max_pos_error_mm']:.3f} mm  e_p "
              f"{m['max_pressure_error_bar']:.4f} bar  TV u_P {m['tv_uP_V_per_s']:7.1f}  "
              f"TV u_N {m['tv_uN_V_per_s']:7.1f} V/s")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, (xk, yk, xl, yl, bound) in zip(axes, (
            ("max_pos_error_mm", "tv_uN_V_per_s", "max position error [mm]", "TV u_N [V/s]",
             (0.5, 290.0)),
            ("max_pressure_error_bar", "tv_uP_V_per_s", "max pressure error [bar]",
             "TV u_P [V/s]", (0.01, 48.0))), strict=True):
        pts = [(m[xk], m[yk]) for _, m in rows]
        front = pareto(pts)
        ax.scatter(*zip(*pts, strict=True), s=12, color="0.6", label="tried")
        fr = sorted(pts[i] for i in front)
        ax.plot(*zip(*fr, strict=True), "o-", color="C3", ms=4, label="Pareto front")
        star = pts[[label for label, _ in rows].index("continuous (the preset)")]
        ax.plot(*star, "*", color="C2", ms=14, label="preset continuous")
        ax.axvline(bound[0], color="C0", lw=0.8, ls="--")
        ax.axhline(bound[1], color="C0", lw=0.8, ls="--", label="target bound")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=8)
        print(f"Pareto front {yk} vs {xk}:")
        for i in sorted(front, key=lambda i: pts[i]):
            print(f"  {rows[i][0]}: {pts[i][0]:.4g}, {pts[i][1]:.4g}")
    fig.suptitle("realistic plant, 8 s tracking: every configuration tried")
    fig.tight_layout()
    fig.savefig(out, dpi=80)
    print(f"figure written to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
