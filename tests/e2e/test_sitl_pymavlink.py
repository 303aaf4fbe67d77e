"""The same flight with raw pymavlink messages, over UDP and over TCP (the SITL listens on
udpin or tcpin); and the setpoint-loss failsafe over the network."""

from __future__ import annotations

import math
import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

SPEED = 2.0
MAV = mavutil.mavlink


def _free_port(transport: str) -> int:
    kind = socket.SOCK_STREAM if transport == "tcp" else socket.SOCK_DGRAM
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Gcs:
    """A minimal ground station: heartbeats, commands with ACK and retries, telemetry."""

    def __init__(self, url: str) -> None:
        deadline = time.monotonic() + 15.0
        while True:
            try:
                self.conn = mavutil.mavlink_connection(url, source_system=255)
                break
            except OSError:
                assert time.monotonic() < deadline, "SITL did not start listening"
                time.sleep(0.2)
        self.last_hb = 0.0
        hb = None
        while hb is None:  # over UDP the SITL hears us only once it is up: keep beating
            assert time.monotonic() < deadline, "no HEARTBEAT from the SITL"
            self.beat()
            hb = self.conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
        assert hb.get_srcComponent() == 1 and hb.get_srcSystem() == 1
        self.latest: dict[str, Any] = {}

    def beat(self) -> None:
        if time.monotonic() - self.last_hb > 0.5:
            self.conn.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            self.last_hb = time.monotonic()

    def pump(self, wall_s: float = 0.0) -> None:
        """Read everything waiting (never blocking), for ``wall_s`` seconds."""
        end = time.monotonic() + wall_s
        while True:
            self.beat()
            while (msg := self.conn.recv_match(blocking=False)) is not None:
                self.latest[msg.get_type()] = msg
            if time.monotonic() >= end:
                return
            time.sleep(0.005)

    def command(self, command: int, *params: float) -> int:
        p = list(params) + [0.0] * (7 - len(params))
        for _ in range(6):
            self.conn.mav.command_long_send(1, 1, command, 0, *p)
            deadline = time.monotonic() + 0.5
            while time.monotonic() < deadline:
                self.beat()
                msg = self.conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.05)
                if msg is not None and msg.command == command:
                    return int(msg.result)
        raise AssertionError(f"no COMMAND_ACK for command {command}")

    def velocity(self, vn: float, ve: float = 0.0, vd: float = 0.0) -> None:
        self.conn.mav.set_position_target_local_ned_send(
            0, 1, 1, MAV.MAV_FRAME_LOCAL_NED, 0xDC7, 0, 0, 0, vn, ve, vd, 0, 0, 0, 0, 0
        )

    def body_velocity(self, forward: float, yaw_rate: float) -> None:
        self.conn.mav.set_position_target_local_ned_send(
            0, 1, 1, MAV.MAV_FRAME_BODY_NED, 0x5C7, 0, 0, 0, forward, 0, 0, 0, 0, 0, 0, yaw_rate
        )

    def stream(self, vn: float, sim_s: float) -> None:
        end = time.monotonic() + sim_s / SPEED
        while time.monotonic() < end:
            self.velocity(vn)
            self.pump(0.05)

    def stream_body(self, forward: float, yaw_rate: float, sim_s: float) -> None:
        end = time.monotonic() + sim_s / SPEED
        while time.monotonic() < end:
            self.body_velocity(forward, yaw_rate)
            self.pump(0.05)

    def wait(self, kind: str, predicate: Any, sim_s: float) -> Any:
        end = time.monotonic() + sim_s / SPEED
        while time.monotonic() < end:
            self.pump(0.02)
            msg = self.latest.get(kind)
            if msg is not None and predicate(msg):
                return msg
        raise AssertionError(f"timed out waiting for {kind}")


@contextmanager
def _sitl(personality: str, transport: str, speed: float = SPEED) -> Iterator[Gcs]:
    """``helipad sitl`` listening on udpin or tcpin, and a ground station connected to it."""
    port = _free_port(transport)
    proc = subprocess.Popen(
        [sys.executable, "-m", "gcs.cli", "sitl", "--personality", personality,
         "--mavlink", f"{transport}in:127.0.0.1:{port}", "--no-video", "--speed", str(speed)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        client = "tcp" if transport == "tcp" else "udpout"
        yield Gcs(f"{client}:127.0.0.1:{port}")
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=20)
        assert proc.returncode == 0, err


@pytest.fixture(params=["px4", "ardupilot"])
def gcs(request: pytest.FixtureRequest) -> Iterator[tuple[str, Gcs]]:
    with _sitl(request.param, "tcp") as g:
        yield request.param, g


# each personality and each transport once: the flight script depends on the personality
# only, the transport on neither (both transports carry both personalities in
# test_vehicle_conformance)
@pytest.mark.parametrize(("personality", "transport"), [("px4", "udp"), ("ardupilot", "tcp")])
def test_raw_pymavlink_flight(personality: str, transport: str) -> None:
    with _sitl(personality, transport) as g:
        _fly(personality, g)


def _fly(personality: str, g: Gcs) -> None:
    """Arm, take off to 1.5 m, 1 m/s north for 3 s, body velocity with a yaw rate, land."""
    accepted = MAV.MAV_RESULT_ACCEPTED
    if personality == "ardupilot":
        assert g.command(MAV.MAV_CMD_DO_SET_MODE, 1, 4) == accepted  # GUIDED
    else:
        g.conn.mav.param_set_send(1, 1, b"MIS_TAKEOFF_ALT", 1.5, MAV.MAV_PARAM_TYPE_REAL32)
    assert g.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1) == accepted
    takeoff_alt = 1.5 if personality == "ardupilot" else math.nan
    assert g.command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan,
                     takeoff_alt) == accepted  # fmt: skip
    g.wait("LOCAL_POSITION_NED", lambda m: m.z < -1.4, 20.0)
    g.pump(2.0 / SPEED)
    if personality == "px4":
        g.stream(0.0, 1.5)  # the setpoint stream first, then OFFBOARD
        assert g.command(MAV.MAV_CMD_DO_SET_MODE, 1, 6) == accepted
    north0 = g.latest["LOCAL_POSITION_NED"].x
    g.stream(1.0, 3.0)
    g.stream(0.0, 4.0)
    assert g.latest["LOCAL_POSITION_NED"].x - north0 == pytest.approx(3.0, rel=0.2)
    yaw0 = g.latest["ATTITUDE"].yaw
    g.stream_body(0.5, 0.5, 3.0)  # 0.5 m/s forward turning at 0.5 rad/s: about 86 degrees
    g.stream_body(0.0, 0.0, 2.0)
    turned = (g.latest["ATTITUDE"].yaw - yaw0 + 3 * math.pi) % (2 * math.pi) - math.pi
    assert math.degrees(turned) == pytest.approx(86.0, abs=25.0)
    assert g.command(MAV.MAV_CMD_NAV_LAND) == accepted
    g.wait("EXTENDED_SYS_STATE", lambda m: m.landed_state == MAV.MAV_LANDED_STATE_ON_GROUND, 30.0)
    g.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    g.wait("HEARTBEAT", lambda m: not m.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED, 10.0)


