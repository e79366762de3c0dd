"""The network cache: the same inputs give the same network without running netconvert again;
any changed input, another netconvert, a damaged entry or ``off`` builds it."""

import subprocess

import pytest

from sumo_hov.scenario.config import Geometry
from sumo_hov.scenario.network import NetworkSpec, build_network
from sumo_hov.sumo import netconvert


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv(netconvert.CACHE_ENV, str(folder))
    return folder


def _forbid_netconvert(monkeypatch):
    def run(*args, **kwargs):
        raise AssertionError("netconvert ran")

    monkeypatch.setattr(netconvert.subprocess, "run", run)


def test_the_same_inputs_come_from_the_cache_byte_identical(tmp_path, cache, monkeypatch):
    first = build_network(NetworkSpec(Geometry()), tmp_path / "a").read_bytes()
    assert len(list(cache.glob("*.net.xml"))) == 1
    _forbid_netconvert(monkeypatch)
    assert build_network(NetworkSpec(Geometry()), tmp_path / "b").read_bytes() == first


def test_another_input_another_netconvert_or_a_damaged_entry_builds_again(tmp_path, cache, monkeypatch):
    build_network(NetworkSpec(Geometry()), tmp_path / "a")
    other = build_network(NetworkSpec(Geometry(merge_length=300.0)), tmp_path / "b").read_bytes()
    entries = sorted(cache.glob("*.net.xml"))
    assert len(entries) == 2
    for entry in entries:  # cut short, as by a crash of a writer without the atomic rename
        entry.write_text(entry.read_text()[:1000])
    assert build_network(NetworkSpec(Geometry(merge_length=300.0)), tmp_path / "c").read_bytes() == other
    calls = []
    real = subprocess.run
    monkeypatch.setattr(netconvert.subprocess, "run", lambda *a, **k: calls.append(a) or real(*a, **k))
    copy = tmp_path / "netconvert"  # the same program at another path: another netconvert
    copy.symlink_to(netconvert._netconvert_binary())
    monkeypatch.setattr(netconvert, "_netconvert_binary", lambda: str(copy))
    assert build_network(NetworkSpec(Geometry(merge_length=300.0)), tmp_path / "d").read_bytes() == other
    assert len(calls) == 1


def test_off_builds_every_time_and_keeps_nothing(tmp_path, monkeypatch):
    monkeypatch.setenv(netconvert.CACHE_ENV, "off")
    assert netconvert.cache_folder() is None
    calls = []
    real = subprocess.run
    monkeypatch.setattr(netconvert.subprocess, "run", lambda *a, **k: calls.append(a) or real(*a, **k))
    for name in ("a", "b"):
        build_network(NetworkSpec(Geometry()), tmp_path / name)
    assert len(calls) == 2


def test_an_unwritable_cache_is_skipped_not_an_error(tmp_path, monkeypatch):
    blocked = tmp_path / "file"
    blocked.write_text("")
    monkeypatch.setenv(netconvert.CACHE_ENV, str(blocked / "cache"))  # under a file: cannot be made
    assert build_network(NetworkSpec(Geometry()), tmp_path / "a").is_file()
