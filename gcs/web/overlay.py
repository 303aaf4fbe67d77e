"""A camera frame as the console shows it: the detection drawn on, the image grid the policy
sees, the track state and whether the autonomy is using this camera; then JPEG.

Runs on the console's own worker thread (OpenCV releases the GIL), never on a tick.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from vision.detect import draw_detection

__all__ = ["OverlayInfo", "render_jpeg"]

_GRID = (200, 200, 200)
_GOAL = (0, 200, 255)
_IN_USE = (0, 220, 0)
_STANDBY = (160, 160, 160)


@dataclass(frozen=True)
class OverlayInfo:
    camera: str
    in_use: bool  # the autonomy takes its frames from this camera now
    looked: bool  # the vision looked at this frame (else: a frame from a camera on standby)
    grid_n: int
    cell: int | None  # the image-grid cell of the pad (1..n*n, row-major), None: not seen
    phase: str


def render_jpeg(image: Any, detection: Any, info: OverlayInfo, quality: int = 75) -> bytes:
    """The annotated frame as JPEG bytes (``image`` is not modified)."""
    out = draw_detection(image, detection) if info.looked else np.array(image, copy=True)
    h, w = out.shape[:2]
    n = max(1, info.grid_n)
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
    state = "tracking the pad" if detection is not None else "searching"
    if not info.looked:
        state = "not searched"
    use = "IN USE" if info.in_use else "standby"
    label = f"{info.camera} {use} | {state} | {info.phase}"
    colour = _IN_USE if info.in_use else _STANDBY
    font = cv2.FONT_HERSHEY_SIMPLEX
    scale = min(1.0, w / 900)  # about the same share of any frame, shrunk until it fits
    while scale > 0.25 and cv2.getTextSize(label, font, scale, 1)[0][0] > w - 8:
        scale *= 0.9
    bar = round(44 * scale)
    cv2.rectangle(out, (0, h - bar), (w - 1, h - 1), (0, 0, 0), -1)
    cv2.putText(out, label, (4, h - bar // 3), font, scale, colour, 1, cv2.LINE_AA)
    ok, data = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError("JPEG encoding failed")
    return bytes(data.tobytes())
