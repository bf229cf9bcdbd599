"""Commissioning of the controller on a bench: its friction identified from one run.

A bench's friction is what its controller knows least: over the documented ranges of the
bench effects the breakaway force spreads 2x, the Coulomb force 3x, the Stribeck velocity
10x and the bristle stiffness 100x, and with the nominal values in its model the preset
``continuous`` keeps 79 % of the uncertain benches within 3 mm (docs/bench.md). Commissioning
runs the controller once on the bench as it is, identifies a LuGre model from that run's
measurements (:func:`identify_lugre`), and returns the gains that put it in the observer
(``lugre_*``), with the input delay of the bench's lines and board (:func:`line_delay`) and
the allocation of a saturated u_N to u_P (``allocate``).

The identification is an equation-error fit on the force balance of the rod. With the
measured position y, pressures p_P, p_N and a Savitzky-Golay filter S (cubic, ``window``
samples) that gives the velocity v = S'(y), the acceleration a = S''(y) and smooths the
rest, the friction the measurements show is

    F_f = S(S_P p_P - S_N p_N - F_ext) - M a                                           (C1)

and the model's is S(F(theta)), F the LuGre force of :func:`~pneumo_fmu.model.control.lugre_step`
driven by v. theta = (F_C, F_s, v_s, sigma0, sigma2) minimises the squared difference
(scipy's ``least_squares``, in logarithms of the positive parameters, from the ``bench``
preset's values) over the samples away from the end stops; sigma1, which the run hardly
excites, stays at its preset value.
"""

from __future__ import annotations

import dataclasses
import math
from types import MappingProxyType

import numpy as np

from ..model.control import lugre_step
from ..model.params import LUGRE_PRESET, check_range
from .codec import gains_with

__all__ = ["COMMISSIONED_GAINS", "RETUNED", "identify_lugre", "line_delay", "commission",
           "commissioned"]

#: Gains a commissioned controller retunes: with the friction in its model the observer's d^
#: has less to follow, and a slower observer (60 instead of 80 rad/s) with a stiffer
#: position law (L_y 100 instead of 70 m/s4) keeps the valve activity of the uncommissioned
#: preset (docs/bench.md, "Commissioning").
RETUNED = MappingProxyType({"obs_omega": 60.0, "L_y": 100.0})
#: The gains :func:`commission` sets.
COMMISSIONED_GAINS = ("lugre_sigma0", "lugre_F_C", "lugre_F_s", "lugre_v_s", "lugre_sigma1",
                      "lugre_sigma2", "obs_delay", "allocate", *RETUNED)

#: Bounds of the identified parameters: F_C [N], F_s / F_C - 1 [-], v_s [m/s],
#: sigma0 [N/m], sigma2 [N.s/m].
_BOUNDS = ((5.0, 300.0), (0.01, 10.0), (1e-3, 0.3), (1e3, 1e7), (0.0, 1000.0))


def _lugre_force(v, h, F_C, F_s, v_s, sigma0, sigma1, sigma2):
    """LuGre force [N] along the velocity samples ``v`` [m/s], from z = 0."""
    z, out = 0.0, np.empty(len(v))
    for i, vi in enumerate(v.tolist()):
        z, out[i] = lugre_step(z, vi, h, F_C, F_s, v_s, sigma0, sigma1, sigma2)
    return out


