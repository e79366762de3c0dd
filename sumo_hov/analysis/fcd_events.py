"""The events of a run without the controller (SUMO's own merging), found in its FCD.

``sumo-hov compare`` keeps SUMO's cases with ``--fcd`` but no controller writes their
events.csv; :func:`fcd_events` finds the insertions and merges in ``fcd.parquet`` instead,
with S_a and S_b of Eq. (4) computed for comparison (SUMO does not use them).
"""

from __future__ import annotations

import math
from typing import Any

from sumo_hov.analysis.events import EVENT_FIELDS
from sumo_hov.model.gate import s_a, s_b
from sumo_hov.scenario.ids import RAMP_PREFIX

EVENT_COLUMNS = tuple(name for name in EVENT_FIELDS if name not in ("spacing", "reason"))
"""The columns of events.csv that a run without the controller has (no gap checks, no failures)."""


def fcd_events(fcd, params, step_length: float):
    """The events of a run without the controller, from its FCD (every step): ``inserted``
    (a ramp vehicle's first sample, on the ramp) and ``merge`` (its first sample on the AV
    lane after one on a ramp lane): x and speed of m then, its leader a and follower b on the
    AV lane at that sample (nearest x above and below), and S_a, S_b of Eq. (4) from those
    samples (computed for comparison: SUMO does not use them; inf where a or b is missing),
    rule ``sumo``. In the order of events.csv (time, then site)."""
    import pandas as pd

    rows = []
    for site, f in fcd.groupby("site", sort=False):
        rows += _site_events(site, f, params)
    out = pd.DataFrame(rows, columns=list(EVENT_COLUMNS))
    return out.sort_values(["time", "site"], kind="stable").reset_index(drop=True)


def _site_events(site: str, f, params) -> list[dict[str, Any]]:
    """One site's events, vehicle by vehicle in the FCD's order."""
    av = f[f["where"] == "av"]
    by_time = dict(tuple(av.groupby("time")[["vehicle", "x", "speed"]]))
    rows = []
    for vid, v in f.groupby("vehicle", sort=False):
        on_ramp = v["where"].to_numpy() == "ramp"
        if not on_ramp.any() or not str(vid).startswith(RAMP_PREFIX):
            continue  # a mainline AV SUMO moved onto the acceleration lane does not merge
        first = v.iloc[0]
        if on_ramp[0]:
            rows.append({"time": first["time"], "site": site, "event": "inserted", "vehicle": vid,
                         "x": first["x"], "speed": first["speed"], "rule": "sumo"})  # fmt: skip
        changed = on_ramp[:-1] & ~on_ramp[1:]
        for k in changed.nonzero()[0] + 1:
            rows.append(_merge_event(site, vid, v.iloc[k], by_time, params))
    return rows


def _merge_event(site: str, vid: str, row, by_time: dict, params) -> dict[str, Any]:
    """m's first sample on the AV lane: its leader a and follower b there, and S_a, S_b (Eq. 4)."""
    t, x, u = float(row["time"]), float(row["x"]), float(row["speed"])
    lane = by_time[t]
    ahead, behind = lane[lane["x"] > x], lane[(lane["x"] < x) & (lane["vehicle"] != vid)]
    lead = ahead.loc[ahead["x"].idxmin()] if len(ahead) else None
    follow = behind.loc[behind["x"].idxmax()] if len(behind) else None
    return {
        "time": t, "site": site, "event": "merge", "vehicle": vid, "x": x, "speed": u,
        "a": None if lead is None else lead["vehicle"], "b": None if follow is None else follow["vehicle"],
        "rule": "sumo",
        "s_a": math.inf if lead is None else float(s_a(lead["x"], lead["speed"], x, u, params)),
        "s_b": math.inf if follow is None else float(s_b(x, u, follow["x"], follow["speed"], params)),
    }  # fmt: skip
