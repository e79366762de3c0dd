"""The model's parameters (Table 1 of the paper, T_v, v_max), the communication and on-board sensing settings, as
validated frozen dataclasses whose fields carry unit, range and meaning."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any


class ConfigError(ValueError):
    """A scenario value is unknown, of the wrong type or out of range."""


def param(default, doc: str, unit: str = "", lo=None, hi=None, lo_open=False, choices=None, neutral=False):
    """A dataclass field with the metadata used for validation and documentation.

    ``neutral``: at its default the key changes nothing (the behaviour from before it existed),
    so a scenario's identity (:meth:`Scenario.identity`: run ids, stored rows) leaves it out
    there, and results recorded before the key was added stay valid."""
    meta = {"doc": doc, "unit": unit, "lo": lo, "hi": hi, "lo_open": lo_open, "choices": choices, "neutral": neutral}
    return field(default=default, metadata=meta)


def describe_range(meta: dict) -> str:
    if meta["choices"]:
        return "one of " + ", ".join(repr(c) for c in meta["choices"])
    lo, hi = meta["lo"], meta["hi"]
    left = "" if lo is None else (f"> {lo}" if meta["lo_open"] else f">= {lo}")
    right = "" if hi is None else f"<= {hi}"
    return " and ".join(part for part in (left, right) if part) or "any value"


def show_value(value: Any, limit: int = 60) -> str:
    """A value for an error message, cut to ``limit`` characters (a 1 MB value gives one short line)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def check_field(section: str, f: dataclasses.Field, value: Any) -> None:
    """Raise ConfigError unless ``value`` has the field's type and lies in its range."""
    name, meta = f"{section}.{f.name}", f.metadata
    kind = type(f.default)
    if kind is bool:
        ok = isinstance(value, bool)
    elif kind is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif kind is float:
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        ok = ok and math.isfinite(value)
    else:
        ok = isinstance(value, kind)
    if not ok:
        raise ConfigError(f"{name}: expected {kind.__name__}, got {show_value(value)}")
    if meta["choices"] and value not in meta["choices"]:
        raise ConfigError(f"{name}: {show_value(value)} is not {describe_range(meta)}")
    lo, hi = meta["lo"], meta["hi"]
    too_low = lo is not None and (value <= lo if meta["lo_open"] else value < lo)
    if too_low or (hi is not None and value > hi):
        unit = f" {meta['unit']}" if meta["unit"] else ""
        raise ConfigError(f"{name}: {show_value(value)}{unit} is out of range (must be {describe_range(meta)})")


class Validated:
    """Mixin: type- and range-check every field after construction."""

    SECTION = ""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if type(f.default) is float and isinstance(value, int) and not isinstance(value, bool):
                object.__setattr__(self, f.name, float(value))
            check_field(self.SECTION, f, getattr(self, f.name))


@dataclass(frozen=True)
class ModelParams(Validated):
    """Parameters of the ACC law and the merging rules (Table 1, Eqs. 1-16, App. A)."""

    SECTION = "model"
    t_v: float = param(2.5, "T_v, velocity-difference coefficient of the merge gate (Eq. 4)", "s", lo=0.0, hi=20.0)
    v_max: float = param(38.0, "v_max, maximum (and free) speed on the AV lane (Eq. 3b)", "m/s", lo=1.0, hi=70.0)
    alpha: float = param(
        2.0, "alpha, ACC sensitivity to the headway error (Eq. 1)", "1/s", lo=0.0, lo_open=True, hi=20.0
    )
    h: float = param(1.0, "h, ACC headway time (Eq. 1)", "s", lo=0.0, lo_open=True, hi=10.0)
    k: float = param(1.0, "k, ACC relative-velocity gain (Eq. 1)", "1/s", lo=0.0, hi=20.0)
    tau: float = param(0.5, "tau, first-order response time of the actual acceleration (Eq. 2)", "s", lo=0.0, hi=10.0)
    xi: float = param(0.6, "xi, ACC acceleration-feedback gain (Eq. 1)", "", lo=0.0, hi=10.0)
    d_max: float = param(2.0, "d_max, largest desired deceleration (Eq. 3a)", "m/s^2", lo=0.0, lo_open=True, hi=15.0)
    a_max: float = param(
        3.0, "a_max, largest desired acceleration (Eq. 3a, Eq. 10c)", "m/s^2", lo=0.0, lo_open=True, hi=15.0
    )
    vehicle_length: float = param(5.0, "physical vehicle length (SUMO length)", "m", lo=0.0, lo_open=True, hi=30.0)
    min_gap: float = param(2.5, "safety margin; D = vehicle_length + min_gap (SUMO minGap)", "m", lo=0.0, hi=30.0)
    merge_min_gap: float = param(10.0, "minimum gap x_a - x_m - D required to merge (Sec. 2)", "m", lo=0.0, hi=200.0)
    brake_factor: float = param(1.5, "d'_max / d_max for the Appendix A braking of b", "", lo=1.0, hi=5.0)
    eq14_with_d: bool = param(True, "include D in Eqs. 14b/14c (docs/MODEL.md, decision 3)")
    midpoint_priority: str = param(
        "eq15", "past L/2 with S_a < 0 and S_b < 0: which of Eqs. 15, 16 acts (decision 4)", choices=("eq15", "eq16")
    )
    appendix_a: str = param(
        "demand",
        "Appendix A reading: demand = trigger on b's linear demand; a1 = only where Eq. A1 predicts more than "
        "d_max; off = no Appendix A braking (decision 6)",
        choices=("demand", "a1", "off"),
    )
    v_m0: float = param(
        0.0, "v_m0, target entry speed of Eqs. 11-12; 0 = a_max T_m as printed (decision 19)", "m/s", lo=0.0, hi=70.0
    )
    gap_reading: str = param(
        "gap", "decision 1, the verified gap 2 h v_max + D: gap = in the paper's meaning (x_a - x_b - D, so a "
        "spacing of 2 (h v_max + D)); spacing = x_a - x_b >= 2 h v_max + D (ablation)", choices=("gap", "spacing"),
        neutral=True,
    )  # fmt: skip
    min_gap_with_d: bool = param(
        True, "decision 2: the minimum gap between a and m as x_a - x_m - D (true) or x_a - x_m (ablation)",
        neutral=True,
    )  # fmt: skip
    region_pair: str = param(
        "current", "decision 14, a and b in the merge region: current = m's neighbours now; released = the pair that "
        "released m while both are on the AV lane (ablation)", choices=("current", "released"), neutral=True,
    )  # fmt: skip
    open_lane_release: bool = param(
        True, "decision 21: release against the open lane's virtual a and b (false: pairs of real AVs only, ablation)",
        neutral=True,
    )  # fmt: skip

    @property
    def D(self) -> float:  # noqa: N802 - the paper's symbol
        """D, vehicle length plus safety margin [m]."""
        return self.vehicle_length + self.min_gap