def test_setpoint_loss_failsafe_over_the_network(gcs: tuple[str, Gcs]) -> None:
    personality, g = gcs
    accepted = MAV.MAV_RESULT_ACCEPTED
    if personality == "ardupilot":
        assert g.command(MAV.MAV_CMD_DO_SET_MODE, 1, 4) == accepted
    assert g.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1) == accepted
    alt = 1.5 if personality == "ardupilot" else math.nan
    assert (
        g.command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, alt) == accepted
    )
    g.wait("LOCAL_POSITION_NED", lambda m: m.z < -1.0, 20.0)
    g.stream(0.0, 1.5)
    if personality == "px4":
        assert g.command(MAV.MAV_CMD_DO_SET_MODE, 1, 6) == accepted
    g.stream(0.5, 1.0)  # moving north, then the setpoints stop
    texts: list[str] = []
    end = time.monotonic() + 6.0 / SPEED
    while time.monotonic() < end:
        g.pump(0.02)
        msg = g.latest.pop("STATUSTEXT", None)
        if msg is not None:
            texts.append(msg.text)
    said = " ".join(texts).lower()
    assert "offboard" in said or "guided" in said or "timeout" in said or "lost" in said, texts
    speed = math.hypot(g.latest["LOCAL_POSITION_NED"].vx, g.latest["LOCAL_POSITION_NED"].vy)
    assert speed < 0.2  # each firmware stops the vehicle


def _reply(g: Gcs, kinds: list[str], timeout_s: float = 3.0) -> Any:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        g.beat()
        msg = g.conn.recv_match(type=kinds, blocking=True, timeout=0.05)
        if msg is not None:
            return msg
    raise AssertionError(f"no {kinds} in {timeout_s} s")


def test_a_mission_as_mavproxy_sends_it_and_broadcast_commands(gcs: tuple[str, Gcs]) -> None:
    """What a ground station does on connect and after: pymavlink's own waypoint loader
    (MAVProxy's) uploads a mission, reads it back, lists the fence; a DroneKit-style
    command addressed to system 0 is obeyed."""
    from pymavlink import mavwp

    personality, g = gcs
    loader = mavwp.MAVWPLoader(target_system=1, target_component=1)
    for i in range(3):
        loader.add(MAV.MAVLink_mission_item_int_message(
            1, 1, i, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV.MAV_CMD_NAV_WAYPOINT, 0, 1,
            0, 0, 0, 0, 473977420 + 100 * i, 85455940, 5.0 + i,
        ))  # fmt: skip
    g.conn.waypoint_count_send(loader.count())
    while True:
        asked = _reply(g, ["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"])
        if asked.get_type() == "MISSION_ACK":
            assert asked.type == MAV.MAV_MISSION_ACCEPTED
            break
        g.conn.mav.send(loader.wp(asked.seq))
    g.conn.waypoint_request_list_send()
    assert _reply(g, ["MISSION_COUNT"]).count == 3
    for seq in range(3):
        g.conn.mav.mission_request_int_send(1, 1, seq)
        item = _reply(g, ["MISSION_ITEM_INT"])
        assert (item.seq, item.x, item.z) == (seq, 473977420 + 100 * seq, 5.0 + seq)
    g.conn.mav.mission_ack_send(1, 1, MAV.MAV_MISSION_ACCEPTED)
    g.conn.mav.mission_request_list_send(1, 1, MAV.MAV_MISSION_TYPE_FENCE)
    assert _reply(g, ["MISSION_COUNT"]).count == 0
    if personality == "ardupilot":  # DroneKit: GUIDED, arm, take off, each to system 0
        g.conn.mav.command_long_send(0, 0, MAV.MAV_CMD_DO_SET_MODE, 0, 1, 4, 0, 0, 0, 0, 0)
        _reply(g, ["COMMAND_ACK"])
    g.conn.mav.command_long_send(0, 0, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    ack = _reply(g, ["COMMAND_ACK"])
    assert (ack.command, ack.result) == (MAV.MAV_CMD_COMPONENT_ARM_DISARM, MAV.MAV_RESULT_ACCEPTED)
    g.wait("HEARTBEAT", lambda m: m.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED, 5.0)
