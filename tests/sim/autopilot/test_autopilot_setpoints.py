"""SET_POSITION_TARGET_LOCAL_NED: type masks, frames, and rejected setpoints (vehicle holds)."""

from __future__ import annotations

import math

import pytest
from autopilot_harness import (
    VELOCITY_ONLY,
    VELOCITY_YAW,
    VELOCITY_YAW_RATE,
    Gcs,
    velocity_ned,
)

from sim.autopilot import mav
from sim.autopilot.firmware import Personality, SpeedLimits
from sim.autopilot.setpoints import (
    ResolvedSetpoint,
    SetpointBounds,
    decode_setpoint,
    setpoint_command,
)
from sim.vehicle import PositionNed, VehicleModel, VelocityBody, VelocityNed

LIMITS = SpeedLimits(12.0, 3.0, 1.5)
BOUNDS = SetpointBounds(50.0, 20.0, 10_000.0)
ALL_FRAMES = frozenset({1, 7, 8, 9})
STATE = VehicleModel().initial_state(
    north_m=1.0, east_m=2.0, yaw_rad=math.pi / 2, height_above_surface_m=1.0
)


def target(frame: int = 1, mask: int = VELOCITY_YAW, **fields: float) -> object:
    values = dict.fromkeys(
        ("x", "y", "z", "vx", "vy", "vz", "afx", "afy", "afz", "yaw", "yaw_rate"), 0.0
    )
    values.update(fields)
    return mav.MAVLink_set_position_target_local_ned_message(0, 1, 1, frame, mask, **values)


def decode(msg: object, frames: frozenset[int] = ALL_FRAMES) -> ResolvedSetpoint | str:
    return decode_setpoint(msg, 5.0, STATE, frames, LIMITS, BOUNDS)


def test_mavsdk_masks_decode() -> None:
    sp = decode(target(8, VELOCITY_YAW_RATE, vx=1.0, vy=0.5, vz=-0.2, yaw_rate=0.3))
    assert isinstance(sp, ResolvedSetpoint)
    assert sp.body and sp.velocity == (1.0, 0.5, -0.2) and sp.yaw_rate_rad_s == 0.3
    assert sp.is_velocity and sp.position_ned is None and sp.yaw_rad is None
    assert setpoint_command(sp, STATE, 2.0) == VelocityBody(1.0, 0.5, -0.2, 0.3)

    sp = decode(target(1, VELOCITY_YAW, vx=1.0, yaw=math.pi / 2 + 0.1))
    assert isinstance(sp, ResolvedSetpoint) and sp.yaw_rad == pytest.approx(math.pi / 2 + 0.1)
    command = setpoint_command(sp, STATE, 2.0)
    assert isinstance(command, VelocityNed)
    assert command.yaw_rate_rad_s == pytest.approx(0.2)  # turns toward the yaw

    sp = decode(target(1, VELOCITY_ONLY, vx=1.0))
    assert isinstance(sp, ResolvedSetpoint)
    assert setpoint_command(sp, STATE, 2.0) == VelocityNed(1.0, 0.0, 0.0, 0.0)


def test_position_frames() -> None:
    local = decode(target(1, 0xDF8, x=5.0, y=-1.0, z=-2.0))
    assert isinstance(local, ResolvedSetpoint) and local.position_ned == (5.0, -1.0, -2.0)
    assert local.yaw_rad == pytest.approx(math.pi / 2)  # keeps the heading it had
    assert not local.is_velocity
    offset = decode(target(7, 0xDF8, x=1.0, y=1.0, z=-0.5))
    assert isinstance(offset, ResolvedSetpoint)
    assert offset.position_ned == pytest.approx((2.0, 3.0, -1.5))
    body = decode(target(9, 0x9F8, x=1.0, y=0.0, z=0.0, yaw=0.5))  # facing east
    assert isinstance(body, ResolvedSetpoint)
    assert body.position_ned == pytest.approx((1.0, 3.0, -1.0))
    assert body.yaw_rad == pytest.approx(math.pi / 2 + 0.5)  # relative in BODY_OFFSET_NED
    assert isinstance(setpoint_command(body, STATE, 2.0), PositionNed)


def test_velocity_is_clamped_to_the_limits() -> None:
    sp = decode(target(1, VELOCITY_ONLY, vx=18.0, vy=24.0, vz=5.0))
    assert isinstance(sp, ResolvedSetpoint) and sp.velocity is not None
    assert math.hypot(sp.velocity[0], sp.velocity[1]) == pytest.approx(12.0)
    assert sp.velocity[2] == 1.5
    sp = decode(target(1, VELOCITY_ONLY, vz=-9.0))
    assert isinstance(sp, ResolvedSetpoint) and sp.velocity is not None and sp.velocity[2] == -3.0


@pytest.mark.parametrize(
    ("msg", "reason"),
    [
        (target(1, VELOCITY_YAW, vx=math.nan), "vx is nan"),
        (target(1, VELOCITY_YAW, vz=math.inf), "vz is inf"),
        (target(1, VELOCITY_YAW, yaw=math.nan), "yaw is nan"),
        (target(8, VELOCITY_YAW_RATE, yaw_rate=-math.inf), "yaw_rate is -inf"),
        (target(1, 0xDF8, x=math.nan), "x is nan"),
        (target(1, VELOCITY_ONLY, vx=300.0), "speed out of range"),
        (target(1, VELOCITY_YAW_RATE, yaw_rate=100.0), "yaw rate out of range"),
        (target(1, 0xDF8, x=1e6), "position out of range"),
        (target(1, VELOCITY_YAW, yaw=1e9), "yaw out of range"),
        (target(12, VELOCITY_YAW), "frame 12 unsupported"),
        (target(1, 0xC3F), "accelerations unsupported"),
        (target(1, 0xDC6), "partial position mask"),
        (target(1, 0xDEF), "partial velocity mask"),
        (target(1, 0xDFF), "no position or velocity"),
        (target(1, 0x1DC7), "type_mask 0x1DC7 unsupported"),
    ],
)
def test_bad_setpoints_are_rejected_with_a_reason(msg: object, reason: str) -> None:
    assert decode(msg) == reason


