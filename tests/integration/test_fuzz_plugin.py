"""No path to a traceback from malformed plugin input (issue #13): Hypothesis generates the
arguments of ``attach`` (lane lists, site specs, parameters, types, intervals: real IDs mixed
with wrong ones, non-finite and out-of-range numbers, wrong types) and the input of
``sumo-hov sites`` (network files of random bytes or broken XML, random lanes and options).
``attach`` returns a controller or raises SiteError / ConfigError naming what is wrong, never
another exception; ``sites`` exits 0 or 2 with one line on stderr."""

from __future__ import annotations

import contextlib
import math
import warnings

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from sumo_hov.cli import app as cli
from sumo_hov.model.params import ConfigError, ModelParams
from sumo_hov.plugin import SiteError, SiteSpec, attach
from sumo_hov.scenario import corridors
from sumo_hov.scenario.corridors import CorridorSpec

pytestmark = pytest.mark.sumo

SPEC = CorridorSpec()
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def corridor(tmp_path_factory):
    folder = tmp_path_factory.mktemp("corridor")
    corridors.build(folder, SPEC)
    corridors.write_routes(folder, SPEC, 60.0)
    return folder


@pytest.fixture(scope="module")
def api(corridor):
    import libsumo

    libsumo.start(["sumo", *corridors.sumo_args(corridor, 60.0)])
    yield libsumo
    with contextlib.suppress(Exception):
        libsumo.close()


LANES = corridors.lane_ids(SPEC)
REAL_LANES = sorted({*LANES["av_lanes"], *(lane for spec in corridors.site_specs(SPEC) for lane in spec.ramp_lanes)})
numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**6), 10**6),
    st.sampled_from([0.0, -1.0, 1e-9, 150.0, -150.0, 1e12]),
)
anything = st.one_of(numbers, st.text(max_size=8), st.none(), st.booleans(), st.lists(st.text(max_size=4), max_size=2))
lane_ids = st.one_of(st.sampled_from(REAL_LANES), st.text(max_size=12))
lane_lists = st.one_of(st.lists(lane_ids, max_size=4), st.just(list(LANES["av_lanes"])), anything)


@st.composite
def site_specs(draw):
    """A real site spec of the corridor, some fields replaced by wrong values."""
    real = corridors.site_specs(SPEC)[0]
    fields = {
        "name": real.name,
        "ramp_lanes": list(real.ramp_lanes),
        "accel_lanes": list(real.accel_lanes),
        "merge_start": real.merge_start,
        "merge_length": real.merge_length,
        "hold": real.hold,
        "hold_x": real.hold_x,
        "ramp_types": tuple(real.ramp_types),
    }
    wrong = {
        "name": st.one_of(st.text(max_size=6), anything),
        "ramp_lanes": lane_lists,
        "accel_lanes": lane_lists,
        "merge_start": st.one_of(st.tuples(lane_ids, numbers), anything),
        "merge_length": st.one_of(numbers, anything),
        "hold": st.one_of(st.none(), st.tuples(lane_ids, numbers), anything),
        "hold_x": st.one_of(st.none(), numbers, anything),
        "ramp_types": st.one_of(st.lists(st.sampled_from(["ramp_av", "cav", "car", ""]), max_size=3), anything),
    }
    for key in draw(st.lists(st.sampled_from(list(wrong)), max_size=2, unique=True)):
        fields[key] = draw(wrong[key])
    return SiteSpec(**fields)


@st.composite
def attach_arguments(draw):
    kwargs = {}
    if not draw(st.integers(0, 3)):
        key = draw(st.sampled_from(["t_v", "v_max", "h", "tau", "d_max", "a_max", "alpha"]))
        kwargs["params"] = {key: draw(numbers)}
    if not draw(st.integers(0, 3)):
        kwargs["av_types"] = draw(st.one_of(st.lists(st.sampled_from(["cav", "ramp_av", "car", "x"]), max_size=3),
                                            anything))  # fmt: skip
    for key in ("decision_interval", "handback_distance"):
        if not draw(st.integers(0, 3)):
            kwargs[key] = draw(numbers)
    return kwargs


