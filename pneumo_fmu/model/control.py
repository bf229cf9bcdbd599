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

import copy
import itertools
import math

from .params import BenchParameters, ControllerGains, check_range
from .valve import fit_affine_model

try:  # the compiled twin of SlidingModeController.step (optional: built with the package)
    from . import _controlc
except ImportError:  # pragma: no cover - depends on the platform
    _controlc = None

__all__ = [
    "LAWS",
    "ACCEL_ESTIMATORS",
    "PRESSURE_LAWS",
    "DISCRETIZATIONS",
    "DIFFERENTIATORS",
    "LEVANT_LAMBDAS",
    "ControllerModel",
    "chamber_volumes",
    "lie_derivatives",
    "alpha_term",
    "Phi_term",
    "feedback_A",
    "decouple",
    "allocate_saturated",
    "lugre_step",
    "det_B",
    "sgn",
    "pressure_law",
    "twisting",
    "prescribed_convergence",
    "super_twisting",
    "super_twisting_gains",
    "implicit_pressure_law",
    "implicit_super_twisting",
    "implicit_twisting",
    "implicit_prescribed_convergence",
    "levant_differentiator",
    "CONTINUOUS_LAWS",
    "CTA_COEFFICIENTS",
    "continuous_twisting",
    "continuous_twisting_gains",
    "discontinuous_integral",
    "discontinuous_integral_gains",
    "super_twisting_sigma",
    "implicit_super_twisting_sigma",
    "OBSERVERS",
    "model_observer",
    "observer_friction",
    "SlidingModeController",
    "check_gains",
    "estimate_bounds",
    "estimate_perturbation_rate",
]

#: Position laws, with their FMU parameter code: the paper's twisting (34) and prescribed
#: convergence law (35)-(36), and three continuous laws beyond the paper (see
#: :data:`CONTINUOUS_LAWS`).
LAWS = {"twisting": 1, "prescribed": 2, "continuous-twisting": 3, "discontinuous-integral": 4,
        "super-twisting": 5}
#: The position laws whose control v1 is a continuous function of time (their gains follow
#: from ``gains.L_y``, a bound on the derivative of the perturbation of (29)).
CONTINUOUS_LAWS = ("continuous-twisting", "discontinuous-integral", "super-twisting")
#: Acceleration estimators: numerical differentiation of the measured velocity (the paper's
#: way) or the nominal model a = F / M from the measured states (exact only on the ideal plant).
ACCEL_ESTIMATORS = ("differentiate", "model")
#: Pressure laws, with their FMU parameter code: first-order sliding mode (33) (the paper's)
#: or the super-twisting algorithm (continuous control).
PRESSURE_LAWS = {"smc": 1, "super-twisting": 2}
#: Discretization of the set-valued sign functions, with their FMU parameter code:
#: explicit (sgn of the current sample, the paper's) or implicit (backward Euler).
DISCRETIZATIONS = {"explicit": 1, "implicit": 2}
#: Estimators of the derivative of the measured velocity, with their FMU parameter code:
#: filtered backward difference (the paper's) or Levant's robust exact differentiator.
DIFFERENTIATORS = {"difference": 1, "levant": 2}
#: State observers, with their FMU parameter code: none (the measurements are used as they
#: are, the paper's) or a high-gain observer on model (3) driven by the known inputs
#: (:func:`model_observer`).
OBSERVERS = {"none": 1, "high-gain": 2}
#: Coefficients lambda_0, ..., lambda_n of Levant's differentiator of order n in the
#: non-recursive form (Levant 2003; Levant and Livne 2018, the list for n = 1, ..., 5).
LEVANT_LAMBDAS = {
    1: (1.1, 1.5),
    2: (1.1, 2.12, 2.0),
    3: (1.1, 3.06, 4.16, 3.0),
    4: (1.1, 4.57, 9.30, 10.03, 5.0),
    5: (1.1, 6.75, 20.26, 32.24, 23.72, 7.0),
}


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


def lugre_step(z, v, h, F_C, F_s, v_s, sigma0, sigma1, sigma2):
    """Advance a LuGre bristle state over ``h`` at a held velocity; return ``(z, F)``.

        z' = v - a z,  a = sigma0 |v| / g(v),  g(v) = F_C + (F_s - F_C) exp(-(v / v_s)^2)
        F = sigma0 z + sigma1 z' + sigma2 v                                          (O4)

    For a held v the equation is linear in z: its exact solution tends to z_ss = v / a at the
    rate a, which stays stable for stiff bristles where forward Euler diverges
    (h a > 2: 1e6 N/m at 0.1 m/s and 1 ms). z' is taken as the mean rate over the step.

    Parameters
    ----------
    z : float
        Bristle deflection at the start of the step [m].
    v : float
        Velocity held over the step [m/s].
    h : float
        Step [s], > 0.
    F_C, F_s : float
        Coulomb and breakaway forces [N], 0 < F_C <= F_s.
    v_s : float
        Stribeck velocity [m/s].
    sigma0 : float
        Bristle stiffness [N/m].
    sigma1, sigma2 : float
        Bristle damping and viscous coefficient [N.s/m].

    Returns
    -------
    tuple of float
        ``(z [m], F [N])`` at the end of the step.

    >>> z, F = 0.0, 0.0
    >>> for _ in range(1000):
    ...     z, F = lugre_step(z, 0.2, 1e-3, 50.0, 80.0, 0.01, 1e6, 290.0, 77.0)
    >>> round(F, 6)  # sliding: g(v) + sigma2 v
    65.4
    """
    r = v / v_s
    g = F_C + (F_s - F_C) * math.exp(-(r * r))
    a = sigma0 * abs(v) / g
    z0 = z
    if a > 0.0:
        z_ss = v / a
        z = z_ss + (z0 - z_ss) * math.exp(-a * h)
    return z, sigma0 * z + sigma1 * (z - z0) / h + sigma2 * v


