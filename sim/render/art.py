"""The marker art on the landing box, and the one line that chooses it.

Every face texture of the box comes from the art module imported here as ``_art``; it must
provide ``helipad_layout(size_m, wall_height_fraction) -> PadLayout`` and
``render_face(layout, face, px_per_m) -> greyscale art`` as :mod:`vision.marker` does.
Switching the art is a change of that import.

The layout gives each face's art and its fiducials' places on the face;
:func:`vision.marker.box_layout` (re-exported here) hangs the walls where a box's sides
are: centred on the box's side faces, below the top (pad-frame z from ``-height`` to 0).
The world, its ground truth and a detector given ``World.layout`` thus agree on every
fiducial.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vision import marker as _art  # the marker art in use: the one-line switch
from vision.marker import PadLayout, box_layout, wall_centre_pad_m

__all__ = [
    "ART_PX_ACROSS_PAD",
    "WALLS",
    "box_layout",
    "face_canvas",
    "marker_ids",
    "wall_centre_pad_m",
]

# Pixels across the pad in the finest texture: a multiple of 360, so every cell edge of the
# art falls on a pixel edge, and fine enough for a camera a few centimetres above the pad.
ART_PX_ACROSS_PAD = 1440
WALLS = ("north", "east", "south", "west")


def marker_ids() -> frozenset[int]:
    """Every fiducial id the art uses (decoys on the floor must avoid them)."""
    return frozenset(f.marker_id for f in _art.helipad_layout().fiducials)


def face_canvas(
    layout: PadLayout,
    face: str,
    size_m: tuple[float, float],
    px_per_m: float,
    background: int = 255,
) -> NDArray[np.uint8]:
    """Greyscale texture of a box face ``size_m`` (width, height) with the face's art centred.

    The art keeps its own size; the rest of the face is ``background``.
    """
    width_px = max(1, round(size_m[0] * px_per_m))
    height_px = max(1, round(size_m[1] * px_per_m))
    canvas = np.full((height_px, width_px), background, dtype=np.uint8)
    art = np.asarray(_art.render_face(layout, face, px_per_m))
    ah, aw = art.shape
    y0, x0 = (height_px - ah) // 2, (width_px - aw) // 2
    sy0, sx0 = max(0, -y0), max(0, -x0)  # art larger than the face: keep its centre
    h, w = min(ah - sy0, height_px), min(aw - sx0, width_px)
    canvas[max(0, y0) : max(0, y0) + h, max(0, x0) : max(0, x0) + w] = art[
        sy0 : sy0 + h, sx0 : sx0 + w
    ]
    return canvas
