"""netconvert, SUMO's network builder: plain XML (nodes, edges, connections) -> ``.net.xml``.

The one runner of the package: the generated scenario's network
(:mod:`sumo_hov.scenario.network`) and the test corridors (:mod:`sumo_hov.scenario.corridors`)
are both built here, and differ only in their files, their header comment and whether the
junctions get internal lanes.

A network is a pure function of its inputs, so each one built is kept in a cache folder
(:func:`cache_folder`) under the digest of the netconvert binary, the options, the header and
the bytes of the input files; the same inputs again are copied from there instead of being
built (docs/PERFORMANCE.md measures what that saves). ``SUMO_HOV_NET_CACHE=off`` builds every
time.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import subprocess
from collections.abc import Sequence
from pathlib import Path

from sumo_hov.files import exit_status

__all__ = [
    "CACHE_ENV",
    "NetconvertError",
    "cache_folder",
    "netconvert",
    "plain_element",
    "run_netconvert",
    "write_plain_files",
]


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
    ``net_file``, whose header comment becomes ``header``; return the net's path. A network
    built before from the same inputs comes from the cache (the module's docstring).

    Raises:
        NetconvertError: netconvert could not be started, failed, or wrote no network.
    """
    folder, binary = Path(folder), _netconvert_binary()
    net, key = folder / net_file, _cache_key(folder, binary, options, header)
    cached = _cached(key)
    if cached is not None:
        net.write_text(cached, encoding="utf-8")
        return net
    cmd = [binary, *options, "--output-file", net_file, "--no-warnings", "true"]
    try:
        proc = subprocess.run(cmd, cwd=folder, capture_output=True, text=True, check=False)
    except OSError as err:
        raise NetconvertError(f"netconvert could not be started: {err}") from err
    if proc.returncode != 0 or not net.exists():
        raise NetconvertError(f"netconvert failed ({exit_status(proc.returncode)}): {proc.stderr.strip()}")
    text = _HEADER.sub(header + "\n", net.read_text(encoding="utf-8"), count=1)
    net.write_text(text, encoding="utf-8")
    _store(key, text)
    return net


CACHE_ENV = "SUMO_HOV_NET_CACHE"
"""The environment variable naming the network cache's folder; ``off`` turns the cache off."""


def cache_folder() -> Path | None:
    """Where built networks are kept: ``$SUMO_HOV_NET_CACHE``, else ``$XDG_CACHE_HOME/sumo-hov/networks``
    (``~/.cache`` without it); None when the variable is ``off``."""
    value = os.environ.get(CACHE_ENV, "")
    if value == "off":
        return None
    if value:
        return Path(value)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "sumo-hov" / "networks"


def _cache_key(folder: Path, binary: str, options: Sequence[str], header: str) -> str | None:
    """The digest of everything the network is a function of: the netconvert binary (path, size,
    mtime), the options, the header and the bytes of every option that names a file in ``folder``.
    None (no caching) when the binary cannot be read or an option asks for a further output."""
    if any(opt.startswith("--") and "output" in opt for opt in options):
        return None
    digest = hashlib.sha256()
    try:
        stat = os.stat(binary)
    except OSError:
        return None
    for part in (binary, str(stat.st_size), str(stat.st_mtime_ns), header, *options):
        digest.update(part.encode() + b"\0")
    for opt in options:
        path = folder / opt
        if path.is_file():
            digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


def _cached(key: str | None) -> str | None:
    """The network built before with this key, if the cache holds a whole one."""
    where = cache_folder()
    if key is None or where is None:
        return None
    try:
        text = (where / f"{key}.net.xml").read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None
    return text if text.rstrip().endswith("</net>") else None


def _store(key: str | None, text: str) -> None:
    """Keep a built network (atomically: a reader sees a whole file or none); a cache that
    cannot be written is skipped, never an error of the build."""
    where = cache_folder()
    if key is None or where is None:
        return
    tmp = where / f".{key}.{os.getpid()}.tmp"
    try:
        where.mkdir(parents=True, exist_ok=True)
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, where / f"{key}.net.xml")
    except OSError:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
