"""Detection, tracking and gating on rendered frames with ground truth (real OpenCV)."""

from __future__ import annotations

import json
import math
import time

import cv2
import numpy as np
import pytest

from vision.camera import ARDRONE2_BOTTOM, ARDRONE2_FRONT, SITL_DOWNWARD, SITL_FORWARD, CameraModel
from vision.detect import (
    Detection,
    DetectorConfig,
    PadDetector,
    detect_frames,
    detect_pad,
    detection_to_dict,
    draw_detection,
)
from vision.marker import helipad_layout
from vision.synth import Appearance, CameraPose, Truth, downward_pose, render_decoys, render_pad

LAYOUT = helipad_layout(0.8)
VGA = CameraModel.from_diagonal_fov(640, 480, 64.0, "vga64")
NOISY = Appearance(texture=40.0, noise_std=2.0, blur_sigma_px=0.5, gain=0.85)


def _render(
    camera: CameraModel, pose: CameraPose, look: Appearance = NOISY, seed: int = 0
) -> tuple[np.ndarray, Truth]:
    return render_pad(LAYOUT, camera, pose, look, np.random.default_rng(seed))


def _centre_error(det: Detection, truth: Truth) -> float:
    assert truth.centre_px is not None
    return math.dist(det.center_px, truth.centre_px)


def _pose_error(det: Detection, pose: CameraPose) -> float:
    assert det.pose is not None
    return math.dist(det.pose.tvec, pose.tvec) / float(np.linalg.norm(pose.tvec))


def _aimed(height: float, miss: tuple[float, float], yaw: float, tilt: float) -> CameraPose:
    """A downward camera tilted by ``tilt`` yet looking at ``miss`` metres off the pad centre."""
    towards = math.radians(yaw + 30.0)
    lean = height * math.tan(math.radians(tilt))
    offset = (miss[0] - lean * math.cos(towards), miss[1] - lean * math.sin(towards))
    return downward_pose(height, offset, yaw_deg=yaw, tilt_deg=tilt, tilt_towards_deg=yaw + 30.0)


DOWNWARD_CASES = [
    # camera, height m, where the optical axis meets the pad plane (m), yaw deg, tilt deg
    (SITL_DOWNWARD, 0.3, (0.0, 0.03), 0.0, 0.0),
    (SITL_DOWNWARD, 0.6, (0.05, -0.05), 35.0, 10.0),
    (SITL_DOWNWARD, 1.2, (0.2, 0.1), 120.0, 15.0),
    (SITL_DOWNWARD, 2.5, (-0.4, 0.3), 200.0, 20.0),
    (SITL_DOWNWARD, 5.0, (1.0, -0.5), 290.0, 12.0),
    (SITL_DOWNWARD, 10.0, (0.5, 0.5), 45.0, 5.0),  # the pad ~26 px across
    (VGA, 0.15, (0.0, 0.05), 10.0, 0.0),  # only the nested fiducials in view
    (VGA, 0.5, (0.12, 0.0), 60.0, 8.0),  # the big code cut by the frame edge
    (VGA, 3.0, (0.8, -0.6), 330.0, 20.0),  # the pad near a corner of the frame
]


@pytest.mark.parametrize(("camera", "height", "miss", "yaw", "tilt"), DOWNWARD_CASES)
def test_downward_views_give_centre_and_pose(
    camera: CameraModel, height: float, miss: tuple[float, float], yaw: float, tilt: float
) -> None:
    pose = _aimed(height, miss, yaw, tilt)
    frame, truth = _render(camera, pose, seed=int(height * 100))  # seed fixed per case
    det = PadDetector(LAYOUT, camera).detect(frame)
    assert det is not None, f"not found; visible fiducials {truth.visible_ids}"
    assert set(det.ids) <= set(truth.visible_ids)
    # the pad is extrapolated from the fiducials seen: allow for the lever
    lever = LAYOUT.size_m / max(LAYOUT.by_id[i].side_m for i in det.ids)
    assert _centre_error(det, truth) <= (1.0 if lever < 10 else 1.5)
    assert _pose_error(det, pose) <= 0.03
    assert det.pose is not None
    assert det.pose.distance_m == pytest.approx(np.linalg.norm(pose.tvec), rel=0.03)
    assert np.abs(det.corners - truth.corners_px).max() <= 1.0 + 1.2 * lever
    assert 0.0 < det.confidence <= 1.0 and det.faces == ("top",)