@dataclass(frozen=True)
class Comms(Validated):
    """What the controller's rules see of the other vehicles (docs/MODEL.md, *Imperfect
    communication*): ideal by default (every state exact and at once, as in the paper)."""

    SECTION = "comms"
    delay: float = param(
        0.0, "age of every received state: a whole multiple of run.step_length", "s", lo=0.0, hi=10.0, neutral=True
    )
    loss: float = param(
        0.0, "probability that a message (one vehicle's state at one step) is lost; the last one received is used",
        "", lo=0.0, hi=0.99, neutral=True,
    )  # fmt: skip
    noise_x: float = param(0.0, "standard deviation of the Gaussian error of a sent position", "m", lo=0.0, hi=100.0,
                            neutral=True)  # fmt: skip
    noise_v: float = param(0.0, "standard deviation of the Gaussian error of a sent speed", "m/s", lo=0.0, hi=20.0,
                            neutral=True)  # fmt: skip
    stale: str = param(
        "extrapolate", "a received position older than now: extrapolate = moved on at its sent speed; hold = as sent",
        choices=("extrapolate", "hold"), neutral=True,
    )  # fmt: skip
    scope: str = param(
        "merge", "what goes over the channel: merge = the coordination (the release, gate and region rules' and "
        "Appendix A's view of a, b and m, and m's commands to b), each ACC law reading its leader on board, exactly; "
        "all = also Eq. (1)'s leader; acc = only Eq. (1)'s leader (ablations)", choices=("merge", "all", "acc"),
        neutral=True,
    )  # fmt: skip
    commands: str = param(
        "late", "m's commands to b (Eqs. 13, 16, Appendix A) with scope merge or all: late = they arrive the channel's "
        "delay late; instant = at once (as measured before they went over the channel)", choices=("late", "instant"),
        neutral=True,
    )  # fmt: skip

    IDENTIFIED = ("scope", "commands")
    """Keys always part of a run's identity where the channel is not ideal: their defaults changed
    after runs with a channel were recorded, so a recorded run never stands for a new one."""

    @property
    def ideal(self) -> bool:
        return self.delay == 0.0 and self.loss == 0.0 and self.noise_x == 0.0 and self.noise_v == 0.0


@dataclass(frozen=True)
class Sensing(Validated):
    """What each AV's own sensors read of its leader for Eq. (1) (docs/MODEL.md, *On-board
    sensing*): exact by default, as in the paper. Its own speed and acceleration stay exact."""

    SECTION = "sensing"
    sensor_delay: float = param(
        0.0, "age of the gap and relative speed Eq. (1) reads of the leader (a lagged sensor reports what it "
        "measured, not extrapolated): a whole multiple of run.step_length", "s", lo=0.0, hi=10.0, neutral=True,
    )  # fmt: skip
    noise_gap: float = param(
        0.0, "standard deviation of the Gaussian error of the measured gap to the leader", "m", lo=0.0, hi=100.0,
        neutral=True,
    )  # fmt: skip
    noise_dv: float = param(
        0.0, "standard deviation of the Gaussian error of the measured relative speed to the leader", "m/s", lo=0.0,
        hi=20.0, neutral=True,
    )  # fmt: skip

    @property
    def exact(self) -> bool:
        return self.sensor_delay == 0.0 and self.noise_gap == 0.0 and self.noise_dv == 0.0
