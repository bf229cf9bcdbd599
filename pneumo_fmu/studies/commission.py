"""Commissioning of the controller on a bench: its friction identified from one run.

A bench's friction is what its controller knows least: over the documented ranges of the
bench effects the breakaway force spreads 2x, the Coulomb force 3x, the Stribeck velocity
10x and the bristle stiffness 100x, and with the nominal values in its model the preset
``continuous`` keeps 79 % of the uncertain benches within 3 mm (docs/bench.md). Commissioning
runs the controller once on the bench as it is, identifies a LuGre model from that run's
measurements (:func:`identify_lugre`), and returns the gains of :func:`commissioned_gains`:
the identified Coulomb force as the observer's Coulomb feedforward on the desired velocity
(``obs_F_ff``), the input delay it measures (:func:`stroke_test`) as ``obs_delay``, and
the gains of :data:`RETUNED`. The whole LuGre model in the observer tracks better, but its
force rate in the jerk feedforward makes the valves busy, and the allocation of a
saturated u_N gives up the pressure (docs/bench.md, "Commissioning").

The identification is an equation-error fit on the force balance of the rod. With the
measured position y, pressures p_P, p_N and a Savitzky-Golay filter S (cubic, ``window``
samples) that gives the velocity v = S'(y), the acceleration a = S''(y) and smooths the
rest, the friction the measurements show is

    F_f = S(S_P p_P - S_N p_N - F_ext) - M a                                           (C1)

and the model's is S(F(theta)), F the LuGre force of :func:`~pneumo_fmu.model.control.lugre_step`
driven by v. theta = (F_C, F_s / F_C - 1, v_s, F_s / sigma0, sigma2) minimises the squared
difference (scipy's ``least_squares``, in logarithms of the positive parameters, from the
``bench`` preset's values clipped into the ranges) over the samples away from the end stops;
sigma1, which the run hardly excites, stays at its preset value (within the dissipativity
bound).

The fit reports how well it holds (:class:`FrictionFit`): the residual left, the parameters
that sit at a bound of their range and the standard error of each, from the Jacobian of the
fit. The ranges are physical: the pre-sliding displacement F_s / sigma0 in
:data:`PRESLIDING_RANGE` (10-200 um), and sigma1 at most :data:`DISSIPATIVITY_MARGIN` of the
dissipativity bound sigma2 F_C / (F_s - F_C). :func:`commission_report` refuses the gains
(:class:`CommissioningError`) when a parameter sits at a bound or more than
:data:`MAX_RELATIVE_RESIDUAL` of the friction force is left unexplained, unless forced.

Commissioning also measures the supply pressure and the input delay of the bench from its
response to a stroke (:func:`stroke_test`), not from its parameters: the supply sets the
controller's nominal p_s (the range its valve model and pressure law work in), the delay
the observer's ``obs_delay``.
"""

from __future__ import annotations

import dataclasses
import math
from types import MappingProxyType

import numpy as np

from ..model.control import lugre_step
from ..model.params import LUGRE_PRESET, check_range
from .codec import gains_with

__all__ = ["COMMISSIONED_GAINS", "RETUNED", "PRESLIDING_RANGE",
           "DISSIPATIVITY_MARGIN", "MAX_RELATIVE_RESIDUAL", "AT_BOUND", "CommissioningError",
           "FrictionFit", "Commissioning", "fit_lugre", "identify_lugre", "dissipative_sigma1",
           "line_delay", "response_delay", "stroke_test", "commissioned_gains",
           "commission_report", "commission", "commissioned"]

#: Gains a commissioned controller retunes, whatever was measured: no allocation of a
#: saturated u_N (which gives up the pressure reference). The observer's bandwidth, L_y and
#: the start-of-motion window stay the preset's: on the bench without the line delay, 80
#: rad/s, L_y 40 and no window (the retuning of the bench with it) make the preset
#: ``holding`` hunt (6-9 mm at seeds 0-5). Found by experiments/holding_objective.py on the
#: bench preset at noise seeds 0-5 and 40 draws of examples/bench-objective.toml
#: (docs/notes/2026-12-18-tune.md).
RETUNED = MappingProxyType({"allocate": 0.0})
#: The gains :func:`commission` sets; the others stay the configuration's.
COMMISSIONED_GAINS = ("obs_F_c", "obs_F_ff", "lugre_sigma0", "obs_delay", *RETUNED)

