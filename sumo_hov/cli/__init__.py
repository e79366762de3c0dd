"""The ``sumo-hov`` command line: one module per command, the parser and dispatch in app.py."""

from sumo_hov.cli.app import COMMANDS, main

__all__ = ["COMMANDS", "main"]
