"""String stability of the ACC law, Eqs. (1)-(2), linearised about equilibrium, with the leader's
state seen through a delayed channel (docs/COMMS.md, *What the linear theory predicts*).

Linearise Eq. (1) about the equilibrium gap: with X_n the Laplace transform of follower n's
position deviation, its own speed s X_n and acceleration s^2 X_n exact (on board), Eq. (2)
gives

    X_n (tau s^3 + (1 + xi) s^2 + (alpha + k) s + alpha / h) = L(s) X_{n-1},

where L(s) is what n sees of its leader. Seen exactly (its own sensors), L = alpha/h + k s.
Through a channel of delay theta, the leader's position and speed arrive theta late:

- ``extrapolate``: the position carried forward at the received speed,
  L = e^{-s theta} (alpha/h (1 + theta s) + k s);
- ``hold``: used as sent, L = e^{-s theta} (alpha/h + k s).

The platoon is string stable when |G(j omega)| = |X_n / X_{n-1}| <= 1 at every frequency: a
disturbance does not grow down the platoon. |e^{-j omega theta}| = 1, so a held (pure) delay
leaves the gain as it is, while extrapolation adds alpha theta / h to the relative-speed gain k.

A lagged on-board sensor (:class:`sumo_hov.model.params.Sensing`) is another matter: the gap and
the relative speed it reports theta late contain the follower's own position and speed too, so
the delay sits inside the follower's own loop. With its own speed and acceleration exact,

    X_n (tau s^3 + (1 + xi) s^2 + alpha s + e^{-s theta} (alpha/h + k s)) = e^{-s theta} (alpha/h + k s) X_{n-1},

and the delay changes both |G| and the follower's own stability: its loop
l(s) = e^{-s theta} (alpha/h + k s) / (tau s^3 + (1 + xi) s^2 + alpha s) stays stable while theta is
below the phase margin of l at theta = 0 over its crossover frequency (:func:`sensor_delay_margin`).
"""

from __future__ import annotations

import numpy as np

from sumo_hov.model.params import ModelParams

OMEGA_MAX = 50.0
"""Highest angular frequency searched [rad/s]: far above where |G| has its peak (|G| ~ 1/omega^2 there)."""


def gain(omega, p: ModelParams, delay: float = 0.0, stale: str = "extrapolate"):
    """|G(j omega)| of Eqs. (1)-(2) with the leader seen ``delay`` seconds late (``stale``:
    ``extrapolate`` or ``hold``, as in :class:`sumo_hov.model.params.Comms`)."""
    s = 1j * np.asarray(omega, dtype=float)
    lead = p.alpha / p.h * (1 + (delay * s if stale == "extrapolate" else 0)) + p.k * s
    own = p.tau * s**3 + (1 + p.xi) * s**2 + (p.alpha + p.k) * s + p.alpha / p.h
    return np.abs(lead / own)


def max_gain(p: ModelParams, delay: float = 0.0, stale: str = "extrapolate", points: int = 20001) -> float:
    """max over omega > 0 of |G(j omega)| (a grid to :data:`OMEGA_MAX`, refined around its peak):
    1 at omega -> 0 for any delay, above 1 where the platoon is string unstable."""
    return _peak(lambda omega: gain(omega, p, delay, stale), points)


def _sensor_loop(s, p: ModelParams, delay: float):
    """l(s): the follower's own loop through a sensor ``delay`` seconds late."""
    return np.exp(-s * delay) * (p.alpha / p.h + p.k * s) / (p.tau * s**3 + (1 + p.xi) * s**2 + p.alpha * s)


def sensor_gain(omega, p: ModelParams, delay: float):
    """|G(j omega)| of Eqs. (1)-(2) with the gap and the relative speed read by the follower's own
    sensor ``delay`` seconds late, its own speed and acceleration exact: |l / (1 + l)|."""
    loop = _sensor_loop(1j * np.asarray(omega, dtype=float), p, delay)
    return np.abs(loop / (1 + loop))


def max_sensor_gain(p: ModelParams, delay: float, points: int = 20001) -> float:
    """max over omega > 0 of :func:`sensor_gain` (as :func:`max_gain`); meaningful only below
    :func:`sensor_delay_margin`, where the follower's own loop is stable."""
    return _peak(lambda omega: sensor_gain(omega, p, delay), points)


def sensor_delay_margin(p: ModelParams, points: int = 200001) -> float:
    """The largest sensor delay [s] at which a single follower's loop stays stable: the phase
    margin of l(j omega) at no delay over its crossover frequency, where |l| = 1 (|l| falls
    with omega, from +inf at omega -> 0, so there is one crossover)."""
    omega = np.geomspace(1e-4, OMEGA_MAX, points)
    loop = _sensor_loop(1j * omega, p, 0.0)
    i = int(np.argmin(np.abs(np.abs(loop) - 1.0)))
    return float((np.pi + np.angle(loop[i])) / omega[i])


def _peak(g_of, points: int) -> float:
    """max over omega > 0 of ``g_of(omega)``, at least 1 (its value at omega -> 0)."""
    omega = np.geomspace(1e-4, OMEGA_MAX, points)
    g = g_of(omega)
    i = int(np.argmax(g))
    fine = np.linspace(omega[max(i - 1, 0)], omega[min(i + 1, points - 1)], 201)
    return float(max(g.max(), g_of(fine).max(), 1.0))