#: Physical range of the pre-sliding displacement F_s / sigma0 of a cylinder's seals [m]:
#: the identified sigma0 is bounded to F_s / 200 um .. F_s / 10 um.
PRESLIDING_RANGE = (10e-6, 200e-6)
#: The identified sigma1 is at most this fraction of the dissipativity bound
#: sigma2 F_C / (F_s - F_C) of the LuGre model (Astrom and Canudas de Wit, 2008) [-].
DISSIPATIVITY_MARGIN = 0.9
#: The fit is refused when its residual's RMS exceeds this fraction of the RMS of the
#: friction force the measurements show (C1) [-].
MAX_RELATIVE_RESIDUAL = 0.5
#: A fitted variable within this fraction of its range from a bound sits at that bound [-].
AT_BOUND = 1e-3

#: The fit's variables: name, unit, bounds; F_C, F_s / F_C - 1, v_s and F_s / sigma0 are
#: fitted in logarithms, sigma2 as it is.
_VARIABLES = (("F_C", "N", (5.0, 300.0)), ("F_s / F_C - 1", "", (0.01, 10.0)),
              ("v_s", "m/s", (1e-3, 0.3)), ("F_s / sigma0", "m", PRESLIDING_RANGE),
              ("sigma2", "N.s/m", (0.0, 1000.0)))
_LOG = (True, True, True, True, False)


class CommissioningError(ValueError):
    """Commissioning refused the gains it found (the message says why, in one line)."""


def dissipative_sigma1(sigma1, F_C, F_s, sigma2, margin=DISSIPATIVITY_MARGIN):
    """``sigma1`` [N.s/m] limited to ``margin`` x the dissipativity bound
    sigma2 F_C / (F_s - F_C) of the LuGre model (no limit when F_s = F_C).

    >>> dissipative_sigma1(290.0, 50.0, 80.0, 77.0)  # 0.9 x 128.3
    115.5
    """
    if F_s <= F_C:
        return float(sigma1)
    return float(min(sigma1, margin * sigma2 * F_C / (F_s - F_C)))


def _lugre_force(v, h, F_C, F_s, v_s, sigma0, sigma1, sigma2):
    """LuGre force [N] along the velocity samples ``v`` [m/s], from z = 0."""
    z, out = 0.0, np.empty(len(v))
    for i, vi in enumerate(v.tolist()):
        z, out[i] = lugre_step(z, vi, h, F_C, F_s, v_s, sigma0, sigma1, sigma2)
    return out


@dataclasses.dataclass(frozen=True)
class FrictionFit:
    """How the LuGre friction of :func:`fit_lugre` fits the run.

    Attributes
    ----------
    gains : dict
        The observer's LuGre gains (``lugre_*``) [N, N, m/s, N/m, N.s/m, N.s/m].
    rms_residual : float
        RMS of the fit's residual, the friction force left unexplained [N].
    relative_residual : float
        ``rms_residual`` over the RMS of the measured friction force (C1) [-].
    at_bound : tuple of str
        One text per fitted variable sitting at a bound of its range, e.g.
        ``"F_C = 300 N at its upper bound 300 N"``.
    std : dict
        Relative standard error of each fitted variable (of ``sigma2``: over its value),
        from the fit's Jacobian, s^2 (J^T J)^-1 with s^2 the residual's variance [-]. The
        filtered residual's samples are correlated: this is a lower bound on the error.
    success : bool
        Whether the least-squares solver converged.
    message : str
        The solver's message.
    samples : int
        Samples the fit used.
    """

    gains: dict
    rms_residual: float
    relative_residual: float
    at_bound: tuple
    std: dict
    success: bool
    message: str
    samples: int

    def problems(self, max_residual=MAX_RELATIVE_RESIDUAL):
        """Why the fit cannot be trusted, one text each (empty when it can)."""
        out = [f"{text} (the run does not determine it)" for text in self.at_bound]
        if not self.success:
            out.append(f"the fit did not converge ({self.message})")
        if not self.relative_residual <= max_residual:
            out.append(f"the fit leaves {100 * self.relative_residual:.0f} % of the friction "
                       f"force unexplained (RMS {self.rms_residual:.3g} N; at most "
                       f"{100 * max_residual:.0f} %)")
        return out

    def summary(self):
        """The fit on one line: parameters, residual, standard errors, bounds."""
        g = self.gains
        std = ", ".join(f"{k} {100 * v:.2g} %" for k, v in self.std.items())
        return (f"friction fit: F_C {g['lugre_F_C']:.4g} N, F_s {g['lugre_F_s']:.4g} N, "
                f"v_s {g['lugre_v_s']:.3g} m/s, sigma0 {g['lugre_sigma0']:.3g} N/m "
                f"(pre-sliding {1e6 * g['lugre_F_s'] / g['lugre_sigma0']:.3g} um), "
                f"sigma1 {g['lugre_sigma1']:.3g} N.s/m, sigma2 {g['lugre_sigma2']:.3g} N.s/m; "
                f"residual {self.rms_residual:.3g} N ({100 * self.relative_residual:.1f} %); "
                f"std error {std}; at a bound: {'; '.join(self.at_bound) or 'none'}")


