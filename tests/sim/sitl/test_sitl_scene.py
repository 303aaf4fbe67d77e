"""The firmware flight's scene (``sim.sitl.scene``): the firmware's state decoded on its
boot clock, placed in the bundled world, frames at 30 Hz of that clock, touchdowns."""

from __future__ import annotations

import io
import json
import math

import pytest

from gcs.mavlink.dialect import mav
from sim.sitl.scene import FirmwareState, Scene, SceneConfig, StateDecoder, euler_from_quaternion

LAT, LON, ALT = -35.363261, 149.165230, 584.0
M_PER_DEG = math.radians(1.0) * 6_378_137.0


Vec = tuple[float, float, float]


def _state(
    t: float, north: float = 0.0, east: float = 0.0, up: float = 0.0, vel: Vec = (0, 0, 0)
) -> FirmwareState:
    lat = LAT + north / M_PER_DEG
    lon = LON + east / (M_PER_DEG * math.cos(math.radians(LAT)))
    return FirmwareState(t, lat, lon, ALT + up, 0.0, 0.0, 0.0, vel)


def test_quaternion_to_euler_either_sign() -> None:
    yaw = 1.2
    w, z = math.cos(yaw / 2), math.sin(yaw / 2)
    assert euler_from_quaternion(w, 0, 0, z) == pytest.approx((0.0, 0.0, yaw))
    assert euler_from_quaternion(-w, 0, 0, -z) == pytest.approx((0.0, 0.0, yaw))


def test_decoder_waits_for_the_boot_clock_and_stamps_with_it() -> None:
    px4 = StateDecoder("px4")
    state = mav.MAVLink_hil_state_quaternion_message(
        0, [1.0, 0.0, 0.0, 0.0], 0, 0, 0, int(LAT * 1e7), int(LON * 1e7), int(ALT * 1000),
        100, -50, 20, 0, 0, 0, 0, 0,
    )  # fmt: skip
    assert px4.feed(state) is None  # no clock yet: its own time_usec is 0
    px4.feed(mav.MAVLink_hil_actuator_controls_message(12_340_000, [0.0] * 16, 0, 0))
    sample = px4.feed(state)
    assert sample is not None and sample.time_s == pytest.approx(12.34)
    assert sample.vel_ned == pytest.approx((1.0, -0.5, 0.2)) and sample.alt_m == pytest.approx(ALT)
    ardupilot = StateDecoder("ardupilot")
    ardupilot.feed(mav.MAVLink_attitude_message(45_678, 0, 0, 0, 0, 0, 0))
    sim_state = mav.MAVLink_sim_state_message(
        1, 0, 0, 0, 0.1, -0.2, 2.5, 0, 0, 0, 0, 0, 0, 0, 0, ALT, 0, 0, 1, -2, 3,
        int(LAT * 1e7), int(LON * 1e7),
    )  # fmt: skip
    sample = ardupilot.feed(sim_state)
    assert sample is not None and sample.time_s == pytest.approx(45.678)
    assert (sample.roll_rad, sample.pitch_rad, sample.yaw_rad) == pytest.approx((0.1, -0.2, 2.5))
    assert sample.vel_ned == pytest.approx((1.0, -2.0, 3.0))


def test_home_is_the_start_point_and_frames_follow_the_firmware_clock() -> None:
    out = io.StringIO()
    scene = Scene(SceneConfig("ardupilot", 5762, start_north_m=-4.0, start_east_m=3.0), None, out)
    first = scene.pose(_state(10.0))
    assert (first.north_m, first.east_m, first.down_m) == pytest.approx((-4.0, 3.0, 0.0))
    moved = scene.pose(_state(11.0, north=1.0, east=-2.0, up=1.5))
    assert (moved.north_m, moved.east_m, moved.down_m) == pytest.approx((-3.0, 1.0, -1.5), abs=1e-3)
    # frames every 1/30 s of the firmware's clock: 25 Hz states give all 30 frame times
    frames = []
    for k in range(26):
        frames += scene.state(_state(20.0 + k * 0.04, up=1.0))
    assert frames.count("forward") == frames.count("downward") == 31
    stamps = [f.time_s for f in scene.feeds["forward"].due(30.0)]
    assert stamps == pytest.approx([20.0 + i / 30 for i in range(31)])
    # a renderer far behind draws the newest two frame times, skipping the rest
    skipped = scene.skipped
    scene.state(_state(22.0, up=1.0))
    assert scene.skipped - skipped == 28


def test_touchdown_on_the_pad_and_beside_it() -> None:
    out = io.StringIO()
    scene = Scene(SceneConfig("px4", 19410, start_north_m=-5.0, start_east_m=0.0), None, out)
    scene.state(_state(1.0))
    scene.state(_state(2.0, up=1.5))
    scene.state(_state(3.0, north=5.1, up=1.0))  # over the pad
    scene.state(_state(3.5, north=5.1, up=0.5))  # 0.2 m above the box top (0.3 m): flying
    # the firmware's physics has no box: the first contact with its top is the touchdown,
    # the descent on through it to the floor is none
    scene.state(_state(4.0, north=5.1, up=0.33, vel=(0.0, 0.0, 0.3)))
    scene.state(_state(4.5, north=5.3, up=0.02, vel=(0.0, 0.0, 0.3)))
    scene.state(_state(5.0, north=5.1, up=1.5))
    scene.state(_state(6.0, north=7.0, up=0.0))  # 2 m beyond it
    records = [json.loads(line) for line in out.getvalue().splitlines()]
    assert records[0]["kind"] == "world" and len(records[0]["pad_corners_ned_m"]) == 4
    touchdowns = [r for r in records if r["kind"] == "touchdown"]
    assert [t["surface"] for t in touchdowns] == ["pad", "floor"]
    assert touchdowns[0]["point_ned_m"] == pytest.approx([0.1, 0.0, -0.33], abs=1e-3)
