"""netconvert, SUMO's network builder: plain XML (nodes, edges, connections) -> ``.net.xml``.

The one runner of the package: the generated scenario's network
(:mod:`sumo_hov.scenario.network`) and the test corridors (:mod:`sumo_hov.scenario.corridors`)
are both built here, and differ only in their files, their header comment and whether the
junctions get internal lanes.
"""

from __future__ import annotations

import re
import subprocess
from collections.abc import Sequence
from pathlib import Path

from sumo_hov.files import exit_status

__all__ = ["NetconvertError", "netconvert", "plain_element", "run_netconvert", "write_plain_files"]


class NetconvertError(RuntimeError):
    """netconvert failed; the message carries its stderr."""


def plain_element(tag: str, rows: Sequence[str]) -> str:
    """A plain-XML root element ``<tag>`` holding ``rows`` (each indented by the caller), one a line."""
    return f"<{tag}>\n" + "\n".join(rows) + f"\n</{tag}>\n"


def write_plain_files(folder: Path, names: Sequence[str], elements: Sequence[str]) -> list[Path]:
    """Write each root element (nodes, edges, connections) as an XML file ``folder/name``."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, element in zip(names, elements, strict=True):
        path = folder / name
        path.write_text('<?xml version="1.0" encoding="UTF-8"?>\n' + element, encoding="utf-8")
        paths.append(path)
    return paths


def _netconvert_binary() -> str:
    import sumolib

    return sumolib.checkBinary("netconvert")


_HEADER = re.compile(r"<!-- generated on .*?-->\n", re.DOTALL)
"""netconvert's own header comment: its date and absolute paths would make every build differ."""


def run_netconvert(folder: Path, plain_files: Sequence[str], net_file: str, header: str, internal_links: bool) -> Path:
    """Run netconvert in ``folder`` on its plain files (nodes, edges, connections); return the net's path.

    netconvert's header comment is replaced by ``header`` (a whole ``<!-- ... -->`` comment), so
    that building the same files twice gives byte-identical networks. ``internal_links``: the
    junctions get internal lanes (without them a vehicle's x along a route is its lane position
    plus its edge's offset, exactly).

    Raises:
        NetconvertError: netconvert could not be started, failed, or wrote no network.
    """
    nod, edg, con = plain_files
    inputs = ["--node-files", nod, "--edge-files", edg, "--connection-files", con]
    options = [
        *([] if internal_links else ["--no-internal-links", "true"]), "--no-turnarounds", "true",
        "--offset.disable-normalization", "true", "--geometry.remove", "false",
    ]  # fmt: skip
    return netconvert(folder, inputs + options, net_file, header)


def netconvert(folder: Path, options: Sequence[str], net_file: str, header: str) -> Path:
    """Run netconvert in ``folder`` with ``options`` (inputs included, warnings off) writing
    ``net_file``, whose header comment becomes ``header``; return the net's path.

    Raises:
        NetconvertError: netconvert could not be started, failed, or wrote no network.
    """
    cmd = [_netconvert_binary(), *options, "--output-file", net_file, "--no-warnings", "true"]
    try:
        proc = subprocess.run(cmd, cwd=folder, capture_output=True, text=True, check=False)
    except OSError as err:
        raise NetconvertError(f"netconvert could not be started: {err}") from err
    net = folder / net_file
    if proc.returncode != 0 or not net.exists():
        raise NetconvertError(f"netconvert failed ({exit_status(proc.returncode)}): {proc.stderr.strip()}")
    text = net.read_text(encoding="utf-8")
    net.write_text(_HEADER.sub(header + "\n", text, count=1), encoding="utf-8")
    return net
