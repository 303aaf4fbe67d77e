"""Windows onto the marker art: the same pixels as painting each whole square and cutting
the window out, without the whole square's memory (a thin window at a high resolution),
and the detector's art checks built before the first frame."""

from __future__ import annotations

import tracemalloc

import cv2
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from vision import cells, verify
from vision.detect import PadDetector
from vision.marker import _place_on_face, helipad_layout, marker_dictionary, render_window

LAYOUT = helipad_layout(0.8)


def _reference_window(
    face: str, origin: tuple[int, int], size: tuple[int, int], ppm: float
) -> np.ndarray:
    """Every square painted whole (OpenCV's nearest-exact resize), then the window cut."""
    spec = LAYOUT.face(face)
    (u0, v0), (w, h) = origin, size
    art = np.full((h, w), 255, np.uint8)
    for fid in sorted((f for f in LAYOUT.fiducials if f.face == face), key=lambda f: -f.side_m):
        u, v, turns = _place_on_face(spec, fid)
        u, v = u - u0 / ppm, v - v0 / ppm
        bits = np.asarray(
            cv2.aruco.generateImageMarker(marker_dictionary(LAYOUT), fid.marker_id, 6)
        )
        for side, image in ((fid.side_m * 8.0 / 6.0, None), (fid.side_m, np.rot90(bits, turns))):
            x0, x1 = round((u - side / 2) * ppm), round((u + side / 2) * ppm)
            y0, y1 = round((v - side / 2) * ppm), round((v + side / 2) * ppm)
            if x1 <= x0 or y1 <= y0:
                continue
            patch: np.ndarray
            if image is None:
                patch = np.full((y1 - y0, x1 - x0), 255, np.uint8)
            else:
                patch = cv2.resize(np.ascontiguousarray(image), (x1 - x0, y1 - y0),
                                   interpolation=cv2.INTER_NEAREST_EXACT)  # fmt: skip
            cx0, cy0, cx1, cy1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
            if cx1 > cx0 and cy1 > cy0:
                art[cy0:cy1, cx0:cx1] = patch[cy0 - y0 : cy1 - y0, cx0 - x0 : cx1 - x0]
    inside = np.zeros((h, w), bool)
    face_w, face_h = round(spec.width_m * ppm), round(spec.height_m * ppm)
    inside[max(0, -v0) : max(0, face_h - v0), max(0, -u0) : max(0, face_w - u0)] = True
    art[~inside] = 0
    return art


@settings(max_examples=60, deadline=None)
@given(
    face=st.sampled_from(sorted({f.face for f in LAYOUT.fiducials})),
    ppm=st.floats(40.0, 3000.0),
    u=st.floats(-0.1, 1.1),
    v=st.floats(-0.1, 1.1),
    w=st.integers(1, 200),
    h=st.integers(1, 200),
)
def test_a_window_is_the_whole_art_cut(
    face: str, ppm: float, u: float, v: float, w: int, h: int
) -> None:
    spec = LAYOUT.face(face)
    origin = (int(u * spec.width_m * ppm), int(v * spec.height_m * ppm))
    art, _ = render_window(LAYOUT, face, origin, (w, h), ppm)
    assert np.array_equal(art, _reference_window(face, origin, (w, h), ppm))


def test_a_thin_window_at_high_resolution_paints_only_itself() -> None:
    ppm = 20_000.0  # a 0.8 m pad's big code would be ~12,000 px wide at this resolution
    tracemalloc.start()
    try:
        render_window(LAYOUT, "top", (6000, 6000), (400, 8), ppm)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 2_000_000, f"{peak / 1e6:.1f} MB for a 400x8 window"


def test_the_art_checks_are_built_with_the_detector_not_at_the_first_frame() -> None:
    layout = helipad_layout(0.65)  # not used by any other test: its caches start empty
    PadDetector(layout)
    probes, canvases = cells._probe.cache_info().misses, verify._canvas.cache_info().misses
    for fid in layout.fiducials:
        cells._probe(layout, fid.marker_id)
        verify._canvas(layout, fid.marker_id, 24)
    assert cells._probe.cache_info().misses == probes
    assert verify._canvas.cache_info().misses == canvases
