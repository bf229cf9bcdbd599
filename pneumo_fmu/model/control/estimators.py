"""The controller's estimators: Levant's differentiator, the model observer of (3) and its
friction models (the Coulomb feedforward and the LuGre bristle state).
"""

from __future__ import annotations

import math

from .feedback import chamber_volumes, sgn

__all__ = ["LEVANT_LAMBDAS", "levant_differentiator", "lugre_step", "model_observer",
           "observer_friction"]

#: non-recursive form (Levant 2003; Levant and Livne 2018, the list for n = 1, ..., 5).
LEVANT_LAMBDAS = {
    1: (1.1, 1.5),
    2: (1.1, 2.12, 2.0),
    3: (1.1, 3.06, 4.16, 3.0),
    4: (1.1, 4.57, 9.30, 10.03, 5.0),
    5: (1.1, 6.75, 20.26, 32.24, 23.72, 7.0),
}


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


def model_observer(xh, meas, u, h, cm, omega, l_p, F_c=0.0, v_c=0.01, F_ff=0.0, v_d=0.0,
                   v_ff=0.01, F_load=0.0, hold_d=False):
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
    hold_d : bool
        Keep d^ as it is: its correction in (O2) is skipped (the rest hold of
        :mod:`~pneumo_fmu.model.control.hold`, where the integral actions freeze).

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
    d_next = d if hold_d else d + omega * omega * wh * e_y
    return [y + 3.0 * wh * e_y, v + 3.0 * omega * wh * e_y, d_next,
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
