"""The release rule's window (sumo_hov.control.release): bounded work, the same releases."""

from __future__ import annotations

from bisect import bisect_left

import numpy as np

from sumo_hov.control.release import WINDOW_MARGIN, ReleaseScan
from sumo_hov.model.params import ModelParams
from sumo_hov.model.release import Arrival, pair_releases, release_pair, release_window

X_G = -150.0


class View:
    """A line-up as the lane view presents it (s increasing), every vehicle active."""

    def __init__(self, xs, vs, active=None):
        self.ids = tuple(f"v{i}" for i in range(len(xs)))
        self.index = {vid: i for i, vid in enumerate(self.ids)}
        self._x, self._v = list(xs), list(vs)
        self.active_ids = active
        self.reads = 0

    def x(self, i):
        self.reads += 1
        return self._x[i]

    def v(self, i):
        return self._v[i]

    def first_at_or_after(self, x, s0):
        return bisect_left(range(len(self.ids)), x, key=lambda i: self.x(i) - s0)


def test_no_pair_whose_a_is_upstream_of_the_window_can_release_at_any_speed():
    """x* bounds Eqs. (10)-(11a) for every speed of a up to v_max and every b."""
    rng = np.random.default_rng(11)
    for _ in range(20000):
        p = ModelParams(t_v=float(rng.choice([0.0, 1.0, 2.5, 4.0])), v_max=float(rng.uniform(30.0, 40.0)))
        arrival = (
            Arrival.paper(X_G, p)
            if rng.random() < 0.7
            else Arrival(float(rng.uniform(8, 16)), float(rng.uniform(8, 30)))
        )
        x_star = release_window(p.v_max, p, arrival)
        x_a = x_star - float(rng.exponential(50.0)) - 1e-9
        x_b = x_a - float(rng.uniform(0.0, 800.0))
        v_a, v_b = float(rng.uniform(0.0, p.v_max)), float(rng.uniform(0.0, p.v_max))
        if rng.random() < 0.3:
            v_a = p.v_max
        assert not pair_releases(x_b, v_b, x_a, v_a, arrival.t_m, p, arrival.v_m0)


def test_the_windowed_scan_finds_the_pair_the_whole_line_up_gives_and_reads_only_the_window():
    """Random line-ups along a long corridor (open lane on): the windowed scan returns the
    pair release_pair returns for the whole line-up, and reads a bounded number of vehicles."""
    rng = np.random.default_rng(12)
    found = 0
    for _ in range(3000):
        p = ModelParams(t_v=float(rng.choice([0.0, 2.5])))
        n = int(rng.integers(0, 60))
        s0 = 5000.0
        xs = np.sort(rng.uniform(0.0, s0 + 600.0, n))
        vs = rng.choice([0.0, 20.0, p.v_max], n, p=[0.05, 0.15, 0.8])
        scan = ReleaseScan(s0, X_G, p, p.v_max * 0.1, edge=-s0)
        view = View(xs, vs)
        got = scan.find(view, "m")
        rel = xs - s0
        upto = next((i + 1 for i, x in enumerate(rel) if x >= 0.0), n)
        pair = release_pair(list(rel[:upto]), list(vs[:upto]), X_G, p, edge=-s0)
        expected = None
        if pair is not None:
            ids = view.ids
            expected = (ids[pair] if pair >= 0 else None, ids[pair + 1] if pair + 1 < n else None)
        assert got == expected
        found += got is not None
        in_window = sum(1 for x in rel if scan.window_start <= x < 0.0)
        assert scan.scanned <= in_window + 3
        assert view.reads <= 2 * (in_window + 3) + 4 * max(1, int(np.log2(max(n, 2)))) + 2
    assert found > 300


def test_the_skip_ahead_is_capped_by_the_window_margin():
    """A line-up that can never release: the skip lasts no longer than the time a vehicle at
    v_max needs to cross WINDOW_MARGIN (pairs behind the window may enter it meanwhile)."""
    p = ModelParams()
    s0 = 5000.0
    # one platoon from the AV lane's start to past x = 0: no gap anywhere, none can ever open
    xs = np.arange(0.0, s0 + 100.0, 45.5)
    view = View(xs, [p.v_max] * len(xs), active=set())
    scan = ReleaseScan(s0, X_G, p, p.v_max * 0.1, edge=-s0)
    assert scan.find(view, "m") is None
    assert scan._skip is not None and scan._skip.ticks <= WINDOW_MARGIN / (p.v_max * 0.1)


def test_a_vehicle_appearing_ahead_of_a_window_that_ended_the_lane_ends_the_skip():
    """A settled platoon ends upstream of x = 0 (the window ends with the lane's last vehicle);
    an AV then appears ahead of it: the pairs it forms were not seen, so the skip ends and the
    scan gives the whole line-up's pair (found in review)."""
    p = ModelParams()
    s0 = 5000.0
    xs = list(np.arange(s0 - 2000.0, s0 - 199.0, p.h * p.v_max + p.D))
    scan = ReleaseScan(s0, X_G, p, p.v_max * 0.1, edge=-s0)
    assert scan.find(View(xs, [p.v_max] * len(xs), active=set()), "m") is None and scan._skip is not None
    xs2, vs2 = [x + 3.8 for x in xs] + [s0 - 100.0], [p.v_max] * len(xs) + [5.0]
    view = View(xs2, vs2, active={f"v{len(xs)}"})
    pair = release_pair([x - s0 for x in xs2], vs2, X_G, p, edge=-s0)
    expected = None if pair is None else (view.ids[pair], view.ids[pair + 1] if pair + 1 < len(xs2) else None)
    assert expected is not None and scan.find(view, "m") == expected
