"""The sliding-mode laws: the paper's (33)-(36), the super-twisting and continuous laws, in
explicit and implicit (backward Euler) sampling, and the gain formulas of the continuous laws.
"""

from __future__ import annotations

import itertools
import math

from ..params import check_range
from .feedback import sgn

__all__ = ["pressure_law", "twisting", "prescribed_convergence", "super_twisting",
           "super_twisting_gains", "implicit_pressure_law", "implicit_super_twisting",
           "implicit_twisting", "implicit_prescribed_convergence", "CTA_COEFFICIENTS",
           "continuous_twisting", "continuous_twisting_gains", "discontinuous_integral",
           "discontinuous_integral_gains", "super_twisting_sigma",
           "implicit_super_twisting_sigma"]


def pressure_law(s2, C1, k1):
    """First-order sliding mode on the pressure (33): v2 = -(C1 + k1) sgn(s2) [Pa/s]."""
    return -(C1 + k1) * sgn(s2)


def twisting(s1, s1_dot, lambda_m, lambda_M):
    """Twisting algorithm (34) [m/s3]."""
    gain = lambda_m if s1 * s1_dot <= 0.0 else lambda_M
    return -gain * sgn(s1)


def prescribed_convergence(s1, s1_dot, alpha, k):
    """Prescribed convergence law (35)-(36): v1 = -alpha sgn(s1' - g(s1)) [m/s3].

    g(s1) = -k |s1|^(1/2) sgn(s1), whose solutions vanish in finite time, and for which
    |g'(s) g(s)| = k^2 / 2 is the bound of (18).
    """
    g = -k * math.sqrt(abs(s1)) * sgn(s1)
    return -alpha * sgn(s1_dot - g)


def _sat(x, bound):
    """Projection of ``x`` onto [-bound, bound]."""
    return bound if x > bound else (-bound if x < -bound else x)


def super_twisting(s, z, k1, k2, h):
    """Super-twisting algorithm, explicit (forward-Euler) sampling (S1)-(S2).

    For a sliding variable of relative degree one, s' = d(t) + w with |d'| <= L, the
    super-twisting algorithm (Levant 1993) is the continuous control

        w = -k1 |s|^(1/2) sgn(s) + z,    z' = -k2 sgn(s)                               (S1)

    sampled here as w_k = -k1 |s_k|^(1/2) sgn(s_k) + z_k, z_(k+1) = z_k - h k2 sgn(s_k)   (S2)

    Parameters
    ----------
    s : float
        Sliding variable at t_k.
    z : float
        Integral term at t_k [units of s / s].
    k1 : float
        Proportional gain [units of s^(1/2) / s].
    k2 : float
        Integral gain [units of s / s2].
    h : float
        Sampling period [s].

    Returns
    -------
    tuple of float
        ``(w_k, z_(k+1))``.
    """
    return -k1 * math.sqrt(abs(s)) * sgn(s) + z, z - h * k2 * sgn(s)


def super_twisting_gains(L, margin=2.0):
    """Super-twisting gains from a bound L on the derivative of the perturbation.

    Sufficient condition of Levant (1993), "Sliding order and sliding accuracy in sliding
    mode control", Int. J. Control 58(6), restated with a unit control gain in Levant
    (1998), "Robust exact differentiation via sliding mode technique", Automatica 34(3),
    condition (4): for s' = d(t) + w with |d'(t)| <= L, the super-twisting algorithm (S1)
    makes s = s' = 0 in finite time if

        k2 > L,    k1^2 >= 4 L (k2 + L) / (k2 - L)                                    (S3)

    This function takes k2 = margin L and the smallest k1 of (S3). (Moreno and Osorio
    2012, "Strict Lyapunov functions for the super-twisting algorithm", IEEE TAC 57(4),
    give Lyapunov-based conditions that are more conservative; (S3) is the one used here.)
    A relative error g on the control gain (s' = d + (1 + g) w) is a perturbation of
    derivative g w': include it in L.

    Parameters
    ----------
    L : float
        Bound on |d'(t)| [units of s / s2], > 0.
    margin : float
        k2 / L, > 1.

    Returns
    -------
    tuple of float
        ``(k1, k2)``.

    Examples
    --------
    >>> super_twisting_gains(1e6)
    (3464.1016151377544, 2000000.0)
    """
    L = check_range("L_p", L, 0.0)
    margin = check_range("st_margin", margin, 1.0)
    k2 = margin * L
    return math.sqrt(4.0 * L * (k2 + L) / (k2 - L)), k2


