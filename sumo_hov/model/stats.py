"""Eqs. (6)-(7)'s normalisation and the summary helpers every metric uses (pure)."""

from __future__ import annotations

import math

import numpy as np


def normalised_rms(integral: float, merges: int, t_max: float) -> float:
    """Eqs. (6)-(7): sqrt(integral / (M T_max)); NaN when no merge happened."""
    if merges <= 0 or t_max <= 0:
        return math.nan
    return math.sqrt(integral / (merges * t_max))


def mean_or_nan(values) -> float:
    values = np.asarray(values, dtype=float)
    return float(values.mean()) if values.size else math.nan


def quantile_or_nan(values, q: float) -> float:
    values = np.asarray(values, dtype=float)
    return float(np.quantile(values, q)) if values.size else math.nan


def max_or_nan(values) -> float:
    values = np.asarray(values, dtype=float)
    return float(values.max()) if values.size else math.nan