def det_B(y, p_P, p_N, cm, sgn_P=1.0, sgn_N=1.0):
    """Determinant of B (27): -L_g2 L_f^2 h1 L_g1 h2, strictly positive [m.Pa/(s4.V2)]."""
    d = lie_derivatives((y, 0.0, p_P, p_N), cm, sgn_P, sgn_N)
    return -d["Lg2_Lf2_h1"] * d["Lg1_h2"]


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


def levant_differentiator(z, f, L, h, known=0.0):
    """One sample of Levant's arbitrary-order robust exact differentiator, discretized.

    The homogeneous discrete differentiator of Livne and Levant (2014), "Proper
    discretization of homogeneous differentiators", Automatica 50(8), in the
    non-recursive form of Levant (2003), "Higher-order sliding modes, differentiation
    and output-feedback control", Int. J. Control 76(9/10). For a signal f whose n-th
    derivative has Lipschitz constant L, with e = z_0 - f and i = 0, ..., n:

        z_i(k+1) = z_i + h (-lambda_(n-i) L^((i+1)/(n+1)) |e|^((n-i)/(n+1)) sgn(e)
                   + z_(i+1)) + sum_(j=i+2..n) h^(j-i) / (j-i)! z_j                    (D1)

    with z_(n+1) = 0 (and the known part of f' added to the z_0 row: z_i then estimates
    the i-th derivative of f minus the known part's (i-1)-th). The Taylor terms make the
    discrete scheme exact on polynomials of degree n and keep the asymptotic accuracy
    |z_i - f^(i)| = O(h^(n+1-i)) without noise, O(eps^((n+1-i)/(n+1))) with noise eps.

    Parameters
    ----------
    z : list of float
        ``[z_0, ..., z_n]``, the estimates of f, f', ..., f^(n) at t_k (not modified).
    f : float
        Sample of the signal at t_k.
    L : float
        Lipschitz constant of f^(n) (filtering constant) [units of f / s^(n+1)].
    h : float
        Time since the previous sample [s].
    known : float
        Known part of f' [units of f / s] (0: pure differentiator).

    Returns
    -------
    list of float
        The estimates at t_(k+1).
    """
    n = len(z) - 1
    lam = LEVANT_LAMBDAS[n]
    e = z[0] - f
    se = sgn(e)
    ae = abs(e)
    out = []
    for i in range(n + 1):
        corr = lam[n - i] * L ** ((i + 1) / (n + 1)) * ae ** ((n - i) / (n + 1)) * se
        nxt = z[i + 1] if i < n else 0.0
        zi = z[i] + h * (nxt - corr + (known if i == 0 else 0.0))
        fact = 1.0
        for j in range(i + 2, n + 1):
            fact *= j - i
            zi += h ** (j - i) / fact * z[j]
        out.append(zi)
    return out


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


