"""`sumo-hov compare --ramp-demands` on SUMO: one comparison per demand, the totals over every
due vehicle recomputed from the run's own files, the table across demands."""

import xml.etree.ElementTree as ET
from pathlib import Path

import pandas as pd
import pytest

from sumo_hov.experiments.compare_demands import FOLDER, run_demands
from sumo_hov.experiments.comparison import Comparison
from sumo_hov.scenario.config import Scenario

pytestmark = pytest.mark.sumo
T_MAX = 150.0
DEMANDS = (240.0, 900.0)


@pytest.fixture(scope="module")
def demands(tmp_path_factory):
    out = tmp_path_factory.mktemp("demands")
    comparison = Comparison(Scenario().with_values({"duration": T_MAX}), 1, grid=(2.5,), sumo=("sumo_krauss_otr",),
                            keep_runs=True)  # fmt: skip
    text, table = run_demands(comparison, DEMANDS, out, jobs=2, progress=False)
    return out, text, table


def _due(routes: Path) -> dict[str, float]:
    return {v.get("id"): float(v.get("depart")) for v in ET.parse(routes).getroot().iter("vehicle")
            if float(v.get("depart")) < T_MAX}  # fmt: skip


def _total(tripinfo: Path, due: dict[str, float]) -> float:
    trips = {t.get("id"): t for t in ET.parse(tripinfo).getroot().iter("tripinfo")}
    total = 0.0
    for vid, t in due.items():
        trip = trips.get(vid)
        if trip is None or float(trip.get("depart")) < 0:
            total += T_MAX - t
        else:
            total += float(trip.get("timeLoss")) + max(0.0, float(trip.get("depart")) - t)
    return total


@pytest.mark.parametrize("demand", DEMANDS)
def test_the_total_delay_is_that_of_every_vehicle_due_in_the_runs_own_files(demands, demand):
    out = demands[0] / FOLDER.format(demand)
    kept = pd.read_csv(out / "kept_runs.tsv", sep="\t").set_index("case")["run_folder"].map(Path)
    rows = pd.read_csv(out / "results.csv").set_index("case")
    ramp_due = _due(kept["sumo_krauss_otr"] / "ramp.rou.xml")  # the same Poisson arrivals under every case
    assert len(ramp_due) >= 0.5 * demand * T_MAX / 3600
    for case, folder in kept.items():
        row = rows.loc[case]
        main_due = _due(folder / "hov.rou.xml")
        assert row["main_scheduled"] == len(main_due) and row["ramp_scheduled"] == len(ramp_due)
        assert row["main_delay_veh_s"] == pytest.approx(_total(folder / "tripinfo.xml", main_due), abs=1e-6)
        rounding = 5e-4 * len(ramp_due)  # ramp.rou.xml writes the arrivals to the millisecond
        assert row["ramp_delay_veh_s"] == pytest.approx(_total(folder / "tripinfo.xml", ramp_due), abs=rounding)
        for stream in ("main", "ramp"):
            parts = sum(row[f"{stream}_{k}"] for k in ("arrived", "running", "removed", "waiting"))
            assert parts == row[f"{stream}_scheduled"], (case, stream)


def test_above_its_capacity_sumo_hov_keeps_ramp_vehicles_waiting_and_they_count(demands):
    rows = pd.read_csv(demands[0] / FOLDER.format(900.0) / "results.csv").set_index("case")
    assert rows.loc["hov_tv2.5", "ramp_waiting"] > 0
    assert rows.loc["hov_tv2.5", "ramp_delay_veh_s"] > rows.loc["hov_tv2.5", "main_delay_veh_s"]


def test_the_table_across_demands_has_every_case_at_every_demand(demands):
    out, text, table = demands
    assert set(table["ramp_veh_per_h"]) == set(DEMANDS)
    assert set(table["case"]) == {"sumo_krauss_otr", "hov_tv0", "hov_tv2.5"}
    assert len(table) == len(DEMANDS) * 3 * table["metric"].nunique()
    assert (out / "demands.csv").exists() and (out / "demands.png").stat().st_size > 10_000
    assert "| 900 | sumo_krauss_otr |" in text and "SUMO 1." in text
    assert (out / "demands.md").read_text() == text
