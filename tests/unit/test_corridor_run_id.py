"""A corridor sweep's run id follows the contents of the configuration and its files (no SUMO)."""

import os

from sumo_hov.experiments.corridor_sweep import CorridorBase, carrier, corridor_run_id

CFG = """<configuration><input>
<net-file value="c.net.xml"/><route-files value="a.rou.xml, b.rou.xml"/>
</input></configuration>
"""


def _corridor(folder):
    (folder / "c.sumocfg").write_text(CFG)
    (folder / "c.net.xml").write_text("<net/>")
    (folder / "a.rou.xml").write_text("<routes/>")
    (folder / "b.rou.xml").write_text("<routes/>")
    return folder / "c.sumocfg"


def _id(cfg, **kw):
    base = CorridorBase(str(cfg), ("av",), ("ramp_av",), av_class="custom1", duration=100.0, **kw)
    return corridor_run_id(base, carrier(base))


def test_the_same_files_give_the_same_id_and_touching_them_changes_nothing(tmp_path):
    cfg = _corridor(tmp_path)
    first = _id(cfg)
    os.utime(tmp_path / "b.rou.xml", (1, 1))
    assert _id(cfg) == first


def test_an_edited_route_network_or_configuration_makes_another_run(tmp_path):
    cfg = _corridor(tmp_path)
    ids = {_id(cfg)}
    for name, text in (("b.rou.xml", '<routes><flow id="f"/></routes>'), ("c.net.xml", "<net version='2'/>"),
                       ("c.sumocfg", CFG.replace("</input>", '</input><time><end value="50"/></time>'))):  # fmt: skip
        (tmp_path / name).write_text(text)
        ids.add(_id(cfg))
    assert len(ids) == 4


def test_a_copy_of_the_corridor_elsewhere_differs_by_its_path_only(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    base_a = CorridorBase(str(_corridor(a)), ("av",), ("ramp_av",), av_class="custom1", duration=100.0)
    base_b = CorridorBase(str(_corridor(b)), ("av",), ("ramp_av",), av_class="custom1", duration=100.0)
    assert base_a.inputs == base_b.inputs