def model_observer(xh, meas, u, h, cm, omega, l_p, F_c=0.0, v_c=0.01, F_ff=0.0, v_d=0.0,
                   v_ff=0.01, F_load=0.0):
    """One sample of the high-gain observer of model (3) driven by the known inputs.

    The estimate xh = (y^, v^, d^, p_P^, p_N^) is predicted over the last hold period with
    the inputs u = (u_P, u_N) that were applied (forward Euler on model (3), with a nominal
    Coulomb friction F_f of :func:`observer_friction` when F_c or F_ff > 0):

        y^' = v^,   v^' = (S_P p_P^ - S_N p_N^ - b v^ - F_f - F_ext) / M + d^,
        d^' = 0
        p_X^' = krT / V_X(y^) (phi(p_X^) + psi(p_X^, sgn u_X) u_X) -/+ k S_X p_X^ v^ / V_X  (O1)

    then corrected with the measurements at t_k, e_y = y - y^ and e_p = p_X - p_X^:

        y^ += 3 w h e_y,   v^ += 3 w^2 h e_y,   d^ += w^3 h e_y,   p_X^ += l_p h e_p       (O2)

    The mechanical gains put the three poles of the linearised error at -w (high-gain
    observer, Khalil and Praly 2014, Int. J. Robust Nonlinear Control 24(6)): d^ estimates
    the unmodelled acceleration (Coulomb friction, mass error), the velocity and
    acceleration come from the position alone, with a bandwidth w instead of the noise's.
    The pressure correction is a first-order filter of bandwidth l_p around the model's
    prediction, which follows the pressure transients without lag.

    Parameters
    ----------
    xh : sequence of float
        ``(y^ [m], v^ [m/s], d^ [m/s2], p_P^ [Pa], p_N^ [Pa])`` at t_(k-1).
    meas : sequence of float
        Measured ``(y, v, p_P, p_N)`` at t_k (the measured velocity is not used).
    u : sequence of float
        ``(u_P, u_N)`` [V] held over [t_(k-1), t_k).
    h : float
        Hold period [s].
    cm : ControllerModel
    omega : float
        Bandwidth w of the mechanical observer [rad/s].
    l_p : float
        Bandwidth of the pressure correction [1/s].
    F_c : float
        Nominal Coulomb friction of the prediction [N] (0: model (3) as it is).
    v_c : float
        Velocity scale of its regularisation [m/s].
    F_ff : float
        Friction feedforward on the desired velocity [N] (0: none).
    v_d : float
        Desired velocity [m/s] (used only when F_ff > 0).
    v_ff : float
        Velocity scale of the feedforward [m/s].
    F_load : float
        A known force on the rod held over the period [N], added to F_ext in the prediction
        (the force of the controller's LuGre friction model; 0: none).

    Returns
    -------
    list of float
        The estimate at t_k.
    """
    y, v, d, p_P, p_N = xh
    u_P, u_N = u
    V_P, V_N = chamber_volumes(y, cm)
    vm = cm.valve
    a = (cm.S_P * p_P - cm.S_N * p_N - cm.b * v - (cm.F_ext + F_load)) / cm.M + d
    if F_c > 0.0 or F_ff > 0.0:
        a -= observer_friction(v, v_d, F_c, F_ff, v_c, v_ff) / cm.M
    dp_P = cm.krT / V_P * (vm.phi_of(p_P) + vm.psi(p_P, u_P > 0.0) * u_P) \
        - cm.k * cm.S_P * p_P * v / V_P
    dp_N = cm.krT / V_N * (vm.phi_of(p_N) + vm.psi(p_N, u_N > 0.0) * u_N) \
        + cm.k * cm.S_N * p_N * v / V_N
    y, v, p_P, p_N = y + h * v, v + h * a, p_P + h * dp_P, p_N + h * dp_N
    e_y = meas[0] - y
    wh = omega * h
    kp = min(l_p * h, 1.0)
    return [y + 3.0 * wh * e_y, v + 3.0 * omega * wh * e_y, d + omega * omega * wh * e_y,
            p_P + kp * (meas[2] - p_P), p_N + kp * (meas[3] - p_N)]


def observer_friction(v, v_d, F_c, F_ff, v_c, v_ff=0.01):
    """Coulomb friction of the observer's prediction [N].

        F_f = F_ff tanh(v_d / v_ff)   while the reference moves (v_d != 0), if F_ff > 0
        F_f = F_c tanh(v^ / v_c)      otherwise                                          (O3)

    The feedforward on the desired velocity v_d [m/s] gives the friction its sign as soon as
    the reference starts, before the plant breaks away (with a small v_ff the friction is
    compensated from the first sample of a move), and vanishes at rest. The term on the
    estimated velocity v^ [m/s] holds at rest (and in motion when F_ff = 0): exact for a
    Coulomb friction without stiction, but against a plant with stiction its sign follows
    the oscillation of v^ and the loop hunts. F_c, F_ff [N]; v_c, v_ff [m/s].

    >>> observer_friction(0.2, 0.0, 30.0, 50.0, 0.01)  # at rest: on the estimate
    30.0
    >>> round(observer_friction(-0.2, 0.1, 30.0, 50.0, 0.01), 6)  # moving: the feedforward
    50.0
    """
    if F_ff > 0.0 and v_d != 0.0:
        return F_ff * math.tanh(v_d / v_ff)
    return F_c * math.tanh(v / v_c)


