"""``sumo-hov corridor``: a researcher's own SUMO configuration run under the controller, attached
at every merge site found on the AV lane (docs/PLUGIN.md, *Your OSM corridor*).

The ``.sumocfg`` is the user's: its network, routes, additional files and options stay. Added or
overridden are only what the plugin needs (ballistic steps, collisions as physical overlaps,
warned and written, no teleports, the trip and collision outputs into the run folder, SUMO's
seed); ``result.json`` lists them. The run folder holds SUMO's outputs, ``events.csv`` and
``result.json``: the AV lane's and each site's figures, the sites, the vehicle balance and the
trip delays per vType.
"""

from __future__ import annotations

import dataclasses
import hashlib
import shutil
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sumo_hov import __version__
from sumo_hov.analysis.events import write_events
from sumo_hov.analysis.tables import clean_row
from sumo_hov.analysis.trajectory_files import plugin_fcd_options, write_trajectories
from sumo_hov.control.geometry import SiteError
from sumo_hov.control.policing import ControlError
from sumo_hov.experiments.runner import EMISSIONS_OPTIONS, advance
from sumo_hov.files import RunFolder
from sumo_hov.model.params import ConfigError, ModelParams
from sumo_hov.plugin import attach, find_sites
from sumo_hov.scenario.ids import AV_CLASS
from sumo_hov.sumo.av_lane import av_lane_of_class, trace_av_lane
from sumo_hov.sumo.discovery import load_net, spec_to_dict
from sumo_hov.sumo.outputs import count_collisions, trip_tables
from sumo_hov.sumo.session import Session, SumoError, sumo_version

NEEDED = {"step-method.ballistic": "true", "collision.mingap-factor": "0", "collision.action": "warn",
          "time-to-teleport": "-1"}  # fmt: skip
"""SUMO options the plugin needs (docs/PLUGIN.md, *SUMO options the plugin needs*)."""


@dataclass(frozen=True)
class SumoConfig:
    """What a ``.sumocfg`` says: its file, the network it names, and every option it sets."""

    path: Path
    net: Path
    options: dict[str, str]

    def demand_files(self) -> list[Path]:
        """The route and additional files the configuration names (where its vTypes are)."""
        return [path for _, path in _named_files(self.path, self.options, ("route-files", "additional-files"))]

    def digest(self) -> str:
        """A hash of the configuration's contents and of every network, route and additional file
        it names: an edited file makes another run, whatever its path."""
        named = [path for _, path in _named_files(self.path, self.options, INPUTS)]
        sha = hashlib.sha256()
        for path in (self.path, *named):
            sha.update(path.read_bytes())
        return sha.hexdigest()[:16]


INPUTS = ("net-file", "route-files", "additional-files")
"""The configuration's options that name its input files."""


def _named_files(cfg: Path, options: dict[str, str], keys: tuple[str, ...]) -> list[tuple[str, Path]]:
    """(option, file) for every file the options ``keys`` of the configuration ``cfg`` name."""
    return [(key, cfg.parent / name) for key in keys for name in options.get(key, "").replace(",", " ").split()]


