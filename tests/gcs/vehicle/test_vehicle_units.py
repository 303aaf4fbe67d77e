"""The vehicle link's pure parts: URLs and config checks, mode names, frames, the setpoint
watchdog and LANDING_TARGET in each autopilot's frame (decoded by the SITL's own decoder)."""

from __future__ import annotations

import math

import pytest

from control.signals import Setpoint, Telemetry
from gcs.mavlink.codec import Codec
from gcs.mavlink.dialect import mav
from gcs.vehicle import (
    AutopilotKind,
    EventKind,
    LandedState,
    LandingTargetBody,
    ManualControl,
    VehicleConfig,
    VehicleConfigError,
    VehicleTelemetry,
    parse_url,
)
from gcs.vehicle.base import SetpointWatchdog, clean_setpoint
from gcs.vehicle.landing import landing_target_message
from gcs.vehicle.mavsdk_backend import mavsdk_url
from gcs.vehicle.state import body_velocity, mode_name
from sim.autopilot.inputs import decode_landing_target
from sim.autopilot.px4 import px4_custom_mode


@pytest.mark.parametrize(
    ("url", "kind", "host", "port"),
    [
        ("udpin:0.0.0.0:14540", "udpin", "0.0.0.0", 14540),
        ("udp://:14540", "udpin", "0.0.0.0", 14540),
        ("udpout:10.0.0.2:14550", "udpout", "10.0.0.2", 14550),
        ("udpout://10.0.0.2:14550", "udpout", "10.0.0.2", 14550),
        ("tcp:127.0.0.1:5760", "tcp", "127.0.0.1", 5760),
        ("tcp://127.0.0.1:5760", "tcp", "127.0.0.1", 5760),
        ("serial:/dev/ttyUSB0:57600", "serial", "/dev/ttyUSB0", 57600),
        ("/dev/ttyACM0:115200", "serial", "/dev/ttyACM0", 115200),
    ],
)
def test_urls(url: str, kind: str, host: str, port: int) -> None:
    e = parse_url(url)
    assert (e.kind, e.host, e.port) == (kind, host, port)


@pytest.mark.parametrize("url", ["udp:1.2.3.4", "http://x:80", "tcp:h:0", "udpin:h:70000", "x"])
def test_bad_urls_say_how_to_fix(url: str) -> None:
    with pytest.raises(VehicleConfigError, match=r"use udpin:HOST:PORT|port must be"):
        parse_url(url)


def test_mavsdk_urls() -> None:
    assert mavsdk_url("udpin:127.0.0.1:14540") == "udpin://127.0.0.1:14540"
    assert mavsdk_url("tcp:127.0.0.1:5760") == "tcpout://127.0.0.1:5760"


@pytest.mark.parametrize(
    ("field", "value", "hint"),
    [
        ("backend", "dronekit", "use pymavlink or mavsdk"),
        ("system_id", 0, "1..255"),
        ("setpoint_rate_hz", 0.5, "use 10..50"),
        ("link_timeout_s", -1.0, "must be > 0"),
        ("stale_hold_after_s", 0.2, "must exceed setpoint_timeout_s"),
        ("safe_action", "rtl", "use hold or land"),
        ("command_timeout_s", 0.1, "several tries"),
    ],
)
def test_config_errors_say_how_to_fix(field: str, value: object, hint: str) -> None:
    with pytest.raises(VehicleConfigError, match=hint):
        VehicleConfig(**{field: value})  # type: ignore[arg-type]
    assert isinstance(VehicleConfigError("x"), ValueError)


def test_mode_names() -> None:
    assert mode_name(AutopilotKind.PX4, px4_custom_mode(6)) == "OFFBOARD"
    assert mode_name(AutopilotKind.PX4, px4_custom_mode(4, 3)) == "AUTO.LOITER"
    assert mode_name(AutopilotKind.PX4, px4_custom_mode(4, 6)) == "AUTO.LAND"
    assert mode_name(AutopilotKind.ARDUPILOT, 4) == "GUIDED"
    assert mode_name(AutopilotKind.ARDUPILOT, 17) == "BRAKE"
    assert mode_name(AutopilotKind.ARDUPILOT, 99) == "MODE(99)"


def test_body_velocity_rotates_by_heading() -> None:
    f, r = body_velocity(1.0, 0.0, math.pi / 2)  # flying north while facing east
    assert f == pytest.approx(0.0, abs=1e-12) and r == pytest.approx(-1.0)
    f, r = body_velocity(0.0, 1.0, math.pi / 2)
    assert f == pytest.approx(1.0) and r == pytest.approx(0.0, abs=1e-12)


