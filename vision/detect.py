"""Find the helipad in frames: detection, tracking between frames and temporal gating.

``PadDetector.detect`` looks at one frame on its own: a search of the whole frame at half
resolution, then at full resolution if that finds nothing, then (for blurred frames and
reflections) of a sharpened and of a relit copy of the frame, and last, for a small code
in a heavily blurred frame (the big code cut by the frame's edge), of a copy enlarged two
and three times and strongly sharpened. ``PadDetector.update`` tracks:
it searches first where the pad should be (the last detection moved by its velocity, with
a margin, around its largest code in view, or around every code it used when that one is
on a wall; scaled so the fiducials are a few dozen pixels wide; again sharpened, and at
full resolution for any size, if that finds nothing the gate accepts), and falls back to
the whole frame when the track is lost. A detection that jumps further or grows faster than
the gate allows is rejected, unless the same new position is confirmed over a few frames.

``PadDetector.update_quick`` bounds the time a frame costs, for a live loop: when the track
is lost, only the whole-frame passes of at most ``DetectorConfig.quick_max_px`` pixels run
(640x480 at half resolution; 320x240 at full), and it says whether it left slower passes
out. ``search_deep`` runs those on the same frame (on another thread if wanted: it shares
no state with the tracker) and ``adopt`` hands its result to the track a few frames later.

Conventions: pixels as in OpenCV (x right, y down, the top-left pixel's centre at (0, 0));
``offset`` is the pad centre relative to the image centre, scaled so the image edges are
at -1 and +1 (x right, y down) and clipped to [-1, 1].
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from vision.camera import CameraModel
from vision.corners import quad_area, quad_inside, quad_side
from vision.fiducials import FiducialObservation, FiducialSearch, OutsideWindow, Rect, as_frame
from vision.marker import PadLayout, helipad_layout
from vision.pose import PadFit, PadPose, estimate_pad, top_fiducials_px

__all__ = [
    "Detection",
    "DetectorConfig",
    "FiducialObservation",
    "NeedsWholeFrame",
    "PadDetector",
    "PadPose",
    "bgr_copy",
    "detect_frames",
    "detect_pad",
    "detection_to_dict",
    "draw_detection",
]

# The last resorts of a cold search: (scale, (unsharp sigma in frame px, amount)).
_DEBLUR: tuple[tuple[float, tuple[float, float]], ...] = ((2.0, (1.5, 3.0)), (3.0, (2.0, 4.0)))
_DEBLUR_MAX_PX = 1000  # frames whose enlarged copy would be wider than this skip the step


@dataclass(frozen=True)
class DetectorConfig:
    """Tuning of the search, the tracker and the gate."""

    cold_scale: float = 0.5  # coarsest whole-frame pass (then twice as fine, up to full)
    target_side_px: float = 40.0  # tracked fiducials are decoded at about this width
    roi_margin: float = 0.35  # the tracking ROI grows by this fraction of its size per side
    roi_margin_px: float = 12.0  # ... plus this, per frame since the pad was last seen
    max_lost_frames: int = 5  # frames without the pad before the track is forgotten
    gate_px: float = 20.0  # the centre may move this far from the prediction per frame ...
    gate_fraction: float = 0.5  # ... plus this fraction of the pad's size
    max_scale_change: float = 1.6  # the pad's size may change by this factor per frame
    confirm_frames: int = 3  # frames a gated-out detection must persist to replace the track
    min_fiducial_confidence: float = 0.5  # per fiducial: OpenCV's decoding x context check
    min_lone_wall_px: float = 12.0  # a wall fiducial seen alone must be this wide on its
    # shortest side: smaller ones decode by chance in busy textures, and foreshortened ones
    # place the pad badly (the pad lies behind the wall, along the camera's ray)
    max_lone_wall_aspect: float = 6.0  # ... no more foreshortened than this (longest side
    # over shortest: about 80 deg off the code's normal; the downward camera sees wall codes
    # at 3.4-5.5:1 near the image's edge and places the pad within 8 px from them), and
    # wholly inside the image with a margin: one cut by the image border can still decode,
    # with a corner pixels off
    tolerance_px: float = 3.0  # layout consistency: allowed corner error ...
    tolerance_fraction: float = 0.15  # ... plus this fraction of the fiducial's side
    quick_max_px: int = 80_000  # update_quick: whole-frame passes of at most this many px

    def __post_init__(self) -> None:
        if not 0.1 <= self.cold_scale <= 1.0:
            raise ValueError(f"cold_scale must be in [0.1, 1], got {self.cold_scale}")
        if self.target_side_px < 12.0:
            raise ValueError(f"target_side_px must be >= 12 px, got {self.target_side_px}")
        if self.max_scale_change <= 1.0:
            raise ValueError(f"max_scale_change must exceed 1, got {self.max_scale_change}")
        if self.max_lost_frames < 0 or self.confirm_frames < 1:
            raise ValueError("max_lost_frames must be >= 0 and confirm_frames >= 1")
        if not 0.0 <= self.min_fiducial_confidence <= 1.0:
            raise ValueError("min_fiducial_confidence must be in [0, 1]")
        if self.min_lone_wall_px < 0.0:
            raise ValueError(f"min_lone_wall_px must be >= 0, got {self.min_lone_wall_px}")
        if self.max_lone_wall_aspect < 1.0:
            raise ValueError(f"max_lone_wall_aspect must be >= 1, got {self.max_lone_wall_aspect}")
        if self.quick_max_px < 0:
            raise ValueError(f"quick_max_px must be >= 0, got {self.quick_max_px}")


@dataclass(frozen=True)
class Detection:
    """The pad in one frame.

    ``confidence`` is the fiducials' mean decoding confidence (OpenCV's, capped by how well
    their surroundings match the art), divided by 1 + the layout fit's RMS residual in
    units of 1/24 of the largest fiducial's side (px for codes of 24 px and less), scaled
    down for fiducials under 24 px, and halved when only walls placed the pad
    through a nominal camera. ``pose`` is the pad frame in the camera frame
    (x_cam = R(rvec) x_pad + tvec, metres); its ``distance_m`` is camera to pad centre.
    """

    center_px: tuple[float, float]
    corners_px: tuple[tuple[float, float], ...]  # TL, TR, BR, BL of the printed art
    ids: tuple[int, ...]
    faces: tuple[str, ...]  # "top" and/or wall names
    area_px: float  # area of the projected pad quadrilateral (may exceed the frame)
    offset: tuple[float, float]  # centre offset from the image centre, each in [-1, 1]
    confidence: float  # in [0, 1]
    pose: PadPose | None  # when the camera's intrinsics are known
    fiducials: tuple[FiducialObservation, ...]
    image_size: tuple[int, int]  # width, height

    @property
    def corners(self) -> NDArray[np.float64]:
        return np.array(self.corners_px, dtype=np.float64)

    @property
    def size_px(self) -> float:
        return math.sqrt(self.area_px)


class NeedsWholeFrame(Exception):
    """``PadDetector.update_within`` cannot answer from the window alone."""


@dataclass
class _Track:
    last: Detection | None = None
    velocity: tuple[float, float] = (0.0, 0.0)
    lost: int = 0
    pending: Detection | None = None
    pending_count: int = 0


class PadDetector:
    """Detects (``detect``) or tracks (``update``) the pad; holds only the track state."""

    def __init__(
        self,
        layout: PadLayout | None = None,
        camera: CameraModel | None = None,
        config: DetectorConfig = DetectorConfig(),
    ) -> None:
        self.layout = layout if layout is not None else helipad_layout()
        self.camera = camera
        self.config = config
        self._search = FiducialSearch(self.layout)
        self._deep_search = FiducialSearch(self.layout)  # search_deep's own, for its thread
        self._track = _Track()
        # the tracked region of the last (detection, frames lost, velocity, frame size):
        # tracked_window and the tracked search of the same frame ask for it in turn
        self._roi: tuple[Detection, tuple[object, ...], tuple[Rect, float]] | None = None

    def reset(self) -> None:
        """Forget the track."""
        self._track = _Track()

    def detect(self, frame: NDArray[np.uint8]) -> Detection | None:
        """The pad in this frame alone, or None; does not touch the track."""
        frame = as_frame(frame)
        return self._cold(frame, self._search)[0]

    def update(self, frame: NDArray[np.uint8]) -> Detection | None:
        """Track the pad into this frame; None when it is not found or gated out."""
        return self._update(as_frame(frame), quick=False)[0]

    def tracked_window(self, width_px: int, height_px: int) -> Rect | None:
        """The part of the next frame (of this size) the tracked search reads first, or
        None without a live track. See ``update_within``."""
        last = self._live_track()
        return None if last is None else self._predict_roi(last, width_px, height_px)[0]

    def update_within(self, frame: NDArray[np.uint8], window: Rect) -> Detection:
        """As ``update`` (and ``update_quick``) for a frame that is right only inside
        ``window`` (``tracked_window``; the rest may be anything), when the tracked search
        finds the pad there. Otherwise raises :class:`NeedsWholeFrame` with the track
        untouched: no live track, nothing the gate accepts in the tracked region, or a
        search round a nested code reaching outside the window; ``update`` on the whole
        frame then answers. For a renderer that can draw just the window."""
        frame = as_frame(frame)
        if self._live_track() is None:
            raise NeedsWholeFrame("no live track")
        try:
            found = self._in_roi(frame, within=window)
        except OutsideWindow as exc:
            raise NeedsWholeFrame(str(exc)) from None
        if found is None or not self._gate_ok(found):
            raise NeedsWholeFrame("the tracked region shows no pad the gate accepts")
        self._accept(found)
        return found

    def update_quick(self, frame: NDArray[np.uint8]) -> tuple[Detection | None, bool]:
        """As ``update``, with the whole-frame search cut to its cheap passes; also returns
        whether slower passes were left out with nothing found (then ``search_deep`` on this
        frame may still find the pad)."""
        return self._update(as_frame(frame), quick=True)

    def search_deep(self, frame: NDArray[np.uint8]) -> Detection | None:
        """The whole-frame passes ``update_quick`` leaves out, on this frame alone. Touches
        no state the tracker uses, so it may run on another thread meanwhile."""
        frame = as_frame(frame)
        return self._cold(frame, self._deep_search, skip_cheap=True)[0]

    def adopt(self, det: Detection, frames_ago: int) -> bool:
        """Take ``det``, found by ``search_deep`` in a frame ``frames_ago`` frames back, as
        the track, unless the track has since found the pad again, ``det`` contradicts a
        live track's gate, or it is older than ``max_lost_frames``. Returns whether it was
        taken."""
        track, cfg = self._track, self.config
        if (track.last is not None and track.lost == 0) or frames_ago > cfg.max_lost_frames:
            return False
        alive = self._live_track() is not None
        if alive and not self._gate_ok(det):
            return False
        track.last, track.pending, track.pending_count = det, None, 0
        track.lost = max(0, frames_ago)
        if not alive:
            track.velocity = (0.0, 0.0)
        return True

    def _live_track(self) -> Detection | None:
        """The track's last detection while the track lives (not lost for longer than
        ``max_lost_frames``), else None."""
        track = self._track
        if track.last is None or track.lost > self.config.max_lost_frames:
            return None
        return track.last

    def _update(self, frame: NDArray[np.uint8], quick: bool) -> tuple[Detection | None, bool]:
        track = self._track
        tracking = self._live_track() is not None
        found = self._in_roi(frame) if tracking else None
        passed = found is not None and self._gate_ok(found)
        skipped = False
        if not passed:
            near = self._gate_rect(frame.shape[1], frame.shape[0]) if tracking else None
            found, skipped = self._cold(frame, self._search, quick=quick, near=near)
            passed = found is not None and self._gate_ok(found)
        if found is None:
            track.lost += 1
            return None, skipped
        if not passed:
            return self._contradiction(found), False
        self._accept(found)
        return found, False

    # -- searches ------------------------------------------------------------------------

    def _cold(
        self,
        frame: NDArray[np.uint8],
        search: FiducialSearch,
        quick: bool = False,
        skip_cheap: bool = False,
        near: Rect | None = None,
    ) -> tuple[Detection | None, bool]:
        """Whole-frame searches, cheapest first, until one sees the pad's top; a pad placed
        from wall codes alone is kept in case none does. ``quick``: stop before the first
        pass over ``quick_max_px`` (the second value says it stopped with nothing found);
        ``skip_cheap``: only the passes ``quick`` leaves out; ``near``: the slow passes
        search only this region (the cheap ones still the whole frame)."""
        walls_only = None
        for run, cheap in self._cold_searches(frame, search, near):
            if quick and not cheap:
                return walls_only, walls_only is None
            if skip_cheap and cheap:
                continue
            det = self._estimate(frame, run())
            if det is not None and "top" in det.faces:
                return det, False
            walls_only = walls_only or det
        return walls_only, False

    def _cold_searches(
        self, frame: NDArray[np.uint8], search: FiducialSearch, near: Rect | None = None
    ) -> Iterator[tuple[Callable[[], list[FiducialObservation]], bool]]:
        """Coarse to fine (e.g. 1/2, then 1); then, for blurred frames and reflections, a
        sharpened and a relit full search; last, for small codes in heavy blur, enlarged and
        strongly sharpened ones. Each with whether it is cheap (plain, ``quick_max_px``);
        the slow ones search ``near`` when given, else the whole frame."""
        h, w = frame.shape[:2]
        full, find = (0, 0, w, h), search.find
        slow = near if near is not None else full
        scales, scale = [1.0], 1.0
        while scale / 2.0 >= self.config.cold_scale - 1e-9:
            scale /= 2.0
            scales.insert(0, scale)
        for s in scales:
            if s == 1.0 or min(w, h) * s >= 64:  # small frames: full resolution only
                cheap = w * h * s * s <= self.config.quick_max_px
                yield functools.partial(find, frame, full if cheap else slow, s), cheap
        yield functools.partial(find, frame, slow, 1.0, sharpen=True), False
        yield functools.partial(find, frame, slow, 1.0, relight=True), False
        for s, deblur in _DEBLUR:
            if max(w, h) * s <= _DEBLUR_MAX_PX:
                yield functools.partial(find, frame, slow, s, deblur=deblur), False

    def _gate_rect(self, w: int, h: int) -> Rect | None:
        """Where a pad the gate would accept can lie in this frame (the predicted pad's
        box, grown as the gate allows), or None when that is most of the frame anyway."""
        track, cfg = self._track, self.config
        last = track.last
        assert last is not None
        steps = track.lost + 1
        centre = np.array(last.center_px) + np.array(track.velocity) * steps
        corners = np.array(last.corners_px) - np.array(last.center_px)
        half = np.abs(corners).max(axis=0) * cfg.max_scale_change**steps
        reach = half + cfg.gate_px * steps + cfg.gate_fraction * last.size_px * steps
        x0, y0 = np.floor(np.maximum(centre - reach, 0)).astype(int)
        x1, y1 = np.ceil(np.minimum(centre + reach + 1, [w, h])).astype(int)
        if x1 - x0 < 16 or y1 - y0 < 16 or (x1 - x0) * (y1 - y0) > 0.6 * w * h:
            return None
        return int(x0), int(y0), int(x1), int(y1)

    def _in_roi(self, frame: NDArray[np.uint8], within: Rect | None = None) -> Detection | None:
        """The tracked region: a sized search, then (blur, a code at an angle) a sharpened
        one and one at full resolution for any size, until one passes the gate; else the
        first find (for the gate's confirmation), or None."""
        last = self._track.last
        assert last is not None
        rect, scale = self._predict_roi(last, frame.shape[1], frame.shape[0])
        find, first = self._search.find, None
        for run in (
            functools.partial(find, frame, rect, scale, sized=True, within=within),
            functools.partial(find, frame, rect, scale, sized=True, sharpen=True, within=within),
            functools.partial(find, frame, rect, min(scale, 1.0), within=within),
        ):
            det = self._estimate(frame, run())
            if det is not None and self._gate_ok(det):
                return det
            first = first or det
        return first

    def _predict_roi(self, last: Detection, w: int, h: int) -> tuple[Rect, float]:
        """Search around one fiducial: the largest seen last time that should still be
        wholly in view, else the largest of the pad's face that should be."""
        key = (self._track.lost, self._track.velocity, w, h)
        memo = self._roi
        if memo is not None and memo[0] is last and memo[1] == key:
            return memo[2]
        roi = self._predict_roi_of(last, w, h)
        self._roi = (last, key, roi)
        return roi

    def _predict_roi_of(self, last: Detection, w: int, h: int) -> tuple[Rect, float]:
        cfg, steps = self.config, self._track.lost + 1
        shift = np.array(self._track.velocity) * steps
        seen = {f.marker_id: f.corners + shift for f in last.fiducials}
        faces = {f.marker_id: f.face for f in last.fiducials}
        found = _largest_in_view(seen, w, h)
        top = found is not None and faces[found[0]] == "top"
        if found is None:  # only then the face's other fiducials, where they should be
            predicted = top_fiducials_px(self.layout, last.corners)
            found = _largest_in_view({k: v + shift for k, v in predicted.items()}, w, h)
            top = found is not None
        target = None if found is None else found[1]
        if target is None:
            quad = np.vstack(list(seen.values()))
        elif top or len(seen) == 1:
            quad = target
        else:
            # a wall code alone seldom places the pad (see _lone_wall_ok): the region holds
            # every code the track last used, or each frame after a find drops the track
            # and the next finds it again (a far pad tracked in every other frame)
            quad = np.vstack([target, *seen.values()])
        lo, hi = quad.min(axis=0), quad.max(axis=0)
        margin = cfg.roi_margin * (hi - lo) + cfg.roi_margin_px * steps
        x0, y0 = np.floor(np.maximum(lo - margin, 0)).astype(int)
        x1, y1 = np.ceil(np.minimum(hi + margin + 1, [w, h])).astype(int)
        side = quad_side(target) if target is not None else max(f.side_px for f in last.fiducials)
        scale = min(2.0, max(0.02, cfg.target_side_px / max(side, 1.0)))
        return (int(x0), int(y0), max(int(x1), int(x0) + 1), max(int(y1), int(y0) + 1)), scale

    def _estimate(
        self, frame: NDArray[np.uint8], observations: list[FiducialObservation]
    ) -> Detection | None:
        good = [o for o in observations if o.confidence >= self.config.min_fiducial_confidence]
        if not good:
            return None
        h, w = frame.shape[:2]
        camera = self.camera.scaled_to(w, h) if self.camera is not None else None
        est = estimate_pad(
            good,
            self.layout,
            (w, h),
            camera,
            self.config.tolerance_px,
            self.config.tolerance_fraction,
        )
        if est is None:
            return None
        lone = est.inliers[0] if len(est.inliers) == 1 else None
        if lone is not None and lone.face != "top" and not self._lone_wall_ok(lone, w, h):
            return None
        return _detection(est, (w, h), camera is not None)

    def _lone_wall_ok(self, fiducial: FiducialObservation, w: int, h: int) -> bool:
        """Whether a wall fiducial seen alone places the pad well enough to act on."""
        quad = fiducial.corners
        sides = np.hypot(*(np.roll(quad, -1, axis=0) - quad).T)
        shortest, longest = float(sides.min()), float(sides.max())
        if shortest < self.config.min_lone_wall_px:
            return False
        if longest > self.config.max_lone_wall_aspect * shortest:
            return False
        return _inside(quad, w, h)

    # -- gating ----------------------------------------------------------------------------

    def _gate_ok(self, det: Detection) -> bool:
        track, cfg = self._track, self.config
        last = track.last
        if last is None or track.lost > cfg.max_lost_frames:
            return True
        steps = track.lost + 1
        predicted = np.array(last.center_px) + np.array(track.velocity) * steps
        radius = cfg.gate_px * steps + cfg.gate_fraction * last.size_px * steps
        jump = math.hypot(det.center_px[0] - predicted[0], det.center_px[1] - predicted[1])
        growth = det.size_px / max(last.size_px, 1e-6)
        limit = cfg.max_scale_change**steps
        return jump <= radius and 1.0 / limit <= growth <= limit

    def _contradiction(self, det: Detection) -> Detection | None:
        """A detection the gate rejects; after enough agreeing frames it becomes the track."""
        track, cfg = self._track, self.config
        track.lost += 1
        agrees = track.pending is not None and _close(track.pending, det, cfg)
        track.pending_count = track.pending_count + 1 if agrees else 1
        track.pending = det
        if track.pending_count < cfg.confirm_frames:
            return None
        self.reset()
        self._accept(det)
        return det

    def _accept(self, det: Detection) -> None:
        track = self._track
        if track.last is not None and track.lost <= self.config.max_lost_frames:
            steps = track.lost + 1
            step = (np.array(det.center_px) - np.array(track.last.center_px)) / steps
            v = 0.5 * np.array(track.velocity) + 0.5 * step
            track.velocity = (float(v[0]), float(v[1]))
        else:
            track.velocity = (0.0, 0.0)
        track.last, track.lost, track.pending, track.pending_count = det, 0, None, 0


def detect_pad(
    frame: NDArray[np.uint8],
    camera: CameraModel | None = None,
    layout: PadLayout | None = None,
) -> Detection | None:
    """The pad in one frame, or None (builds a detector each call; keep one to go faster)."""
    return PadDetector(layout, camera).detect(frame)


def detect_frames(
    frames: Iterable[NDArray[np.uint8]],
    camera: CameraModel | None = None,
    layout: PadLayout | None = None,
    config: DetectorConfig = DetectorConfig(),
    track: bool = True,
) -> Iterator[dict[str, Any]]:
    """One JSON-able dict per frame (see ``detection_to_dict``), tracking across frames."""
    detector = PadDetector(layout, camera, config)
    for index, frame in enumerate(frames):
        det = detector.update(frame) if track else detector.detect(frame)
        yield detection_to_dict(det, index)


def detection_to_dict(det: Detection | None, frame_index: int | None = None) -> dict[str, Any]:
    """Fields: frame, found, center_px, corners_px, ids, faces, area_px, offset, confidence,
    pose {rvec, tvec, distance_m, reprojection_error_px} (only with intrinsics)."""
    out: dict[str, Any] = {} if frame_index is None else {"frame": frame_index}
    if det is None:
        out["found"] = False
        return out
    out.update(
        found=True,
        center_px=[round(v, 3) for v in det.center_px],
        corners_px=[[round(x, 3), round(y, 3)] for x, y in det.corners_px],
        ids=list(det.ids),
        faces=list(det.faces),
        area_px=round(det.area_px, 1),
        offset=[round(v, 4) for v in det.offset],
        confidence=round(det.confidence, 3),
    )
    if det.pose is not None:
        out["pose"] = {
            "rvec": [round(v, 5) for v in det.pose.rvec],
            "tvec": [round(v, 4) for v in det.pose.tvec],
            "distance_m": round(det.pose.distance_m, 4),
            "reprojection_error_px": round(det.pose.reprojection_error_px, 3),
        }
    return out


def bgr_copy(frame: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """A BGR copy of any frame :func:`as_frame` accepts (grey, BGR or BGRA)."""
    frame = as_frame(frame)
    if frame.ndim == 2 or frame.shape[2] == 1:
        return np.asarray(cv2.cvtColor(np.ascontiguousarray(frame), cv2.COLOR_GRAY2BGR))
    if frame.shape[2] == 4:
        return np.asarray(cv2.cvtColor(np.ascontiguousarray(frame), cv2.COLOR_BGRA2BGR))
    return frame.copy()


def draw_detection(frame: NDArray[np.uint8], det: Detection | None) -> NDArray[np.uint8]:
    """A BGR copy of the frame with the pad outline, fiducials, centre and ids drawn on."""
    out = bgr_copy(frame)
    if det is None:
        cv2.putText(out, "no pad", (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 255), 1)
        return np.asarray(out, dtype=np.uint8)
    shift = 4  # fixed-point bits for sub-pixel drawing
    for fid in det.fiducials:
        pts = np.round(fid.corners * (1 << shift)).astype(np.int32)
        cv2.polylines(out, [pts], True, (255, 128, 0), 1, cv2.LINE_AA, shift)
    pad = np.round(det.corners * (1 << shift)).astype(np.int32)
    cv2.polylines(out, [pad], True, (0, 255, 0), 2, cv2.LINE_AA, shift)
    cx, cy = (round(v * (1 << shift)) for v in det.center_px)
    cv2.drawMarker(out, (cx >> shift, cy >> shift), (0, 0, 255), cv2.MARKER_CROSS, 12, 2)
    label = f"ids {list(det.ids)} conf {det.confidence:.2f}"
    if det.pose is not None:
        label += f" d {det.pose.distance_m:.2f} m"
    cv2.putText(out, label, (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 255, 0), 1)
    return np.asarray(out, dtype=np.uint8)


def _detection(est: PadFit, image_size: tuple[int, int], with_pose: bool) -> Detection:
    w, h = image_size
    cx, cy = est.center_px
    offset = (
        min(max(float(cx + 0.5 - w / 2) / (w / 2), -1.0), 1.0),  # scalars: no array overhead
        min(max(float(cy + 0.5 - h / 2) / (h / 2), -1.0), 1.0),
    )
    inliers = est.inliers
    decode = sum(o.confidence for o in inliers) / len(inliers)
    largest = max(o.side_px for o in inliers)
    # the fit's residual counts against the fiducials' size (1 px on a 24 px code is as bad
    # as 10 px on a 240 px one): a sharp marker scores the same at every resolution
    confidence = decode / (1.0 + est.fit_error_px * 24.0 / max(largest, 24.0))
    confidence *= min(1.0, largest / 24.0)
    if not any(o.face == "top" for o in inliers) and not with_pose:
        confidence *= 0.5  # placed through a nominal camera
    faces = tuple(dict.fromkeys(o.face for o in sorted(inliers, key=lambda o: o.face != "top")))
    return Detection(
        center_px=(float(cx), float(cy)),
        corners_px=tuple((float(x), float(y)) for x, y in est.corners_px),
        ids=tuple(sorted(o.marker_id for o in inliers)),
        faces=faces,
        area_px=quad_area(est.corners_px),
        offset=offset,
        confidence=min(max(float(confidence), 0.0), 1.0),
        pose=est.pose if with_pose else None,
        fiducials=tuple(sorted(inliers, key=lambda o: o.marker_id)),
        image_size=(w, h),
    )


def _largest_in_view(
    quads: dict[int, NDArray[np.float64]], w: int, h: int, min_side_px: float = 10.0
) -> tuple[int, NDArray[np.float64]] | None:
    """The id and quad of the largest quad lying wholly inside the image with a margin."""
    best: tuple[float, int, NDArray[np.float64]] | None = None
    for key, quad in quads.items():
        side = quad_side(quad)
        if side >= min_side_px and (best is None or side > best[0]) and _inside(quad, w, h):
            best = (side, key, quad)
    return None if best is None else (best[1], best[2])


def _inside(quad: NDArray[np.float64], w: int, h: int) -> bool:
    """Whether a quad lies wholly inside a ``w`` x ``h`` image, with a margin of 2 px plus
    a tenth of its side (a quad cut by the border may still decode, its corners off)."""
    return quad_inside(quad, w, h, 2.0 + 0.1 * quad_side(quad))


def _close(a: Detection, b: Detection, cfg: DetectorConfig) -> bool:
    jump = math.hypot(a.center_px[0] - b.center_px[0], a.center_px[1] - b.center_px[1])
    growth = b.size_px / max(a.size_px, 1e-6)
    within = cfg.gate_px + cfg.gate_fraction * a.size_px
    return jump <= within and 1.0 / cfg.max_scale_change <= growth <= cfg.max_scale_change