def _expect_clean(call):
    """The call returns, or raises SiteError/ConfigError with a message that names something."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return call()
    except (SiteError, ConfigError) as err:
        assert str(err).strip() and "\n" not in str(err).strip() and len(str(err)) < 600
        return None


@SETTINGS
@given(
    av_lanes=st.one_of(st.just(list(LANES["av_lanes"])), lane_lists),
    sites=st.lists(site_specs(), min_size=1, max_size=1),
    kwargs=attach_arguments(),
)
def test_attach_with_any_arguments_returns_a_controller_or_raises_a_clean_error(api, av_lanes, sites, kwargs):
    def call():
        params = kwargs.pop("params", None)
        params = ModelParams(**params) if params is not None else None  # ConfigError for a bad value
        return attach(api, av_lanes, sites, params=params, **{"av_types": ("cav",), **kwargs})

    ctrl = _expect_clean(call)
    event("attached" if ctrl is not None else "refused")
    if ctrl is not None:  # what was accepted is sane
        assert ctrl.sites and all(math.isfinite(s.site.merge_length) and s.site.merge_length > 0 for s in ctrl.sites)
        assert ctrl.timing.every >= 1 and ctrl.timing.every * ctrl.timing.dt == pytest.approx(
            kwargs.get("decision_interval", 0.1)
        )


def test_attach_with_the_real_arguments_works(api):
    """The generator's starting point is valid (so the property above is not vacuous)."""
    ctrl = attach(api, LANES["av_lanes"], corridors.site_specs(SPEC), av_types=("cav",))
    assert [s.site.name for s in ctrl.sites] == [spec.name for spec in corridors.site_specs(SPEC)]


@pytest.mark.parametrize("interval", [1.797693134862316e307, 1e308])
def test_a_decision_interval_that_overflows_in_steps_is_a_clean_error(api, interval):
    """Found by the property above: a finite interval whose number of steps is infinite."""
    with pytest.raises(SiteError, match="decision_interval: .* too large"):
        attach(api, LANES["av_lanes"], corridors.site_specs(SPEC), av_types=("cav",), decision_interval=interval)


net_texts = st.one_of(
    st.binary(max_size=300).map(lambda b: b.decode("latin-1")),
    st.sampled_from(
        [
            "",
            "<net>",
            "<net></net>",
            "<net><edge id='e'><lane id='e_0' length='x'/></edge></net>",
            "<?xml version='1.0'?><net version='1.20'><edge id='a'/></net>",
            "<html/>",
        ]
    ),  # fmt: skip
)


@SETTINGS
@given(
    text=st.one_of(st.none(), net_texts),
    av_lanes=st.lists(st.one_of(st.sampled_from(REAL_LANES), st.text(min_size=1, max_size=8)), min_size=1, max_size=3),
    hold_x=st.one_of(st.none(), st.floats(allow_nan=True, allow_infinity=True)),
    ramp_types=st.one_of(st.none(), st.lists(st.text(min_size=1, max_size=5), min_size=1, max_size=2)),
)
def test_sites_on_any_network_and_options_exits_0_or_2_with_one_line(
    corridor, tmp_path_factory, capsys, text, av_lanes, hold_x, ramp_types
):
    net = corridor / corridors.NET_FILE if text is None else tmp_path_factory.mktemp("net") / "x.net.xml"
    if text is not None:
        net.write_text(text, encoding="utf-8", errors="surrogateescape")
    argv = ["sites", str(net), "--av-lanes", *(lane.lstrip("-") or "x" for lane in av_lanes)]
    if hold_x is not None:
        argv += [f"--hold-x={hold_x!r}"]
    if ramp_types is not None:
        argv += ["--ramp-types", *(t.lstrip("-") or "t" for t in ramp_types)]
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse: a value it cannot parse
        code = exc.code
    err = capsys.readouterr().err
    assert code in (0, 2), err
    if code == 2:
        assert "Traceback" not in err and err.strip()
        if err.startswith("sumo-hov: error:"):
            assert len(err.strip().splitlines()) == 1 and len(err) < 600