class SlidingModeController:
    """Sampled sliding-mode position and pressure controller (paper, section III).

    Parameters
    ----------
    law : {"twisting", "prescribed"}
        Position law: twisting (34) or the prescribed convergence law (35)-(36).
    gains : ControllerGains, optional
    model : ControllerModel, optional
        The nominal model the controller believes.
    Ts : float
        Sampling period [s].
    accel : {"differentiate", "model"}
        Acceleration estimate: derivative of the measured velocity (by ``differentiator``),
        or the nominal model F / M from the measured states. The model-based estimate is
        exact on the ideal plant but biased by any unmodelled force (Coulomb friction, mass
        error); with ``differentiator="levant"`` the differentiator estimates that bias
        (the model is the known part of v', as in the sliding-mode observer of Davila,
        Fridman and Levant 2005, IEEE TAC 50(11)).
    pressure_law : {"smc", "super-twisting"}
        First-order sliding mode (33) (the paper's) or the super-twisting algorithm (S1),
        a continuous control with gains from ``gains.L_p`` by (S3).
    discretization : {"explicit", "implicit"}
        Sampling of the sign functions of every law: explicit (the paper's) or implicit,
        backward Euler (I1)-(I9).
    equivalent_control : bool
        Add the nominal equivalent control: v1 = -alpha_nom + w1, v2 = -Phi_nom + w2 with
        alpha (23) and Phi (24) of the fitted model, so that the switching parts w1, w2
        only cover the residual alpha - alpha_nom, Phi - Phi_nom.
    differentiator : {"difference", "levant"}
        Derivative of the measured velocity: backward difference low-passed with
        ``gains.tau_a`` (the paper's), or Levant's robust exact differentiator (D1) of
        order ``gains.diff_order`` and filtering constant ``gains.L_a``, whose estimate
        z_0 of the velocity then replaces the measured velocity in s1, s1' and the
        feedback (z_1 is the acceleration).

    Notes
    -----
    :meth:`step` is the controller's whole sampled behaviour: given the samples at t_k it
    returns u_k, held by the plant over [t_k, t_k + Ts). The defaults are the paper's
    controller, computed exactly as before these options existed.

    With the paper's options (either law, either acceleration estimator), :meth:`step`
    runs the compiled twin ``pneumo_fmu.model._controlc`` where it was built: the same
    doubles, bit for bit (a test), about three times faster. ``native`` holds its constants
    (None: every step runs the Python definition, which stays the reference; set it to None
    to force that). The twin declines any sample it could compute otherwise than Python
    (a non-float input, a zero divisor), and that sample runs in Python.
    """

    def __init__(self, law="twisting", gains=None, model=None, Ts=1e-3, accel="differentiate",
                 pressure_law="smc", discretization="explicit", equivalent_control=False,
                 differentiator="difference", observer="none"):
        if law not in LAWS:
            raise ValueError(f"law {law!r} is not one of {', '.join(LAWS)}")
        if accel not in ACCEL_ESTIMATORS:
            raise ValueError(
                f"acceleration estimator {accel!r} is not one of {', '.join(ACCEL_ESTIMATORS)}"
            )
        _check_option("pressure law", pressure_law, PRESSURE_LAWS)
        _check_option("discretization", discretization, DISCRETIZATIONS)
        _check_option("differentiator", differentiator, DIFFERENTIATORS)
        _check_option("observer", observer, OBSERVERS)
        if not isinstance(equivalent_control, bool):
            raise ValueError(f"equivalent_control = {equivalent_control!r} is not a bool")
        self.law = law
        self.gains = ControllerGains() if gains is None else gains
        #: the nominal model given; :attr:`model` is the one the controller uses (without
        #: its viscous friction when the LuGre model of ``gains.lugre_sigma0`` holds it)
        self.nominal_model = ControllerModel() if model is None else model
        self.Ts = check_range("Ts", Ts, 0.0, 0.1)
        self.accel = accel
        self.pressure_law = pressure_law
        self.discretization = discretization
        self.equivalent_control = equivalent_control
        self.differentiator = differentiator
        self.observer = observer
        #: True when the observer runs the LuGre friction model of ``gains.lugre_sigma0``
        self.lugre = observer != "none" and self.gains.lugre_sigma0 > 0.0
        self.model = _friction_model(self.nominal_model, self.lugre)
        self.st_gains = super_twisting_gains(self.gains.L_p, self.gains.st_margin)
        #: gains of the continuous position law (None for the paper's laws), and those of
        #: its start-of-motion window (from L_y_start)
        self.position_gains = _position_gains(law, self.gains)
        self.start_gains = _start_gains(law, self.gains, self.position_gains)
        #: True when every option is the paper's (the default)
        self.paper = (pressure_law == "smc" and discretization == "explicit"
                      and not equivalent_control and differentiator == "difference")
        #: the paper's laws with the measurements as they are (no continuous law, no observer)
        self.paper = self.paper and law in ("twisting", "prescribed") and observer == "none"
        self.native = self._compiled()
        self.reset()

    def _compiled(self):
        """Constants of the compiled twin of :meth:`step`, or None where it does not apply."""
        if _controlc is None or not self.paper or self.gains.allocate:
            return None  # (the twin has no allocation)
        g, cm = self.gains, self.model
        vm = cm.valve
        gains = (g.lambda_, g.lambda_m, g.lambda_M, g.alpha, g.k, g.C1, g.k1, g.tau_a)
        model = (cm.M, cm.b, cm.S_P, cm.S_N, cm.V_P0, cm.V_N0, cm.krT, cm.k, cm.F_ext,
                 cm.u_max)
        valve = (vm.p_lo, vm.p_hi, vm.psi_floor)
        numbers = gains + model + valve + tuple(vm.psi_pos) + tuple(vm.psi_neg)
        if (not all(type(x) is float for x in numbers) or len(vm.psi_pos) != len(vm.psi_neg)
                or not 1 <= len(vm.psi_pos) <= 16):
            return None  # the twin computes in doubles only
        return _controlc.constants(self.law == "prescribed", self.accel == "model", gains,
                                   model, (*valve, vm.psi_pos, vm.psi_neg))

    def reset(self):
        """Forget the past samples."""
        self.v_prev = 0.0
        self.a_est = 0.0
        self.started = False
        self.outputs = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        #: integral term z of the super-twisting pressure law [Pa/s]
        self.z_st = 0.0
        #: estimates z_0..z_n of Levant's differentiator (v, a, ...)
        self.z_diff = [0.0] * (int(self.gains.diff_order) + 1)
        self.v_est = 0.0
        #: integral term eta of the continuous position laws [m/s3], and its next value
        self.eta = 0.0
        self._eta_next = 0.0
        #: estimate (y, v, d, p_P, p_N) of the model observer (None before the first sample)
        self.x_obs = None
        #: desired velocity of the previous sample [m/s] (the observer's start of motion)
        self.v_d_prev = 0.0
        #: time since the last start of motion [s] (None before the first)
        self.since_start = None
        #: inputs issued but not yet at the chambers in the observer's prediction, oldest
        #: first (``gains.obs_delay`` of them)
        self.u_pending = [(0.0, 0.0)] * int(self.gains.obs_delay)
        #: bristle state [m] and force [N] of the observer's LuGre model (lugre_sigma0 > 0),
        #: and the force's rate over the last sample [N/s]
        self.z_fr = 0.0
        self.F_fr = 0.0
        self.dF_fr = 0.0

    def get_state(self):
        """Internal state as JSON-serialisable plain data."""
        return {
            "v_prev": float(self.v_prev),
            "a_est": float(self.a_est),
            "started": bool(self.started),
            "outputs": [float(v) for v in self.outputs],
            "z_st": float(self.z_st),
            "z_diff": [float(v) for v in self.z_diff],
            "eta": float(self.eta),
            "x_obs": None if self.x_obs is None else [float(v) for v in self.x_obs],
            "v_d_prev": float(self.v_d_prev),
            "since_start": None if self.since_start is None else float(self.since_start),
            "u_pending": [[float(u_P), float(u_N)] for u_P, u_N in self.u_pending],
            "z_fr": float(self.z_fr),
            "F_fr": float(self.F_fr),
        }

    def set_state(self, state):
        """Restore a state returned by :meth:`get_state` (nothing changes if it is invalid)."""
        v_prev = float(state["v_prev"])
        a_est = float(state["a_est"])
        started = bool(state["started"])
        outputs = tuple(float(v) for v in state["outputs"])
        z_st = float(state.get("z_st", 0.0))
        z_diff = [float(v) for v in state.get("z_diff", self.z_diff)]
        eta = float(state.get("eta", 0.0))
        x_obs = state.get("x_obs")
        x_obs = None if x_obs is None else [float(v) for v in x_obs]
        v_d_prev = float(state.get("v_d_prev", 0.0))
        since_start = state.get("since_start")
        since_start = None if since_start is None else float(since_start)
        u_pending = [(float(u_P), float(u_N)) for u_P, u_N in state.get("u_pending", ())]
        z_fr, F_fr = float(state.get("z_fr", 0.0)), float(state.get("F_fr", 0.0))
        if len(u_pending) != int(self.gains.obs_delay):
            raise ValueError(f"controller state: {len(u_pending)} pending inputs, the "
                             f"observer's delay is {int(self.gains.obs_delay)} samples")
        if len(outputs) != 6 or len(z_diff) != int(self.gains.diff_order) + 1:
            raise ValueError("controller state: wrong number of outputs or differentiator "
                             "estimates")
        if x_obs is not None and len(x_obs) != 5:
            raise ValueError("controller state: wrong number of observer states")
        self.v_prev, self.a_est, self.started, self.outputs = v_prev, a_est, started, outputs
        self.z_st, self.z_diff, self.eta, self.x_obs = z_st, z_diff, eta, x_obs
        self.v_d_prev, self.since_start, self.u_pending = v_d_prev, since_start, u_pending
        self.z_fr, self.F_fr = z_fr, F_fr

    def set_gains(self, gains):
        """Use other gains from the next sample on (tunable gains); the state is kept.

        Every quantity derived from the gains is derived again: the super-twisting gains,
        those of a continuous position law and the compiled twin's constants.

        Parameters
        ----------
        gains : ControllerGains
            Validated already; its ``diff_order`` must be the running one (the
            differentiator's state has that many estimates).
        """
        if int(gains.diff_order) != int(self.gains.diff_order):
            raise ValueError(f"parameter diff_order = {gains.diff_order!r} cannot change "
                             f"while running (it is {self.gains.diff_order!r})")
        if int(gains.obs_delay) != int(self.gains.obs_delay):
            raise ValueError(f"parameter obs_delay = {gains.obs_delay!r} cannot change "
                             f"while running (it is {self.gains.obs_delay!r})")
        position_gains = _position_gains(self.law, gains)
        start_gains = _start_gains(self.law, gains, position_gains)
        self.st_gains = super_twisting_gains(gains.L_p, gains.st_margin)
        self.gains = gains
        self.lugre = self.observer != "none" and gains.lugre_sigma0 > 0.0
        self.model = _friction_model(self.nominal_model, self.lugre)
        self.position_gains, self.start_gains = position_gains, start_gains
        self.native = self._compiled()

    def _estimate_acceleration(self, y, v, p_P, p_N, dt):
        cm = self.model
        if self.differentiator == "levant":
            known = 0.0
            if self.accel == "model":
                known = (cm.S_P * p_P - cm.S_N * p_N - cm.b * v - cm.F_ext) / cm.M
            if not self.started:
                self.z_diff = [v] + [0.0] * (len(self.z_diff) - 1)
                self.started = True
            a = known + self.z_diff[1]
            self.v_est = self.z_diff[0]
            self.z_diff = levant_differentiator(self.z_diff, v, self.gains.L_a, dt, known)
            self.a_est = a
            return a
        if self.accel == "model":
            return (cm.S_P * p_P - cm.S_N * p_N - cm.b * v - cm.F_ext) / cm.M
        if not self.started:
            self.v_prev = v
            self.started = True
            return 0.0
        raw = (v - self.v_prev) / dt
        self.v_prev = v
        tau = self.gains.tau_a
        # backward-Euler discretisation of tau da/dt = raw - a
        self.a_est += (raw - self.a_est) * dt / (tau + dt)
        return self.a_est

    def step(self, meas, ref, dt=None):
        """Compute the control for one sample.

        Parameters
        ----------
        meas : sequence of float
            Measured ``(y [m], v [m/s], p_P [Pa], p_N [Pa])`` at t_k.
        ref : sequence of float
            ``(y_d, v_d, a_d, j_d, p_Pd, dp_Pd)`` at t_k.
        dt : float, optional
            Time since the previous sample [s] (default: ``Ts``), used by the velocity
            differentiator; also the hold period of the implicit laws' prediction.

        Returns
        -------
        tuple of float
            ``(u_P [V], u_N [V], s1 [m/s], s1_dot [m/s2], s2 [Pa], a_est [m/s2])``.
        """
        h = self.Ts if dt is None else dt
        if self.native is not None:
            done = _controlc.step(self.native, meas, ref, h, self.v_prev, self.a_est,
                                  self.started)
            if done is not None:
                self.outputs, self.v_prev, self.a_est, self.started = done
                return self.outputs
        y, v, p_P, p_N = meas[0], meas[1], meas[2], meas[3]
        g = self.gains
        cm = self.model
        a = self._estimate_acceleration(y, v, p_P, p_N, h)
        if self.differentiator == "levant":
            v = self.v_est  # the differentiator's z_0: the velocity, filtered
        in_window = False
        if self.observer != "none" or self.position_gains is not None:
            start, in_window = self._motion_clock(ref[1], h)
        if self.observer != "none":
            y, v, p_P, p_N, a = self._observe(meas, h, ref[1], start, in_window)
        lam = g.lambda_
        s1 = lam * (y - ref[0]) + (v - ref[1])
        s1_dot = lam * (v - ref[1]) + (a - ref[2])
        s2 = p_P - ref[4]
        w1, w2, z_next = self.switching_parts(s1, s1_dot, s2, h, in_window)
        if self.equivalent_control:
            w1 -= alpha_term(y, v, p_P, p_N, cm)
            w2 -= Phi_term(y, p_P, cm)
        A1, A2 = feedback_A(y, v, a, p_P, p_N, ref, lam, cm)
        if self.lugre:
            A1 += self.dF_fr / cm.M  # the friction's rate, which the jerk of y'' carries
        u_P, u_N = decouple(A1 + w1, A2 + w2, y, p_P, p_N, cm)
        if g.allocate:
            u_P, u_N = allocate_saturated(A1 + w1, u_P, u_N, y, p_P, p_N, cm)
        u_max = cm.u_max
        if self.pressure_law == "super-twisting" and abs(u_P) >= u_max and (
                (z_next - self.z_st) * u_P > 0.0):
            z_next = self.z_st  # anti-windup: no integration further into the saturation
        self.z_st = z_next
        if self.position_gains is not None:
            self._commit_eta(u_N, u_max)
        u_P = u_max if u_P > u_max else (-u_max if u_P < -u_max else u_P)
        u_N = u_max if u_N > u_max else (-u_max if u_N < -u_max else u_N)
        self.outputs = (u_P, u_N, s1, s1_dot, s2, a)
        return self.outputs

    def switching_parts(self, s1, s1_dot, s2, h, in_window=False):
        """Switching parts ``(w1 [m/s3], w2 [Pa/s], z_next [Pa/s])`` of the selected laws.

        Pure in the controller's state: ``z_next`` is the super-twisting integral term for
        the next sample (unchanged with the first-order pressure law). ``in_window``: the
        sample is in the start-of-motion window, where a continuous position law takes the
        gains of ``L_y_start``.
        """
        g = self.gains
        implicit = self.discretization == "implicit"
        if self.position_gains is not None:
            w1 = self._continuous_position(s1, s1_dot, h, implicit, in_window)
        elif self.law == "twisting":
            w1 = (implicit_twisting(s1, s1_dot, g.lambda_m, g.lambda_M, h) if implicit
                  else twisting(s1, s1_dot, g.lambda_m, g.lambda_M))
        else:
            w1 = (implicit_prescribed_convergence(s1, s1_dot, g.alpha, g.k, h) if implicit
                  else prescribed_convergence(s1, s1_dot, g.alpha, g.k))
        z_next = self.z_st
        if self.pressure_law == "smc":
            w2 = implicit_pressure_law(s2, g.C1, g.k1, h) if implicit else pressure_law(
                s2, g.C1, g.k1)
        else:
            k1s, k2s = self.st_gains
            if implicit:
                w2, z_next, _ = implicit_super_twisting(s2, self.z_st, k1s, k2s, h)
            else:
                w2, z_next = super_twisting(s2, self.z_st, k1s, k2s, h)
        return w1, w2, z_next

    def _motion_clock(self, v_d, h):
        """``(start, in_window)`` at this sample: a start of motion (v_d leaves 0), and
        whether the sample lies in the start-of-motion window of ``gains.start_window``."""
        start = self.v_d_prev == 0.0 and v_d != 0.0
        self.v_d_prev = v_d
        if start:
            self.since_start = 0.0
        elif self.since_start is not None:
            self.since_start += h
        # half a sample of slack: a window of n periods holds n samples whatever the rounding
        in_window = (self.since_start is not None
                     and self.since_start + 0.5 * h < self.gains.start_window)
        return start, in_window

    def _observe(self, meas, h, v_d, start=False, in_window=False):
        """Estimates ``(y, v, p_P, p_N, a)`` of the model observer at this sample."""
        cm, g = self.model, self.gains
        omega = g.obs_omega_start if in_window and g.obs_omega_start > 0.0 else g.obs_omega
        u = self.outputs[:2]  # issued at the last sample, held over the last period
        if self.u_pending:  # ... but reaching the chambers obs_delay samples later
            u, self.u_pending = self.u_pending[0], [*self.u_pending[1:], u]
        if self.x_obs is None:
            self.x_obs = [meas[0], 0.0, 0.0, meas[2], meas[3]]
        else:
            if g.obs_reset and start:
                # start of motion: the stiction that d^ held at rest reverses with the motion
                self.x_obs[2] = 0.0
            if self.lugre:  # the last sample's friction force held over the period, as a load
                self.x_obs = model_observer(self.x_obs, meas, u, h, cm, omega, g.obs_lp,
                                            F_load=self.F_fr)
            else:
                self.x_obs = model_observer(self.x_obs, meas, u, h, cm,
                                            omega, g.obs_lp, g.obs_F_c, g.obs_v_c,
                                            g.obs_F_ff, v_d, g.obs_v_ff)
        y, v, d, p_P, p_N = self.x_obs
        if self.lugre:
            self.z_fr, friction = lugre_step(self.z_fr, v, h, g.lugre_F_C, g.lugre_F_s,
                                             g.lugre_v_s, g.lugre_sigma0, g.lugre_sigma1,
                                             g.lugre_sigma2)
            self.F_fr, self.dF_fr = friction, (friction - self.F_fr) / h
        else:
            friction = cm.b * v
        a = (cm.S_P * p_P - cm.S_N * p_N - friction - cm.F_ext) / cm.M + d
        if not self.lugre and (g.obs_F_c > 0.0 or g.obs_F_ff > 0.0):
            a -= observer_friction(v, v_d, g.obs_F_c, g.obs_F_ff, g.obs_v_c, g.obs_v_ff) / cm.M
        return y, v, p_P, p_N, a

    def _continuous_position(self, s1, s1_dot, h, implicit, in_window=False):
        """v1 of a continuous position law; keeps its integral term's next value."""
        k = self.start_gains if in_window else self.position_gains
        if self.law == "continuous-twisting":
            w1, self._eta_next = continuous_twisting(s1, s1_dot, self.eta, k, h)
        elif self.law == "discontinuous-integral":
            w1, self._eta_next = discontinuous_integral(s1, s1_dot, self.eta, k, h)
        else:
            law = implicit_super_twisting_sigma if implicit else super_twisting_sigma
            w1, self._eta_next = law(s1, s1_dot, self.eta, self.gains.c_sigma, k, h)
        return w1

    def _commit_eta(self, u_N, u_max):
        """Advance the position law's integral term, not further into a saturation of u_N.

        v1 enters u_N with the negative coefficient 1 / B12: a growing eta lowers u_N.
        """
        if abs(u_N) >= u_max and (self._eta_next - self.eta) * u_N < 0.0:
            return
        self.eta = self._eta_next