def implicit_pressure_law(s2, C1, k1, h):
    """First-order sliding mode (33) with implicit (backward-Euler) sampling [Pa/s].

    Derivation (Acary and Brogliato 2010, "Implicit Euler numerical scheme and
    chattering-free implementation of sliding mode systems", Syst. Control Lett. 59).
    After the static feedback s2' = Phi + v2 (30); the known part of the drift is cancelled
    by A2 (and by -Phi_nom with the equivalent control), so the sampled model predicts
    s2(k+1) = s2(k) + h v2(k). The implicit law evaluates the set-valued sign at the
    predicted next sample:

        v2 in -G Sgn(s2 + h v2),   G = C1 + k1                                          (I1)

    The right-hand side is monotone decreasing in v2, so (I1) has the unique solution

        v2 = -G proj_[-1,1](s2 / (h G)) = -proj_[-G,G](s2 / h)                          (I2)

    When |s2| <= h G the multiplier is interior and the predicted s2(k+1) is exactly 0
    (the discrete-time sliding set); otherwise v2 = -G sgn(s2), the explicit law.
    """
    return -_sat(s2 / h, C1 + k1)


def implicit_super_twisting(s, z, k1, k2, h):
    """Super-twisting algorithm with implicit (backward-Euler) sampling.

    Derivation (Brogliato, Polyakov and Efimov 2020, "The implicit discretization of the
    super-twisting sliding-mode control algorithm", IEEE TAC 65(8)). The backward-Euler
    discretization of (S1) on the prediction s(k+1) = s(k) + h w(k) is

        s+ = s + h (-k1 |s+|^(1/2) xi + z+),   z+ = z - h k2 xi,   xi in Sgn(s+)       (I3)

    Eliminating z+: s+ + h k1 |s+|^(1/2) xi + h^2 k2 xi = q with q = s + h z. Its unique
    solution is

        |q| <= h^2 k2:  s+ = 0,  xi = q / (h^2 k2)                                     (I4)
        otherwise:      xi = sgn(q), s+ = xi r^2 with r > 0 the root of
                        r^2 + h k1 r - (|q| - h^2 k2) = 0                               (I5)

    and the control held over the sample is w = -k1 |s+|^(1/2) xi + z+ = (s+ - s) / h.

    Parameters
    ----------
    s, z, k1, k2, h : float
        As in :func:`super_twisting`.

    Returns
    -------
    tuple of float
        ``(w_k, z_(k+1), s+)``, s+ the predicted sliding variable at t_(k+1).
    """
    q = s + h * z
    hk2 = h * h * k2
    if abs(q) <= hk2:
        xi = q / hk2
        s_next = 0.0
    else:
        xi = sgn(q)
        hk1 = h * k1
        r = 0.5 * (math.sqrt(hk1 * hk1 + 4.0 * (abs(q) - hk2)) - hk1)
        s_next = xi * r * r
    z_next = z - h * k2 * xi
    return (s_next - s) / h, z_next, s_next


def implicit_twisting(s1, s1_dot, lambda_m, lambda_M, h):
    """Twisting algorithm (34) with implicit (backward-Euler) sampling [m/s3].

    Derivation (Huber, Acary, Brogliato and Plestan 2016, "Implicit discrete-time
    twisting controller without numerical chattering: analysis and experimental results",
    Control Eng. Pract. 46, on an electropneumatic actuator). Write (34) as
    v1 in -r1 Sgn(s1) - r2 Sgn(s1') with r1 = (lambda_M + lambda_m) / 2,
    r2 = (lambda_M - lambda_m) / 2 (r1 > r2 > 0). After the static feedback s1'' = alpha + v1
    (29); the backward-Euler prediction of the double integrator is

        s1'+ = s1' + h v1,   s1+ = s1 + h s1'+ = s1 + h s1' + h^2 v1                   (I6)

    and the implicit law evaluates both signs at the prediction:

        0 in v1 + r1 Sgn(s1 + h s1' + h^2 v1) + r2 Sgn(s1' + h v1)                      (I7)

    The right-hand side is a strictly increasing set-valued function of v1, so (I7) has
    exactly one solution: either one of the breakpoints v1 = -(s1 + h s1') / h^2 (the
    predicted s1+ is 0, first multiplier interior) or v1 = -s1' / h (the predicted s1'+ is
    0), or a vertex -(r1 sgn(s1+) + r2 sgn(s1'+)) with consistent signs: the explicit
    values lambda_m, lambda_M. The origin s1 = s1' = 0 of (I6) is reached in a finite number
    of samples and then kept with v1 = 0.
    """
    r1 = 0.5 * (lambda_M + lambda_m)
    r2 = 0.5 * (lambda_M - lambda_m)
    return _monotone_root(((s1 + h * s1_dot, h * h, r1), (s1_dot, h, r2)))


