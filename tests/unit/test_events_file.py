"""events.csv read back: SUMO IDs stay text where they are numbers (an OSM import names its ramps,
and so the sites, by their ways: ``31101``), so a site's events are found by its name."""

from sumo_hov.analysis.events import EVENT_FIELDS, read_events, write_events


def test_numeric_site_and_vehicle_ids_are_read_back_as_the_text_they_were(tmp_path):
    path = tmp_path / "events.csv"
    rows = [
        {"time": 1.5, "site": "31101", "event": "release", "vehicle": "17", "x": -150.0, "b": "42"},
        {"time": 9.0, "site": "31101", "event": "merge", "vehicle": "17", "x": 3.2, "a": "007", "s_a": 12.5},
    ]
    write_events(path, [{key: row.get(key, "") for key in EVENT_FIELDS} for row in rows])
    events = read_events(path)
    assert list(events["site"]) == ["31101", "31101"] and list(events["vehicle"]) == ["17", "17"]
    assert events["b"][0] == "42" and events["a"][1] == "007"  # not 42.0, not 7
    assert events["x"].tolist() == [-150.0, 3.2] and events["s_a"][1] == 12.5
    assert events["a"].isna()[0]  # an empty cell is still missing
