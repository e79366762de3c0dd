"""The total delay over every vehicle due by T_max and the vehicle balance (no SUMO)."""

import math

import numpy as np
import pytest

from sumo_hov.experiments.delay_totals import stream_totals
from sumo_hov.sumo.outputs import Trips


def _trips(rows):
    """rows: (id, timeLoss, depart, removed, running)."""
    ids = [r[0] for r in rows]
    loss, depart = (np.array([r[k] for r in rows], dtype=float) for k in (1, 2))
    removed, running = (np.array([r[k] for r in rows], dtype=bool) for k in (3, 4))
    zeros = np.zeros(len(rows))
    return Trips(ids, loss, zeros, zeros, depart, removed, running)


def test_every_due_vehicle_counts_its_loss_and_wait_or_its_whole_wait_if_never_inserted():
    trips = _trips([("ramp.0", 5.0, 12.0, False, False),   # due 10, inserted 12: 5 + 2
                    ("ramp.1", 3.0, 20.0, False, True),    # still running at T_max: 3 + 0
                    ("ramp.2", 1.5, 31.0, True, False),    # removed: its loss up to the removal + 1
                    ("ramp.9", 0.0, -1.0, False, True)])  # written but never departed: waiting  # fmt: skip
    due = {"ramp.0": 10.0, "ramp.1": 20.0, "ramp.2": 30.0, "ramp.3": 90.0, "ramp.9": 95.0}
    total, balance = stream_totals(trips, due, t_max=100.0)
    assert total == pytest.approx(7.0 + 3.0 + 2.5 + 10.0 + 5.0)
    assert balance == {"scheduled": 5, "arrived": 1, "running": 1, "removed": 1, "waiting": 2}
    assert balance["scheduled"] == sum(balance[k] for k in ("arrived", "running", "removed", "waiting"))


def test_an_insertion_before_the_due_time_never_counts_negative_wait():
    total, _ = stream_totals(_trips([("av.0", 0.25, 9.9, False, False)]), {"av.0": 10.0}, t_max=50.0)
    assert total == pytest.approx(0.25)


def test_an_unlimited_queue_has_no_due_times_so_no_total_and_no_waiting_count():
    total, balance = stream_totals(_trips([("ramp.0", 4.0, 1.0, False, False)]), None, t_max=10.0)
    assert math.isnan(total) and math.isnan(balance["scheduled"]) and math.isnan(balance["waiting"])
    assert balance["arrived"] == 1