def _monotone_root(terms):
    """Unique w with 0 in w + sum_i c_i Sgn(a_i + b_i w), for b_i > 0 and c_i > 0.

    ``terms`` is a sequence of ``(a_i, b_i, c_i)``. The set-valued function is strictly
    increasing: its root is a breakpoint -a_i / b_i (multiplier i interior) or lies where
    every sign is fixed.
    """
    best, gap = 0.0, math.inf
    for j, (a_j, b_j, _) in enumerate(terms):
        p = -a_j / b_j
        lo = hi = p
        for i, (a, b, c) in enumerate(terms):
            x = 0.0 if i == j else a + b * p
            if x > 0.0:
                lo += c
                hi += c
            elif x < 0.0:
                lo -= c
                hi -= c
            else:
                lo -= c
                hi += c
        if lo <= 0.0 <= hi:
            return p
        miss = lo if lo > 0.0 else -hi
        if miss < gap:  # kept for rounding at a breakpoint
            best, gap = p, miss
    for signs in itertools.product((1.0, -1.0), repeat=len(terms)):
        w = -sum(s * c for s, (_, _, c) in zip(signs, terms, strict=True))
        if all(sgn(a + b * w) == s for s, (a, b, _) in zip(signs, terms, strict=True)):
            return w
    return best


def implicit_prescribed_convergence(s1, s1_dot, alpha, k, h):
    """Prescribed convergence law (35)-(36) with implicit (backward-Euler) sampling [m/s3].

    Derivation. With the prediction (I6), the implicit law is

        v1 in -alpha Sgn(s1'+ - g(s1+)),   g(s) = -k |s|^(1/2) sgn(s)                   (I8)

    sigma(v1) = s1'+ - g(s1+) is continuous and strictly increasing in v1 (s1+ and s1'+
    increase with v1, g decreases), so the solution of (I8) is the projection
    v1 = proj_[-alpha, alpha](v0) of the root v0 of sigma. Since s1'+ = (s1+ - s1) / h,
    sigma = 0 reads s1+ + h k |s1+|^(1/2) sgn(s1+) = s1, whence

        s1+ = sgn(s1) r^2,  r = (sqrt(h^2 k^2 + 4 |s1|) - h k) / 2,
        v0 = (s1'+ - s1') / h  with  s1'+ = -k r sgn(s1)                               (I9)

    When |v0| <= alpha the prediction lands exactly on the discrete prescribed curve
    s1'+ = g(s1+), and |s1+| = r^2 < |s1| with |s1+| ~ s1^2 / (h k)^2 near 0: s1 vanishes
    to rounding in a few samples.
    """
    hk = h * k
    r = 0.5 * (math.sqrt(hk * hk + 4.0 * abs(s1)) - hk)
    v0 = (-k * r * sgn(s1) - s1_dot) / h
    return _sat(v0, alpha)


def _spow(x, p):
    """Signed power |x|^p sgn(x)."""
    return math.copysign(abs(x) ** p, x) if x != 0.0 else 0.0


#: Coefficients (c1, c2, c3, c4) of the continuous twisting gains
#: k1 = c1 L^(2/3), k2 = c2 L^(1/2), k3 = c3 L, k4 = c4 L (Torres-Gonzalez et al. 2017).
CTA_COEFFICIENTS = (25.0, 15.0, 2.3, 1.1)


def continuous_twisting_gains(L, coefficients=CTA_COEFFICIENTS):
    """Continuous twisting gains from a bound L on the derivative of the perturbation.

    For x1' = x2, x2' = rho(t) + w with |rho'(t)| <= L (here x1 = s1, x2 = s1', rho the
    residual of alpha in (29)), Torres-Gonzalez, Sanchez, Fridman and Moreno (2017),
    "Design of continuous twisting algorithm", Automatica 80, give a gain set that makes the
    origin finite-time stable; the closed loop is homogeneous (weights 3, 2, 1 for x1, x2,
    eta), so a set valid for L = 1 scales to any L as

        k1 = c1 L^(2/3),  k2 = c2 L^(1/2),  k3 = c3 L,  k4 = c4 L                   (C3)

    with (c1, c2, c3, c4) = (25, 15, 2.3, 1.1). The integral term must dominate the
    perturbation's derivative on the axis x2 = 0, which needs k3 > k4 + L (satisfied:
    2.3 > 1.1 + 1).

    Parameters
    ----------
    L : float
        Bound on |rho'| [m/s4], > 0.
    coefficients : tuple of float

    Returns
    -------
    tuple of float
        ``(k1 [m^(2/3)/s^(7/3)], k2 [m^(1/2)/s^(5/2)], k3 [m/s4], k4 [m/s4])``.

    Examples
    --------
    >>> [round(k, 6) for k in continuous_twisting_gains(1000.0)]
    [2500.0, 474.341649, 2300.0, 1100.0]
    """
    L = check_range("L_y", L, 0.0)
    c1, c2, c3, c4 = coefficients
    return c1 * L ** (2.0 / 3.0), c2 * math.sqrt(L), c3 * L, c4 * L


