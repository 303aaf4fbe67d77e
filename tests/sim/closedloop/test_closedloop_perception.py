"""The closed loop's cameras: grey frames for the one perception path, every frame searched,
the tracked region rendered alone with the same answer, false detections scored."""

from __future__ import annotations

import numpy as np
import pytest

from control.signals import CameraName, Observation
from sim.closedloop import DEFAULT_SCENARIO, RenderedCameras, draw_flight
from sim.closedloop.perception import FrameTruth, is_false_detection
from sim.render import RenderedFrame
from sim.render.truth import GroundTruth
from sim.vehicle import VehicleModel, VehicleState
from vision.detect import Detection

SEED = 5


def _state(north_offset_m: float, height_m: float, time_s: float = 0.0) -> VehicleState:
    model = VehicleModel(draw_flight(DEFAULT_SCENARIO, 0).vehicle)
    pad_n, pad_e = DEFAULT_SCENARIO.pad_center_ne_m
    state = model.initial_state(
        north_m=pad_n + north_offset_m, east_m=pad_e, height_above_surface_m=height_m
    )
    return state._replace(time_s=time_s)


def test_the_perception_reads_grey_frames_and_finds_the_pad_below() -> None:
    rig = RenderedCameras(DEFAULT_SCENARIO, np.random.default_rng(SEED))
    obs, seen = rig.see(CameraName.DOWN, _state(0.0, 1.2), np.random.default_rng(1))
    frame = rig.last_frame
    assert frame is not None and frame.image.ndim == 2 and frame.image.dtype == np.uint8
    assert seen.detected and obs is not None and not seen.false_detection
    assert abs(obs.u) < 0.3 and abs(obs.v) < 0.3


def test_every_frame_is_searched_even_when_the_pad_is_too_small_to_decode() -> None:
    rig = RenderedCameras(DEFAULT_SCENARIO, np.random.default_rng(SEED))
    far = _state(-30.0, 1.0)  # the box 30 m ahead: wholly in view, a few pixels across
    for _ in range(3):
        obs, seen = rig.see(CameraName.FORWARD, far, np.random.default_rng(1))
        assert seen.pad_visible and obs is None and not seen.detected
    assert rig.detector_runs == 3
    assert rig.last_frame is not None and rig.last_frame.window is None  # rendered whole


def test_a_far_pad_seen_by_two_wall_codes_stays_tracked_from_frame_to_frame() -> None:
    """6 m off, facing the box's corner (a pose flown on PX4 SIH): the two wall codes in
    view place the pad, one alone does not. The tracked region was cut around the larger
    code alone, so every frame after a find dropped the track and the next found it again
    with a deep search: the pad was seen in every other frame and the search never counted
    three in a row."""
    rig = RenderedCameras(DEFAULT_SCENARIO, np.random.default_rng(SEED))
    pad_n, pad_e = DEFAULT_SCENARIO.pad_center_ne_m
    rng = np.random.default_rng(0)
    seen = ""
    for i in range(30):
        state = _state(0.0, 1.5, 80.0 + i / 30.0)._replace(
            north_m=pad_n - 4.227, east_m=pad_e + 4.346, down_m=-1.495,
            roll_rad=0.016, pitch_rad=-0.065, yaw_rad=-0.805,
        )  # fmt: skip
        obs, truth = rig.see(CameraName.FORWARD, state, rng)
        assert not truth.false_detection
        seen += "." if obs is None else "X"
    assert seen.count("X") >= 28, seen
    assert rig.perception.deep_runs <= 2, (seen, rig.perception.deep_runs)


class _WholeFrames(RenderedCameras):
    """The same cameras, always rendering whole frames."""

    def __init__(self) -> None:
        super().__init__(DEFAULT_SCENARIO, np.random.default_rng(SEED))
        self.perception.tracked_window = lambda *args: None  # type: ignore[method-assign]