def test_pads_twenty_pixels_across_are_found() -> None:
    seed = 42
    rng = np.random.default_rng(seed)
    detector, checked = PadDetector(LAYOUT, SITL_DOWNWARD), 0
    for i in range(24):
        across = float(rng.uniform(20.0, 26.0))
        height = LAYOUT.size_m * SITL_DOWNWARD.fx_px / across
        pose = _aimed(
            height, tuple(rng.uniform(-0.3, 0.3, 2) * height), float(rng.uniform(0, 360)), 10.0
        )
        look = Appearance(
            texture=float(rng.uniform(0, 40)),
            noise_std=float(rng.uniform(0, 3)),
            blur_sigma_px=float(rng.uniform(0, 0.8)),
            gain=float(rng.uniform(0.6, 1.1)),
        )
        frame, truth = render_pad(LAYOUT, SITL_DOWNWARD, pose, look, rng)
        big = truth.fiducials_px[269]
        if not (
            np.all(big >= 4)
            and np.all(big <= [SITL_DOWNWARD.width_px - 5, SITL_DOWNWARD.height_px - 5])
        ):
            continue
        checked += 1
        det = detector.detect(frame)
        assert det is not None, f"frame {i} ({across:.1f} px across), seed {seed}"
        assert _centre_error(det, truth) <= 1.5
    assert checked >= 18


@pytest.mark.parametrize(
    ("eye", "walls"),
    [
        ((0.3, -3.0, 1.2), False),
        ((1.5, -4.0, 2.5), False),
        ((-2.0, -6.0, 3.0), False),
        ((0.5, -2.5, 3.5), True),
    ],
)
def test_forward_views_at_shallow_angles(eye: tuple[float, float, float], walls: bool) -> None:
    pose = CameraPose.look_at(eye, (0.0, 0.0, 0.1))
    frame, truth = _render(SITL_FORWARD, pose, Appearance(box_walls=walls, noise_std=1.5), seed=3)
    det = PadDetector(LAYOUT, SITL_FORWARD).detect(frame)
    assert det is not None
    assert _centre_error(det, truth) <= (2.0 if walls else 1.0)  # walls: small, far codes
    assert _pose_error(det, pose) <= 0.03


def test_walls_alone_place_the_pad() -> None:
    pose = CameraPose.look_at((0.3, -2.5, -0.12), (0.0, 0.0, -0.14))  # below the box top
    frame, truth = _render(SITL_FORWARD, pose, Appearance(box_walls=True), seed=5)
    assert truth.visible_ids == (327,)
    det = PadDetector(LAYOUT, SITL_FORWARD).detect(frame)
    assert det is not None and det.ids == (327,) and det.faces == ("south",)
    assert _centre_error(det, truth) <= 3.0
    assert _pose_error(det, pose) <= 0.04


@pytest.mark.parametrize("wall", ["north", "east", "south", "west"])
@pytest.mark.parametrize(("reach_m", "height_m"), [(2.0, -0.1), (3.5, 0.3), (5.0, 0.8)])
def test_one_wall_code_gives_the_pose_with_the_camera_above_the_floor(
    wall: str, reach_m: float, height_m: float
) -> None:
    # IPPE's two solutions for one small square reproject alike; the mirrored one puts the
    # camera under the floor, 0.28 m below the pad, and must not be chosen
    normal = {"north": (0, 1), "east": (1, 0), "south": (0, -1), "west": (-1, 0)}[wall]
    side = (-normal[1] * 0.3, normal[0] * 0.3)  # a little off the wall's axis
    eye = (normal[0] * reach_m + side[0], normal[1] * reach_m + side[1], height_m)
    target = (normal[0] * 0.4, normal[1] * 0.4, -0.14)
    pose = CameraPose.look_at(eye, target)
    frame, truth = _render(SITL_FORWARD, pose, Appearance(box_walls=True, noise_std=1.0), seed=9)
    wall_id = LAYOUT.by_id[next(f.marker_id for f in LAYOUT.fiducials if f.face == wall)]
    assert wall_id.marker_id in truth.visible_ids
    det = PadDetector(LAYOUT, SITL_FORWARD).detect(frame)
    assert det is not None and wall in det.faces
    assert det.pose is not None
    rot, _ = cv2.Rodrigues(np.array(det.pose.rvec))
    camera_z = float((-rot.T @ np.array(det.pose.tvec))[2])
    assert camera_z > -LAYOUT.wall_height_m  # above the floor, as it truly is
    assert _pose_error(det, pose) <= 0.03
    assert _centre_error(det, truth) <= 5.0  # a 16-25 px code, 0.4 m from the pad centre


