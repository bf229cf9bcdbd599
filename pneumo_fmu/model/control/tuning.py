"""The gains' sufficient conditions and the bounds they need, estimated along a run."""

from __future__ import annotations

from .feedback import ControllerModel, Phi_term, alpha_term, lie_derivatives, sgn
from .laws import continuous_twisting_gains, discontinuous_integral_gains, super_twisting_gains

__all__ = ["check_gains", "estimate_bounds", "estimate_perturbation_rate"]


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