def read_sumocfg(path: str | Path) -> SumoConfig:
    """The configuration at ``path``; ConfigError (one line) for a missing or malformed file, or a
    network or route/additional file it names that does not exist."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except OSError as err:
        raise ConfigError(f"{path}: cannot read the SUMO configuration: {err.strerror}") from None
    except ET.ParseError as err:
        raise ConfigError(f"{path}: not a SUMO configuration: {err}") from None
    options = {elem.tag: elem.get("value", "") for elem in root.iter() if elem.get("value") is not None}
    if "net-file" not in options:
        raise ConfigError(f"{path}: names no net-file")
    for key, named in _named_files(path, options, INPUTS):
        if not named.is_file():
            raise ConfigError(f"{path}: {key} {str(named)!r} does not exist")
    return SumoConfig(path, path.parent / options["net-file"], options)


def sumo_args(
    cfg: SumoConfig, folder: RunFolder, seed: int, emissions: bool = True
) -> tuple[list[str], dict[str, tuple[str | None, str]]]:
    """SUMO's options for the run (after ``-c``) and what they add or change: option -> (the
    configuration's value or None, the run's). An ``output-prefix`` of the configuration is
    cleared (it would move the outputs the run reads); ``emissions`` puts SUMO's emissions
    device (its default model) on every vehicle, with the fuel by mass."""
    wanted = {**NEEDED, "tripinfo-output": str(folder / folder.TRIPINFO), "seed": str(seed),
              "collision-output": str(folder / folder.COLLISIONS)}  # fmt: skip
    if cfg.options.get("output-prefix"):
        wanted["output-prefix"] = ""
    if emissions:
        wanted[EMISSIONS_OPTIONS[0].removeprefix("--")] = EMISSIONS_OPTIONS[1]
        wanted["emissions.volumetric-fuel"] = "false"  # fuel in mg, as the trip tables read it (not ml)
    if "step-length" not in cfg.options:
        wanted["step-length"] = "0.1"
    changes = {key: (cfg.options.get(key), value) for key, value in wanted.items() if cfg.options.get(key) != value}
    args = ["-c", str(cfg.path)] + [item for key, value in wanted.items() for item in (f"--{key}", value)]
    return args, changes


@dataclass(frozen=True)
class CorridorRun:
    """One run of a user's configuration under the controller."""

    config: SumoConfig
    av_lanes: Callable[[Any], list[str]]
    """The sumolib network -> the AV lane's lanes (a list, a trace or a class: cli/av_lane.py)."""
    av_types: tuple[str, ...]
    ramp_types: tuple[str, ...]
    params: ModelParams = dataclasses.field(default_factory=ModelParams)
    hold_x: float = -150.0
    duration: float | None = None
    seed: int = 1

    emissions: bool = True
    """SUMO's emissions device on every vehicle: CO2, fuel and electricity per vType and vClass."""
    fcd: bool = False
    """Write the sites' trajectories for ``sumo-hov show`` (docs/PICTURES.md)."""

    def sites(self):
        """The AV lane and its merge sites on the configuration's network; SiteError if none."""
        net = load_net(self.config.net)
        lanes = self.av_lanes(net)
        specs = find_sites(net, lanes, hold_x=self.hold_x, ramp_types=self.ramp_types)
        if not specs:
            raise SiteError(f"no merge sites on the AV lane {' '.join(lanes[:3])} ... of {self.config.net}")
        return lanes, specs


def run_corridor(run: CorridorRun, out: str | Path, gui: bool = False) -> dict[str, Any]:
    """Run ``run`` into the folder ``out``; its result (also in ``result.json``, written last)."""
    duration = run.duration or end_time(run.config)
    if duration is None:
        raise ConfigError(f"{run.config.path}: sets no end time: give --duration")
    lanes, specs = run.sites()  # bad input fails before anything is written
    folder, fresh = RunFolder(Path(out)), not Path(out).exists()
    folder.start()
    args, changes = sumo_args(run.config, folder, run.seed, run.emissions)
    if run.fcd:  # the sites' trajectories for `show`, in the run folder
        fcd = plugin_fcd_options(folder.path, run.config.net, lanes, specs)
        args += fcd
        changes.update({k[2:]: (run.config.options.get(k[2:]), v) for k, v in zip(fcd[::2], fcd[1::2], strict=True)})
    ctrl, balance, t_end = _run_session(run, (lanes, specs), args, duration, gui, folder, fresh)
    if run.fcd:
        write_trajectories(folder.path, ctrl)
    else:
        write_events(folder / folder.EVENTS, ctrl.events)
    result = {"sumocfg": str(run.config.path), "options_changed": {k: list(v) for k, v in changes.items()},
              "av_lanes": lanes, "sites": [spec_to_dict(spec) for spec in specs], "t_end_s": t_end,
              "av_lane": clean_row(ctrl.lane_metrics(t_end)), "balance": balance,
              "per_site": {name: clean_row(m) for name, m in ctrl.site_metrics(t_end).items()},
              "collisions": count_collisions(folder / folder.COLLISIONS),
              **trip_tables(folder / folder.TRIPINFO, run.config.demand_files()), "seed": run.seed,
              "params": dataclasses.asdict(run.params), "sumo_version": sumo_version(),
              "sumo_hov_version": __version__}  # fmt: skip
    folder.finish(result)
    return result


