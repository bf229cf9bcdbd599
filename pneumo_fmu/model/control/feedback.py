"""The paper's controller: static decoupling feedback, first- and second-order sliding modes.

Lie derivatives of model (3), derived here (the printed (8), (9), (12) and (21) are garbled).
With F = S_P p_P - S_N p_N - b v - F_ext, V_P = V_P(y), V_N = V_N(y), phi_X = phi(p_X) and
psi_X = psi(p_X, sgn u_X):

    L_f h1 = v,   L_f^2 h1 = a = F / M
    L_f^3 h1 = krT/M (S_P phi_P / V_P - S_N phi_N / V_N)
               - k v / M (S_P^2 p_P / V_P + S_N^2 p_N / V_N) - b F / M^2          (8)-(9)
    L_g1 L_f^2 h1 =  krT S_P psi_P / (M V_P) > 0                                  (10)
    L_g2 L_f^2 h1 = -krT S_N psi_N / (M V_N) < 0                                  (11)
    L_f h2 = krT phi_P / V_P - k S_P p_P v / V_P                                  (12)
    L_g1 h2 = krT psi_P / V_P > 0,   L_g2 h2 = 0                                  (13)

Sliding variables (20): s1 = lambda (y - y_d) + (v - v_d), s2 = p_P - p_Pd. Then

    s1'' = lambda (a - a_d) - j_d - k v / M (S_P^2 p_P / V_P + S_N^2 p_N / V_N)
           + alpha(x) + B11 u_P + B12 u_N                                          (21)
    s2'  = -k S_P p_P v / V_P + Phi(y, p_P) + B21 u_P - dp_Pd                       (22)
    alpha(x) = krT/M (S_P phi_P / V_P - S_N phi_N / V_N) - b F / M^2               (23)
    Phi(y, p_P) = krT phi_P / V_P                                                  (24)

and the static feedback U = B^-1 (A + V) (25)-(28) leaves s1'' = alpha + v1 (29) and
s2' = Phi + v2 (30). B depends on sgn u through psi; since psi > 0, the sign of u_P is the
sign of the pressure row's right-hand side A2 + v2, and, B12 being negative, the sign of u_N
is the opposite of the position row's A1 + v1 - B11 u_P. No iteration is needed and the
previous sample's sign is never used.
"""

from __future__ import annotations

import math

from ..params import BenchParameters
from ..valve import fit_affine_model

__all__ = ["sgn", "ControllerModel", "chamber_volumes", "lie_derivatives", "alpha_term",
           "Phi_term", "feedback_A", "decouple", "allocate_saturated", "det_B"]


def sgn(x):
    """Sign function with sgn(0) = 0."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


class ControllerModel:
    """The nominal model the controller believes: bench numbers and fitted valve polynomials.

    Parameters
    ----------
    bench : BenchParameters, optional
        Nominal bench (default: the representative bench of docs/design.md).
    valve_model : AffineValveModel, optional
        Fitted affine flow model; fitted from ``bench`` when omitted.
    """

    __slots__ = (
        "bench", "valve", "M", "b", "S_P", "S_N", "V_P0", "V_N0", "krT", "k", "F_ext", "u_max",
    )

    def __init__(self, bench=None, valve_model=None):
        bench = BenchParameters() if bench is None else bench
        self.bench = bench
        self.valve = fit_affine_model(bench) if valve_model is None else valve_model
        self.M = bench.M
        self.b = bench.b
        self.S_P = bench.S_P
        self.S_N = bench.S_N
        self.V_P0 = bench.V_P0
        self.V_N0 = bench.V_N0
        self.krT = bench.k * bench.r * bench.T
        self.k = bench.k
        self.F_ext = bench.F_ext
        self.u_max = bench.u_max


def chamber_volumes(y, cm):
    """Chamber volumes ``(V_P(y), V_N(y))`` [m3]."""
    return cm.V_P0 + cm.S_P * y, cm.V_N0 - cm.S_N * y


def lie_derivatives(x, cm, sgn_P=1.0, sgn_N=1.0):
    """Lie derivatives (8)-(13) of the outputs h1 = y, h2 = p_P along model (3).

    Parameters
    ----------
    x : sequence of float
        ``(y [m], v [m/s], p_P [Pa], p_N [Pa])``.
    cm : ControllerModel
    sgn_P, sgn_N : float
        Signs of u_P and u_N, which select psi(., sgn u).

    Returns
    -------
    dict
        ``Lf_h1`` [m/s], ``Lf2_h1`` [m/s2], ``Lf3_h1`` [m/s3], ``Lg1_Lf2_h1``,
        ``Lg2_Lf2_h1`` [m/(s3.V)], ``Lf_h2`` [Pa/s], ``Lg1_h2``, ``Lg2_h2`` [Pa/(s.V)].
    """
    y, v, p_P, p_N = x[0], x[1], x[2], x[3]
    V_P, V_N = chamber_volumes(y, cm)
    vm = cm.valve
    phi_P, phi_N = vm.phi_of(p_P), vm.phi_of(p_N)
    psi_P, psi_N = vm.psi(p_P, sgn_P > 0), vm.psi(p_N, sgn_N > 0)
    F = cm.S_P * p_P - cm.S_N * p_N - cm.b * v - cm.F_ext
    return {
        "Lf_h1": v,
        "Lf2_h1": F / cm.M,
        "Lf3_h1": cm.krT / cm.M * (cm.S_P * phi_P / V_P - cm.S_N * phi_N / V_N)
        - cm.k * v / cm.M * (cm.S_P**2 * p_P / V_P + cm.S_N**2 * p_N / V_N)
        - cm.b * F / cm.M**2,
        "Lg1_Lf2_h1": cm.krT * cm.S_P * psi_P / (cm.M * V_P),
        "Lg2_Lf2_h1": -cm.krT * cm.S_N * psi_N / (cm.M * V_N),
        "Lf_h2": cm.krT * phi_P / V_P - cm.k * cm.S_P * p_P * v / V_P,
        "Lg1_h2": cm.krT * psi_P / V_P,
        "Lg2_h2": 0.0,
    }


def alpha_term(y, v, p_P, p_N, cm):
    """alpha(y, v, p_P, p_N) of (23), the uncompensated drift of s1'' [m/s3]."""
    V_P, V_N = chamber_volumes(y, cm)
    vm = cm.valve
    F = cm.S_P * p_P - cm.S_N * p_N - cm.b * v - cm.F_ext
    return cm.krT / cm.M * (
        cm.S_P * vm.phi_of(p_P) / V_P - cm.S_N * vm.phi_of(p_N) / V_N
    ) - cm.b * F / cm.M**2


def Phi_term(y, p_P, cm):
    """Phi(y, p_P) of (24), the uncompensated drift of s2' [Pa/s]."""
    return cm.krT * cm.valve.phi_of(p_P) / (cm.V_P0 + cm.S_P * y)


