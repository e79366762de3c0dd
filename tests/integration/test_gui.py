"""sumo-gui shows the merge (issue #24): ``sumo-hov corridor --gui`` on an OSM-like motorway under a
virtual display opens on the site's merge region with the vehicles coloured by role, and a run
folder's ``hov.gui.xml`` looks at the same region."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from sumo_hov.cli import main
from sumo_hov.control.records import Role
from sumo_hov.model.params import ModelParams
from sumo_hov.scenario import motorway as mw
from sumo_hov.scenario.config import Geometry
from sumo_hov.scenario.network import NetworkSpec, merge_site
from sumo_hov.sumo.gui import COLOURS, net_viewport

ROOT = Path(__file__).resolve().parents[2]
END = 37.0
SHOTS = (34.0, 35.0, 36.0)
"""[s] sumo-gui's snapshots: the second merge is at 36.8 s, with m, its a and b beside the acceleration
lane, AVs on the AV lane and the next ramp vehicles queued at x_g (seed 1)."""


def test_a_run_folders_gui_settings_look_at_the_merge_region_from_x_g_to_l():
    site = merge_site(NetworkSpec(Geometry()))
    zoom, x, y = net_viewport(ROOT / "networks" / "default" / "hov.net.xml", site)
    # the box: x_g's AV lane (x = -165 drawn) and ramp (y = 29) to L (x = 504 drawn), 25 m around
    assert (x, y) == pytest.approx(((-190.3 + 529.0) / 2, (-29.8 + 54.0) / 2), abs=0.1)
    assert zoom == pytest.approx(100.0 * 3500.0 / (529.0 + 190.3), rel=1e-3)  # the network is 3,500 m wide


@pytest.fixture
def display():
    """A virtual X display of the test's own (Xvfb picks a free number and tells it): its DISPLAY."""
    read, write = os.pipe()
    xvfb = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0", "1280x1024x24", "-nolisten", "tcp"],
                            pass_fds=(write,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    os.close(write)
    with os.fdopen(read) as pipe:
        number = pipe.readline().strip()  # empty if Xvfb failed: it closed its end
    try:
        assert number, f"Xvfb did not start (exit code {xvfb.poll()})"
        yield f":{number}"
    finally:
        xvfb.terminate()
        xvfb.wait(timeout=10)


def gui_corridor(folder: Path) -> Path:
    """One on-ramp of an OSM-like motorway, and a .sumocfg whose sumo-gui settings take the snapshots."""
    spec = mw.MotorwaySpec(ramps=("on",))
    mw.build(folder, spec)
    demand = mw.MotorwayDemand(av=1200.0, ramp=1800.0, general=1200.0)  # a queue at x_g at once
    cfg = mw.write_config(folder, spec, demand, ModelParams(v_max=mw.MOTORWAY_SPEED), END)
    shots = "".join(f'    <snapshot file="{folder / f"shot{t:g}.png"}" time="{t:g}"/>\n' for t in SHOTS)
    (folder / "shots.xml").write_text(f"<viewsettings>\n{shots}</viewsettings>\n")
    gui = ('    <gui_only>\n        <gui-settings-file value="shots.xml"/>\n'
           '        <window-size value="1000,600"/>\n    </gui_only>\n</configuration>')  # fmt: skip
    path = folder / "gui.sumocfg"
    path.write_text(cfg.read_text().replace("</configuration>", gui))
    return path


def colours(png: Path) -> dict[tuple[int, int, int], int]:
    """How many pixels of each colour the picture has (Pillow: matplotlib's own dependency)."""
    from PIL import Image

    counts: dict[tuple[int, int, int], int] = {}
    with Image.open(png) as image:
        for count, rgb in image.convert("RGB").getcolors(maxcolors=1 << 24):
            counts[rgb] = count
    return counts


@pytest.mark.filterwarnings("ignore::sumo_hov.plugin.SiteWarning")  # the 70 km/h ramp's limit binds
@pytest.mark.skipif(shutil.which("Xvfb") is None, reason="Xvfb is not on PATH (apt-get install xvfb): no display")
def test_corridor_gui_shows_the_merge_region_with_every_role_in_its_colour(display, tmp_path):
    cfg = gui_corridor(tmp_path)
    path = os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))  # this checkout's sumo_hov
    env = {**os.environ, "DISPLAY": display, "PYTHONPATH": path}
    args = ["corridor", str(cfg), "--av-lane-from", "-4711#0_0", "--av-types", mw.AV_TYPE, "--ramp-types",
            mw.RAMP_TYPE, "--set", f"v_max={mw.MOTORWAY_SPEED}", "--gui", "--out", str(tmp_path / "run")]  # fmt: skip
    proc = subprocess.run([sys.executable, "-m", "sumo_hov", *args], env=env, cwd=tmp_path, capture_output=True,
                          text=True, timeout=120)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    seen: dict[tuple[int, int, int], int] = {}
    for t in SHOTS:
        counts = colours(tmp_path / f"shot{t:g}.png")
        assert len(counts) > 5, f"the snapshot at {t:g} s is blank: {counts}"
        for rgb, n in counts.items():
            seen[rgb] = seen.get(rgb, 0) + n
    # the view is on the merge region: every role is there, in its own colour, at full zoom (vehicles are
    # tens of pixels: a view of the whole 5 km corridor would show them as specks)
    missing = {role.value: seen.get(COLOURS[role][:3], 0) for role in Role if seen.get(COLOURS[role][:3], 0) < 20}
    assert not missing, f"roles too rare or absent in the snapshots (pixels): {missing}"
    # and sumo-gui changed nothing the controller did: the same events as without --gui (libsumo)
    plain = [arg if arg != str(cfg) else str(cfg.with_name(mw.CONFIG_FILE)) for arg in args if arg != "--gui"]
    plain[-1] = str(tmp_path / "plain")
    assert main(plain) == 0
    assert (tmp_path / "run" / "events.csv").read_text() == (tmp_path / "plain" / "events.csv").read_text()