def _friction_model(model, lugre):
    """The model the controller uses: ``model`` without its viscous friction b v when the
    observer's LuGre model (whose sigma2 v holds it) is on."""
    if lugre and model.b != 0.0:
        model = copy.copy(model)
        model.b = 0.0
    return model


def _position_gains(law, gains):
    """Gains of a continuous position law from ``gains.L_y`` (None for the paper's laws)."""
    if law == "continuous-twisting":
        return continuous_twisting_gains(gains.L_y)
    if law == "discontinuous-integral":
        return discontinuous_integral_gains(gains.L_y)
    if law == "super-twisting":
        return super_twisting_gains(gains.L_y, gains.st_margin)
    return None


def _start_gains(law, gains, position_gains):
    """Gains of a continuous position law in the start-of-motion window (from
    ``gains.L_y_start``; ``position_gains`` where it is 0 or the law is the paper's)."""
    if position_gains is None or gains.L_y_start <= 0.0:
        return position_gains
    return _position_gains(law, gains.replace(L_y=gains.L_y_start))


def _check_option(what, value, table):
    if value not in table:
        raise ValueError(f"{what} {value!r} is not one of {', '.join(table)}")


def check_gains(gains, C0, C1, k_m=1.0, k_M=1.0, L_y=None):
    """Check the sufficient conditions of finite-time convergence for given gains.

    After the static feedback, s1'' = alpha + v1 with |alpha| < C0 and the control gain
    in [k_m, k_M] (1 for an exact B; an error on B widens the interval).

    Parameters
    ----------
    gains : ControllerGains
    C0 : float
        Bound (31) on |alpha| [m/s3].
    C1 : float
        Bound (32) on |Phi| [Pa/s].
    k_m, k_M : float
        Bounds on the control gain of (14) [-].
    L_y : float, optional
        Bound on the derivative of the perturbation of (29) [m/s4] (for instance from
        :func:`estimate_perturbation_rate`); adds the conditions of the continuous laws.

    Returns
    -------
    dict
        ``twisting_16``: lambda_M > lambda_m > C0 / k_m; ``twisting_17``:
        k_m lambda_M - C0 > k_M lambda_m + C0; ``prescribed_19``: alpha > (C0 + k^2/2) / k_m
        (with |g' g| = k^2/2, the bound of (18)); ``pressure_33``: C1 + k1 > C1 (the
        gain's bound covers the actual one); ``super_twisting_S3``: the super-twisting
        gains made from ``gains.L_p`` satisfy (S3) for the bound L_p; each a bool, with the
        bounds used. With ``L_y``: ``continuous_twisting_C3``: the gains (C3) made from
        ``gains.L_y`` are at least those made from ``L_y`` and k3 > k4 + L_y;
        ``discontinuous_integral_C4``: the same for (C4), with k3 > L_y;
        ``super_twisting_position_S3``: the super-twisting gains made from ``gains.L_y``
        satisfy (S3) for ``L_y``.
    """
    C_g = gains.k**2 / 2.0
    return {
        "C0": C0,
        "C1": C1,
        "C_g": C_g,
        "twisting_16": bool(gains.lambda_M > gains.lambda_m > C0 / k_m),
        "twisting_17": bool(k_m * gains.lambda_M - C0 > k_M * gains.lambda_m + C0),
        "prescribed_19": bool(gains.alpha > (C0 + C_g) / k_m),
        "pressure_33": bool(gains.C1 + gains.k1 > C1 and gains.C1 >= C1),
        # Levant's condition (S3) for the super-twisting gains made from gains.L_p
        "super_twisting_S3": _st_condition(super_twisting_gains(gains.L_p, gains.st_margin),
                                           gains.L_p),
        **({} if L_y is None else _continuous_conditions(gains, L_y)),
    }


