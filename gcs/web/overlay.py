"""A camera frame as the console shows it: the detection, the image grid the policy sees
with its zones shaded (goal, safe, danger: ``control.grid.zone_of`` for this camera, the
very cells the autonomy rewards), the track state and whether the autonomy is using this
camera.

Two forms of the same picture: :func:`overlay_json`, what the page draws over the camera's
own JPEG (the live streams: no drawing or encoding in the daemon), and :func:`render_jpeg`,
the frame with all of it drawn on, as JPEG (a snapshot, on the console's own worker thread:
OpenCV releases the GIL, never on a tick).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from control.grid import GridConfig, Zone, zone_of
from control.signals import CameraName
from vision.detect import bgr_copy, draw_detection

__all__ = [
    "ZONE_COLOURS",
    "OverlayInfo",
    "encode_jpeg",
    "overlay_json",
    "render_jpeg",
    "zone_layer",
]

_GRID = (200, 200, 200)
_GOAL = (0, 200, 255)
_IN_USE = (0, 220, 0)
_STANDBY = (160, 160, 160)
# BGR tints of the policy's zones (none is pure red: the pad's centre is the red cross)
ZONE_COLOURS: dict[Zone, tuple[int, int, int]] = {
    Zone.GOAL: (60, 210, 60),  # green
    Zone.SAFE: (220, 140, 40),  # blue
    Zone.DANGER: (200, 40, 200),  # magenta
}
_ZONE_ALPHA = 0.22


@dataclass(frozen=True)
class OverlayInfo:
    camera: str
    in_use: bool  # the autonomy takes its frames from this camera now
    looked: bool  # the vision looked at this frame (else: a frame from a camera on standby)
    grid: GridConfig  # the autonomy's grid (its n and each camera's goal cells)
    cell: int | None  # the image-grid cell of the pad (1..n*n, row-major), None: not seen
    phase: str

    def label(self, detection: Any) -> str:
        """The bar under the frame: camera, in use or not, track state, phase."""
        state = "tracking the pad" if detection is not None else "searching"
        if not self.looked:
            state = "not searched"
        use = "IN USE" if self.in_use else "standby"
        if self.phase == "connecting":  # no autonomy yet: no camera is in use
            use = "no vehicle yet"
        return f"{self.camera} {use} | {state} | {self.phase}"


def overlay_json(detection: Any, info: OverlayInfo, width: int, height: int) -> dict[str, object]:
    """What the page draws over a ``width`` x ``height`` frame (pixel coordinates of that
    frame): the pad (outline, fiducials, centre, ids, confidence, distance) when the vision
    found it, the grid's zones (``zones``: one letter a cell, row-major: g goal, s safe, d
    danger) and the pad's cell when it looked, and the bar's label."""
    pad: dict[str, object] | None = None
    if detection is not None:
        pose = detection.pose
        pad = {
            "corners": [[round(x, 1), round(y, 1)] for x, y in detection.corners_px],
            "centre": [round(detection.center_px[0], 1), round(detection.center_px[1], 1)],
            "fiducials": [
                [[round(float(x), 1), round(float(y), 1)] for x, y in f.corners]
                for f in detection.fiducials
            ],
            "ids": [int(i) for i in detection.ids],
            "confidence": round(float(detection.confidence), 3),
            "distance_m": None if pose is None else round(float(pose.distance_m), 3),
        }
    return {
        "camera": info.camera,
        "width": width,
        "height": height,
        "in_use": info.in_use,
        "looked": info.looked,
        "phase": info.phase,
        "grid": info.grid.n,
        "zones": zone_letters(info.grid, CameraName(info.camera)) if info.looked else None,
        "cell": info.cell if info.looked else None,
        "pad": pad if info.looked else None,
        "label": info.label(detection),
    }


@functools.lru_cache(maxsize=8)
def zone_letters(grid: GridConfig, camera: CameraName) -> str:
    """Each cell's zone for ``camera``, row-major, one letter a cell (g, s, d)."""
    return "".join(zone_of(grid, camera, c).name[0].lower() for c in range(1, grid.n_cells + 1))