def feedback_A(y, v, a, p_P, p_N, ref, lam, cm):
    """Vector A of the static feedback (28).

    Parameters
    ----------
    y, v, a, p_P, p_N : float
        Measured (or estimated) state [m, m/s, m/s2, Pa, Pa].
    ref : sequence of float
        ``(y_d, v_d, a_d, j_d, p_Pd, dp_Pd)``.
    lam : float
        lambda of (20) [1/s].
    cm : ControllerModel

    Returns
    -------
    tuple of float
        ``(A1 [m/s3], A2 [Pa/s])``.
    """
    V_P, V_N = chamber_volumes(y, cm)
    A1 = (
        -lam * (a - ref[2]) + ref[3]
        + cm.k * v / cm.M * (cm.S_P**2 * p_P / V_P + cm.S_N**2 * p_N / V_N)
    )
    A2 = cm.k * cm.S_P * p_P * v / V_P + ref[5]
    return A1, A2


def decouple(r1, r2, y, p_P, p_N, cm):
    """Solve B U = (r1, r2) for U = (u_P, u_N), with psi chosen by the sign of each input.

    Row 2 is B21 u_P = r2 with B21 = krT psi_P / V_P > 0, so sgn u_P = sgn r2. Row 1 is
    B11 u_P + B12 u_N = r1 with B12 < 0, so sgn u_N = -sgn(r1 - B11 u_P).

    Parameters
    ----------
    r1 : float
        A1 + v1 [m/s3].
    r2 : float
        A2 + v2 [Pa/s].
    y, p_P, p_N : float
        Position [m] and pressures [Pa].
    cm : ControllerModel

    Returns
    -------
    tuple of float
        ``(u_P, u_N)`` [V], not saturated.
    """
    V_P, V_N = chamber_volumes(y, cm)
    vm = cm.valve
    B21 = cm.krT * vm.psi(p_P, r2 > 0.0) / V_P
    u_P = r2 / B21
    rest = r1 - cm.S_P / cm.M * B21 * u_P
    B12 = -cm.krT * cm.S_N * vm.psi(p_N, rest < 0.0) / (cm.M * V_N)
    return u_P, rest / B12


def allocate_saturated(r1, u_P, u_N, y, p_P, p_N, cm):
    """Give row 1 of B U = (r1, r2) to u_P when u_N would saturate.

    Row 1 is B11 u_P + B12 u_N = r1. When |u_N| > u_max, u_N is held at the saturation and
    u_P solves row 1 with it, B11 u_P = r1 - B12 u_N: the position loop keeps its jerk and the
    pressure loop (row 2) gives up its reference for as long (the chambers' force is what
    the motion needs; their mean level is not). Otherwise ``(u_P, u_N)`` is returned as it is.

    Parameters
    ----------
    r1 : float
        A1 + v1 [m/s3].
    u_P, u_N : float
        The solution of :func:`decouple` [V].
    y, p_P, p_N : float
        Position [m] and pressures [Pa].
    cm : ControllerModel

    Returns
    -------
    tuple of float
        ``(u_P, u_N)`` [V]; u_P is not saturated.
    """
    if abs(u_N) <= cm.u_max:
        return u_P, u_N
    u_N = math.copysign(cm.u_max, u_N)
    V_P, V_N = chamber_volumes(y, cm)
    vm = cm.valve
    rest = r1 + cm.krT * cm.S_N * vm.psi(p_N, u_N > 0.0) / (cm.M * V_N) * u_N
    return rest / (cm.S_P / cm.M * cm.krT * vm.psi(p_P, rest > 0.0) / V_P), u_N


def det_B(y, p_P, p_N, cm, sgn_P=1.0, sgn_N=1.0):
    """Determinant of B (27): -L_g2 L_f^2 h1 L_g1 h2, strictly positive [m.Pa/(s4.V2)]."""
    d = lie_derivatives((y, 0.0, p_P, p_N), cm, sgn_P, sgn_N)
    return -d["Lg2_Lf2_h1"] * d["Lg1_h2"]
