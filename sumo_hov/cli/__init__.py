"""The ``sumo-hov`` command line."""

from sumo_hov.cli.app import main

__all__ = ["main"]
