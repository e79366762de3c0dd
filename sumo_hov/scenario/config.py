"""Scenario parameters as validated frozen dataclasses, loaded from TOML.

A scenario has six tables: ``[model]`` (Table 1 of the paper plus ``t_v`` and
``v_max``), ``[geometry]`` (the generated network), ``[demand]`` (Eqs. 17-18 and the
ramp queue), ``[run]`` (duration, seed, step length, backend), ``[comms]`` (what the rules
see of the other vehicles over V2V) and ``[sensing]`` (what each AV's own sensors read of its
leader for Eq. 1). Every field carries
its unit, its allowed range and a one-line description in its metadata; validation,
the key documentation and ``--set key=value`` are all driven from that metadata.
Keys may be written in their table or bare at the top level (``t_v = 2.5``) wherever
the bare name is unambiguous.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sumo_hov.model.params import (
    Comms,
    ConfigError,
    ModelParams,
    Sensing,
    Validated,
    describe_range,
    param,
    show_value,
)


@dataclass(frozen=True)
class Geometry(Validated):
    """Geometry of the generated network; x = 0 is the start of the merge region."""

    SECTION = "geometry"
    merge_length: float = param(500.0, "L, length of the merge region beside the AV lane", "m", lo=10.0, hi=5000.0)
    hold_x: float = param(-150.0, "x_g, hold point on the ramp (negative: upstream of x = 0)", "m", lo=-2000.0, hi=-1.0)
    ramp_extra: float = param(50.0, "ramp length upstream of the hold point", "m", lo=10.0, hi=2000.0)
    upstream_length: float = param(1000.0, "mainline length upstream of the merge region", "m", lo=100.0, hi=20000.0)
    downstream_length: float = param(
        2000.0, "mainline length downstream of the merge region", "m", lo=100.0, hi=50000.0
    )
    general_lanes: int = param(2, "general-purpose lanes beside the AV lane", "", lo=0, hi=8)
    general_speed: float = param(33.33, "speed limit of the general lanes", "m/s", lo=1.0, hi=70.0)
    ramp_side: str = param(
        "left",
        "side of the AV lane the ramp's acceleration lane joins: left = the AV lane is the leftmost mainline lane "
        "(as HOV lanes usually are); right = the AV lane is the rightmost, so SUMO's rule against overtaking on "
        "the right never holds its vehicles back beside a slow ramp vehicle",
        choices=("left", "right"), neutral=True,
    )  # fmt: skip

    def __post_init__(self) -> None:
        super().__post_init__()
        if -self.hold_x >= self.upstream_length:
            raise ConfigError(
                f"geometry.hold_x: {self.hold_x} m lies further upstream than the mainline "
                f"(upstream_length {self.upstream_length} m); must be > -{self.upstream_length}"
            )


@dataclass(frozen=True)
class Demand(Validated):
    """Mainline platoon demand (Eqs. 17-18) and the ramp queue."""

    SECTION = "demand"
    l_plat: float = param(5.0, "L_plat, platoon-separation factor (Eq. 18)", "", lo=1.0, hi=100.0)
    n_plat: int = param(6, "N_plat, largest number of gaps in a platoon (Eq. 17)", "", lo=2, hi=100)
    ramp_veh_per_h: float = param(0.0, "ramp demand; 0 = unlimited queue at x_g", "veh/h", lo=0.0, hi=10000.0)
    background_veh_per_h: float = param(
        0.0, "background traffic on the general lanes (all lanes together)", "veh/h", lo=0.0, hi=20000.0
    )
    refill: str = param(
        "gate",
        "when the next ramp vehicle is placed at x_g: gate = at the step its predecessor's merge is ordered (it "
        "stands there when the merge happens); merged = once the merge is seen (one step later; decision 10)",
        choices=("gate", "merged"),
    )


@dataclass(frozen=True)
class RunSettings(Validated):
    """How one simulation is run."""

    SECTION = "run"
    duration: float = param(1500.0, "T_max, simulated time", "s", lo=0.0, lo_open=True, hi=1e7)
    seed: int = param(1, "seed for the demand generator and SUMO's --seed", "", lo=0, hi=2**31 - 1)
    step_length: float = param(0.1, "SUMO step length", "s", lo=0.001, hi=1.0)
    decision_interval: float = param(
        0.1, "interval of release and merge decisions (the paper: 0.1 s)", "s", lo=0.001, hi=10.0
    )
    backend: str = param("libsumo", "SUMO interface", choices=("libsumo", "traci"))
    integration: str = param(
        "second_order", "the ACC loop's time integration: second_order = Eq. (1) held at the step's midpoint, Eq. (2) "
        "exact (docs/MODEL.md); first_order = Eq. (1) at the step's start, v advanced by the end-of-step "
        "acceleration, in the AV-lane ACC loop only (the ramp approach and the safety check stay exact; ablation)",
        choices=("second_order", "first_order"), neutral=True,
    )  # fmt: skip

    def __post_init__(self) -> None:
        super().__post_init__()
        ratio = self.decision_interval / self.step_length
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ConfigError(
                f"run.decision_interval: {self.decision_interval} s must be a whole multiple "
                f"of run.step_length ({self.step_length} s)"
            )


SECTIONS: dict[str, type[Validated]] = {
    "model": ModelParams,
    "geometry": Geometry,
    "demand": Demand,
    "run": RunSettings,
    "comms": Comms,
    "sensing": Sensing,
}


@dataclass(frozen=True)
class Scenario:
    """A complete, validated scenario."""

    model: ModelParams = field(default_factory=ModelParams)
    geometry: Geometry = field(default_factory=Geometry)
    demand: Demand = field(default_factory=Demand)
    run: RunSettings = field(default_factory=RunSettings)
    comms: Comms = field(default_factory=Comms)
    sensing: Sensing = field(default_factory=Sensing)

    def __post_init__(self) -> None:
        for key, delay in (("comms.delay", self.comms.delay), ("sensing.sensor_delay", self.sensing.sensor_delay)):
            ratio = delay / self.run.step_length
            if abs(ratio - round(ratio)) > 1e-9:
                raise ConfigError(
                    f"{key}: {delay} s must be a whole multiple of run.step_length ({self.run.step_length} s)"
                )
        if not self.sensing.exact and not self.comms.ideal and self.comms.scope != "merge":
            raise ConfigError(
                f"sensing: Eq. (1) reads its leader over the channel with comms.scope {self.comms.scope!r}, "
                "not on board; on-board sensing needs comms.scope 'merge' (or an ideal channel)"
            )
        m, g = self.model, self.geometry
        # the release rule (Eqs. 8-11) must see b where T_b exceeds T_m + D/v + h + T_v
        from sumo_hov.model.release import hold_time  # Eq. (10c); here, so the CLI starts without numpy

        t_m = hold_time(g.hold_x, m)
        needed = m.v_max * (t_m + m.h + m.t_v) + m.D
        if g.upstream_length < needed:
            raise ConfigError(
                f"geometry.upstream_length: {g.upstream_length:g} m is too short for the release rule at "
                f"v_max {m.v_max:g} m/s, T_v {m.t_v:g} s (must be >= {math.ceil(needed)} m)"
            )

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """The resolved scenario as nested plain data (for JSON and TOML provenance)."""
        return {name: dataclasses.asdict(getattr(self, name)) for name in SECTIONS}

    def identity(self) -> dict[str, dict[str, Any]]:
        """:meth:`to_dict` without the neutral keys at their defaults (what a run id hashes)."""
        out = {}
        for name in SECTIONS:
            part = getattr(self, name)
            table = {f.name: getattr(part, f.name) for f in dataclasses.fields(part)
                     if not (f.metadata["neutral"] and getattr(part, f.name) == f.default)}  # fmt: skip
            if name == "comms" and not part.ideal:
                table.update({key: getattr(part, key) for key in part.IDENTIFIED})
            if table:
                out[name] = table
        return out

    def flat(self) -> dict[str, Any]:
        """All keys as ``section.key`` -> value."""
        return {f"{s}.{k}": v for s, table in self.to_dict().items() for k, v in table.items()}

    def with_values(self, values: dict[str, Any]) -> Scenario:
        """A copy with ``{"t_v": 2.5, "run.seed": 3, ...}`` applied (keys resolved)."""
        tables = self.to_dict()
        for key, value in values.items():
            section, name = resolve_key(key)
            tables[section][name] = value
        return _build(tables)


def neutral_defaults() -> dict[str, Any]:
    """Qualified key -> default of every neutral key (see :func:`param`)."""
    return {f"{section}.{f.name}": f.default for section, cls in SECTIONS.items() for f in dataclasses.fields(cls)
            if f.metadata["neutral"]}  # fmt: skip


def key_index() -> dict[str, list[str]]:
    """Bare key -> the sections that define it."""
    index: dict[str, list[str]] = {}
    for section, cls in SECTIONS.items():
        for f in dataclasses.fields(cls):
            index.setdefault(f.name, []).append(section)
    return index


def resolve_key(key: str) -> tuple[str, str]:
    """Resolve ``t_v`` or ``model.t_v`` to ``("model", "t_v")``; raise ConfigError if unknown."""
    if "." in key:
        section, _, name = key.partition(".")
        cls = SECTIONS.get(section)
        if cls is None or name not in {f.name for f in dataclasses.fields(cls)}:
            raise ConfigError(f"{key}: unknown key")
        return section, name
    sections = key_index().get(key)
    if not sections:
        raise ConfigError(f"{key}: unknown key")
    if len(sections) > 1:
        raise ConfigError(f"{key}: ambiguous key, write one of " + ", ".join(f"{s}.{key}" for s in sections))
    return sections[0], key


def _build(tables: dict[str, dict[str, Any]]) -> Scenario:
    parts = {}
    for section, cls in SECTIONS.items():
        known = {f.name for f in dataclasses.fields(cls)}
        values = tables.get(section, {})
        for name in values:
            if name not in known:
                raise ConfigError(f"{section}.{name}: unknown key")
        parts[section] = cls(**values)
    return Scenario(**parts)


def scenario_from_mapping(data: dict[str, Any]) -> Scenario:
    """Build a Scenario from parsed TOML: tables and/or bare top-level keys."""
    tables: dict[str, dict[str, Any]] = {name: {} for name in SECTIONS}
    for key, value in data.items():
        if key in SECTIONS:
            if not isinstance(value, dict):
                raise ConfigError(f"{key}: expected a table [{key}], got {show_value(value)}")
            for name, item in value.items():
                section, resolved = resolve_key(f"{key}.{name}")
                if resolved in tables[section]:
                    raise ConfigError(f"{section}.{resolved}: given twice")
                tables[section][resolved] = item
        elif isinstance(value, dict):
            raise ConfigError(f"[{key}]: unknown table (known: {', '.join(SECTIONS)})")
        else:
            section, name = resolve_key(key)
            if name in tables[section]:
                raise ConfigError(f"{section}.{name}: given twice")
            tables[section][name] = value
    return _build(tables)


def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a scenario TOML file; errors name the file and the key."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
        if not data:
            raise ConfigError("the file defines no keys (run without a file for the defaults)")
        return scenario_from_mapping(data)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: invalid TOML: {err}") from None
    except ConfigError as err:
        raise ConfigError(f"{path}: {err}") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a directory, not a scenario file") from None
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"{path}: cannot read: {err}") from None
    except ValueError as err:  # a path with a NUL byte (open refuses it before any OSError)
        raise ConfigError(f"{str(path)!r}: cannot read: {err}") from None


def parse_assignment(text: str) -> tuple[str, Any]:
    """Parse ``key=value`` from ``--set``; the value is read as a TOML value."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ConfigError(f"--set {show_value(text)}: expected key=value")
    resolve_key(key)
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()  # a bare word such as traci
    return key, value


def key_docs() -> str:
    """Markdown table of every scenario key: section, name, default, unit, range, meaning."""
    rows = ["| key | default | unit | allowed | meaning |", "|---|---|---|---|---|"]
    for section, cls in SECTIONS.items():
        for f in dataclasses.fields(cls):
            m = f.metadata
            rows.append(f"| `{section}.{f.name}` | `{f.default!r}` | {m['unit']} | {describe_range(m)} | {m['doc']} |")
    return "\n".join(rows) + "\n"


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return repr(value)


def to_toml(scenario: Scenario) -> str:
    """The resolved scenario as TOML text that :func:`load_scenario` reads back identically."""
    out = []
    for section, table in scenario.to_dict().items():
        out.append(f"[{section}]")
        out += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
        out.append("")
    return "\n".join(out)


def flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """TOML's dotted keys (``model.t_v = ...``) as the qualified keys they spell."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, f"{name}."))
        else:
            out[name] = value
    return out