def test_watchdog_zero_then_hold() -> None:
    w = SetpointWatchdog(timeout_s=0.5, hold_after_s=3.0)
    w.set(Setpoint(forward_m_s=1.0), now_s=10.0)
    assert w.current(10.4) == (Setpoint(forward_m_s=1.0), None)
    assert w.current(10.6) == (Setpoint(), EventKind.SETPOINT_STALE)
    assert w.current(11.0) == (Setpoint(), None)
    assert w.current(13.1) == (Setpoint(), EventKind.SETPOINT_HOLD)
    assert w.current(20.0) == (Setpoint(), None)  # each event once
    w.set(Setpoint(right_m_s=0.5), now_s=20.0)
    assert w.current(20.1) == (Setpoint(right_m_s=0.5), None)
    never = SetpointWatchdog(timeout_s=0.5, hold_after_s=None)
    never.set(Setpoint(forward_m_s=1.0), 0.0)
    assert [never.current(t)[1] for t in (0.6, 5.0, 100.0)] == [
        EventKind.SETPOINT_STALE,
        None,
        None,
    ]


def test_watchdog_times_on_the_autopilots_clock() -> None:
    """At 4x the stale setpoint lasts 0.5 s of the autopilot's time: 0.125 s of wall."""
    rate = [4.0]
    w = SetpointWatchdog(timeout_s=0.5, hold_after_s=3.0, rate=lambda: rate[0])
    w.set(Setpoint(forward_m_s=1.0), now_s=100.0)
    assert w.current(100.12) == (Setpoint(forward_m_s=1.0), None)
    assert w.current(100.13) == (Setpoint(), EventKind.SETPOINT_STALE)
    assert w.age(100.25) == pytest.approx(1.0)
    rate[0] = 1.0  # the autopilot slows down (a loaded machine): its seconds count
    assert w.current(102.2) == (Setpoint(), None)  # 2.95 s of its time
    assert w.current(102.3) == (Setpoint(), EventKind.SETPOINT_HOLD)  # 3.05 s
    rate[0] = float("nan")  # unknown: one per wall second, never backwards
    assert w.age(102.0) == pytest.approx(3.05)
    assert w.age(103.3) == pytest.approx(4.05)


def test_vehicle_watchdog_follows_the_measured_clock_rate() -> None:
    from gcs.vehicle.mavlink_backend import MavlinkVehicle

    vehicle = MavlinkVehicle(VehicleConfig(url="udpin:127.0.0.1:14999", clock_speed=4.0))
    vehicle.watchdog.set(Setpoint(forward_m_s=1.0), 50.0)
    assert vehicle.watchdog.age(50.1) == pytest.approx(0.4)  # nominal 4x until measured
    vehicle.state.clock_rate = 2.0
    assert vehicle.watchdog.age(50.2) == pytest.approx(0.6)


def test_non_finite_setpoints_become_zero() -> None:
    sp = clean_setpoint(Setpoint(math.nan, 1.0, math.inf, -math.inf))
    assert sp == Setpoint(0.0, 1.0, 0.0, 0.0)


def test_manual_control_to_pilot_input() -> None:
    p = ManualControl(x=1000, y=-500, z=750, r=2000, buttons=0, source_system=255, t_s=3.0)
    pilot = p.to_pilot_input()
    assert (pilot.forward, pilot.right, pilot.up, pilot.yaw) == (1.0, -0.5, 0.5, 1.0)
    assert pilot.source == "manual_control" and pilot.stamp_s == 3.0


def _snap(local: tuple[float, float, float]) -> VehicleTelemetry:
    t = Telemetry(0.0, 1.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, True, True)
    return VehicleTelemetry(t, 0.0, "AUTO.LAND", LandedState.IN_AIR, 1.5, 1.5, local)


def _through_the_wire(msg: object) -> object:
    """Frame it with our codec, parse it with the SITL's: what the autopilot receives."""
    frame = Codec(245, 191).encode(msg)
    (parsed,) = Codec(1, 1).feed_datagram(frame)
    return parsed


def test_landing_target_px4_local_ned() -> None:
    target = LandingTargetBody(forward_m=1.0, right_m=0.5, down_m=2.0)
    msg = landing_target_message(AutopilotKind.PX4, target, _snap((10.0, 5.0, -2.0)), math.pi / 2)
    got = decode_landing_target(_through_the_wire(msg), now_s=1.0)
    assert got is not None and got.frame == mav.MAV_FRAME_LOCAL_NED and got.is_fresh(2.0)
    assert got.position == pytest.approx((10.0 - 0.5, 5.0 + 1.0, 0.0), abs=1e-5)  # facing east


