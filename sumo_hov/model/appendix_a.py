"""Appendix A of the paper: the follower b's braking after a merge, as pure functions.

Eqs. (A1), (A2), (A4), (A5) give the linear ACC response's constants and the largest
deceleration of b after a speed step; the trigger, the end of the d'_max braking and which
merges are watched are decision 6 of ``docs/MODEL.md``.
"""

from __future__ import annotations

import numpy as np

from sumo_hov.model.params import ModelParams


def appendix_a_constants(p: ModelParams) -> dict[str, float]:
    """Eqs. (A2), (A4), (A5): lambda_1, lambda_2, theta and T of the linear ACC response.

    ``T`` is the time scale of Eq. (A5): the largest deceleration of a follower after a
    speed step ``dv`` (neglecting tau and xi) is ``dv / T`` (Eq. A1). For Table 1, T = 2 s.
    Underdamped parameter sets (complex lambdas) are rejected: Appendix A assumes real roots.
    """
    s = p.alpha + p.k
    disc = s * s - 4.0 * p.alpha / p.h
    if disc <= 0.0:
        raise ValueError("Appendix A needs real, distinct eigenvalues: (alpha + k)^2 > 4 alpha / h")
    lam1 = 0.5 * (-s + np.sqrt(disc))
    lam2 = 0.5 * (-s - np.sqrt(disc))
    theta = np.log(lam2 / lam1) / (lam1 - lam2)
    peak = lam1 * lam2 / (lam1 - lam2) * (np.exp(lam1 * theta) - np.exp(lam2 * theta))
    return {"lambda1": float(lam1), "lambda2": float(lam2), "theta": float(theta), "T": float(1.0 / peak)}


def appendix_a_max_decel(dv: float, p: ModelParams) -> float:
    """Eq. (A1): largest deceleration of b after a merge with speed difference ``dv``."""
    return dv / appendix_a_constants(p)["T"]


def appendix_a_trigger(x_m, v_m, x_b, v_b, p: ModelParams) -> bool:
    """Appendix A trigger: (x_m - x_b - D - h v_b) + (h k / alpha)(v_m - v_b) < 0.

    That is, b's linear ACC demand towards the merged m turns negative (decision 6).
    """
    return bool((x_m - x_b - p.D - p.h * v_b) + (p.h * p.k / p.alpha) * (v_m - v_b) < 0)


def appendix_a_release(x_m, v_m, x_b, v_b, p: ModelParams) -> bool:
    """Appendix A end of the d'_max braking of b (decision 6).

    Braking stops once alpha/h (x_m - x_b - D - h v_b) + k (v_m - v_b) > -d'_max and
    v_b < v_m + d'_max T; a b already no faster than m needs no more braking.
    """
    d_prime = p.brake_factor * p.d_max
    big_t = appendix_a_constants(p)["T"]
    demand = p.alpha / p.h * (x_m - x_b - p.D - p.h * v_b) + p.k * (v_m - v_b)
    return bool(v_b <= v_m or (demand > -d_prime and v_b < v_m + d_prime * big_t))


def appendix_a_watched(dv: float, p: ModelParams) -> bool:
    """Whether a merge whose follower b is faster than m by ``dv`` is watched by Appendix A.

    ``p.appendix_a``: "demand" watches every merge (the trigger then decides, decision 6);
    "a1" only those for which Eq. (A1) predicts a deceleration of b beyond d_max, the
    "acceptable level" the appendix speaks of; "off" none.
    """
    if p.appendix_a == "demand":
        return True
    return p.appendix_a == "a1" and appendix_a_max_decel(dv, p) > p.d_max
