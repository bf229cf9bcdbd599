"""The paper's figures for a run: position, errors, phase portrait (figures 3-8), controls."""

from __future__ import annotations

from pathlib import Path

__all__ = ["plot_run", "save_figure"]


def save_figure(fig, path, dpi=110):
    """Lay out a matplotlib figure, write it to ``path`` and close it; returns the path."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return Path(path)


def plot_run(data, outdir, title=""):
    """Draw the figures of a run into ``outdir`` as PNG files.

    Parameters
    ----------
    data : numpy structured array
        Result of a run.
    outdir : str or Path
        Folder, created if missing.
    title : str
        Prefix of each figure's title.

    Returns
    -------
    list of Path
        The files written: ``position.png`` (y and y_d), ``errors.png`` (position and
        pressure errors), ``phase.png`` (s1, s1_dot: figures 5 and 8), ``controls.png``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    t = data["time"]
    files = []

    def save(fig, name):
        files.append(save_figure(fig, outdir / name))

    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(t, data["y_d"] * 1e3, "k--", label="desired $y_d$")
    ax.plot(t, data["y"] * 1e3, label="position $y$")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position [mm]")
    ax.set_title(f"{title} position and desired position".strip())
    ax.legend()
    ax.grid(True)
    save(fig, "position.png")

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ax1.plot(t, (data["y"] - data["y_d"]) * 1e3)
    ax1.set_ylabel("$y - y_d$ [mm]")
    ax1.set_title(f"{title} position and pressure errors".strip())
    ax1.grid(True)
    ax2.plot(t, (data["p_P"] - data["p_Pd"]) / 1e5)
    ax2.set_ylabel("$p_P - p_{Pd}$ [bar]")
    ax2.set_xlabel("time [s]")
    ax2.grid(True)
    save(fig, "errors.png")

    fig, ax = plt.subplots(figsize=(6, 5))
    ax.plot(data["s1"][:-1], data["s1_dot"][:-1], lw=0.8)
    ax.plot([data["s1"][0]], [data["s1_dot"][0]], "go", label="start")
    ax.plot([0], [0], "k+", ms=12)
    ax.set_xlabel("$s_1$ [m/s]")
    ax.set_ylabel(r"$\dot s_1$ [m/s$^2$]")
    ax.set_title(f"{title} phase trajectory".strip())
    ax.grid(True)
    ax.legend()
    save(fig, "phase.png")

    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(t, data["u_P"], lw=0.6, label="$u_P$")
    ax.plot(t, data["u_N"], lw=0.6, label="$u_N$", alpha=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("voltage [V]")
    ax.set_ylim(-10.5, 10.5)
    ax.set_title(f"{title} servodistributor inputs".strip())
    ax.legend()
    ax.grid(True)
    save(fig, "controls.png")
    return files

