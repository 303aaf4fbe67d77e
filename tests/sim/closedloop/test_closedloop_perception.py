"""The rendered rig: grey frames for the detector, and which frames it runs on."""

from __future__ import annotations

import numpy as np

from control.signals import CameraName
from sim.closedloop import DEFAULT_SCENARIO, CameraRig, draw_flight
from sim.closedloop.perception import MIN_DECODABLE_PX
from sim.render import camera_view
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