def test_landing_target_px4_turns_the_offset_with_the_whole_attitude() -> None:
    # nose up by 0.1 rad: the belly (and the camera) looks ahead, so a pad straight below
    # the camera's axis lies 2 sin(0.1) m ahead of the vehicle, not under it
    t = Telemetry(0.0, 1.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, True, True, pitch_rad=0.1)
    snap = VehicleTelemetry(t, 0.0, "AUTO.PRECLAND", LandedState.IN_AIR, 2.0, 2.0, (0.0, 0.0, -2.0))
    msg = landing_target_message(AutopilotKind.PX4, LandingTargetBody(0.0, 0.0, 2.0), snap, 0.0)
    got = decode_landing_target(_through_the_wire(msg), now_s=1.0)
    assert got is not None and got.position is not None
    assert got.position[:2] == pytest.approx((2.0 * math.sin(0.1), 0.0), abs=1e-5)
    assert got.position[2] == pytest.approx(-2.0 + 2.0 * math.cos(0.1), abs=1e-5)


def test_landing_target_ardupilot_body_frd() -> None:
    target = LandingTargetBody(forward_m=1.0, right_m=0.5, down_m=2.0)
    msg = landing_target_message(AutopilotKind.ARDUPILOT, target, _snap((0.0, 0.0, 0.0)), 0.0)
    got = decode_landing_target(_through_the_wire(msg), now_s=1.0)
    assert got is not None and got.frame == mav.MAV_FRAME_BODY_FRD
    assert got.position == pytest.approx((1.0, 0.5, 2.0))
    assert got.distance_m == pytest.approx(math.sqrt(1 + 0.25 + 4), rel=1e-6)
    # ArduPilot's line of sight from angles: (-tan(angle_y), tan(angle_x), 1) * down
    assert -math.tan(got.angle_y_rad) * 2.0 == pytest.approx(1.0, rel=1e-5)
    assert math.tan(got.angle_x_rad) * 2.0 == pytest.approx(0.5, rel=1e-5)


def test_landing_target_needs_the_pad_below() -> None:
    with pytest.raises(ValueError, match="down_m > 0"):
        landing_target_message(AutopilotKind.ARDUPILOT, LandingTargetBody(0.0, 0.0, -1.0),
                               _snap((0.0, 0.0, 0.0)), 0.0)  # fmt: skip


class _Offboard:
    """MAVSDK's offboard plugin as the backend uses it: what was asked of it."""

    def __init__(self, _system: object = None) -> None:
        self.stopped = self.destroyed = 0
        self.sent: list[object] = []

    def stop_async(self, _callback: object) -> None:
        self.stopped += 1  # MAVSDK commands a hold here

    def set_velocity_body(self, sp: object) -> None:
        self.sent.append(sp)

    def destroy(self) -> None:
        self.destroyed += 1  # MAVSDK's resend of the last setpoint ends with the plugin


@pytest.mark.parametrize(("mode", "link_ok", "stops"), [
    ("OFFBOARD", True, True),  # ours, heard: MAVSDK's stop (and its hold) is right
    ("OFFBOARD", False, False),  # an outage: the mode known is from before it
    ("AUTO.LAND", True, False),  # the autopilot's own: no hold into it
])  # fmt: skip
def test_mavsdk_stops_its_stream_with_a_hold_only_when_heard_in_our_mode(
    mode: str, link_ok: bool, stops: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    from gcs.vehicle import mavsdk_backend
    from gcs.vehicle.mavsdk_backend import MavsdkVehicle

    monkeypatch.setattr(mavsdk_backend, "Offboard", _Offboard)
    vehicle = MavsdkVehicle(VehicleConfig(url="udpin:127.0.0.1:14999", backend="mavsdk"))
    offboard = _Offboard()
    vehicle._offboard = offboard  # type: ignore[assignment]
    vehicle._system = object()  # type: ignore[assignment]
    vehicle._streaming = True
    vehicle.state.mode, vehicle.state.link_ok = mode, link_ok
    vehicle.stop_streaming()
    assert not vehicle.streaming
    assert offboard.stopped == (1 if stops else 0)
    # else no hold and no resent zero (it would end PX4's offboard-loss landing): the
    # plugin, and MAVSDK's resend with it, is replaced by a fresh one that sends nothing
    assert offboard.sent == [] and offboard.destroyed == (0 if stops else 1)
    assert (vehicle._offboard is offboard) is stops
    assert vehicle._offboard.sent == []  # type: ignore[attr-defined]
