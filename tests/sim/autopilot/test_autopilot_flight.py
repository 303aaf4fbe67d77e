"""The flight a client flies: arm, take off, offboard / guided velocity, land, disarm."""

from __future__ import annotations

import math

import pytest
from autopilot_harness import Gcs, position_ned, velocity_body, velocity_ned

from sim.autopilot import mav
from sim.autopilot.firmware import Personality
from sim.vehicle.command import VelocityNed


def test_full_flight_for_each_personality(personality: Personality) -> None:
    gcs = Gcs(personality)
    gcs.take_off(1.5)
    assert gcs.last("EXTENDED_SYS_STATE").landed_state == mav.MAV_LANDED_STATE_IN_AIR
    gcs.start_external()

    # NED velocity north 1 m/s for 3 s, then stop: about 3 m north
    north0, east0 = gcs.ap.state.north_m, gcs.ap.state.east_m
    gcs.stream = velocity_ned(1.0)
    gcs.run(3.0)
    gcs.stream = velocity_ned(0.0)
    gcs.run(4.0)
    moved = gcs.ap.state.north_m - north0
    assert moved == pytest.approx(3.0, rel=0.2)
    assert abs(gcs.ap.state.east_m - east0) < 0.2
    assert gcs.height_m == pytest.approx(1.5, abs=0.15)

    # body-frame velocity with a yaw rate: turns and moves forward along the heading
    yaw0 = gcs.ap.state.yaw_rad
    gcs.stream = velocity_body(0.5, yaw_rate=0.3)
    gcs.run(3.0)
    turned = math.remainder(gcs.ap.state.yaw_rad - yaw0, math.tau)
    assert turned == pytest.approx(0.9, abs=0.15)
    gcs.stream = velocity_body(0.0)
    gcs.run(3.0)
    assert gcs.ap.state.horizontal_speed_m_s < 0.05
    assert abs(gcs.ap.state.yaw_rate_rad_s) < 0.01

    # land: touchdown, landed state ON_GROUND, then disarmed (automatically or on request)
    assert gcs.command(mav.MAV_CMD_NAV_LAND).result == mav.MAV_RESULT_ACCEPTED
    gcs.run(20.0, until=lambda g: g.last("EXTENDED_SYS_STATE").landed_state == 1)
    assert gcs.ap.state.on_ground
    assert gcs.last("EXTENDED_SYS_STATE").landed_state == mav.MAV_LANDED_STATE_ON_GROUND
    assert gcs.disarm().result == mav.MAV_RESULT_ACCEPTED
    gcs.run(1.5)
    assert not gcs.ap.armed
    assert not gcs.heartbeat().base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert gcs.heartbeat().system_status == mav.MAV_STATE_STANDBY


def test_landing_disarms_by_itself_after_a_couple_of_seconds(personality: Personality) -> None:
    gcs = Gcs(personality)
    gcs.take_off(1.0)
    gcs.command(mav.MAV_CMD_NAV_LAND)
    gcs.run(20.0, until=lambda g: g.ap.state.on_ground)
    touchdown = gcs.t
    gcs.run(10.0, until=lambda g: not g.ap.armed)
    assert not gcs.ap.armed
    # land detection (1 s) plus PX4's COM_DISARM_LAND (2 s); ArduPilot disarms on landing
    expected = 3.0 if personality == "px4" else 1.0
    assert gcs.t - touchdown == pytest.approx(expected, abs=0.1)
    assert gcs.ap.state.last_touchdown is not None
    assert gcs.ap.state.last_touchdown.vertical_speed_m_s < 0.8


