"""Score the detector on an evaluation set: detection rate, false positives, centre and pose.

Each frame is searched on its own (``PadDetector.detect``, a cold start with no track)
with its camera's intrinsics, so the pose is always estimated.

* **Detection rate** over the pad frames where the pad shows at least ``min_pad_px`` (20)
  across: the projected pad is at least that big (square root of its area), and a
  fiducial lies wholly in view with its quiet zone, unoccluded, at least as big as the
  largest fiducial of a pad ``min_pad_px`` across (0.8 x 20 = 16 px). A pad cut by the
  frame's edge with no whole fiducial left in view shows no marker to find; such frames
  are counted but not scored.
* **False positives**: any detection on a frame without a pad.
* **Centre error**: pixels from the detected to the true pad centre, over the scored frames
  where the pad was found, however far off (median and 95th percentile).
* **Pose error**: the translation error as a fraction of the true camera-to-pad distance
  (``|t - t_true| / |t_true|``), over the same frames; a found pad without a pose counts
  as an infinite error.

Gross errors (a pad found more than 10 px from the truth, on any pad frame) are reported too.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from vision.camera import CameraModel
from vision.detect import Detection, PadDetector
from vision.evalset import EvalFrame, FrameLabels, FrameRenderer, FrameSpec, SynthRenderer
from vision.marker import PadLayout

__all__ = [
    "EvalMetrics",
    "Evaluator",
    "FrameResult",
    "Goals",
    "GroupMetrics",
    "is_scored",
    "metrics_to_dict",
    "result_to_dict",
    "summarise",
]

_GROSS_PX = 10.0


@dataclass(frozen=True)
class Goals:
    """The issue's acceptance goals."""

    min_pad_px: float = 20.0
    detection_rate: float = 0.99
    false_positives: int = 0
    centre_median_px: float = 1.0
    centre_p95_px: float = 3.0
    pose_median_fraction: float = 0.03


@dataclass(frozen=True)
class FrameResult:
    """How the detector did on one frame."""

    index: int
    scenario: str
    camera: str
    pad: bool
    scored: bool  # counts towards the detection rate (see the module docstring)
    found: bool
    centre_error_px: float | None  # pad frames where the pad was found
    pose_error: float | None  # fraction of the distance; inf when found without a pose
    pad_px_across: float
    readable_px: float
    altitude_m: float
    tilt_rad: float
    edge: bool
    walls: bool
    ids: tuple[int, ...]


@dataclass(frozen=True)
class GroupMetrics:
    """The metrics of one group of frames (all, or one scenario)."""

    frames: int
    pad_frames: int
    scored_frames: int
    detected: int
    detection_rate: float
    no_pad_frames: int
    false_positives: int
    centre_median_px: float
    centre_p95_px: float
    centre_max_px: float
    pose_median_fraction: float
    pose_p95_fraction: float
    gross_errors: int


@dataclass(frozen=True)
class EvalMetrics:
    overall: GroupMetrics
    by_scenario: dict[str, GroupMetrics]
    goals: Goals = field(default_factory=Goals)

    @property
    def met(self) -> dict[str, bool]:
        """Each goal, met or not (a metric with no frames to measure it is not met)."""
        m, g = self.overall, self.goals
        return {
            "detection_rate": m.detection_rate >= g.detection_rate,
            "false_positives": m.no_pad_frames > 0 and m.false_positives <= g.false_positives,
            "centre_median_px": m.centre_median_px <= g.centre_median_px,
            "centre_p95_px": m.centre_p95_px <= g.centre_p95_px,
            "pose_median_fraction": m.pose_median_fraction <= g.pose_median_fraction,
        }

    @property
    def all_met(self) -> bool:
        return all(self.met.values())


def is_scored(truth: FrameLabels, layout: PadLayout, min_pad_px: float = 20.0) -> bool:
    """Whether the pad shows at least ``min_pad_px`` across (see the module docstring)."""
    if not truth.pad:
        return False
    largest = max(f.side_m for f in layout.fiducials if f.face == "top") / layout.size_m
    return truth.pad_px_across >= min_pad_px and truth.readable_px >= largest * min_pad_px


