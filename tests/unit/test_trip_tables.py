"""Trip tables per vType and vClass from SUMO's tripinfo (sumo_hov/sumo/outputs.py), on files
written here the way SUMO writes them."""

from __future__ import annotations

import math

import pytest

from sumo_hov.sumo.outputs import delays_by_type, trip_tables, vtype_classes

EMIT = '<emissions CO_abs="1" CO2_abs="{co2}" NOx_abs="0" fuel_abs="{fuel}" electricity_abs="{el}"/>'


def _trip(vid: str, vtype: str, loss: float, wait: float, emissions: str = "") -> str:
    return (f'  <tripinfo id="{vid}" depart="0" departDelay="{wait}" duration="10" routeLength="100" '
            f'timeLoss="{loss}" vType="{vtype}" vaporized="">{emissions}</tripinfo>\n')  # fmt: skip


@pytest.fixture
def files(tmp_path):
    trips = [
        _trip("a0", "av", 1.0, 0.0, EMIT.format(co2=2e6, fuel=1e6, el=0)),
        _trip("a1", "av", 3.0, 2.0, EMIT.format(co2=4e6, fuel=2e6, el=0)),
        _trip("r0", "ramp", 5.0, 0.0, EMIT.format(co2=1e6, fuel=5e5, el=0)),
        _trip("c0", "car", 2.0, 4.0, EMIT.format(co2=3e6, fuel=1e6, el=1500)),
    ]
    tripinfo = tmp_path / "tripinfo.xml"
    tripinfo.write_text("<tripinfos>\n" + "".join(trips) + "</tripinfos>\n")
    routes = tmp_path / "r.rou.xml"
    routes.write_text('<routes><vType id="av" vClass="custom1"/><vType id="ramp" vClass="custom1"/>'
                      '<vType id="car"/></routes>')  # fmt: skip
    return tripinfo, routes


def test_delays_and_emissions_per_vtype_are_sums_and_means_of_the_trips_in_our_units(files):
    table = delays_by_type(files[0])
    assert set(table) == {"av", "ramp", "car"}
    av = table["av"]
    assert av["trips"] == 2 and av["total_time_loss_s"] == 4.0 and av["mean_time_loss_s"] == 2.0
    assert av["total_depart_delay_s"] == 2.0 and av["mean_depart_delay_s"] == 1.0
    assert math.isclose(av["co2_kg"], 6.0) and math.isclose(av["fuel_kg"], 3.0)  # mg -> kg
    assert math.isclose(table["car"]["electricity_kwh"], 1.5)  # Wh -> kWh


def test_per_vclass_sums_the_vtypes_of_a_class_and_defaults_to_passenger(files):
    classes = vtype_classes([files[1]])
    assert classes["av"] == "custom1" and classes["car"] == "passenger"
    by_class = trip_tables(*files[:1], [files[1]])["delays_by_class"]
    assert set(by_class) == {"custom1", "passenger"}
    assert by_class["custom1"]["trips"] == 3 and by_class["custom1"]["total_time_loss_s"] == 9.0
    assert math.isclose(by_class["custom1"]["co2_kg"], 7.0) and by_class["passenger"]["trips"] == 1


def test_without_the_emissions_device_on_every_trip_no_emission_figures_are_claimed(tmp_path):
    tripinfo = tmp_path / "tripinfo.xml"
    tripinfo.write_text("<tripinfos>\n" + _trip("a0", "av", 1.0, 0.0, EMIT.format(co2=1, fuel=1, el=0))
                        + _trip("a1", "av", 1.0, 0.0) + "</tripinfos>\n")  # fmt: skip
    assert "co2_kg" not in delays_by_type(tripinfo)["av"] and delays_by_type(tripinfo)["av"]["trips"] == 2


def test_gzipped_route_files_are_read_and_sumos_built_in_types_keep_their_classes(tmp_path):
    import gzip

    routes = tmp_path / "r.rou.xml.gz"
    with gzip.open(routes, "wt") as fh:
        fh.write('<routes><vType id="bus" vClass="bus"/></routes>')
    classes = vtype_classes([routes])
    assert classes["bus"] == "bus"
    assert classes["DEFAULT_BIKETYPE"] == "bicycle" and classes["DEFAULT_VEHTYPE"] == "passenger"


def test_a_vehicle_still_on_its_way_at_the_end_is_not_a_trip(tmp_path):
    tripinfo = tmp_path / "tripinfo.xml"
    unfinished = _trip("a1", "av", 7.0, 0.0).replace('vaporized=""', 'arrival="-1.00" vaporized="end"')
    tripinfo.write_text("<tripinfos>\n" + _trip("a0", "av", 1.0, 0.0) + unfinished + "</tripinfos>\n")
    assert delays_by_type(tripinfo)["av"]["trips"] == 1 and delays_by_type(tripinfo)["av"]["total_time_loss_s"] == 1.0
