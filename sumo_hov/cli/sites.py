"""``sumo-hov sites``: the merge sites of your own network, for sumo_hov.plugin.attach."""

from __future__ import annotations

import argparse
import json

from sumo_hov.cli.av_lane import add_av_lane_options, add_site_options, av_lanes_of
from sumo_hov.cli.options import add_set_option, model_params
from sumo_hov.model.params import ConfigError

HELP = "find the merge sites of a network"
DESCRIPTION = (
    "Find every on-ramp that joins the AV lane of NET through an acceleration lane and print its "
    "resolved geometry (or, with --json, the SiteSpecs for sumo_hov.plugin.attach); --set model keys "
    "(v_max, h, a_max, ...) make its speed warnings those of your run. Exit codes: 0 done, "
    "2 bad input (a missing file, an unknown lane, no sites found, a ramp too short for x_g)."
)


def add_arguments(sites: argparse.ArgumentParser) -> None:
    sites.add_argument("net", help="the network (.net.xml)")
    add_av_lane_options(sites)
    add_site_options(sites)
    add_set_option(sites)
    sites.add_argument("--json", action="store_true", help="print the SiteSpecs as one JSON object")


def execute(args: argparse.Namespace) -> int:
    from sumo_hov.control.geometry import SiteError
    from sumo_hov.sumo.discovery import describe, find_sites, load_net, spec_to_dict

    params = model_params(args.set)  # the warnings' v_max, h, a_max: the run's
    try:
        net = load_net(args.net)
        av_lanes = av_lanes_of(args, net)
        specs = find_sites(net, av_lanes, hold_x=args.hold_x, ramp_types=args.ramp_types)
        if not specs:
            raise SiteError(f"no merge sites on the AV lane {' '.join(av_lanes)} of {args.net}")
        text = describe(specs, net, av_lanes, params)
    except (OSError, SiteError) as err:
        raise ConfigError(str(err)) from None
    if args.json:
        print(json.dumps({"net": str(args.net), "av_lanes": av_lanes,
                          "sites": [spec_to_dict(spec) for spec in specs]}, indent=2))  # fmt: skip
    else:
        print(text, end="")
    return 0
