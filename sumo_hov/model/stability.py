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
    omega = np.geomspace(1e-4, OMEGA_MAX, points)
    g = gain(omega, p, delay, stale)
    i = int(np.argmax(g))
    fine = np.linspace(omega[max(i - 1, 0)], omega[min(i + 1, points - 1)], 201)
    return float(max(g.max(), gain(fine, p, delay, stale).max(), 1.0))
