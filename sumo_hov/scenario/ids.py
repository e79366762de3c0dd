"""The IDs the generated scenario shares between its network, demand and results: vehicle classes,
edges, vTypes, routes and vehicle-ID prefixes."""

from __future__ import annotations

AV_CLASS = "custom1"
"""SUMO vehicle class of the connected AVs (mainline and ramp)."""


GENERAL_CLASSES = "passenger truck bus delivery motorcycle evehicle trailer coach"
"""Road classes admitted on the general-purpose lanes."""


UP, MERGE, DOWN, RAMP = "up", "merge", "down", "ramp"


AV_TYPE = "av"


RAMP_TYPE = "ramp_av"


CAR_TYPE = "car"


MAIN_ROUTE = "main"


RAMP_ROUTE = "ramp"


MAIN_PREFIX = "av."


RAMP_PREFIX = "ramp."
