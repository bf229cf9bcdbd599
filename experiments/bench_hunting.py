"""Stiction hunting of the continuous law on the bench plant, with the observer's friction on
its estimate and as a feedforward on the desired velocity (which stopped it on the previous
bench, not on the recalibrated one: docs/bench.md).

    python experiments/bench_hunting.py [OUT.png]

Runs the 8 s tracking scenario on the bench plant (reference engine) with the paper's
twisting, ``continuous`` with the observer's friction on the estimated velocity
(:data:`ON_ESTIMATE`, its gains before the feedforward) and the preset ``continuous`` (the
friction a feedforward on the desired velocity, none at rest); prints each run's metrics
and the peak-to-peak position error over the second half of each dwell, and draws the
position error and the velocity over the high dwell (default docs/figures/bench_hunting.png).
"""

from __future__ import annotations

import sys

#: ``continuous`` with the observer's friction on its velocity estimate (its earlier gains).
ON_ESTIMATE = {"obs_F_c": 30.0, "obs_F_ff": 0.0, "L_y": 300.0, "start_window": 0.0,
               "obs_delay": 0}

RUNS = (("paper's twisting", "paper", {}),
        ("continuous, friction on the estimate v^", "continuous", ON_ESTIMATE),
        ("continuous (feedforward on v_d)", "continuous", {}))


def peak_to_peak(data, dwells):
    """Peak-to-peak position error [mm] over the second half of each dwell ``[(a, b), ...]``,
    to 0.01 mm."""
    from pneumo_fmu.model.metrics import dwell_peak_to_peak

    return [round(v, 2) for v in dwell_peak_to_peak(data, dwells)]


def main(argv=None):
    from pneumo_fmu.engines.monolithic import simulate_reference
    from pneumo_fmu.model.params import BENCH_EFFECTS
    from pneumo_fmu.studies.codec import config_from_flat

    argv = sys.argv[1:] if argv is None else argv
    out = argv[0] if argv else "docs/figures/bench_hunting.png"
    results = []
    for label, preset, gains in RUNS:
        flat = {"preset": preset, "fidelity": "bench",
                **{f"gains.{k}": v for k, v in (gains or {}).items()}}
        r = simulate_reference(config_from_flat(flat)[0])
        m = r.metrics
        dwells = r.config.trajectory_params().dwell_intervals(r.config.duration)
        print(f"{label:42s} max e_y {m['max_pos_error_mm']:.3f} mm  steady "
              f"{m['steady_pos_error_mm']:.3f} mm  TV u_P {m['tv_uP_V_per_s']:6.1f}  TV u_N "
              f"{m['tv_uN_V_per_s']:7.1f} V/s  peak-to-peak error per dwell "
              f"{peak_to_peak(r.data, dwells)} mm")
        results.append((label, r.data))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for label, d in results:
        mask = (d["time"] >= 2.6) & (d["time"] <= 5.25)
        ax1.plot(d["time"][mask], 1e3 * (d["y"] - d["y_d"])[mask], lw=0.8, label=label)
        ax2.plot(d["time"][mask], 1e3 * d["v"][mask], lw=0.8, label=label)
    ax1.set_ylabel("y - y_d [mm]")
    ax2.set_ylabel("v [mm/s]")
    ax2.set_xlabel("time [s] (high dwell from 2.75 s)")
    ax1.grid(True, lw=0.3)
    ax2.grid(True, lw=0.3)
    ax1.legend(fontsize=8)
    be = BENCH_EFFECTS
    fig.suptitle(f"bench plant (LuGre friction, F_s {be.F_s:g} N > F_C {be.F_C:g} N, "
                 f"pre-sliding {1e6 * be.F_s / be.sigma0:.0f} um), high dwell")
    fig.tight_layout()
    fig.savefig(out, dpi=80)
    plt.close(fig)
    print(f"figure written to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