@pytest.mark.parametrize("camera", [ARDRONE2_BOTTOM, ARDRONE2_FRONT])
def test_distorted_lenses(camera: CameraModel) -> None:
    pose = _aimed(2.0, (0.1, -0.05), 25.0, 10.0)
    frame, truth = _render(camera, pose, Appearance(noise_std=1.0), seed=11)
    assert 269 in truth.visible_ids
    det = PadDetector(LAYOUT, camera).detect(frame)
    assert det is not None
    assert _centre_error(det, truth) <= 1.5
    assert _pose_error(det, pose) <= 0.03


def test_centre_outside_the_frame_clips_the_offset() -> None:
    pose = downward_pose(0.12, (0.0, 0.075))  # right over the tiny fiducial
    frame, truth = _render(SITL_DOWNWARD, pose, Appearance(), seed=2)
    det = detect_pad(frame, SITL_DOWNWARD)
    assert det is not None and det.ids == (228,)
    assert truth.centre_px is not None and truth.centre_px[1] > SITL_DOWNWARD.height_px
    assert det.offset[1] == 1.0 and abs(det.offset[0]) < 0.01
    assert _centre_error(det, truth) <= 2.0


def test_no_pose_without_intrinsics_but_the_same_centre() -> None:
    frame, truth = _render(VGA, downward_pose(2.0, (0.1, 0.1), yaw_deg=40.0, tilt_deg=10.0))
    det = detect_pad(frame)
    assert det is not None and det.pose is None
    assert _centre_error(det, truth) <= 1.0


def test_no_false_positives_on_decoy_frames() -> None:
    seed = 2024
    rng = np.random.default_rng(seed)
    detector = PadDetector(LAYOUT, SITL_FORWARD)
    for i in range(45):
        camera = (SITL_FORWARD, SITL_DOWNWARD, VGA)[i % 3]
        look = Appearance(
            texture=float(rng.uniform(0, 60)),
            noise_std=float(rng.uniform(0, 4)),
            blur_sigma_px=float(rng.uniform(0, 1.2)),
        )
        frame = render_decoys(camera, rng, n_squares=8, n_h_shapes=4, n_markers=6, appearance=look)
        assert detector.detect(frame) is None, f"false positive on decoy frame {i}, seed {seed}"
        assert detector.update(frame) is None, f"false positive while tracking, frame {i}"


def test_foreign_markers_decode_elsewhere_but_not_here() -> None:
    seed = 99
    rng = np.random.default_rng(seed)
    frame = render_decoys(VGA, rng, n_squares=0, n_h_shapes=0, n_markers=16)
    own = cv2.aruco.ArucoDetector(
        cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_1000), cv2.aruco.DetectorParameters()
    )
    others = [
        cv2.aruco.ArucoDetector(
            cv2.aruco.getPredefinedDictionary(d), cv2.aruco.DetectorParameters()
        )
        for d in (cv2.aruco.DICT_5X5_250, cv2.aruco.DICT_6X6_250, cv2.aruco.DICT_APRILTAG_36h11)
    ]
    decoded = [
        np.ravel(ids).tolist()
        for ids in (d.detectMarkers(frame)[1] for d in [own, *others])
        if ids is not None
    ]
    assert sum(len(ids) for ids in decoded) >= 2, "the frame should hold real markers"
    assert not set(LAYOUT.by_id) & {i for ids in decoded[:1] for i in ids}
    assert detect_pad(frame) is None


def test_layout_contradictions_are_rejected() -> None:
    from vision.fiducials import FiducialObservation
    from vision.pose import estimate_pad

    pose = downward_pose(2.0, (0.1, 0.0), yaw_deg=30.0)
    frame, truth = _render(VGA, pose, Appearance())
    det = PadDetector(LAYOUT, VGA).detect(frame)
    assert det is not None and {269, 45} <= set(det.ids)
    real = {f.marker_id: f for f in det.fiducials}
    shifted = tuple((x + 60.0, y - 25.0) for x, y in real[45].corners_px)
    fake = FiducialObservation(45, "top", shifted, 1.0)
    turned = FiducialObservation(45, "top", real[45].corners_px[1:] + real[45].corners_px[:1], 1.0)
    for wrong in (fake, turned):
        est = estimate_pad([real[269], wrong], LAYOUT, (640, 480), VGA)
        assert est is not None and [o.marker_id for o in est.inliers] == [269]
        assert math.dist(est.center_px, truth.centre_px or (0, 0)) <= 1.0
    # two copies of the big code: the one the small code agrees with wins
    far = FiducialObservation(269, "top", tuple((x + 200, y) for x, y in real[269].corners_px), 1.0)
    est = estimate_pad([far, real[269], real[45]], LAYOUT, (640, 480), VGA)
    assert est is not None and sorted(o.marker_id for o in est.inliers) == [45, 269]
    assert math.dist(est.center_px, truth.centre_px or (0, 0)) <= 1.0