def _see_both(
    rigs: tuple[RenderedCameras, RenderedCameras], state: VehicleState, seed: int
) -> list[tuple[Observation | None, FrameTruth, RenderedFrame | None]]:
    out = []
    for rig in rigs:
        obs, seen = rig.see(CameraName.DOWN, state, np.random.default_rng(seed))
        out.append((obs, seen, rig.last_frame))
    return out


def test_a_tracked_frame_renders_only_the_tracked_region_and_sees_the_same() -> None:
    rigs = (RenderedCameras(DEFAULT_SCENARIO, np.random.default_rng(SEED)), _WholeFrames())
    _see_both(rigs, _state(0.0, 1.2), 1)
    (obs, seen, frame), (obs_whole, _, frame_whole) = _see_both(rigs, _state(0.02, 1.2), 2)
    assert frame is not None and frame.window is not None
    x0, y0, x1, y1 = frame.window
    assert (x1 - x0) * (y1 - y0) < 0.8 * frame.image.size
    assert frame_whole is not None and frame_whole.window is None
    assert obs is not None and obs_whole is not None and seen.detected
    assert abs(obs.u - obs_whole.u) < 1e-3 and abs(obs.v - obs_whole.v) < 1e-3
    assert abs(obs.area - obs_whole.area) < 1e-3 * obs_whole.area
    assert rigs[0].whole_frame_retries == 0


def test_a_pad_that_left_the_tracked_region_is_found_in_the_whole_frame_rendered_again() -> None:
    rigs = (RenderedCameras(DEFAULT_SCENARIO, np.random.default_rng(SEED)), _WholeFrames())
    _see_both(rigs, _state(0.0, 1.2), 1)
    # the vehicle jumped: the pad is far from where the track expects it
    (obs, _, frame), (obs_whole, _, _) = _see_both(rigs, _state(0.22, 1.2), 2)
    assert rigs[0].whole_frame_retries == 1
    assert frame is not None and frame.window is None
    assert obs is not None and obs_whole is not None
    assert (obs.u, obs.v, obs.area) == (obs_whole.u, obs_whole.v, obs_whole.area)


def test_the_flights_of_a_process_share_their_noise_banks() -> None:
    a = RenderedCameras(DEFAULT_SCENARIO, np.random.default_rng(1))
    b = RenderedCameras(DEFAULT_SCENARIO, np.random.default_rng(2))
    for name in (CameraName.DOWN, CameraName.FORWARD):
        assert a.cameras[name].noise is not None and a.cameras[name].noise is b.cameras[name].noise


def _truth(centre: tuple[float, float] | None, side_px: float) -> GroundTruth:
    corners = None
    if centre is not None:
        h = side_px / 2
        cx, cy = centre
        corners = np.array([[cx - h, cy - h], [cx + h, cy - h], [cx + h, cy + h], [cx - h, cy + h]])
    return GroundTruth((0.0, 0.0, 0.0), np.eye(3), None, None, corners, centre, True, {})


def _detection(centre: tuple[float, float]) -> Detection:
    return Detection(centre, ((0, 0),) * 4, (269,), ("top",), 100.0, (0.0, 0.0), 0.9, None, (),
                     (320, 240))  # fmt: skip


@pytest.mark.parametrize(
    ("found", "centre", "visible", "false"),
    [
        (None, (160.0, 120.0), True, False),  # nothing found: never false
        ((160.0, 120.0), (160.0, 120.0), False, True),  # a find with no fiducial in view
        ((165.0, 118.0), (160.0, 120.0), True, False),  # close to the true centre
        ((160.0 + 41.0, 120.0), (160.0, 120.0), True, True),  # more than a pad width off
        ((160.0 + 39.0, 120.0), (160.0, 120.0), True, False),  # within a pad width
        ((10.0, 10.0), None, True, False),  # the centre behind the camera: cannot say
    ],
)
def test_a_false_detection_is_one_without_a_fiducial_or_a_pad_width_off(
    found: tuple[float, float] | None,
    centre: tuple[float, float] | None,
    visible: bool,
    false: bool,
) -> None:
    det = None if found is None else _detection(found)
    assert is_false_detection(det, _truth(centre, 40.0), visible) is false