def identify_lugre(data, bench, Ts, window=31, sigma1=LUGRE_PRESET["sigma1"]):
    """LuGre friction of a bench from the measurements of one closed-loop run.

    Parameters
    ----------
    data : numpy structured array
        Result rows with fields ``y_meas`` [m], ``p_P_meas``, ``p_N_meas`` [Pa] (the rows of
        :class:`~pneumo_fmu.model.config.RunResult`), sampled every ``Ts``.
    bench : BenchParameters
        The bench's nominal data, as the controller knows them: mass M, areas S_P, S_N,
        load F_ext, stroke l.
    Ts : float
        Sampling period [s].
    window : int
        Length of the Savitzky-Golay filter [samples], odd, at least 7.
    sigma1 : float
        Bristle damping kept fixed [N.s/m].

    Returns
    -------
    dict
        ``{"lugre_F_C", "lugre_F_s", "lugre_v_s", "lugre_sigma0", "lugre_sigma1",
        "lugre_sigma2"}``: the gains of the observer's LuGre model [N, N, m/s, N/m, N.s/m,
        N.s/m].

    Raises
    ------
    ValueError
        If the run is shorter than the filter or the filter length is not valid.
    """
    from scipy.optimize import least_squares
    from scipy.signal import savgol_filter

    window = int(window)
    if window < 7 or window % 2 == 0:
        raise ValueError(f"parameter window = {window!r} must be an odd number of samples >= 7")
    check_range("Ts", Ts, 0.0, 0.1)
    y = np.asarray(data["y_meas"], dtype=float)
    if len(y) < 10 * window:
        raise ValueError(f"a run of {len(y)} samples is too short to identify the friction "
                         f"(at least {10 * window}, ten filter lengths)")
    force = bench.S_P * np.asarray(data["p_P_meas"]) - bench.S_N * np.asarray(data["p_N_meas"])
    v = savgol_filter(y, window, 3, deriv=1, delta=Ts)
    a = savgol_filter(y, window, 3, deriv=2, delta=Ts)
    measured = savgol_filter(force - bench.F_ext, window, 3) - bench.M * a   # (C1)
    keep = np.abs(y) < 0.45 * bench.l  # away from the end stops

    def params(theta):
        F_C = math.exp(theta[0])
        return (F_C, F_C * (1.0 + math.exp(theta[1])), math.exp(theta[2]),
                math.exp(theta[3]), float(theta[4]))

    def residual(theta):
        F_C, F_s, v_s, sigma0, sigma2 = params(theta)
        model = _lugre_force(v, Ts, F_C, F_s, v_s, sigma0, sigma1, sigma2)
        return (savgol_filter(model, window, 3) - measured)[keep]

    p = LUGRE_PRESET
    start = [math.log(p["F_C"]), math.log(p["F_s"] / p["F_C"] - 1.0), math.log(p["v_s"]),
             math.log(p["sigma0"]), p["sigma2"]]
    low = [math.log(lo) if i < 4 else lo for i, (lo, _) in enumerate(_BOUNDS)]
    high = [math.log(hi) if i < 4 else hi for i, (_, hi) in enumerate(_BOUNDS)]
    fit = least_squares(residual, start, bounds=(low, high), x_scale=[1, 1, 1, 1, 100],
                        max_nfev=200)
    F_C, F_s, v_s, sigma0, sigma2 = params(fit.x)
    return {"lugre_F_C": F_C, "lugre_F_s": F_s, "lugre_v_s": v_s, "lugre_sigma0": sigma0,
            "lugre_sigma1": float(sigma1), "lugre_sigma2": sigma2}


def line_delay(config):
    """Samples by which a command reaches the chambers of the configured bench: the board's
    computation delay plus the lines' transport delay L / c, rounded (0 for a plant without
    them)."""
    plant = config.make_plant()
    const = getattr(plant, "const", None)
    if const is None or not hasattr(const, "delay"):
        return 0
    return int(config.plant_bench_effects().comp_delay + round(const.delay / config.Ts))


def commission(config):
    """The gains of ``config``'s controller commissioned on its plant.

    Runs ``config`` once in the reference engine (the commissioning run), identifies the
    plant's friction from its measurements (:func:`identify_lugre`) and returns the gains
    with that friction in the observer, the input delay of :func:`line_delay` (when the plant
    has lines or a board delay; the gains' own otherwise), ``allocate`` = 1 and the gains of
    :data:`RETUNED`.

    Parameters
    ----------
    config : SimulationConfig
        A configuration with the model observer (``observer="high-gain"``, as the preset
        ``continuous``).

    Returns
    -------
    ControllerGains

    Raises
    ------
    ValueError
        If the configuration has no model observer, in which the friction model acts.
    """
    from ..engines.monolithic import simulate_reference

    if config.observer == "none":
        raise ValueError("commissioning identifies a friction model for the observer: the "
                         "configuration has observer 'none' (use the preset 'continuous')")
    run = simulate_reference(config)
    gains = identify_lugre(run.data, config.nominal, config.Ts)  # what the controller knows
    delay = line_delay(config)
    if delay:
        gains["obs_delay"] = delay
    return gains_with(config.gains, {"allocate": 1.0, **gains, **RETUNED})


def commissioned(config):
    """``config`` with its controller's gains commissioned (:func:`commission`)."""
    return dataclasses.replace(config, gains=commission(config))
