"""The evaluation set (what it covers, its renderer port) and the issue's four metrics.

The metrics are asserted on the first half of the default set (1,000 of its 2,000 frames,
seed 0, both cameras, 250 without a pad), rendered by the SITL's scene renderer and scored
in two worker processes. The whole set, with both renderers, is the benchmark:
``helipad vision eval [--renderer synth]`` (docs/benchmarks.md).
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from gcs.commands.vision_eval import RENDERERS, evaluate_parallel
from vision.camera import SITL_DOWNWARD, SITL_FORWARD
from vision.evalset import (
    DEFAULT_FRAMES,
    EvalSetConfig,
    FrameLabels,
    FrameSpec,
    SynthRenderer,
    check_renderer,
    eval_specs,
)
from vision.evaluate import Evaluator, FrameResult, Goals, is_scored, metrics_to_dict, summarise
from vision.marker import helipad_layout

SEED = 0  # the default set
TEST_FRAMES = DEFAULT_FRAMES // 2  # the whole set is the benchmark's
LAYOUT = helipad_layout()


@pytest.fixture(scope="module")
def full_set() -> list[FrameSpec]:
    return eval_specs(DEFAULT_FRAMES, SEED)


def test_the_set_covers_what_the_issue_asks(full_set: list[FrameSpec]) -> None:
    pads = [s for s in full_set if s.pose is not None]
    empty = [s for s in full_set if s.pose is None]
    assert len(full_set) >= 2000 and len(empty) >= 500
    assert {s.camera for s in pads} == {SITL_FORWARD, SITL_DOWNWARD}
    assert {s.camera for s in empty} == {SITL_FORWARD, SITL_DOWNWARD}
    altitudes = np.array([s.altitude_m for s in pads])
    assert altitudes.min() >= 0.3 and altitudes.max() <= 8.0
    assert np.mean(altitudes < 0.5) > 0.05 and np.mean(altitudes > 5.0) > 0.05
    tilts = np.array([s.tilt_rad for s in pads])
    assert tilts.max() <= 0.52 and np.mean(tilts <= 0.21) > 0.75 and np.mean(tilts > 0.3) > 0.05
    yaws = [_yaw_deg(s) for s in pads]
    assert np.histogram(yaws, bins=8, range=(-180, 180))[0].min() > 0.05 * len(pads)
    looks = [s.appearance for s in full_set]
    assert min(a.gain for a in looks) < 0.5 and max(a.gain for a in looks) > 1.2
    assert np.mean([a.blur_sigma_px > 1.0 for a in looks]) > 0.1
    assert np.mean([a.noise_std > 3.0 for a in looks]) > 0.3
    assert 0.2 < np.mean([a.glare > 0 for a in looks]) < 0.4  # reflections
    assert 0.15 < np.mean([s.edge for s in pads]) < 0.35  # pad partly outside the frame
    assert np.mean([s.appearance.box_walls for s in pads]) > 0.1
    assert all(sum(s.decoys[:2]) >= 6 for s in empty)  # distractor squares and H shapes


def _yaw_deg(spec: FrameSpec) -> float:
    """The pad's heading in the image: the angle of its art's x axis."""
    assert spec.pose is not None
    x_axis = spec.pose.rotation[:, 0]
    return math.degrees(math.atan2(x_axis[1], x_axis[0]))


def test_a_smaller_set_is_the_start_of_the_full_one(full_set: list[FrameSpec]) -> None:
    assert eval_specs(120, SEED) == full_set[:120]
    assert eval_specs(120, SEED + 1) != full_set[:120]


def test_synth_renderer_passes_the_port_check() -> None:
    specs = eval_specs(20, seed=11)  # both cameras, pad and no-pad frames
    check_renderer(SynthRenderer(), specs)


def test_truth_of_a_pad_seen_straight_down() -> None:
    from vision.evalset import ground_truth
    from vision.synth import downward_pose

    pose = downward_pose(2.0)
    truth = ground_truth(LAYOUT, SITL_DOWNWARD, pose, (269, 45, 228))
    side = 0.8 * SITL_DOWNWARD.fx_px / 2.0
    assert truth.pad_px_across == pytest.approx(side, rel=1e-6)
    assert truth.readable_px == pytest.approx(0.8 * side, rel=1e-6)  # the big code
    assert truth.centre_px == pytest.approx((SITL_DOWNWARD.cx_px, SITL_DOWNWARD.cy_px))
    assert truth.distance_m == pytest.approx(2.0)
    assert is_scored(truth, LAYOUT)
    far = ground_truth(LAYOUT, SITL_DOWNWARD, downward_pose(14.0), (269, 45, 228))
    assert far.pad_px_across < 20 and not is_scored(far, LAYOUT)


def test_a_grazing_view_is_not_twenty_pixels_across() -> None:
    from vision.evalset import _across_px

    diamond = np.array([[0.0, 0.0], [90.0, 2.5], [180.0, 0.0], [90.0, -2.5]])
    assert _across_px(diamond) == pytest.approx(5.0, abs=0.01)
    square = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
    assert _across_px(square) == pytest.approx(10.0)
    turned = square @ np.array([[0.6, -0.8], [0.8, 0.6]])
    assert _across_px(turned) == pytest.approx(10.0)
    tilted = FrameLabels(pad=True, pad_px_across=19.9, readable_px=40.0)
    assert not is_scored(tilted, LAYOUT)
    cut = FrameLabels(pad=True, pad_px_across=200.0, readable_px=15.9)  # nothing whole in view
    assert not is_scored(cut, LAYOUT)


def test_config_validation_says_how_to_fix() -> None:
    with pytest.raises(ValueError, match="min_altitude_m"):
        EvalSetConfig(min_altitude_m=9.0)
    with pytest.raises(ValueError, match="tilt"):
        EvalSetConfig(tilt_limit_rad=0.6)
    with pytest.raises(ValueError, match="n_frames"):
        eval_specs(0)


def _result(index: int, **kw: object) -> FrameResult:
    base: dict[str, object] = dict(
        index=index,
        scenario="downward",
        camera="c",
        pad=True,
        scored=True,
        found=True,
        centre_error_px=0.5,
        pose_error=0.01,
        pad_px_across=40.0,
        readable_px=32.0,
        altitude_m=2.0,
        tilt_rad=0.1,
        edge=False,
        walls=False,
        ids=(269,),
    )
    base.update(kw)
    return FrameResult(**base)  # type: ignore[arg-type]


def test_metrics_count_what_they_say() -> None:
    results = [_result(i) for i in range(98)]
    results += [_result(98, found=False, centre_error_px=None, pose_error=None)]
    results += [_result(99, pose_error=math.inf, centre_error_px=30.0)]  # found, no pose
    results += [_result(100, scored=False, centre_error_px=12.0)]  # counted as gross only
    results += [_result(101, scenario="no_pad", pad=False, scored=False, found=True)]
    results += [_result(102, scenario="no_pad", pad=False, scored=False, found=False)]
    m = summarise(results)
    assert m.overall.scored_frames == 100 and m.overall.detected == 99
    assert m.overall.detection_rate == pytest.approx(0.99)
    assert m.overall.false_positives == 1 and m.overall.no_pad_frames == 2
    assert m.overall.gross_errors == 2 and m.overall.centre_median_px == 0.5
    assert m.met == {
        "detection_rate": True,
        "false_positives": False,
        "centre_median_px": True,
        "centre_p95_px": True,
        "pose_median_fraction": True,
    }
    record = metrics_to_dict(m)
    assert record["overall"]["pose_p95_fraction"] == 0.01 and not record["all_met"]
    nothing = summarise([_result(0, scored=False)])
    assert not any(nothing.met.values())  # no frames to measure is not a goal met


@pytest.mark.parametrize("renderer", ["sitl"])  # synth: `helipad vision eval --renderer synth`
def test_the_four_metrics_on_the_evaluation_set(full_set: list[FrameSpec], renderer: str) -> None:
    specs = full_set[:TEST_FRAMES]
    start = time.perf_counter()
    results = evaluate_parallel(specs, workers=2, renderer=renderer)
    wall_s = time.perf_counter() - start
    metrics = summarise(results)
    m, goals = metrics.overall, Goals()
    print(
        f"{renderer} renderer, seed {SEED}, {len(specs)} frames, {wall_s:.1f} s: detection "
        f"{m.detected}/{m.scored_frames} = {100 * m.detection_rate:.2f} %, false positives "
        f"{m.false_positives}/{m.no_pad_frames}, centre median {m.centre_median_px:.3f} px, "
        f"p95 {m.centre_p95_px:.3f} px, pose median {100 * m.pose_median_fraction:.2f} %"
    )
    assert [r.index for r in results] == list(range(TEST_FRAMES))
    assert m.scored_frames >= 300 and m.no_pad_frames >= 250
    assert m.detection_rate >= goals.detection_rate
    assert m.false_positives == 0
    assert m.centre_median_px <= 1.0 and m.centre_p95_px <= 3.0
    assert m.pose_median_fraction <= 0.03
    # the worker processes change nothing: a slice scored here agrees exactly
    here = Evaluator(RENDERERS[renderer]()).evaluate(specs[:20])
    assert here == results[:20]
