"""The rendered rig: grey frames for the detector, and which frames it runs on."""

from __future__ import annotations

import numpy as np
import pytest

from control.signals import CameraName, Observation
from sim.closedloop import DEFAULT_SCENARIO, CameraRig, draw_flight
from sim.closedloop.perception import MIN_DECODABLE_PX, MIN_DEEP_SEARCH_PX, Sight
from sim.render import Frame, camera_view
from sim.render.truth import ground_truth
from sim.vehicle import VehicleModel, VehicleState

SEED = 5


def _state(north_offset_m: float, height_m: float) -> VehicleState:
    model = VehicleModel(draw_flight(DEFAULT_SCENARIO, 0).vehicle)
    pad_n, pad_e = DEFAULT_SCENARIO.pad_center_ne_m
    return model.initial_state(
        north_m=pad_n + north_offset_m, east_m=pad_e, height_above_surface_m=height_m
    )


def _shortest_sides(rig: CameraRig, camera: CameraName, state: VehicleState) -> list[float]:
    cam = rig.cameras[camera]
    truth = ground_truth(cam.model, camera_view(cam, state), rig.world)
    w, h = cam.model.width_px, cam.model.height_px
    sides = []
    for c in truth.fiducials_px.values():
        inside_x = c[:, 0].min() >= -0.5 and c[:, 0].max() <= w - 0.5
        if inside_x and c[:, 1].min() >= -0.5 and c[:, 1].max() <= h - 0.5:
            d = c[[1, 2, 3, 0]] - c
            sides.append(float(np.sqrt((d**2).sum(axis=1)).min()))
    return sides


def test_the_detector_reads_grey_frames_and_finds_the_pad_below() -> None:
    rig = CameraRig(DEFAULT_SCENARIO, np.random.default_rng(SEED))
    obs, sight, frame = rig.look(CameraName.DOWN, _state(0.0, 1.2), np.random.default_rng(1))
    assert frame is not None and frame.image.ndim == 2 and frame.image.dtype == np.uint8
    assert sight.detector_ran and sight.detected and obs is not None
    assert abs(obs.u) < 0.3 and abs(obs.v) < 0.3


def test_fiducials_too_small_to_decode_are_not_searched_for_but_count_as_visible() -> None:
    rig = CameraRig(DEFAULT_SCENARIO, np.random.default_rng(SEED))
    far = _state(-30.0, 1.0)  # the box 30 m ahead: wholly in view, a few pixels across
    sides = _shortest_sides(rig, CameraName.FORWARD, far)
    assert sides and max(sides) < MIN_DECODABLE_PX, sides
    obs, sight, frame = rig.look(CameraName.FORWARD, far, np.random.default_rng(1))
    assert sight.pad_visible
    assert frame is None and obs is None and not sight.detector_ran and not sight.detected
    near = _state(-4.0, 1.0)
    assert max(_shortest_sides(rig, CameraName.FORWARD, near)) >= MIN_DECODABLE_PX
    _, sight, frame = rig.look(CameraName.FORWARD, near, np.random.default_rng(1))
    assert frame is not None and sight.detector_ran


def _two_rigs() -> tuple[CameraRig, CameraRig]:
    """A rig as flown and one that always renders whole frames."""
    windowed = CameraRig(DEFAULT_SCENARIO, np.random.default_rng(SEED))
    whole = CameraRig(DEFAULT_SCENARIO, np.random.default_rng(SEED))
    for detector in whole.detectors.values():
        detector.tracked_window = lambda width_px, height_px: None  # type: ignore[method-assign]
    return windowed, whole


def _look_both(
    rigs: tuple[CameraRig, CameraRig], state: VehicleState, seed: int
) -> list[tuple[Observation | None, Sight, Frame | None]]:
    return [rig.look(CameraName.DOWN, state, np.random.default_rng(seed)) for rig in rigs]


def test_a_tracked_frame_renders_only_the_tracked_region_and_sees_the_same() -> None:
    rigs = _two_rigs()
    _look_both(rigs, _state(0.0, 1.2), 1)
    (obs, sight, frame), (obs_whole, _, frame_whole) = _look_both(rigs, _state(0.02, 1.2), 2)
    assert frame is not None and frame.window is not None
    x0, y0, x1, y1 = frame.window
    assert (x1 - x0) * (y1 - y0) < 0.8 * frame.image.size
    assert frame_whole is not None and frame_whole.window is None
    assert obs is not None and obs_whole is not None and sight.detected
    assert abs(obs.u - obs_whole.u) < 1e-3 and abs(obs.v - obs_whole.v) < 1e-3
    assert abs(obs.area - obs_whole.area) < 1e-3 * obs_whole.area
    assert rigs[0].whole_frame_retries == 0


def test_a_pad_that_left_the_tracked_region_is_found_in_the_whole_frame_rendered_again() -> None:
    rigs = _two_rigs()
    _look_both(rigs, _state(0.0, 1.2), 1)
    # the vehicle jumped: the pad is far from where the track expects it
    (obs, _, frame), (obs_whole, _, _) = _look_both(rigs, _state(0.22, 1.2), 2)
    assert rigs[0].whole_frame_retries == 1
    assert frame is not None and frame.window is None
    assert obs is not None and obs_whole is not None
    assert (obs.u, obs.v, obs.area) == (obs_whole.u, obs_whole.v, obs_whole.area)


def test_frames_showing_only_small_codes_get_only_the_quick_passes(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    rig = CameraRig(DEFAULT_SCENARIO, np.random.default_rng(SEED))
    small = next(
        (s for d in np.arange(6.0, 30.0, 0.5) if MIN_DECODABLE_PX
         <= max(_shortest_sides(rig, CameraName.FORWARD, s := _state(-float(d), 1.0)))
         < MIN_DEEP_SEARCH_PX),
        None,
    )  # fmt: skip
    assert small is not None
    detector = rig.detectors[CameraName.FORWARD]

    def slow(frame: np.ndarray) -> None:
        raise AssertionError("the whole cascade ran")

    monkeypatch.setattr(detector, "update", slow)
    _, sight, frame = rig.look(CameraName.FORWARD, small, np.random.default_rng(1))
    assert frame is not None and sight.detector_ran
    near = _state(-3.0, 1.0)
    assert max(_shortest_sides(rig, CameraName.FORWARD, near)) >= MIN_DEEP_SEARCH_PX
    with pytest.raises(AssertionError, match="whole cascade"):
        rig.look(CameraName.FORWARD, near, np.random.default_rng(1))


def test_the_flights_of_a_process_share_their_noise_banks() -> None:
    a = CameraRig(DEFAULT_SCENARIO, np.random.default_rng(1))
    b = CameraRig(DEFAULT_SCENARIO, np.random.default_rng(2))
    for name in (CameraName.DOWN, CameraName.FORWARD):
        assert a.cameras[name].noise is not None and a.cameras[name].noise is b.cameras[name].noise