def _descent(camera: CameraModel, frames: int, seed: int) -> list[tuple[np.ndarray, Truth]]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(frames):
        s = i / (frames - 1)
        height = 5.0 * (0.7 / 5.0) ** s
        pose = downward_pose(height, (0.1 * height * math.sin(4 * s), 0.05 * height), 30.0 * s, 6.0)
        out.append(render_pad(LAYOUT, camera, pose, NOISY, rng))
    return out


def test_tracking_matches_cold_detection_and_is_faster() -> None:
    seed = 17
    sequence = _descent(VGA, 24, seed)
    cold_detector, tracker = PadDetector(LAYOUT, VGA), PadDetector(LAYOUT, VGA)
    for frame, truth in sequence:
        cold, tracked = cold_detector.detect(frame), tracker.update(frame)
        assert cold is not None and tracked is not None, f"seed {seed}"
        assert math.dist(cold.center_px, tracked.center_px) <= 0.3
        assert _centre_error(tracked, truth) <= 1.0

    def best_of(run: object, repeats: int = 3) -> float:
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            run()  # type: ignore[operator]
            times.append(time.perf_counter() - start)
        return min(times)

    frames = [f for f, _ in sequence]
    cold_s = best_of(lambda: [cold_detector.detect(f) for f in frames])

    def track() -> None:
        tracker.reset()
        for f in frames:
            tracker.update(f)

    track_s = best_of(track)
    print(
        f"cold {cold_s * 1e3 / len(frames):.2f} ms/frame, track {track_s * 1e3 / len(frames):.2f}"
    )
    assert track_s < 0.8 * cold_s


def test_gate_rejects_a_jump_until_it_is_confirmed() -> None:
    config = DetectorConfig(confirm_frames=3)
    tracker = PadDetector(LAYOUT, VGA, config)
    here = [_render(VGA, downward_pose(3.0, (0.0, 0.0)), seed=i)[0] for i in range(4)]
    there = [_render(VGA, downward_pose(3.0, (1.2, 0.6)), seed=10 + i)[0] for i in range(3)]
    assert all(tracker.update(f) is not None for f in here)
    assert tracker.detect(there[0]) is not None  # a detection in its own right...
    assert tracker.update(there[0]) is None  # ...that jumps too far for the track
    assert tracker.update(there[1]) is None
    moved = tracker.update(there[2])  # the third agreeing frame replaces the track
    assert moved is not None and moved.center_px[0] < 200


def test_track_lost_for_long_accepts_anywhere() -> None:
    tracker = PadDetector(LAYOUT, VGA, DetectorConfig(max_lost_frames=2))
    assert tracker.update(_render(VGA, downward_pose(3.0))[0]) is not None
    empty = np.full((480, 640, 3), 90, np.uint8)
    for _ in range(3):
        assert tracker.update(empty) is None
    assert tracker.update(_render(VGA, downward_pose(3.0, (1.2, 0.6)))[0]) is not None


@pytest.mark.parametrize(
    ("frame", "error"),
    [
        (None, TypeError),
        ([[0, 1], [2, 3]], TypeError),
        (np.zeros((48, 64), np.float32), TypeError),
        (np.zeros((48, 64, 3), np.int16), TypeError),
        (np.zeros((0, 0), np.uint8), ValueError),
        (np.zeros((0, 64, 3), np.uint8), ValueError),
        (np.zeros((48, 64, 2), np.uint8), ValueError),
        (np.zeros((4, 48, 64, 3), np.uint8), ValueError),
        (np.zeros(64, np.uint8), ValueError),
    ],
)
def test_bad_frames_fail_with_clear_errors(frame: object, error: type[Exception]) -> None:
    detector = PadDetector(LAYOUT)
    with pytest.raises(error, match="frame"):
        detector.detect(frame)  # type: ignore[arg-type]
    with pytest.raises(error, match="frame"):
        detector.update(frame)  # type: ignore[arg-type]