def render_jpeg(image: Any, detection: Any, info: OverlayInfo, quality: int = 75) -> bytes:
    """The annotated frame as JPEG bytes (``image`` is not modified)."""
    if info.looked:
        bgr = bgr_copy(image)
        layer = zone_layer(info.grid, CameraName(info.camera), *bgr.shape[:2])
        shaded = np.asarray(
            cv2.addWeighted(bgr, 1.0 - _ZONE_ALPHA, layer, _ZONE_ALPHA, 0.0), np.uint8
        )
        out = draw_detection(shaded, detection)  # the pad drawn over the zones, untinted
    else:
        out = np.array(image, copy=True)
    h, w = out.shape[:2]
    n = info.grid.n
    if info.looked:
        for i in range(1, n):
            x, y = round(i * w / n), round(i * h / n)
            cv2.line(out, (x, 0), (x, h - 1), _GRID, 1, cv2.LINE_AA)
            cv2.line(out, (0, y), (w - 1, y), _GRID, 1, cv2.LINE_AA)
        if info.cell is not None and 1 <= info.cell <= n * n:
            row, col = divmod(info.cell - 1, n)  # cells are 1..n*n, row-major
            top_left = (round(col * w / n), round(row * h / n))
            bottom_right = (round((col + 1) * w / n) - 1, round((row + 1) * h / n) - 1)
            cv2.rectangle(out, top_left, bottom_right, _GOAL, 2)
    font = cv2.FONT_HERSHEY_SIMPLEX
    scale = min(1.0, w / 900)  # about the same share of any frame, shrunk until it fits
    if info.looked:
        _legend(out, font, max(0.3, scale * 0.8), round(44 * scale))
    label = info.label(detection)
    colour = _IN_USE if info.in_use else _STANDBY
    while scale > 0.25 and cv2.getTextSize(label, font, scale, 1)[0][0] > w - 8:
        scale *= 0.9
    bar = round(44 * scale)
    cv2.rectangle(out, (0, h - bar), (w - 1, h - 1), (0, 0, 0), -1)
    cv2.putText(out, label, (4, h - bar // 3), font, scale, colour, 1, cv2.LINE_AA)
    return encode_jpeg(out, quality)


def encode_jpeg(image: Any, quality: int = 75) -> bytes:
    """``image`` (H x W x 3 BGR) as JPEG bytes, nothing drawn."""
    ok, data = cv2.imencode(".jpg", np.asarray(image), [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError("JPEG encoding failed")
    return bytes(data.tobytes())


@functools.lru_cache(maxsize=8)
def zone_layer(grid: GridConfig, camera: CameraName, h: int, w: int) -> Any:
    """An H x W BGR image, each grid cell filled with its zone's colour for ``camera``
    (read-only: shared by every frame of that size)."""
    layer = np.zeros((h, w, 3), np.uint8)
    n = grid.n
    for cell in range(1, grid.n_cells + 1):
        row, col = divmod(cell - 1, n)
        y0, y1 = round(row * h / n), round((row + 1) * h / n)
        x0, x1 = round(col * w / n), round((col + 1) * w / n)
        layer[y0:y1, x0:x1] = ZONE_COLOURS[zone_of(grid, camera, cell)]
    layer.flags.writeable = False
    return layer


def _legend(out: Any, font: int, scale: float, bar: int) -> None:
    """The zones' swatches and names, bottom right, just above the label bar."""
    h, w = out.shape[:2]
    size = max(6, round(14 * scale / 0.8))
    x, y = w - 4, h - bar - 4
    for zone in reversed(ZONE_COLOURS):
        name = zone.name.lower()
        tw = cv2.getTextSize(name, font, scale, 1)[0][0]
        x -= tw
        cv2.rectangle(out, (x - 2, y - size - 1), (x + tw + 1, y + 2), (0, 0, 0), -1)
        cv2.putText(out, name, (x, y), font, scale, (235, 235, 235), 1, cv2.LINE_AA)
        x -= size + 3
        cv2.rectangle(out, (x - 1, y - size - 1), (x + size + 1, y + 2), (0, 0, 0), -1)
        cv2.rectangle(out, (x, y - size), (x + size, y + 1), ZONE_COLOURS[zone], -1)
        x -= 8