def _continuous_conditions(gains, L):
    cta, cta_need = continuous_twisting_gains(gains.L_y), continuous_twisting_gains(L)
    dia, dia_need = discontinuous_integral_gains(gains.L_y), discontinuous_integral_gains(L)
    return {
        "L_y": L,
        "continuous_twisting_C3": bool(all(a >= b for a, b in zip(cta, cta_need, strict=True))
                                       and cta[2] > cta[3] + L),
        "discontinuous_integral_C4": bool(all(a >= b for a, b in zip(dia[:3], dia_need[:3],
                                                                       strict=True))
                                          and dia[2] > L),
        "super_twisting_position_S3": _st_condition(
            super_twisting_gains(gains.L_y, gains.st_margin), L),
    }


def _st_condition(k, L):
    k1, k2 = k
    return bool(k2 > L and k1 * k1 >= 4.0 * L * (k2 + L) / (k2 - L) * (1.0 - 1e-12))


def estimate_bounds(data, model=None):
    """Estimate the bounds C0 (31) and C1 (32) along a run.

    Parameters
    ----------
    data : numpy structured array
        Result of a run (true states ``y``, ``v``, ``p_P``, ``p_N``).
    model : ControllerModel, optional
        The nominal model whose alpha and Phi are bounded.

    Returns
    -------
    tuple of float
        ``(C0 [m/s3], C1 [Pa/s])``: max |alpha| and max |Phi| over the run.
    """
    model = ControllerModel() if model is None else model
    C0 = C1 = 0.0
    for y, v, p_P, p_N in zip(data["y"], data["v"], data["p_P"], data["p_N"], strict=True):
        y, v, p_P, p_N = float(y), float(v), float(p_P), float(p_N)
        C0 = max(C0, abs(alpha_term(y, v, p_P, p_N, model)))
        C1 = max(C1, abs(Phi_term(y, p_P, model)))
    return C0, C1