def continuous_twisting(x1, x2, eta, k, h):
    """Continuous twisting algorithm (CTA), explicit (forward-Euler) sampling.

    Torres-Gonzalez et al. (2017): for x1' = x2, x2' = rho(t) + w, |rho'| <= L,

        w = -k1 |x1|^(1/3) sgn(x1) - k2 |x2|^(1/2) sgn(x2) + eta,
        eta' = -k3 sgn(x1) - k4 sgn(x2)                                                (C1)

    a control continuous in time (the discontinuity is integrated). Sampled as
    eta(k+1) = eta(k) - h (k3 sgn x1(k) + k4 sgn x2(k)) (C2).

    Parameters
    ----------
    x1, x2 : float
        s1 [m/s] and s1' [m/s2] at t_k.
    eta : float
        Integral term at t_k [m/s3].
    k : tuple of float
        ``(k1, k2, k3, k4)``, see :func:`continuous_twisting_gains`.
    h : float
        Sampling period [s].

    Returns
    -------
    tuple of float
        ``(w_k [m/s3], eta_(k+1) [m/s3])``.
    """
    k1, k2, k3, k4 = k
    w = -k1 * _spow(x1, 1.0 / 3.0) - k2 * _spow(x2, 0.5) + eta
    return w, eta - h * (k3 * sgn(x1) + k4 * sgn(x2))


def discontinuous_integral_gains(L, coefficients=CTA_COEFFICIENTS):
    """Gains of the discontinuous integral algorithm from the bound L on |rho'|.

    The same homogeneous scaling as (C3): k1 = c1 L^(2/3), k2 = c2 L^(1/2), k3 = c3 L
    (k3 > L is necessary for the integral term to follow the perturbation), and the
    coefficient of the switching curve k4 = L^(-1/2) [s^2/m^(1/2)], which keeps the curve
    x1 + k4 |x2|^(3/2) sgn(x2) = 0 invariant under the homogeneous scaling in L (the
    published paper states the structure; this scaling of k4 is the choice made here).

    Returns
    -------
    tuple of float
        ``(k1, k2, k3, k4)``.
    """
    L = check_range("L_y", L, 0.0)
    c1, c2, c3, _ = coefficients
    return c1 * L ** (2.0 / 3.0), c2 * math.sqrt(L), c3 * L, 1.0 / math.sqrt(L)


def discontinuous_integral(x1, x2, eta, k, h):
    """Discontinuous integral algorithm (DIA), explicit sampling.

    Zamora, Moreno and Kamal (2013), "Control integral discontinuo para sistemas
    mecanicos", CNCA: a continuous homogeneous state feedback plus an integral of a single
    discontinuous term on a switching curve,

        w = -k1 |x1|^(1/3) sgn(x1) - k2 |x2|^(1/2) sgn(x2) + eta,
        eta' = -k3 sgn(x1 + k4 |x2|^(3/2) sgn(x2))                                    (C4)

    sampled like (C2). Arguments and returns as in :func:`continuous_twisting`.
    """
    k1, k2, k3, k4 = k
    w = -k1 * _spow(x1, 1.0 / 3.0) - k2 * _spow(x2, 0.5) + eta
    return w, eta - h * k3 * sgn(x1 + k4 * _spow(x2, 1.5))


def super_twisting_sigma(x1, x2, z, c, k, h):
    """Super-twisting on sigma = s1' + c s1, explicit sampling.

    With x1 = s1, x2 = s1' and (29), sigma' = rho + w + c x2 has relative degree one in w;
    the control

        w = -c x2 + w_st,   w_st = super-twisting (S1) of sigma with gains k = (k1, k2)  (C5)

    makes sigma = 0 in finite time when |rho'| <= L and k satisfies (S3) for L; on sigma = 0,
    s1 decays as exp(-c t). Arguments: ``z`` the integral term [m/s3], ``c`` [1/s]; the rest
    as in :func:`continuous_twisting`.

    Returns
    -------
    tuple of float
        ``(w_k [m/s3], z_(k+1) [m/s3])``.
    """
    w, z_next = super_twisting(x2 + c * x1, z, k[0], k[1], h)
    return w - c * x2, z_next


def implicit_super_twisting_sigma(x1, x2, z, c, k, h):
    """(C5) with the implicit (backward-Euler) super-twisting (I3)-(I5) on sigma.

    The prediction sigma(k+1) = sigma + h w_st of the sampled sigma' = w_st (the term -c x2
    cancels c x2 exactly) is the one of :func:`implicit_super_twisting`.
    """
    w, z_next, _ = implicit_super_twisting(x2 + c * x1, z, k[0], k[1], h)
    return w - c * x2, z_next