def test_position_setpoint_flies_there_and_holds(personality: Personality) -> None:
    gcs = Gcs(personality)
    gcs.take_off(1.5)
    gcs.start_external()
    gcs.stream = position_ned(2.0, -1.0, -2.0, yaw=math.pi / 2)
    gcs.run(12.0)
    s = gcs.ap.state
    assert (s.north_m, s.east_m, s.down_m) == pytest.approx((2.0, -1.0, -2.0), abs=0.1)
    assert s.yaw_rad == pytest.approx(math.pi / 2, abs=0.05)
    pos = gcs.last("LOCAL_POSITION_NED")
    assert (pos.x, pos.y, pos.z) == pytest.approx((2.0, -1.0, -2.0), abs=0.1)


def test_velocity_setpoints_are_clamped_to_the_speed_parameter(personality: Personality) -> None:
    gcs = Gcs(personality)
    if personality == "px4":
        gcs.set_param("MPC_XY_VEL_MAX", 0.5)
    else:
        gcs.set_param("WPNAV_SPEED", 50.0)  # cm/s
    gcs.take_off(1.5)
    gcs.start_external()
    gcs.stream = velocity_ned(2.0)
    gcs.run(4.0)
    assert gcs.ap.state.v_north_m_s == pytest.approx(0.5, abs=0.03)


def test_return_to_launch_climbs_returns_and_lands(personality: Personality) -> None:
    gcs = Gcs(personality)
    if personality == "px4":
        gcs.set_param("RTL_RETURN_ALT", 2.5)
    else:
        gcs.set_param("RTL_ALT", 250, mav.MAV_PARAM_TYPE_INT32)
        gcs.set_param("RTL_LOIT_TIME", 1000, mav.MAV_PARAM_TYPE_INT32)
    gcs.take_off(1.5)
    gcs.start_external()
    gcs.stream = velocity_ned(1.0, 1.0)
    gcs.run(3.0)
    gcs.stream = None
    assert gcs.command(mav.MAV_CMD_NAV_RETURN_TO_LAUNCH).result == mav.MAV_RESULT_ACCEPTED
    assert gcs.ap.mode == ("AUTO.RTL" if personality == "px4" else "RTL")
    peak = 0.0

    def landed(g: Gcs) -> bool:
        nonlocal peak
        peak = max(peak, g.height_m)
        return g.ap.state.on_ground

    gcs.run(40.0, until=landed)
    s = gcs.ap.state
    assert s.on_ground
    assert peak == pytest.approx(2.5, abs=0.15)
    assert math.hypot(s.north_m, s.east_m) < 0.35  # home is where it armed


@pytest.mark.parametrize("gain", [0.5, 2.0])
def test_a_landing_flies_to_its_spot_with_the_firmwares_position_gain(
    personality: Personality, gain: float
) -> None:
    """LAND closes on its spot (the stopping point where it began) at the firmware's own
    position gain (PX4 ``MPC_XY_P`` 0.95/s, ArduPilot ``PSC_POSXY_P`` 1.0/s by default),
    set in flight: it is read at every use."""
    default = {"px4": 0.95, "ardupilot": 1.0}[personality]
    assert Gcs(personality).ap.flight.gains.position_per_s == pytest.approx(default)
    gcs = Gcs(personality)
    gcs.take_off(3.0)
    gcs.start_external()
    gcs.stream = velocity_ned(1.0)
    gcs.run(3.0)
    gcs.stream = None
    gcs.set_param({"px4": "MPC_XY_P", "ardupilot": "PSC_POSXY_P"}[personality], gain)
    mode = "AUTO.LAND" if personality == "px4" else "LAND"
    assert gcs.set_mode(mode).result == mav.MAV_RESULT_ACCEPTED
    for _ in range(5):  # the command of the tick just run, of the state it ended in
        gcs.run(0.1)
        spot, s, command = gcs.ap.flight.land_over, gcs.ap.state, gcs.ap.command
        assert spot is not None and isinstance(command, VelocityNed)
        off = (spot.north_m - s.north_m, spot.east_m - s.east_m)
        assert math.hypot(*off) > 0.1  # still closing in
        asked = (command.v_north_m_s, command.v_east_m_s)
        assert asked == pytest.approx((gain * off[0], gain * off[1]), abs=1e-9)
