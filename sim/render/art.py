"""The marker art on the landing box, and the one line that chooses it.

Every face texture of the box comes from the art module imported here as ``_art``; it must
provide ``helipad_layout(size_m, wall_height_fraction) -> PadLayout`` and
``render_face(layout, face, px_per_m) -> greyscale art`` as :mod:`vision.marker` does.
Switching the art is a change of that import.

The layout gives each face's art and its fiducials' places on the face. :func:`box_layout`
then hangs the walls where a box's sides are: centred on the box's side faces, below the
top (pad-frame z from ``-height`` to 0), whatever the art module's own wall placement. The
world, its ground truth and a detector given ``World.layout`` thus agree on every fiducial.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from vision import marker as _art  # the marker art in use: the one-line switch
from vision.marker import PadLayout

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


def wall_centre_pad_m(
    normal: NDArray[np.float64], box_size_m: tuple[float, float], height_m: float
) -> NDArray[np.float64]:
    """Centre (pad frame) of the box side with this outward normal; the box's (x, y) size."""
    half_depth = box_size_m[0] / 2 if abs(normal[0]) > 0.5 else box_size_m[1] / 2
    return np.asarray(normal * half_depth - np.array([0.0, 0.0, height_m / 2]))


def box_layout(pad_size_m: float, box_size_m: tuple[float, float], height_m: float) -> PadLayout:
    """The marker layout of a pad ``pad_size_m`` wide on a box of pad-frame (x, y) size
    ``box_size_m`` and ``height_m`` tall, its wall markers centred on the box's sides."""
    fraction = min(1.0, max(0.1, height_m / pad_size_m))
    layout = _art.helipad_layout(pad_size_m, fraction)
    faces, moved = [], {}
    for face in layout.faces:
        if face.name in WALLS:
            normal = np.cross(np.array(face.right), np.array(face.up))
            centre = wall_centre_pad_m(normal, box_size_m, height_m)
            moved[face.name] = centre - np.array(face.centre_m)
            face = replace(face, centre_m=_vec(centre))
        faces.append(face)
    fiducials = [
        replace(f, centre_m=_vec(np.array(f.centre_m) + moved[f.face])) if f.face in moved else f
        for f in layout.fiducials
    ]
    return replace(layout, faces=tuple(faces), fiducials=tuple(fiducials))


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


def _vec(v: NDArray[np.float64]) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))