def estimate_perturbation_rate(data, model=None, gains=None):
    """Estimate the bound L_y on |rho'|, rho the perturbation of the position loop (29).

    With the nominal equivalent control, s1'' = rho + w1 where rho = j - j_nom is the
    difference between the true jerk and the jerk the nominal model (3) predicts from the
    true state and the applied inputs, j_nom = L_f^3 h1 + B11 u_P + B12 u_N (8)-(11). Along
    a run, j is the difference quotient of the true acceleration over each hold period and
    rho' the difference quotient of rho.

    Parameters
    ----------
    data : numpy structured array
        Result of a run (true ``y``, ``v``, ``a``, ``p_P``, ``p_N``; ``u_P``, ``u_N``).
    model : ControllerModel, optional
    gains : ControllerGains, optional
        Unused (kept for symmetry with :func:`check_gains`).

    Returns
    -------
    dict
        ``L_y_max``, ``L_y_p99`` [m/s4]: max and 99th percentile of |rho'| over the run
        (the maximum is dominated by the Coulomb friction's switching and the spool lag,
        which no continuous law follows; the percentile is the bound the gains are made
        from), and ``rho_max`` [m/s3].
    """
    import numpy as np

    model = ControllerModel() if model is None else model
    t = np.asarray(data["time"], dtype=float)
    h = np.diff(t)
    jerk = np.diff(np.asarray(data["a"], dtype=float)) / h
    rho = np.empty(h.size)
    for i in range(h.size):
        x = (float(data["y"][i]), float(data["v"][i]), float(data["p_P"][i]),
             float(data["p_N"][i]))
        u_P, u_N = float(data["u_P"][i]), float(data["u_N"][i])
        d = lie_derivatives(x, model, sgn(u_P) or 1.0, sgn(u_N) or 1.0)
        rho[i] = jerk[i] - (d["Lf3_h1"] + d["Lg1_Lf2_h1"] * u_P + d["Lg2_Lf2_h1"] * u_N)
    rate = np.abs(np.diff(rho) / h[1:])
    return {"L_y_max": float(rate.max()), "L_y_p99": float(np.percentile(rate, 99.0)),
            "rho_max": float(np.abs(rho).max())}
