"""sumo-hov: Davis's optimal merging into a dedicated AV lane, run in SUMO."""

__version__ = "0.1.0"