class Evaluator:
    """Renders frames and scores one detector per camera (``detect`` keeps no state)."""

    def __init__(self, renderer: FrameRenderer | None = None, goals: Goals = Goals()) -> None:
        self.renderer = renderer if renderer is not None else SynthRenderer()
        self.goals = goals
        self._detectors: dict[CameraModel, PadDetector] = {}

    def evaluate(self, specs: Iterable[FrameSpec]) -> list[FrameResult]:
        return [self.score(self.renderer.render(spec)) for spec in specs]

    def score(self, frame: EvalFrame) -> FrameResult:
        spec, truth = frame.spec, frame.truth
        detector = self._detector(spec.camera)
        det = detector.detect(frame.image)
        centre = _centre_error(det, truth)
        return FrameResult(
            index=spec.index,
            scenario=spec.scenario,
            camera=spec.camera.name,
            pad=truth.pad,
            scored=is_scored(truth, self.renderer.layout, self.goals.min_pad_px),
            found=det is not None,
            centre_error_px=centre,
            pose_error=_pose_error(det, truth) if centre is not None else None,
            pad_px_across=truth.pad_px_across,
            readable_px=truth.readable_px,
            altitude_m=spec.altitude_m,
            tilt_rad=spec.tilt_rad,
            edge=spec.edge,
            walls=spec.appearance.box_walls,
            ids=det.ids if det is not None else (),
        )

    def _detector(self, camera: CameraModel) -> PadDetector:
        if camera not in self._detectors:
            self._detectors[camera] = PadDetector(self.renderer.layout, camera)
        return self._detectors[camera]


def _centre_error(det: Detection | None, truth: FrameLabels) -> float | None:
    if det is None or truth.centre_px is None:
        return None
    return math.dist(det.center_px, truth.centre_px)


def _pose_error(det: Detection | None, truth: FrameLabels) -> float | None:
    if det is None or truth.tvec_m is None:
        return None
    if det.pose is None:
        return math.inf
    return math.dist(det.pose.tvec, truth.tvec_m) / truth.distance_m


def summarise(results: Sequence[FrameResult], goals: Goals = Goals()) -> EvalMetrics:
    """The metrics over all frames and per scenario."""
    scenarios = sorted({r.scenario for r in results})
    return EvalMetrics(
        _group(results),
        {s: _group([r for r in results if r.scenario == s]) for s in scenarios},
        goals,
    )


def _group(results: Sequence[FrameResult]) -> GroupMetrics:
    pads = [r for r in results if r.pad]
    scored = [r for r in pads if r.scored]
    found = [r for r in scored if r.found]
    centre = np.array([r.centre_error_px for r in found], dtype=np.float64)
    pose = np.array([r.pose_error for r in found], dtype=np.float64)
    empty = [r for r in results if not r.pad]
    gross = sum(1 for r in pads if r.centre_error_px is not None and r.centre_error_px > _GROSS_PX)
    return GroupMetrics(
        frames=len(results),
        pad_frames=len(pads),
        scored_frames=len(scored),
        detected=len(found),
        detection_rate=len(found) / len(scored) if scored else math.nan,
        no_pad_frames=len(empty),
        false_positives=sum(1 for r in empty if r.found),
        centre_median_px=_percentile(centre, 50.0),
        centre_p95_px=_percentile(centre, 95.0),
        centre_max_px=float(centre.max()) if len(centre) else math.nan,
        pose_median_fraction=_percentile(pose, 50.0),
        pose_p95_fraction=_percentile(pose, 95.0),
        gross_errors=gross,
    )


def _percentile(values: np.ndarray[Any, np.dtype[np.float64]], q: float) -> float:
    return float(np.percentile(values, q)) if len(values) else math.nan


def metrics_to_dict(metrics: EvalMetrics) -> dict[str, Any]:
    """JSON-able metrics (NaN as null), with the goals and which were met."""
    return {
        "overall": _clean(asdict(metrics.overall)),
        "by_scenario": {k: _clean(asdict(v)) for k, v in metrics.by_scenario.items()},
        "goals": asdict(metrics.goals),
        "met": metrics.met,
        "all_met": metrics.all_met,
    }


def result_to_dict(result: FrameResult) -> dict[str, Any]:
    out = _clean(asdict(result))
    out["ids"] = list(result.ids)
    return out


def _clean(record: dict[str, Any]) -> dict[str, Any]:
    def fix(v: Any) -> Any:
        if isinstance(v, float):
            return None if math.isnan(v) else (str(v) if math.isinf(v) else round(v, 6))
        return v

    return {k: fix(v) for k, v in record.items()}
