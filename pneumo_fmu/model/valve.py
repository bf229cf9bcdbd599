"""Servodistributor flow: the physical three-way valve and its fitted affine model (2).

The physical valve (``"iso6358"``) plays the paper's measured static characteristic. Each
three-way servodistributor has a supply path (p_s -> chamber) and an exhaust path
(chamber -> p_atm), each an ISO 6358 restriction of sonic conductance C and critical
pressure ratio b_cr. The conductances are affine in the opening x = sat(u / u_max):

    C_sup = C_max (leak + (1 - leak) max(x, 0)),   C_exh = C_max (leak + (1 - leak) max(-x, 0))

so that the mass flow into the chamber, q_m = q(C_sup, p_s, p) - q(C_exh, p, p_atm), has
exactly the affine structure of the paper's model (2), q_m = phi(p) + psi(p, sgn u) u, with
non-polynomial phi and psi. The controller only knows polynomial approximations of phi and
psi, fitted by least squares on a grid of the static characteristic (:func:`fit_affine_model`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .params import RHO0, T0_ISO, BenchParameters

__all__ = [
    "iso6358_flow",
    "iso6358_flow_array",
    "flow_factor",
    "valve_flow",
    "AffineValveModel",
    "fit_affine_model",
    "fit_report",
]

#: Pressure ratio above which ISO 6358-1:2013 uses its laminar (linear) branch.
_LAMINAR_RATIO = 0.999


def iso6358_flow(C, p_up, p_down, b_cr, T):
    """Mass flow through an ISO 6358 restriction, signed from ``p_up`` to ``p_down``.

    q = C p_1 rho_0 sqrt(T_0 / T) f(p_2 / p_1), with f = 1 in choked flow (ratio <= b_cr),
    f = sqrt(1 - ((ratio - b_cr) / (1 - b_cr))^2) in subsonic flow, and, above a ratio of
    0.999, the laminar branch of ISO 6358-1:2013 (linear to zero at ratio 1) that keeps the
    flow Lipschitz-continuous in pressure. When ``p_down > p_up`` the flow reverses.

    Parameters
    ----------
    C : float
        Sonic conductance [m3/(s.Pa)], >= 0.
    p_up, p_down : float
        Pressures on each side [Pa], > 0.
    b_cr : float
        Critical pressure ratio [-].
    T : float
        Upstream temperature [K].

    Returns
    -------
    float
        Mass flow from ``p_up`` to ``p_down`` [kg/s].

    Examples
    --------
    >>> round(iso6358_flow(2.5e-8, 7e5, 1e5, 0.3, 293.15) * 1e3, 4)  # choked [g/s]
    20.7375
    >>> iso6358_flow(2.5e-8, 3e5, 3e5, 0.3, 293.15)
    0.0
    """
    if p_down > p_up:
        return -iso6358_flow(C, p_down, p_up, b_cr, T)
    return C * p_up * RHO0 * math.sqrt(T0_ISO / T) * flow_factor(p_down / p_up, b_cr)


def iso6358_flow_array(C, p_up, p_down, b_cr, T):
    """:func:`iso6358_flow` [kg/s] on arrays ``p_up >= p_down`` [Pa] (no reversal).

    The arguments and units are those of :func:`iso6358_flow`; the pressures may be arrays
    (broadcast). The result equals :func:`iso6358_flow` to rounding (a test).
    """
    p_up = np.asarray(p_up, dtype=float)
    ratio = np.clip(np.asarray(p_down, dtype=float) / p_up, 0.0, 1.0)
    z = np.clip((np.minimum(ratio, _LAMINAR_RATIO) - b_cr) / (1.0 - b_cr), 0.0, 1.0)
    f = np.sqrt(1.0 - z * z) * np.where(ratio > _LAMINAR_RATIO,
                                        (1.0 - ratio) / (1.0 - _LAMINAR_RATIO), 1.0)
    return C * p_up * RHO0 * math.sqrt(T0_ISO / T) * f


def flow_factor(ratio, b_cr):
    """The ISO 6358 flow function f(p_2 / p_1) of :func:`iso6358_flow` [-].

    1 in choked flow (``ratio <= b_cr``), the elliptic subsonic branch up to a ratio of 0.999,
    then the laminar branch of ISO 6358-1:2013, linear to 0 at ratio 1.

    Parameters
    ----------
    ratio : float
        Downstream over upstream pressure, in [0, 1] [-].
    b_cr : float
        Critical pressure ratio [-].

    Examples
    --------
    >>> flow_factor(0.2, 0.3), flow_factor(1.0, 0.3)
    (1.0, 0.0)
    """
    if ratio <= b_cr:
        return 1.0
    if ratio <= _LAMINAR_RATIO:
        z = (ratio - b_cr) / (1.0 - b_cr)
        return math.sqrt(1.0 - z * z)
    z = (_LAMINAR_RATIO - b_cr) / (1.0 - b_cr)
    return math.sqrt(1.0 - z * z) * (1.0 - ratio) / (1.0 - _LAMINAR_RATIO)


def valve_flow(u, p, bench):
    """Mass flow into a chamber through its three-way servodistributor [kg/s].

    Parameters
    ----------
    u : float
        Valve voltage [V]; saturated to +/- ``bench.u_max``.
    p : float
        Chamber pressure [Pa].
    bench : BenchParameters
        Supplies p_s, p_atm, T, C_max, b_cr, leak and u_max.

    Returns
    -------
    float
        q_m [kg/s], positive into the chamber.
    """
    x = u / bench.u_max
    x = 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)
    c_sup = bench.C_max * (bench.leak + (1.0 - bench.leak) * (x if x > 0.0 else 0.0))
    c_exh = bench.C_max * (bench.leak + (1.0 - bench.leak) * (-x if x < 0.0 else 0.0))
    return iso6358_flow(c_sup, bench.p_s, p, bench.b_cr, bench.T) - iso6358_flow(
        c_exh, p, bench.p_atm, bench.b_cr, bench.T
    )


def _horner(coefs, x):
    acc = 0.0
    for c in coefs:
        acc = acc * x + c
    return acc


@dataclass(frozen=True)
class AffineValveModel:
    """Polynomial affine flow model (2): q_m = phi(p) + psi(p, sgn u) u.

    The polynomials are in the scaled pressure x = (2 p - p_s - p_atm) / (p_s - p_atm),
    coefficients highest degree first.

    Parameters
    ----------
    phi, psi_pos, psi_neg : tuple of float
        Coefficients of phi [kg/s] and psi(., +1), psi(., -1) [kg/(s.V)].
    p_lo, p_hi : float
        Fit domain [Pa] (p_atm, p_s).
    psi_floor : float
        Lower bound applied to psi by :meth:`psi` [kg/(s.V)], so that the decoupling
        matrix stays invertible where the fit crosses zero (at the ends of the domain).
    """

    phi: tuple
    psi_pos: tuple
    psi_neg: tuple
    p_lo: float
    p_hi: float
    psi_floor: float

    @property
    def degree(self):
        """Degree of the polynomials."""
        return len(self.phi) - 1

    def scaled(self, p):
        """Scaled pressure x in [-1, 1] over the fit domain."""
        return (2.0 * p - self.p_lo - self.p_hi) / (self.p_hi - self.p_lo)

    def phi_of(self, p):
        """phi(p) [kg/s]: the flow at zero voltage (null leakage balance)."""
        return _horner(self.phi, self.scaled(p))

    def psi(self, p, positive):
        """psi(p, sgn u) [kg/(s.V)], bounded below by ``psi_floor``.

        Parameters
        ----------
        p : float
            Chamber pressure [Pa].
        positive : bool
            True for sgn u > 0 (supply path opening), False otherwise.
        """
        val = _horner(self.psi_pos if positive else self.psi_neg, self.scaled(p))
        return val if val > self.psi_floor else self.psi_floor

    def flow(self, u, p):
        """Mass flow of the affine model [kg/s], evaluated on the clipped pressure.

        Used as the flow of the ``ideal`` plant. Outside the fit domain the polynomials are
        evaluated at the nearest bound, and a flow that would push the pressure further out
        of [p_atm, p_s] is set to zero.
        """
        pc = self.p_lo if p < self.p_lo else (self.p_hi if p > self.p_hi else p)
        x = self.scaled(pc)
        psi = _horner(self.psi_pos if u > 0.0 else self.psi_neg, x)
        q = _horner(self.phi, x) + (psi if psi > 0.0 else 0.0) * u
        if p >= self.p_hi and q > 0.0:
            return 0.0
        if p <= self.p_lo and q < 0.0:
            return 0.0
        return q


def _characteristic(bench, n_p, n_u):
    p = np.linspace(bench.p_atm, bench.p_s, n_p)
    u = np.linspace(-bench.u_max, bench.u_max, n_u)
    pp, uu = np.meshgrid(p, u, indexing="ij")
    q = np.vectorize(valve_flow, excluded={2})(uu, pp, bench)
    return pp.ravel(), uu.ravel(), q.ravel()


def fit_affine_model(bench=None, degree=5, n_p=241, n_u=41, psi_floor_frac=0.02):
    """Fit the affine model (2); see :func:`_fit_affine_model` (results are cached)."""
    bench = BenchParameters() if bench is None else bench
    if not 1 <= int(degree) <= 12:
        raise ValueError(f"parameter degree = {degree!r} is outside the allowed range [1, 12]")
    return _fit_affine_model(bench, int(degree), int(n_p), int(n_u), float(psi_floor_frac))


@functools.lru_cache(maxsize=64)
def _fit_affine_model(bench, degree, n_p, n_u, psi_floor_frac):
    """Fit the affine model (2) to the valve's static characteristic by least squares.

    The characteristic q_m(u, p) of :func:`valve_flow` is sampled on a grid of ``n_p``
    pressures in [p_atm, p_s] and ``n_u`` voltages in [-u_max, u_max]; phi, psi(., +) and
    psi(., -) are polynomials of degree ``degree`` in the scaled pressure, fitted jointly.

    Parameters
    ----------
    bench : BenchParameters, optional
        Valve and supply parameters (default: the representative bench).
    degree : int
        Polynomial degree, 1 to 12. The default 5 is the lowest whose RMS error is below
        0.5 % of the choked full-open flow (see :func:`fit_report`).
    n_p, n_u : int
        Grid size.
    psi_floor_frac : float
        ``psi_floor`` as a fraction of the largest fitted psi.

    Returns
    -------
    AffineValveModel
    """
    pp, uu, q = _characteristic(bench, n_p, n_u)
    x = (2.0 * pp - bench.p_atm - bench.p_s) / (bench.p_s - bench.p_atm)
    powers = np.vander(x, degree + 1)  # highest degree first
    pos = (uu > 0)[:, None]
    neg = (uu < 0)[:, None]
    design = np.hstack([powers, powers * uu[:, None] * pos, powers * uu[:, None] * neg])
    coef, *_ = np.linalg.lstsq(design, q, rcond=None)
    n = degree + 1
    phi, psi_pos, psi_neg = coef[:n], coef[n : 2 * n], coef[2 * n :]
    xs = np.linspace(-1.0, 1.0, 201)
    psi_max = max(np.polyval(psi_pos, xs).max(), np.polyval(psi_neg, xs).max())
    return AffineValveModel(
        phi=tuple(float(c) for c in phi),
        psi_pos=tuple(float(c) for c in psi_pos),
        psi_neg=tuple(float(c) for c in psi_neg),
        p_lo=float(bench.p_atm),
        p_hi=float(bench.p_s),
        psi_floor=float(psi_floor_frac * psi_max),
    )


def fit_report(bench=None, degrees=range(1, 10)):
    """Fit error of the affine model for several polynomial degrees.

    Parameters
    ----------
    bench : BenchParameters, optional
    degrees : iterable of int

    Returns
    -------
    list of dict
        One row per degree: ``degree``, ``rms_rel`` and ``max_rel``, the RMS and maximum
        absolute flow error over the grid divided by the choked full-open flow
        C_max p_s rho_0 sqrt(T_0 / T).
    """
    bench = BenchParameters() if bench is None else bench
    pp, uu, q = _characteristic(bench, 121, 21)
    q_ref = bench.C_max * bench.p_s * RHO0 * math.sqrt(T0_ISO / bench.T)
    rows = []
    for deg in degrees:
        model = fit_affine_model(bench, deg)
        qf = np.array([model.flow(u, p) for u, p in zip(uu, pp, strict=True)])
        err = np.abs(qf - q) / q_ref
        rows.append(
            {"degree": deg, "rms_rel": float(np.sqrt(np.mean(err**2))), "max_rel": float(err.max())}
        )
    return rows