def fit_lugre(data, bench, Ts, window=31, sigma1=LUGRE_PRESET["sigma1"]):
    """LuGre friction of a bench from the measurements of one closed-loop run, with its fit.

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
        Bristle damping [N.s/m], kept fixed but for the dissipativity bound
        (:func:`dissipative_sigma1`).

    Returns
    -------
    FrictionFit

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
        x = [math.exp(t) if log else float(t) for t, log in zip(theta, _LOG, strict=True)]
        F_C = x[0]
        F_s = F_C * (1.0 + x[1])
        sigma2 = x[4]
        return (F_C, F_s, x[2], F_s / x[3], dissipative_sigma1(sigma1, F_C, F_s, sigma2),
                sigma2)

    def residual(theta):
        model = _lugre_force(v, Ts, *params(theta))
        return (savgol_filter(model, window, 3) - measured)[keep]

    p = LUGRE_PRESET
    low = np.array([math.log(lo) if log else lo
                    for (_, _, (lo, _)), log in zip(_VARIABLES, _LOG, strict=True)])
    high = np.array([math.log(hi) if log else hi
                     for (_, _, (_, hi)), log in zip(_VARIABLES, _LOG, strict=True)])
    start = np.array([math.log(p["F_C"]), math.log(p["F_s"] / p["F_C"] - 1.0),
                      math.log(p["v_s"]), math.log(p["F_s"] / p["sigma0"]), p["sigma2"]])
    start = np.clip(start, low + 0.01 * (high - low), high - 0.01 * (high - low))
    fit = least_squares(residual, start, bounds=(low, high), x_scale=[1, 1, 1, 1, 100],
                        max_nfev=200)
    F_C, F_s, v_s, sigma0, sigma1_fit, sigma2 = params(fit.x)
    values = (F_C, F_s / F_C - 1.0, v_s, F_s / sigma0, sigma2)
    at_bound = []
    for (name, unit, (lo, hi)), value, t, tl, th in zip(_VARIABLES, values, fit.x, low, high,
                                                        strict=True):
        tol = AT_BOUND * (th - tl)
        if t - tl <= tol or th - t <= tol:
            side, bound = ("lower", lo) if t - tl <= tol else ("upper", hi)
            at_bound.append(f"{name} = {value:.6g}{' ' + unit if unit else ''} at its {side} "
                            f"bound {bound:g}{' ' + unit if unit else ''}")
    n, m = len(fit.x), int(keep.sum())
    rms = float(np.sqrt(np.mean(fit.fun ** 2)))
    scale = float(np.sqrt(np.mean(measured[keep] ** 2)))
    std = {}
    try:
        s2 = float(np.sum(fit.fun ** 2)) / max(m - n, 1)
        cov = np.linalg.inv(fit.jac.T @ fit.jac) * s2
        errors = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:  # a singular Jacobian: the run determines none of them
        errors = np.full(n, math.inf)
    for (name, _, _), e, log, value in zip(_VARIABLES, errors, _LOG, values, strict=True):
        std[name] = float(e) if log else (float(e / abs(value)) if value else math.inf)
    gains = {"lugre_F_C": F_C, "lugre_F_s": F_s, "lugre_v_s": v_s, "lugre_sigma0": sigma0,
             "lugre_sigma1": sigma1_fit, "lugre_sigma2": sigma2}
    return FrictionFit(gains=gains, rms_residual=rms,
                       relative_residual=rms / scale if scale > 0 else math.inf,
                       at_bound=tuple(at_bound), std=std, success=bool(fit.success),
                       message=str(fit.message), samples=m)


def identify_lugre(data, bench, Ts, window=31, sigma1=LUGRE_PRESET["sigma1"]):
    """The LuGre gains of :func:`fit_lugre` (its ``gains``), without the fit's report.

    Returns
    -------
    dict
        ``{"lugre_F_C", "lugre_F_s", "lugre_v_s", "lugre_sigma0", "lugre_sigma1",
        "lugre_sigma2"}`` [N, N, m/s, N/m, N.s/m, N.s/m].
    """
    return fit_lugre(data, bench, Ts, window, sigma1).gains


def line_delay(config):
    """Samples by which a command reaches the valves of the configured bench by its
    parameters: the board's computation delay (0 or 1; 0 for a plant without a board). It is
    the dead time of the command path only: the lines add no transport delay (the wave's
    travel L / c is the lag of their node at the valve and gas column), and that lag delays
    the chamber's response further (:func:`response_delay`, the figure the stroke test
    measures). The bench's ``const.delay``, a further dead time of the command in seconds
    (0 on this bench), is counted in samples, rounded."""
    plant = config.make_plant()
    const = getattr(plant, "const", None)
    if const is None or not hasattr(const, "delay"):
        return 0
    return int(config.plant_bench_effects().comp_delay + round(const.delay / config.Ts))


#: Samples of the stroke test before the step, at rest with both spools at null [-].
_BASELINE = 30
#: Spool opening of the stroke test, as a fraction of u_max [-]: a stroke at full opening
#: reaches 1.5 m/s, at 0.3 about 0.7 m/s.
_STROKE_OPENING = 0.3
#: Samples after the step at which a bench without delay shows a pressure change: the
#: command's hold period, then the spool's rise [-].
_RESPONSE_SAMPLES = 3


def _detection_level(noise):
    """The pressure change [Pa] the stroke test detects, with sensor noise ``noise`` [Pa]:
    6 noise standard deviations, at least 2 kPa."""
    return max(6.0 * noise, 2e3)


def _onset(config, level, n=200):
    """Time after the stroke's step [samples, fractional] at which the plant's true p_P (its
    state, no sensor) has moved by ``level`` [Pa] from its value at the step, interpolated
    between samples (None if it does not within ``n`` samples)."""
    plant = config.make_plant()
    Ts, u = config.Ts, _STROKE_OPENING * config.nominal.u_max
    for _ in range(_BASELINE):
        plant.step(0.0, 0.0, Ts)
    at_step, before = plant.x[2], 0.0
    for k in range(n):
        plant.step(u, -u, Ts)
        moved = abs(plant.x[2] - at_step)
        if moved > level:
            return k + (level - before) / (moved - before)
        before = moved
    return None


def response_delay(config):
    """Samples by which the configured bench's chamber pressure responds later than the same
    bench's without its delays: the input delay the observer needs, by the plant's truth.

    Both benches are driven by the stroke of :func:`stroke_test`; the delay-free bench is the
    configured one with its lines off and no board delay (the piping's volume is then in the
    chambers' dead volumes, as in the controller's model). The delay is the difference of
    the samples each takes before its true p_P (the plant's state, not a measurement) has
    moved by the stroke test's detection level (6 sensor noise standard deviations, at least
    2 kPa), interpolated between samples, rounded. It counts the board's delay and the lag
    of the lines' node and gas column, which :func:`line_delay` leaves out. A figure of the
    simulation, to check the stroke test against: a real bench has no delay-free twin.

    Returns
    -------
    int
        The delay [samples] (0 for a plant without lines and board delay).

    Raises
    ------
    ValueError
        If either bench's p_P does not move by the detection level within 0.2 s.
    """
    effects = config.plant_bench_effects()
    if not hasattr(config.make_plant(), "bench_effects"):
        return 0
    level = _detection_level(config.plant_effects()[1].sigma_p)
    free = dataclasses.replace(config, bench_effects=effects.replace(lines=0, comp_delay=0))
    onsets = _onset(config, level), _onset(free, level)
    if None in onsets:
        raise ValueError(f"the chamber pressure did not move by {level:g} Pa within 200 "
                         "samples of the stroke")
    return max(int(round(onsets[0] - onsets[1])), 0)


def stroke_test(config, max_time=3.0, hold=0.3):
    """Supply pressure and input delay of the configured plant, measured from its response.

    The test a commissioning engineer runs first: with the rod at rest, both spools at null
    for :data:`_BASELINE` samples (the pressure sensors' noise), then u_P = +u (chamber P to
    supply) and u_N = -u (chamber N to exhaust), u = :data:`_STROKE_OPENING` u_max, which
    strokes the rod to its extended end stop, held until the rod has stayed there ``hold``
    seconds. Only the
    measurements (``plant.measured``) are read, not the plant's parameters:

    - the delay is the number of samples after the step before p_P leaves its level at rest
      by more than 6 noise standard deviations (at least 2 kPa), less the
      :data:`_RESPONSE_SAMPLES` a bench without delay takes. That is the board's delay and
      the lag of the lines' node and gas column: the delay of the chamber's response the
      observer sees (:func:`response_delay`), longer than the command path's dead time
      :func:`line_delay` (5 samples against 1 on the bench preset);
    - the supply is the mean p_P over the last 50 ms, when the chamber, at the end stop,
      holds the supply pressure (less the regulator's droop at the leak's flow).

    Parameters
    ----------
    config : SimulationConfig
    max_time : float
        Longest test [s].
    hold : float
        Time the rod must stay at the end stop [s].

    Returns
    -------
    tuple
        ``(supply [Pa], delay [samples])``.

    Raises
    ------
    CommissioningError
        If the rod does not reach its end stop and settle within ``max_time``.
    """
    plant = config.make_plant()
    Ts, u = config.Ts, _STROKE_OPENING * config.nominal.u_max
    n_hold, n_max = max(int(round(hold / Ts)), 100), int(round(max_time / Ts))
    rows = []
    try:
        for _ in range(_BASELINE):
            rows.append(plant.measured)
            plant.step(0.0, 0.0, Ts)
        for k in range(n_max):
            rows.append(plant.measured)
            plant.step(u, -u, Ts)
            if k <= n_hold or k % 50:
                continue
            recent = np.array(rows[-n_hold:])
            still = np.ptp(recent[:, 0]) < 1e-3
            p = recent[:, 2]
            if still and abs(p[-50:].mean() - p[-100:-50].mean()) < 2e-3 * p[-50:].mean():
                break
        else:
            raise CommissioningError(
                f"commissioning refused: the stroke test did not settle at the end stop "
                f"within {max_time:g} s (the supply pressure cannot be measured)")
    except ValueError as exc:  # a plant whose state left its range (e.g. NaN)
        raise CommissioningError(f"commissioning refused: the plant failed during the stroke "
                                 f"test ({exc})") from None
    m = np.array(rows)
    base = m[:_BASELINE, 2]
    noise = float(np.std(np.diff(base)) / math.sqrt(2.0))
    level = float(base[-10:].mean())
    moved = np.flatnonzero(np.abs(m[_BASELINE:, 2] - level) > _detection_level(noise))
    delay = max(int(moved[0]) - _RESPONSE_SAMPLES, 0) if moved.size else 0
    return float(m[-50:, 2].mean()), delay


def commissioned_gains(gains, friction, delay):
    """The gains commissioning writes on top of ``gains``: the gains of
    :data:`COMMISSIONED_GAINS`, the others as they are.

    - ``obs_F_ff`` = the identified Coulomb force ``friction["lugre_F_C"]``, the observer's
      Coulomb feedforward on the desired velocity, with ``obs_F_c`` = 0 and ``lugre_sigma0``
      = 0 (no LuGre model: its force rate in the jerk feedforward makes u_N busy; the
      Coulomb force on the estimated velocity makes the rest hold hunt);
    - ``obs_delay`` = the measured ``delay``, all of it (``gains``' own when ``delay`` is 0;
      docs/notes/2026-12-18-tune.md compares it with half of it);
    - the gains of :data:`RETUNED`.

    Parameters
    ----------
    gains : ControllerGains
        The configuration's gains.
    friction : dict
        The identified friction (:attr:`FrictionFit.gains`): ``lugre_F_C`` [N].
    delay : int
        The measured input delay (:func:`stroke_test`) [samples].

    Returns
    -------
    ControllerGains

    >>> from pneumo_fmu.model.params import ControllerGains
    >>> g = commissioned_gains(ControllerGains(lambda_=61.0), {"lugre_F_C": 33.0}, 9)
    >>> g.obs_F_ff, g.obs_F_c, g.obs_delay, g.allocate, g.lambda_
    (33.0, 0.0, 9, False, 61.0)
    """
    changes = {"obs_F_ff": float(friction["lugre_F_C"]), "obs_F_c": 0.0, "lugre_sigma0": 0.0}
    if delay:
        changes["obs_delay"] = int(delay)
    return gains_with(gains, {**changes, **RETUNED})


@dataclasses.dataclass(frozen=True)
class Commissioning:
    """What :func:`commission_report` found.

    Attributes
    ----------
    gains : ControllerGains
        The commissioned gains.
    nominal : BenchParameters
        The controller's nominal bench with the measured supply pressure.
    fit : FrictionFit
        The friction identification's fit.
    supply : float
        Measured supply pressure [Pa].
    delay : int
        Measured input delay [samples].
    problems : tuple of str
        Why the fit cannot be trusted (:meth:`FrictionFit.problems`): empty, or the reasons
        that ``force`` overrode.
    """

    gains: object
    nominal: object
    fit: FrictionFit
    supply: float
    delay: int
    problems: tuple

    def summary(self):
        """Supply, delay and the friction fit, on one line."""
        return (f"measured supply {self.supply / 1e5:.3f} bar, input delay {self.delay} "
                f"samples; {self.fit.summary()}")


def commission_report(config, force=False, max_residual=MAX_RELATIVE_RESIDUAL):
    """Commission ``config``'s controller on its plant, with what was measured and how well.

    Measures the supply pressure and the input delay (:func:`stroke_test`), runs ``config``
    once in the reference engine with its rest hold off (the commissioning run), identifies
    the plant's friction from its measurements (:func:`fit_lugre`) and makes the gains of
    :func:`commissioned_gains`: the identified Coulomb force as the observer's Coulomb
    feedforward, the measured delay as ``obs_delay`` (the gains' own when it is 0) and the
    gains of
    :data:`RETUNED`; the nominal bench takes the measured supply.

    Parameters
    ----------
    config : SimulationConfig
        A configuration with the model observer (``observer="high-gain"``, as the preset
        ``continuous``).
    force : bool
        Keep the gains of a fit that cannot be trusted (its ``problems`` are returned).
    max_residual : float
        Largest relative residual accepted [-] (default :data:`MAX_RELATIVE_RESIDUAL`).

    Returns
    -------
    Commissioning

    Raises
    ------
    CommissioningError
        If a fitted parameter sits at a bound of its range, the fit did not converge or its
        relative residual exceeds ``max_residual`` (unless ``force``), or the stroke test
        does not settle. The message is one line.
    ValueError
        If the configuration has no model observer, in which the friction model acts.
    """
    from ..engines.monolithic import simulate_reference

    if config.observer == "none":
        raise ValueError("commissioning identifies a friction model for the observer: the "
                         "configuration has observer 'none' (use the preset 'continuous')")
    supply, delay = stroke_test(config)
    try:
        nominal = config.nominal.replace(p_s=supply)
    except ValueError as exc:
        raise CommissioningError(f"commissioning refused: the measured supply pressure "
                                 f"{supply:.6g} Pa is not usable ({exc})") from None
    # the commissioning run without the rest hold: a held rod rests in the dwells, where the
    # run shows the pre-sliding and the breakaway (held, the fit leaves F_s / sigma0 at its
    # bound on the bench preset and trades F_C for the viscous sigma2)
    run = simulate_reference(dataclasses.replace(config,
                                                 gains=config.gains.replace(hold_band=0.0)))
    fit = fit_lugre(run.data, config.nominal, config.Ts)  # what the controller knows
    problems = tuple(fit.problems(max_residual))
    if problems and not force:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise CommissioningError(f"commissioning refused: {problems[0]}{more}; a longer run "
                                 "excites the friction better (--commission-force, or "
                                 "force=True, keeps the gains)")
    gains = commissioned_gains(config.gains, fit.gains, delay)
    return Commissioning(gains=gains, nominal=nominal, fit=fit, supply=supply, delay=delay,
                         problems=problems)


def commission(config, force=False):
    """The gains of ``config``'s controller commissioned on its plant
    (:func:`commission_report`'s ``gains``).

    Returns
    -------
    ControllerGains

    Raises
    ------
    CommissioningError, ValueError
        As :func:`commission_report`.
    """
    return commission_report(config, force).gains


def commissioned(config, force=False):
    """``config`` commissioned (:func:`commission_report`): its controller's gains, and its
    nominal bench with the measured supply pressure."""
    found = commission_report(config, force)
    return dataclasses.replace(config, gains=found.gains, nominal=found.nominal)
