"""The picture of one merge: the time-space diagram around it, speed and acceleration of a, b
and m, S_a and S_b (Eq. 4) up to the merge, and the rule that set each one's a^d."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from sumo_hov.analysis.drawing import plt
from sumo_hov.analysis.merges import gap_functions, rule_spans
from sumo_hov.analysis.time_space import time_space
from sumo_hov.analysis.trajectories import Trajectories, states

ROLE_COLOURS = {"a": "tab:blue", "b": "tab:red", "m": "tab:green"}
RULE_COLOURS = {
    "acc": "0.85", "leave": "tab:brown", "eq13": "tab:orange", "eq16": "tab:pink", "appendix_a": "tab:red",
    "hold": "0.55", "sumo": "0.55", "approach": "tab:cyan", "eq5": "tab:blue", "eq5+eq13": "tab:purple",
    "eq14b": "tab:olive", "eq14c": "gold", "eq15": "tab:gray", "merge": "tab:green",
}  # fmt: skip


def merge_picture(traj: Trajectories, site: str, window: dict[str, Any], fig, title_prefix: str = "") -> dict[str, Any]:
    """Draw one merge (:func:`sumo_hov.analysis.merges.merge_window`) into ``fig``: the
    time-space diagram around it, speed and acceleration of a, b and m (SUMO's acceleration
    solid, the controller's a dotted, a^d dashed), S_a and S_b up to the merge, and a band per
    vehicle with the rule that set its a^d (:data:`sumo_hov.control.trace.RULES`).

    Returns:
        ``window``, ``states`` (role -> that vehicle's rows: time, x, speed, acceleration, a,
        a_des, rule), ``gaps`` (time, s_a, s_b), ``rules`` (role -> rule spans), ``time_space``.
    """
    t0, t1 = window["t0"], window["t1"]
    axes = fig.subplots(4, 1, sharex=True, gridspec_kw={"height_ratios": [2.2, 1.2, 1.2, 1.2]})
    rec = traj.site(site)
    ts = time_space(traj, site, axes[0], (t0, t1), (rec["hold_x"] - 50.0, rec["merge_length"]), stride=1,
                    colorbar_axes=list(axes))  # fmt: skip
    series = _vehicle_panels(traj, site, window, axes)
    rules = {role: rule_spans(st) for role, st in series.items()}
    gaps = gap_functions(traj, site, window)
    _gap_panel(axes[3], gaps, traj.controller)
    rules = _rule_key(axes[3], rules, traj)
    for ax in axes[1:]:
        for t, style in ((window["release"], ":"), (window["time"], "--")):
            ax.axvline(t, color="0.3", linewidth=0.7, linestyle=style)
    _labels(axes, traj.controller)
    axes[0].set_title(_title(site, window, traj.controller, title_prefix), fontsize=8)
    return {"window": window, "states": series, "gaps": gaps, "rules": rules, "time_space": ts}


def _vehicle_panels(traj: Trajectories, site: str, window: dict[str, Any], axes) -> dict[str, pd.DataFrame]:
    """a, b and m (those the lane had): their paths on the time-space diagram, their speeds
    and accelerations; each one's rows (:func:`sumo_hov.analysis.trajectories.states`)."""
    series = {}
    for role in ("a", "b", "m"):
        vid = window[role]
        if vid is None:
            continue
        st = states(traj, site, vid, window["t0"], window["t1"])
        series[role] = st
        colour = ROLE_COLOURS[role]
        axes[0].plot(st["time"], st["x"], color=colour, linewidth=1.6, label=f"{role} = {vid}")
        axes[1].plot(st["time"], st["speed"], color=colour, label=f"{role} = {vid}")
        axes[2].plot(st["time"], st["acceleration"], color=colour, linewidth=1.0)
        if traj.controller:
            axes[2].plot(st["time"], st["a"], color=colour, linestyle=":", linewidth=1.2)
            axes[2].step(st["time"], st["a_des"], where="post", color=colour, linestyle="--", linewidth=0.8)
    return series


def _gap_panel(ax, gaps: pd.DataFrame, controller: bool) -> None:
    """S_a and S_b against time, the axis cut to what they span (within -200 m and 300 m)."""
    note = "" if controller else ", computed, not used by SUMO"
    ax.plot(gaps["time"], gaps["s_a"], color=ROLE_COLOURS["a"], label=f"S_a (Eq. 4a){note}")
    ax.plot(gaps["time"], gaps["s_b"], color=ROLE_COLOURS["b"], label=f"S_b (Eq. 4b){note}")
    ax.axhline(0.0, color="black", linewidth=0.6)
    finite = gaps[["s_a", "s_b"]].to_numpy()
    finite = finite[np.isfinite(finite)]
    if finite.size:
        ax.set_ylim(max(finite.min() - 10.0, -200.0), min(finite.max() + 10.0, 300.0))


def _rule_band(ax, spans, y0: float, height: float, dt: float) -> None:
    for t0, t1, rule in spans:  # a rule acts from its first step to the step after its last
        ax.broken_barh([(t0, t1 - t0 + dt)], (y0, height), color=RULE_COLOURS.get(rule, "0.5"),
                       transform=ax.get_xaxis_transform())  # fmt: skip


def _rule_key(ax, rules: dict, traj: Trajectories) -> dict:
    """A band per vehicle with its rules (under the controller; without it there are none),
    and the legend of the rules and S; the rules drawn."""
    if traj.controller:
        for k, role in enumerate(("m", "b", "a")):
            if role in rules:
                _rule_band(ax, rules[role], 0.92 - 0.08 * k, 0.07, traj.step_length)
                ax.annotate(role, (0.0, 0.955 - 0.08 * k), xycoords="axes fraction", xytext=(-10, 0),
                            textcoords="offset points", fontsize=7, va="center", color=ROLE_COLOURS[role])  # fmt: skip
    else:
        rules = {}
        ax.text(0.5, 0.93, "rules: not available (no controller: SUMO's own car-following and lane changing)",
                transform=ax.transAxes, ha="center", va="top", fontsize=7, color="0.3")  # fmt: skip
    used = sorted({rule for spans in rules.values() for _, _, rule in spans})
    handles = [plt.Rectangle((0, 0), 1, 1, color=RULE_COLOURS.get(r, "0.5")) for r in used]
    s_labels = ["S_a", "S_b"] if traj.controller else [f"S_{r} (computed, not used by SUMO)" for r in "ab"]
    ax.legend(handles + ax.get_lines()[:2], used + s_labels, fontsize=6, ncol=6, loc="lower right")
    return rules


def _labels(axes, controller: bool) -> None:
    axes[0].legend(loc="upper left", fontsize=7)
    axes[0].set_xlabel("")
    axes[1].set_ylabel("speed [m/s]")
    axes[2].set_ylabel("accel. [m/s²]")
    accel_note = (
        "solid: SUMO; dotted: a (Eq. 2); dashed: a^d" if controller
        else "SUMO's acceleration (speed change over a step); a (Eq. 2) and a^d: not available, no controller"
    )  # fmt: skip
    axes[2].annotate(accel_note, (0.01, 0.04), xycoords="axes fraction", fontsize=7, color="0.3")
    axes[3].set_ylabel("S [m]")
    axes[3].set_xlabel("t [s]")


def _title(site: str, window: dict[str, Any], controller: bool, prefix: str) -> str:
    gate = (
        f"rule {window['rule']}, S_a = {window['s_a']:.1f} m, S_b = {window['s_b']:.1f} m" if controller
        else f"SUMO's lane change; S_a = {window['s_a']:.1f} m, S_b = {window['s_b']:.1f} m computed, not used by SUMO"
    )  # fmt: skip
    start = "release" if controller else "insertion at x_g"
    return (
        f"{prefix}site {site}, merge {window['index']}: m = {window['m']} at x = {window['x']:.0f} m, "
        f"t = {window['time']:.1f} s; b's speed drop {window['disturbance']:.1f} m/s\n"
        f"{gate} (dotted line: m's {start}; dashed: the merge)"
    )
