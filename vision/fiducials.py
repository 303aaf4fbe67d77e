"""Find the layout's fiducials in a region of a frame with OpenCV's ArucoDetector.

A search crops a rectangle of the frame, converts only that crop to grey, scales it so
the fiducials of interest are a few dozen pixels wide, decodes with ``ArucoDetector`` on a
dictionary holding just the layout's codes, maps the corners back, refines them with
``vision.corners`` on the full-resolution crop, and drops any whose surroundings contradict
the marker's art (``vision.verify``) or whose nested code is missing (``vision.cells``).
Two harder searches serve the detector's last resorts: of an unsharp-masked crop (blur),
and of one with its local white level taken out (a reflection across a marker), both
decoded with each cell sampled finer. A relit crop stands in for the crop throughout, so
its finds must also show their cells ordered as the art in the crop as it was.

OpenCV skips any candidate that surrounds a decoded marker, so a fiducial nested in
another hides its host. The search therefore "peels": when a nested fiducial is found and
its host is not, the nested one is painted over with the white it sits on (exactly the
host's own design) and the host's predicted region is searched again.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from vision.cells import (
    MIN_CELL_CONTRAST,
    MIN_NESTED_DARKNESS,
    cell_contrast,
    nested_darkness,
    prepare_cells,
)
from vision.corners import quad_inside, quad_side, refine_corners
from vision.marker import PadLayout, marker_dictionary
from vision.verify import MAX_CONTEXT_SCORE, context_score, prepare_context

__all__ = ["FiducialObservation", "FiducialSearch", "OutsideWindow", "Rect", "as_frame"]

Rect = tuple[int, int, int, int]  # x0, y0, x1, y1 (exclusive), pixels of the frame
_MIN_SIDE_PX = 8  # images smaller than this cannot hold a decodable marker
_PEEL_TARGET_PX = 64.0
_PREDICT_FROM_PX = 16.0  # a nested fiducial this wide predicts its host's corners well
_RECHECK_BELOW_PX = 24.0  # fiducials smaller than this in a scaled search are re-decoded
_EDGE_PX = 3.0
_RESCUE_MIN_PX, _RESCUE_BELOW_PX, _RESCUE_MAX = 8.0, 32.0, 8  # small rejected candidates
_ANY_SIZE = (3, 23, 10)  # adaptive threshold windows (min, max, step) for unknown sizes
_KNOWN_SIZE = (9, 9, 1)  # ... and for fiducials scaled to a few dozen pixels
_SHARPEN_SIGMA_PX, _SHARPEN_AMOUNT = 1.0, 2.0  # unsharp mask of the sharpened search
_BLURRED_PX_PER_CELL = 8
_RELIGHT_PX, _RELIGHT_WHITE = 25, 220.0  # window of the local white level; white after


class OutsideWindow(Exception):
    """A search asked for pixels outside the part of the frame known to be right."""


@dataclass(frozen=True)
class FiducialObservation:
    """One decoded fiducial: its id, face and corners (ArUco order) in frame pixels."""

    marker_id: int
    face: str
    corners_px: tuple[tuple[float, float], ...]
    confidence: float

    @functools.cached_property
    def corners(self) -> NDArray[np.float64]:
        """The corners as a 4x2 array (do not modify)."""
        return np.array(self.corners_px, dtype=np.float64)

    @functools.cached_property
    def side_px(self) -> float:
        """Mean side length in pixels."""
        return _side(self.corners)


def as_frame(frame: object) -> NDArray[np.uint8]:
    """Check that ``frame`` is a usable image: uint8, HxW, HxWx1, HxWx3 (BGR) or HxWx4."""
    if not isinstance(frame, np.ndarray):
        raise TypeError(f"frame must be a numpy array, got {type(frame).__name__}")
    if frame.dtype != np.uint8:
        raise TypeError(
            f"frame must be uint8, got {frame.dtype}; "
            "convert with np.clip(frame, 0, 255).astype(np.uint8)"
        )
    if frame.ndim not in (2, 3) or (frame.ndim == 3 and frame.shape[2] not in (1, 3, 4)):
        raise ValueError(f"frame must be HxW, HxWx1, HxWx3 or HxWx4, got shape {frame.shape}")
    if frame.size == 0:
        raise ValueError(f"frame is empty (shape {frame.shape})")
    return frame


class FiducialSearch:
    """Decoders for one layout; ``find`` searches one region of one frame."""

    def __init__(self, layout: PadLayout):
        self.layout = layout
        self.ids = [f.marker_id for f in layout.fiducials]
        full = marker_dictionary(layout)
        codes = np.ascontiguousarray(full.bytesList[self.ids])
        # Only the layout's own codes, no error correction: anything else is unknown.
        self._dictionary = cv2.aruco.Dictionary(codes, full.markerSize, 0)
        self._any_size = cv2.aruco.ArucoDetector(self._dictionary, _parameters(_ANY_SIZE, 0.03))
        # A sized search sees its target at 40-64 px in an image at most ~4 times as wide;
        # smaller candidates (nested fiducials, noise) are not even looked at. Its cells are
        # sampled finer: tracked codes are often enlarged from a blurred 15-20 px, and in
        # the default closed-loop flights 8 px per cell kept the track in a third of the
        # frames where 4 px per cell lost it, at no measurable cost.
        self._known_size = cv2.aruco.ArucoDetector(
            self._dictionary, _parameters(_KNOWN_SIZE, 0.4, _BLURRED_PX_PER_CELL)
        )
        # For sharpened (blurred) images: each cell sampled finer before its bit is read.
        self._blurred = cv2.aruco.ArucoDetector(
            self._dictionary, _parameters(_ANY_SIZE, 0.03, _BLURRED_PX_PER_CELL)
        )
        self._hosts = _hosts(layout)
        # the art-derived checks are cached per layout: build them now (tens of ms, once
        # per process), not at the first frame that needs one, in the middle of a flight
        prepare_cells(layout)
        prepare_context(layout)

    def find(
        self,
        frame: NDArray[np.uint8],
        rect: Rect,
        scale: float,
        paint: tuple[NDArray[np.float64], ...] = (),
        peel: bool = True,
        sized: bool = False,
        sharpen: bool = False,
        relight: bool = False,
        deblur: tuple[float, float] | None = None,
        within: Rect | None = None,
    ) -> list[FiducialObservation]:
        """Fiducials fully inside ``rect``, searched at ``scale`` (1 = full resolution).

        ``sized``: the scale brings the fiducials sought to about 40-60 px, so fewer
        thresholding windows are needed. ``paint``: quads (frame pixels) to paint white.
        ``sharpen``: decode an unsharp-masked image (for blurred frames and washed-out
        reflections); corners are still refined, and context checked, on the frame itself.
        ``relight``: search the frame with its local white level taken out (for frames where
        a reflection lifts part of a marker's black above its white elsewhere).
        ``deblur``: ``(sigma, amount)``, a stronger unsharp mask than ``sharpen``'s, with a
        blur of ``sigma`` frame pixels, for small codes in heavily blurred frames; use it
        with ``scale`` 2 or 3, so the cells are resampled finer before they are sharpened.
        ``within``: only this part of the frame is right; a search that would read outside
        it (here or around a nested code) raises :class:`OutsideWindow`.
        """
        x0, y0, x1, y1 = rect
        factor = max(1, int(1.0 / scale + 1e-9)) if scale < 1.0 else 1
        x1, y1 = x0 + (x1 - x0) // factor * factor, y0 + (y1 - y0) // factor * factor
        if min(x1 - x0, y1 - y0) < _MIN_SIDE_PX * factor:
            return []
        if within is not None and not (
            within[0] <= x0 and within[1] <= y0 and x1 <= within[2] and y1 <= within[3]
        ):
            raise OutsideWindow(f"the search of {rect} reads outside {within}")
        grey = original = _grey(frame[y0:y1, x0:x1])
        if relight:
            grey = _relight(original)
        small = _rescale(grey, factor, min(scale, 3.0) if scale > 1.0 else 1.0)
        sx, sy = small.shape[1] / grey.shape[1], small.shape[0] / grey.shape[0]
        if deblur is not None:
            small = _sharpen(small, max(sx, sy), *deblur)
            sharpen = True
        elif sharpen:
            small = _sharpen(small, max(sx, sy))
        for quad in paint:
            _paint_white(small, (quad - (x0, y0) + 0.5) * (sx, sy) - 0.5)
        detector = self._known_size if sized else self._any_size
        if (sharpen or relight) and not sized:
            detector = self._blurred
        rescue = not sized and factor == 1 and scale <= 1.0
        found = self._decode(detector, small, grey, (x0, y0), (sx, sy), rescue, sharpen)
        if relight:  # the relit crop may show patterns the frame does not have
            found = [o for o in found if _locally_ordered(original, o, (x0, y0), self.layout)]
        if peel:
            found += self._peel(frame, found, sharpen, within)
        return found

    def _decode(
        self,
        detector: cv2.aruco.ArucoDetector,
        small: NDArray[np.uint8],
        grey: NDArray[np.uint8],
        origin: tuple[int, int],
        scale: tuple[float, float],
        rescue: bool,
        sharpen: bool = False,
    ) -> list[FiducialObservation]:
        """Decode, bring the corners to full resolution, and check each one's context."""
        corners, idx, conf, rejected = detector.detectMarkersWithConfidence(small)
        hits: list[tuple[NDArray[np.float64], int, float]] = []  # corners in grey, index, conf
        h, w = small.shape
        ids = np.ravel(idx) if idx is not None else np.zeros(0, np.int32)
        for quad, i, c in zip(corners, ids, np.ravel(conf), strict=True):
            raw = np.asarray(quad, np.float64).reshape(4, 2)
            if 0 <= int(i) < len(self.ids) and quad_inside(raw, w, h, _EDGE_PX):  # else cut off
                hits.append((self._to_full(raw, small, grey, scale, int(i)), int(i), float(c)))
        if rescue:
            hits += self._rescue(grey, rejected, {i for _, i, _ in hits}, sharpen)
        out = []
        for pts, index, decoded in hits:
            fid = self.layout.fiducials[index]
            context = context_score(grey, pts, self.layout, fid.marker_id)
            if context is not None and context > MAX_CONTEXT_SCORE:
                continue  # the right bits in the wrong surroundings: not our marker
            nested = nested_darkness(grey, pts, self.layout, fid.marker_id)
            if nested is not None and nested < MIN_NESTED_DARKNESS:
                continue  # an H without the code nested in its crossbar: not the helipad
            confidence = decoded if context is None else min(decoded, 1.0 - context)
            corners_px = tuple((float(x), float(y)) for x, y in pts + origin)
            out.append(FiducialObservation(fid.marker_id, fid.face, corners_px, confidence))
        return out

    def _to_full(
        self,
        raw: NDArray[np.float64],
        small: NDArray[np.uint8],
        grey: NDArray[np.uint8],
        scale: tuple[float, float],
        index: int,
    ) -> NDArray[np.float64]:
        if scale == (1.0, 1.0):
            return refine_corners(grey, raw)
        if scale[0] > 1.0 and scale[1] > 1.0:
            # enlarged: refine where the cells are wider (a marker seen at a slant may be
            # too thin in the frame for its edges to be fitted)
            return np.asarray((refine_corners(small, raw) + 0.5) / scale - 0.5, np.float64)
        if _side(raw) >= _RECHECK_BELOW_PX:  # close enough to refine at full size
            return refine_corners(grey, (raw + 0.5) / scale - 0.5)
        # too small to refine when scaled down: decode again at full resolution
        return self._full_resolution(grey, (raw + 0.5) / scale - 0.5, self.ids[index])

    def _rescue(
        self, grey: NDArray[np.uint8], rejected: object, known: set[int], sharpen: bool = False
    ) -> list[tuple[NDArray[np.float64], int, float]]:
        """Small candidates OpenCV could not decode, decoded again in an enlarged crop (tiny
        markers' contours are too coarse at their own size)."""
        quads = [np.asarray(q, np.float64).reshape(4, 2) for q in rejected]  # type: ignore[attr-defined]
        small = sorted(
            (q for q in quads if _RESCUE_MIN_PX <= _side(q) < _RESCUE_BELOW_PX), key=_side
        )[::-1][:_RESCUE_MAX]
        h, w = grey.shape
        out: list[tuple[NDArray[np.float64], int, float]] = []
        for quad in small:
            x0, y0, x1, y1 = _rect_around(quad, 0.6 * _side(quad) + 4.0, w, h)
            factor = 3 if _side(quad) < 14 else 2
            crop = np.ascontiguousarray(grey[y0:y1, x0:x1])
            up = np.asarray(
                cv2.resize(crop, None, fx=factor, fy=factor, interpolation=cv2.INTER_CUBIC),
                np.uint8,
            )
            if sharpen:
                up = _sharpen(up, float(factor))
            decoder = self._blurred if sharpen else self._any_size
            corners, idx, conf, _ = decoder.detectMarkersWithConfidence(up)
            ids = np.ravel(idx) if idx is not None else np.zeros(0, np.int32)
            for q, i, c in zip(corners, ids, np.ravel(conf), strict=True):
                raw = np.asarray(q, np.float64).reshape(4, 2)
                full = (refine_corners(up, raw) + 0.5) / factor - 0.5 + (x0, y0)
                if int(i) not in known and quad_inside(full, w, h, _EDGE_PX):
                    known.add(int(i))
                    out.append((full, int(i), float(c)))
        return out

    def _full_resolution(
        self, grey: NDArray[np.uint8], approx: NDArray[np.float64], marker_id: int
    ) -> NDArray[np.float64]:
        h, w = grey.shape
        x0, y0, x1, y1 = _rect_around(approx, 0.5 * _side(approx) + 4.0, w, h)
        crop = np.ascontiguousarray(grey[y0:y1, x0:x1])
        corners, idx, _, _ = self._any_size.detectMarkersWithConfidence(crop)
        for quad, i in zip(corners, np.ravel(idx) if idx is not None else [], strict=False):
            raw = np.asarray(quad, np.float64).reshape(4, 2)
            if self.ids[int(i)] == marker_id and quad_inside(raw, x1 - x0, y1 - y0, _EDGE_PX):
                return refine_corners(crop, raw) + np.array([x0, y0], dtype=np.float64)
        return refine_corners(grey, approx)

    def _peel(
        self,
        frame: NDArray[np.uint8],
        found: list[FiducialObservation],
        sharpen: bool = False,
        within: Rect | None = None,
    ) -> list[FiducialObservation]:
        """Search again for hosts hidden by the nested fiducials found in them."""
        extra: list[FiducialObservation] = []
        seen = {o.marker_id for o in found}
        h, w = frame.shape[:2]
        for _ in range(len(self._hosts)):
            nested = {
                self._hosts[o.marker_id]: o for o in found + extra if o.marker_id in self._hosts
            }
            wanted = [(host, o) for host, o in nested.items() if host not in seen]
            if not wanted:
                break
            for host, child in wanted:
                seen.add(host)
                quad = self._host_region(child, host)
                side = _side(quad) if quad is not None else 0.0
                if quad is None or not quad_inside(quad, w, h, margin=2.0 + 0.05 * side):
                    continue  # not wholly in view: it would not decode anyway
                rect = _rect_around(quad, 0.15 * side + 4.0, w, h)
                paint = tuple(o.corners for o in found + extra if self._inside_host(o, host))
                scale = min(1.0, _PEEL_TARGET_PX / max(side, 1.0))
                hits = self.find(
                    frame, rect, scale, _grow(paint), peel=False, sized=True, sharpen=sharpen,
                    within=within,
                )  # fmt: skip
                extra += [
                    o for o in hits if o.marker_id not in {e.marker_id for e in found + extra}
                ]
        return extra

    def _host_region(self, child: FiducialObservation, host: int) -> NDArray[np.float64] | None:
        """Where the host should be: through the child's homography, or, for a child too
        small for that to extrapolate well, a square of the right size round it."""
        if child.side_px >= _PREDICT_FROM_PX:
            return _predict(self.layout, child, host)
        ratio = self.layout.by_id[host].side_m / self.layout.by_id[child.marker_id].side_m
        half = 0.6 * ratio * child.side_px
        square = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
        return np.asarray(child.corners.mean(axis=0) + half * square, dtype=np.float64)

    def _inside_host(self, obs: FiducialObservation, host: int) -> bool:
        parent = self._hosts.get(obs.marker_id)
        while parent is not None:
            if parent == host:
                return True
            parent = self._hosts.get(parent)
        return False


def _parameters(
    windows: tuple[int, int, int], min_perimeter_rate: float, px_per_cell: int = 4
) -> cv2.aruco.DetectorParameters:
    params = cv2.aruco.DetectorParameters()
    params.perspectiveRemovePixelPerCell = px_per_cell
    params.minMarkerPerimeterRate = min_perimeter_rate
    params.adaptiveThreshWinSizeMin, params.adaptiveThreshWinSizeMax = windows[0], windows[1]
    params.adaptiveThreshWinSizeStep = windows[2]
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_NONE  # refined at full resolution
    # OpenCV drops a whole group of nested candidates when its largest (here: the pad's own
    # outline, which may touch a crop's edge) is near the border; check the border ourselves.
    params.minDistanceToBorder = 0
    return params


def _hosts(layout: PadLayout) -> dict[int, int]:
    """For each nested fiducial, the smallest fiducial on the same face that contains it."""
    hosts: dict[int, int] = {}
    for inner in layout.fiducials:
        best: tuple[float, int] | None = None
        for outer in layout.fiducials:
            if outer is inner or outer.face != inner.face or outer.side_m <= inner.side_m:
                continue
            offset = np.abs(np.array(inner.centre_m) - np.array(outer.centre_m)).max()
            if offset + inner.side_m / 2 < outer.side_m / 2 and (
                best is None or outer.side_m < best[0]
            ):
                best = (outer.side_m, outer.marker_id)
        if best is not None:
            hosts[inner.marker_id] = best[1]
    return hosts


def _grey(crop: NDArray[np.uint8]) -> NDArray[np.uint8]:
    if crop.ndim == 2:
        return np.ascontiguousarray(crop)
    if crop.shape[2] == 1:
        return np.ascontiguousarray(crop[:, :, 0])
    code = cv2.COLOR_BGR2GRAY if crop.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
    return np.asarray(cv2.cvtColor(crop, code), dtype=np.uint8)


def _rescale(grey: NDArray[np.uint8], factor: int, upscale: float) -> NDArray[np.uint8]:
    """Shrink by an integer factor (OpenCV's fast exact area average) or enlarge."""
    h, w = grey.shape
    if factor > 1:
        size = (w // factor, h // factor)
        return np.asarray(cv2.resize(grey, size, interpolation=cv2.INTER_AREA), dtype=np.uint8)
    if upscale > 1.0:
        size = (round(w * upscale), round(h * upscale))
        return np.asarray(cv2.resize(grey, size, interpolation=cv2.INTER_LINEAR), dtype=np.uint8)
    return grey.copy()


def _locally_ordered(
    original: NDArray[np.uint8],
    obs: FiducialObservation,
    origin: tuple[int, int],
    layout: PadLayout,
) -> bool:
    """Whether the crop as it was shows the fiducial's neighbouring cells ordered as its art."""
    score = cell_contrast(original, obs.corners - origin, layout, obs.marker_id)
    return score is not None and score >= MIN_CELL_CONTRAST


def _relight(grey: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """The image less its local white level (a smoothed running maximum over a window wider
    than a marker's black areas), lifted to a fixed white: a smooth highlight added over a
    marker is taken out, the marker's black and white are kept."""
    window = cv2.getStructuringElement(cv2.MORPH_RECT, (_RELIGHT_PX, _RELIGHT_PX))
    white = cv2.GaussianBlur(cv2.dilate(grey, window).astype(np.float32), (0, 0), _RELIGHT_PX / 3)
    flat = grey.astype(np.float32) - white + _RELIGHT_WHITE
    return np.asarray(np.clip(flat, 0, 255), dtype=np.uint8)


def _sharpen(
    img: NDArray[np.uint8],
    scale: float,
    sigma_px: float = _SHARPEN_SIGMA_PX,
    amount: float = _SHARPEN_AMOUNT,
) -> NDArray[np.uint8]:
    """Unsharp masking: the image plus ``amount`` times its difference from a blur of
    ``sigma_px`` frame pixels (``scale`` image pixels per frame pixel)."""
    sigma = max(0.5, sigma_px * scale)
    soft = cv2.GaussianBlur(img, (0, 0), sigma)
    return np.asarray(cv2.addWeighted(img, 1.0 + amount, soft, -amount, 0.0), np.uint8)


def _paint_white(img: NDArray[np.uint8], quad: NDArray[np.float64]) -> None:
    """Cover a quad with the brightest level found just outside it."""
    centre = quad.mean(axis=0)
    ring = centre + 1.25 * (quad - centre)
    ring = np.vstack([ring, (ring + np.roll(ring, -1, axis=0)) / 2])
    h, w = img.shape
    xs = np.clip(np.round(ring[:, 0]).astype(int), 0, w - 1)
    ys = np.clip(np.round(ring[:, 1]).astype(int), 0, h - 1)
    level = int(np.max(img[ys, xs]))
    cv2.fillConvexPoly(img, np.round(quad * 16).astype(np.int32), level, cv2.LINE_8, 4)


def _grow(
    quads: tuple[NDArray[np.float64], ...], factor: float = 1.15
) -> tuple[NDArray[np.float64], ...]:
    return tuple(q.mean(axis=0) + factor * (q - q.mean(axis=0)) for q in quads)


def _predict(
    layout: PadLayout, obs: FiducialObservation, target: int
) -> NDArray[np.float64] | None:
    """Where fiducial ``target`` (same face) should appear, from ``obs``'s homography."""
    src, dst = layout.corners_2d[obs.marker_id], layout.corners_2d[target]
    homography = cv2.getPerspectiveTransform(src.astype(np.float32), obs.corners.astype(np.float32))
    pts = cv2.perspectiveTransform(dst.reshape(-1, 1, 2), homography)
    out = np.asarray(pts, dtype=np.float64).reshape(4, 2)
    return out if np.all(np.isfinite(out)) else None


_side = quad_side


def _rect_around(quad: NDArray[np.float64], margin: float, w: int, h: int) -> Rect:
    lo = np.floor(quad.min(axis=0) - margin).astype(int)
    hi = np.ceil(quad.max(axis=0) + margin).astype(int) + 1
    return (max(0, int(lo[0])), max(0, int(lo[1])), min(w, int(hi[0])), min(h, int(hi[1])))
