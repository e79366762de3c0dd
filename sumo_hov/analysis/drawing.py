"""What the figures share: the Agg backend; and, for the pictures of a run, the
speed-coloured vehicle lines and the saving as PNG and SVG.

Importing this module selects matplotlib's Agg backend before pyplot loads (the figures are
files, never windows); every figure module takes ``plt`` from here.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402

SPEED_CMAP = "turbo_r"
"""Speed colours: red slow, blue at v_max."""
PNG_DPI, SVG_RASTER_DPI = 100, 60
"""Resolution of the PNGs, and of the vehicle lines rasterized inside the SVGs (the rest of an
SVG is vector): a run of thousands of vehicles stays a file of a few hundred kB."""


def vehicle_lines(frame: pd.DataFrame, stride: int) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Each vehicle's (t, x, speed), every ``stride``-th sample (the last one kept)."""
    out = {}
    for vid, rows in frame.groupby("vehicle", sort=False):
        t, x, v = rows["time"].to_numpy(), rows["x"].to_numpy(), rows["speed"].to_numpy()
        if stride > 1 and len(t) > 2:
            keep = np.r_[np.arange(0, len(t) - 1, stride), len(t) - 1]
            t, x, v = t[keep], x[keep], v[keep]
        out[vid] = (t, x, v)
    return out


def speed_lines(ax, lines: dict, v_max: float, **style) -> LineCollection | None:
    """Draw :func:`vehicle_lines` into ``ax``, each segment coloured by its speed (0 to
    ``v_max``); the collection, or None where no line has two samples."""
    segments, speeds = [], []
    for t, x, v in lines.values():
        if len(t) < 2:
            continue
        pts = np.column_stack([t, x])
        segments.append(np.stack([pts[:-1], pts[1:]], axis=1))
        speeds.append(v[:-1])
    if not segments:
        return None
    lc = LineCollection(np.concatenate(segments), cmap=SPEED_CMAP, norm=Normalize(0.0, v_max), rasterized=True, **style)
    lc.set_array(np.concatenate(speeds))
    ax.add_collection(lc)
    return lc


def _palette(png: Path) -> None:
    """Store a PNG with a 256-colour palette (Pillow, matplotlib's own dependency): a third
    of the size for the same picture."""
    from PIL import Image

    with Image.open(png) as img:
        small = img.convert("RGB").quantize(colors=256)
    small.save(png, optimize=True)


def save_figure(fig, path: Path) -> list[Path]:
    """Save ``fig`` as ``path`` .png (palette) and .svg, and close it; the two files."""
    out = []
    for ext, dpi in (("png", PNG_DPI), ("svg", SVG_RASTER_DPI)):
        target = path.with_suffix(f".{ext}")
        fig.savefig(target, dpi=dpi)
        out.append(target)
    _palette(out[0])
    plt.close(fig)
    return out