def test_nan_in_an_ignored_field_is_fine() -> None:
    sp = decode(target(1, VELOCITY_ONLY, vx=1.0, x=math.nan, yaw=math.nan, afx=math.nan))
    assert isinstance(sp, ResolvedSetpoint)


def test_px4_takes_only_local_ned_and_body_ned() -> None:
    px4_frames = frozenset({mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_BODY_NED})
    assert decode(target(9, VELOCITY_YAW_RATE), px4_frames) == "frame 9 unsupported"
    assert decode(target(7, VELOCITY_YAW), px4_frames) == "frame 7 unsupported"


def test_nan_setpoint_in_flight_is_rejected_and_the_vehicle_holds(personality: Personality) -> None:
    gcs = Gcs(personality)
    gcs.take_off(1.5)
    gcs.start_external()
    gcs.stream = velocity_ned(1.0)
    gcs.run(3.0)
    gcs.stream = velocity_ned(math.nan)
    replies = gcs.run(1.0)
    assert any("ResolvedSetpoint rejected: vx is nan" in t for t in gcs.texts(replies))
    assert len(gcs.texts(replies)) <= 2  # rate limited: 20 Hz of NaN, one text a second
    assert isinstance(gcs.ap.command, PositionNed)  # holding, never flying the NaN
    gcs.run(4.0)
    assert gcs.ap.state.horizontal_speed_m_s < 0.05
    assert gcs.ap.mode in ("OFFBOARD", "GUIDED", "AUTO.LOITER")
    assert all(math.isfinite(v) for v in gcs.ap.state.position_ned)


def test_out_of_range_setpoint_is_rejected_and_the_vehicle_holds(personality: Personality) -> None:
    gcs = Gcs(personality)
    gcs.take_off(1.5)
    gcs.start_external()
    gcs.stream = velocity_ned(0.5)
    gcs.run(2.0)
    replies = gcs.exchange(velocity_ned(500.0))
    assert any("speed out of range" in t for t in gcs.texts(replies))
    assert isinstance(gcs.ap.command, PositionNed)
    gcs.run(0.3)
    assert gcs.ap.state.v_north_m_s < 0.6  # never accelerated toward 500 m/s


def test_ardupilot_ignores_setpoints_outside_guided() -> None:
    gcs = Gcs("ardupilot")
    gcs.set_mode("LOITER")
    gcs.stream = velocity_ned(1.0)
    gcs.run(1.0)
    assert gcs.ap.flight.setpoint is None


def test_px4_keeps_the_stream_but_flies_it_only_in_offboard() -> None:
    gcs = Gcs("px4")
    gcs.take_off(1.5)
    north = gcs.ap.state.north_m
    gcs.stream = velocity_ned(1.0)
    gcs.run(2.0)
    assert gcs.ap.flight.setpoint is not None
    assert gcs.ap.state.north_m == pytest.approx(north, abs=0.02)  # still in AUTO.LOITER


def test_geodetic_and_local_points_convert_both_ways() -> None:
    from sim.autopilot.geo import GeoOrigin, geodetic_to_ned, ned_to_geodetic

    origin = GeoOrigin(47.397742, 8.545594, 488.0)
    for point in ((0.0, 0.0, 0.0), (12.5, -7.25, -3.0), (-250.0, 400.0, 1.5)):
        back = geodetic_to_ned(origin, *ned_to_geodetic(origin, *point))
        assert back == pytest.approx(point, abs=1e-6)


def test_a_global_position_target_flies_there(personality: Personality) -> None:
    """SET_POSITION_TARGET_GLOBAL_INT, as DroneKit's ``simple_goto`` sends it (to system 0,
    altitude above home): the vehicle flies to that point; a frame it does not take is
    refused and the vehicle holds."""
    from sim.autopilot.geo import ned_to_geodetic

    gcs = Gcs(personality)
    gcs.take_off(1.5)
    gcs.start_external()
    gcs.stream = None
    lat, lon, _ = ned_to_geodetic(gcs.ap.origin, 4.0, -2.0, 0.0)
    goto = mav.MAVLink_set_position_target_global_int_message(
        0, 0, 0, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0x0FF8, round(lat * 1e7),
        round(lon * 1e7), 2.5, 0, 0, 0, 0, 0, 0, 0, 0,
    )  # fmt: skip
    for _ in range(20):  # resent at 2 Hz, as DroneKit's users do
        gcs.exchange(goto, seconds=0.5)
    state = gcs.ap.state
    home = gcs.ap.flight.home
    assert (state.north_m - home.north_m, state.east_m - home.east_m) == pytest.approx(
        (4.0, -2.0), abs=0.2
    )
    assert home.down_m - state.down_m == pytest.approx(2.5, abs=0.2)
    local = mav.MAV_FRAME_LOCAL_NED
    bad = mav.MAVLink_set_position_target_global_int_message(
        0, 1, 1, local, 0x0FF8, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0
    )
    replies = gcs.exchange(bad, seconds=0.2)
    assert any("rejected: frame 1 unsupported" in t for t in gcs.texts(replies))