def _odd_frames() -> list[np.ndarray]:
    rng = np.random.default_rng(7)  # seed fixed
    base, _ = _render(VGA, downward_pose(2.0), Appearance())
    return [
        np.zeros((480, 640, 3), np.uint8),
        np.full((480, 640), 255, np.uint8),
        np.zeros((1, 1), np.uint8),
        np.full((1, 1, 3), 200, np.uint8),
        np.zeros((2, 3, 4), np.uint8),
        np.full((7, 7, 1), 128, np.uint8),
        rng.integers(0, 256, (3, 1000, 3), dtype=np.uint8),
        rng.integers(0, 256, (1000, 3), dtype=np.uint8),
        rng.integers(0, 256, (240, 320, 3), dtype=np.uint8),
        base[::2, ::3],  # a non-contiguous view
        np.asfortranarray(base),
        cv2.cvtColor(base, cv2.COLOR_BGR2BGRA),
        base[:, :, :1],
        np.clip(base.astype(np.int32) * 4, 0, 255).astype(np.uint8),  # saturated
    ]


def test_odd_but_valid_frames_never_raise() -> None:
    detector = PadDetector(LAYOUT)
    for frame in _odd_frames():
        result = detector.detect(frame)
        assert result is None or isinstance(result, Detection)
        result = detector.update(frame)
        assert result is None or isinstance(result, Detection)
        assert draw_detection(frame, result).shape[:2] == frame.shape[:2]


def test_a_camera_for_another_frame_shape_is_refused() -> None:
    frame, _ = _render(VGA, downward_pose(2.0))
    with pytest.raises(ValueError, match="aspect ratio"):
        PadDetector(LAYOUT, SITL_FORWARD).detect(frame)
    half = np.asarray(cv2.resize(frame, (320, 240), interpolation=cv2.INTER_AREA), np.uint8)
    det = PadDetector(LAYOUT, VGA).detect(half)  # same aspect: the intrinsics are scaled
    assert det is not None and det.pose is not None


def test_grey_and_colour_frames_agree() -> None:
    frame, _ = _render(VGA, downward_pose(2.0, (0.1, 0.0), yaw_deg=15.0))
    grey = np.asarray(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY), np.uint8)
    colour, mono = detect_pad(frame), detect_pad(grey)
    assert colour is not None and mono is not None
    assert math.dist(colour.center_px, mono.center_px) < 1e-6


def test_json_records_have_the_issue_fields() -> None:
    frames = [f for f, _ in _descent(SITL_DOWNWARD, 3, seed=1)] + [np.zeros((240, 320), np.uint8)]
    records = list(detect_frames(frames, SITL_DOWNWARD))
    assert [r["frame"] for r in records] == [0, 1, 2, 3]
    assert records[-1] == {"frame": 3, "found": False}
    first = json.loads(json.dumps(records[0]))
    for key in (
        "found",
        "center_px",
        "corners_px",
        "ids",
        "faces",
        "area_px",
        "offset",
        "confidence",
        "pose",
    ):
        assert key in first
    assert len(first["corners_px"]) == 4 and set(first["pose"]) >= {"rvec", "tvec", "distance_m"}
    assert all(-1.0 <= v <= 1.0 for v in first["offset"])
    assert "pose" not in detection_to_dict(detect_pad(frames[0]))


def test_draw_detection_leaves_the_frame_alone() -> None:
    frame, _ = _render(VGA, downward_pose(2.0))
    before = frame.copy()
    out = draw_detection(frame, detect_pad(frame))
    assert out.shape == frame.shape and np.array_equal(frame, before)
    assert not np.array_equal(out, frame)


def test_config_validation_says_how_to_fix() -> None:
    with pytest.raises(ValueError, match="cold_scale"):
        DetectorConfig(cold_scale=0.0)
    with pytest.raises(ValueError, match="max_scale_change"):
        DetectorConfig(max_scale_change=1.0)
    with pytest.raises(ValueError, match="confirm_frames"):
        DetectorConfig(confirm_frames=0)


@pytest.mark.quick
def test_a_sharp_print_scores_the_same_confidence_at_every_resolution() -> None:
    """confidence says how cleanly the pad was seen, not how many pixels it covers: the
    printed top face at 20, 60 and 200 dpi scores alike (and high)."""
    from vision.marker import render_face

    scores = []
    for dpi in (20, 60, 200):
        art = render_face(LAYOUT, "top", dpi / 0.0254)
        frame = cv2.copyMakeBorder(art, 40, 40, 40, 40, cv2.BORDER_CONSTANT, value=255)
        det = detect_pad(cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR), layout=LAYOUT)
        assert det is not None, dpi
        scores.append(det.confidence)
    assert min(scores) >= 0.8, scores
    assert max(scores) - min(scores) <= 0.1, scores