def _run_session(run: CorridorRun, sites, args: list[str], duration: float, gui: bool, folder: RunFolder, fresh: bool):
    """SUMO started with ``args``, the controller attached at ``sites`` (the AV lane, the
    SiteSpecs), stepped to ``duration``: (controller, vehicle balance, end time). A vType SUMO
    has not loaded is bad input (SiteError, a fresh folder removed); SUMO or the controller
    failing marks the folder failed (SumoError)."""
    session = None
    try:
        session = Session(args + (["--start", "true", "--quit-on-end", "true"] if gui else []),
                          backend="traci" if gui else "libsumo", gui=gui)  # fmt: skip
        ctrl = attach(session.api, *sites, params=run.params, av_types=run.av_types, backend=session.backend)
        if run.fcd:
            ctrl.record_trajectories()
        return (ctrl, *_simulate(session, ctrl, duration))
    except SiteError:  # bad input SUMO's start revealed (a vType it has not loaded): nothing is kept
        if fresh:
            shutil.rmtree(folder.path, ignore_errors=True)
        raise
    except (SumoError, ControlError, RuntimeError) as err:
        folder.fail(err)
        raise SumoError(f"{type(err).__name__}: {err}") from err
    finally:
        if session is not None:
            session.close()


def av_lane_finder(lanes: list[str] | tuple[str, ...] = (), start: str = "", av_class: str = ""):
    """The AV lane from what a researcher knows, as a function of the sumolib network: its lanes
    as listed, traced downstream from ``start`` keeping to ``av_class`` (default custom1), or the
    chain of lanes only ``av_class`` may use."""
    if not (lanes or start or av_class):
        raise ConfigError("give the AV lane: --av-lanes LANE ..., --av-lane-from LANE or --av-class CLASS")

    def find(net) -> list[str]:
        if lanes:
            return list(lanes)
        if start:
            return trace_av_lane(net, start, av_class or AV_CLASS)
        return av_lane_of_class(net, av_class)

    return find


def end_time(cfg: SumoConfig) -> float | None:
    """The configuration's own end time [s], if it sets one."""
    try:
        return float(cfg.options["end"]) if "end" in cfg.options else None
    except ValueError:
        raise ConfigError(f"{cfg.path}: end {cfg.options['end']!r} is not a time in seconds") from None


def _simulate(session: Session, ctrl, duration: float) -> tuple[dict[str, int], float]:
    """Step to ``duration`` (or until SUMO has no vehicle left to run); the vehicle balance."""
    session.show_merge(ctrl)  # sumo-gui only: the first site's merge region in view, vehicles coloured by role
    api = session.api
    sim, balance = api.simulation, dict.fromkeys(("loaded", "inserted", "arrived", "teleports"), 0)
    while sim.getTime() < duration and sim.getMinExpectedNumber() > 0:
        advance(session, 1, (ctrl.step,))
        balance["loaded"] += sim.getLoadedNumber()
        balance["inserted"] += sim.getDepartedNumber()
        balance["arrived"] += sim.getArrivedNumber()
        balance["teleports"] += sim.getStartingTeleportNumber()
    balance["running"] = api.vehicle.getIDCount()
    balance["not_inserted"] = len(sim.getPendingVehicles())
    balance["removed"] = balance["inserted"] - balance["arrived"] - balance["running"]
    # ramp vehicles that needed more than their decel to stop at x_g (sumo/holds.py)
    balance["held_harder"], balance["held_harder_max_decel_mps2"] = session.holds.count, session.holds.max_decel
    return balance, sim.getTime()
