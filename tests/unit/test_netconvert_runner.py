"""The netconvert runner's failure path and the plain-XML text, without netconvert."""

import pytest

from sumo_hov.scenario.network import NetconvertError as ImportedFromNetwork
from sumo_hov.sumo import netconvert
from sumo_hov.sumo.netconvert import NetconvertError, plain_element, write_plain_files


def test_a_missing_netconvert_raises_a_netconvert_error_naming_it(tmp_path, monkeypatch):
    monkeypatch.setattr(netconvert, "_netconvert_binary", lambda: str(tmp_path / "no-netconvert"))
    files = ("a.nod.xml", "a.edg.xml", "a.con.xml")
    with pytest.raises(NetconvertError, match="netconvert could not be started"):
        netconvert.run_netconvert(tmp_path, files, "a.net.xml", "<!-- x -->", internal_links=False)


def test_a_failing_netconvert_names_its_exit_code_and_its_stderr(tmp_path, monkeypatch):
    fake = tmp_path / "netconvert"
    fake.write_text("#!/bin/sh\necho 'bad edge' >&2\nexit 3\n")
    fake.chmod(0o755)
    monkeypatch.setattr(netconvert, "_netconvert_binary", lambda: str(fake))
    with pytest.raises(NetconvertError, match=r"netconvert failed \(exit code 3\): bad edge"):
        netconvert.run_netconvert(tmp_path, ("n", "e", "c"), "a.net.xml", "<!-- x -->", internal_links=True)


def test_netconvert_error_is_still_importable_from_the_scenario_network():
    assert ImportedFromNetwork is NetconvertError


def test_plain_files_are_an_xml_declaration_and_one_root_element_a_row_per_line(tmp_path):
    (path,) = write_plain_files(tmp_path / "new", ["x.nod.xml"], [plain_element("nodes", ["    <node/>", "    <n2/>"])])
    assert path.read_text() == '<?xml version="1.0" encoding="UTF-8"?>\n<nodes>\n    <node/>\n    <n2/>\n</nodes>\n'
