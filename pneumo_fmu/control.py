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

from .params import BenchParameters, ControllerGains, check_range
from .valve import fit_affine_model

__all__ = [
    "LAWS",
    "ACCEL_ESTIMATORS",
    "ControllerModel",
    "chamber_volumes",
    "lie_derivatives",
    "alpha_term",
    "Phi_term",
    "feedback_A",
    "decouple",
    "det_B",
    "sgn",
    "pressure_law",
    "twisting",
    "prescribed_convergence",
    "SlidingModeController",
    "check_gains",
    "estimate_bounds",
]

#: Position laws, with their FMU parameter code.
LAWS = {"twisting": 1, "prescribed": 2}
#: Acceleration estimators: numerical differentiation of the measured velocity (the paper's
#: way) or the nominal model a = F / M from the measured states (exact only on the ideal plant).
ACCEL_ESTIMATORS = ("differentiate", "model")


def sgn(x):
    """Sign function with sgn(0) = 0."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


class ControllerModel:
    """The nominal model the controller believes: bench numbers and fitted valve polynomials.

    Parameters
    ----------
    bench : BenchParameters, optional
        Nominal bench (default: DESIGN's).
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
        Acceleration estimate: backward difference of the measured velocity, low-pass
        filtered with ``gains.tau_a`` (the paper's way), or the nominal model F / M
        from the measured states. The model-based estimate is exact on the ideal plant
        but biased by any unmodelled force (Coulomb friction, mass error).

    Notes
    -----
    :meth:`step` is the controller's whole sampled behaviour: given the samples at t_k it
    returns u_k, held by the plant over [t_k, t_k + Ts).
    """

    def __init__(self, law="twisting", gains=None, model=None, Ts=1e-3, accel="differentiate"):
        if law not in LAWS:
            raise ValueError(f"law {law!r} is not one of {', '.join(LAWS)}")
        if accel not in ACCEL_ESTIMATORS:
            raise ValueError(
                f"acceleration estimator {accel!r} is not one of {', '.join(ACCEL_ESTIMATORS)}"
            )
        self.law = law
        self.gains = ControllerGains() if gains is None else gains
        self.model = ControllerModel() if model is None else model
        self.Ts = check_range("Ts", Ts, 0.0, 0.1)
        self.accel = accel
        self.reset()

    def reset(self):
        """Forget the past samples."""
        self.v_prev = 0.0
        self.a_est = 0.0
        self.started = False
        self.outputs = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    def get_state(self):
        """Internal state as JSON-serialisable plain data."""
        return {
            "v_prev": float(self.v_prev),
            "a_est": float(self.a_est),
            "started": bool(self.started),
            "outputs": [float(v) for v in self.outputs],
        }

    def set_state(self, state):
        """Restore a state returned by :meth:`get_state`."""
        self.v_prev = float(state["v_prev"])
        self.a_est = float(state["a_est"])
        self.started = bool(state["started"])
        self.outputs = tuple(float(v) for v in state["outputs"])

    def _estimate_acceleration(self, y, v, p_P, p_N, dt):
        cm = self.model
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
            differentiator.

        Returns
        -------
        tuple of float
            ``(u_P [V], u_N [V], s1 [m/s], s1_dot [m/s2], s2 [Pa], a_est [m/s2])``.
        """
        y, v, p_P, p_N = meas[0], meas[1], meas[2], meas[3]
        g = self.gains
        cm = self.model
        a = self._estimate_acceleration(y, v, p_P, p_N, self.Ts if dt is None else dt)
        lam = g.lambda_
        s1 = lam * (y - ref[0]) + (v - ref[1])
        s1_dot = lam * (v - ref[1]) + (a - ref[2])
        s2 = p_P - ref[4]
        if self.law == "twisting":
            v1 = twisting(s1, s1_dot, g.lambda_m, g.lambda_M)
        else:
            v1 = prescribed_convergence(s1, s1_dot, g.alpha, g.k)
        v2 = pressure_law(s2, g.C1, g.k1)
        A1, A2 = feedback_A(y, v, a, p_P, p_N, ref, lam, cm)
        u_P, u_N = decouple(A1 + v1, A2 + v2, y, p_P, p_N, cm)
        u_max = cm.u_max
        u_P = u_max if u_P > u_max else (-u_max if u_P < -u_max else u_P)
        u_N = u_max if u_N > u_max else (-u_max if u_N < -u_max else u_N)
        self.outputs = (u_P, u_N, s1, s1_dot, s2, a)
        return self.outputs


def check_gains(gains, C0, C1, k_m=1.0, k_M=1.0):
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

    Returns
    -------
    dict
        ``twisting_16``: lambda_M > lambda_m > C0 / k_m; ``twisting_17``:
        k_m lambda_M - C0 > k_M lambda_m + C0; ``prescribed_19``: alpha > (C0 + k^2/2) / k_m
        (with |g' g| = k^2/2, the bound of (18)); ``pressure_33``: C1 + k1 > C1 (the
        gain's bound covers the actual one); each a bool, with the bounds used.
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
    }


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
