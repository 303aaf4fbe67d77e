"""Test harness: a ground station that drives the autopilot over MAVLink bytes in simulated time.

Everything goes through the real codec both ways (the autopilot's :class:`AutopilotLink`
and the station's own :class:`Codec`), so headers, sequence numbers and CRCs are real;
no sockets: time is simulated and advances only in :meth:`Gcs.run`.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Iterable

from sim.autopilot import Autopilot, AutopilotConfig, AutopilotLink, Codec, Message, mav
from sim.autopilot.firmware import Personality

NAN = math.nan
GCS_SYSTEM, GCS_COMPONENT = 255, 190
VELOCITY_YAW_RATE, VELOCITY_YAW, VELOCITY_ONLY = 0x5C7, 0x9C7, 0xDC7
POSITION_YAW = 0x9F8

PX4_MODES = {  # name -> (main, sub)
    "MANUAL": (1, 0),
    "ALTCTL": (2, 0),
    "POSCTL": (3, 0),
    "AUTO.TAKEOFF": (4, 2),
    "AUTO.LOITER": (4, 3),
    "AUTO.MISSION": (4, 4),
    "AUTO.RTL": (4, 5),
    "AUTO.LAND": (4, 6),
    "AUTO.PRECLAND": (4, 9),
    "OFFBOARD": (6, 0),
    "STABILIZED": (7, 0),
}
ARDUPILOT_MODES = {
    "STABILIZE": 0,
    "ALT_HOLD": 2,
    "AUTO": 3,
    "GUIDED": 4,
    "LOITER": 5,
    "RTL": 6,
    "LAND": 9,
    "POSHOLD": 16,
    "BRAKE": 17,
}


def command_long(command: int, *params: float, target: int = 1) -> Message:
    p = list(params) + [0.0] * (7 - len(params))
    return mav.MAVLink_command_long_message(target, 1, command, 0, *p)


def velocity_ned(vn: float, ve: float = 0.0, vd: float = 0.0, yaw: float = 0.0) -> Message:
    return mav.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, mav.MAV_FRAME_LOCAL_NED, VELOCITY_YAW, 0, 0, 0, vn, ve, vd, 0, 0, 0, yaw, 0
    )


def velocity_body(
    forward: float, right: float = 0.0, down: float = 0.0, yaw_rate: float = 0.0
) -> Message:
    return mav.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, mav.MAV_FRAME_BODY_NED, VELOCITY_YAW_RATE, 0, 0, 0, forward, right, down,
        0, 0, 0, 0, yaw_rate,
    )  # fmt: skip


def position_ned(north: float, east: float, down: float, yaw: float = 0.0) -> Message:
    return mav.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, mav.MAV_FRAME_LOCAL_NED, POSITION_YAW, north, east, down, 0, 0, 0, 0, 0, 0,
        yaw, 0,
    )  # fmt: skip


def manual_control(x: int = 0, y: int = 0, z: int = 500, r: int = 0) -> Message:
    return mav.MAVLink_manual_control_message(1, x, y, z, r, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)


class Gcs:
    """A ground station (system 255, component 190) flying one autopilot."""

    def __init__(self, personality: Personality, config: AutopilotConfig | None = None) -> None:
        self.ap = Autopilot(personality, config)
        self.personality = personality
        self.link = AutopilotLink(self.ap)
        self.codec = Codec(GCS_SYSTEM, GCS_COMPONENT)
        self.t = 0.0
        self.received: list[tuple[float, Message]] = []
        self.stream: Message | None = None  # resent at stream_hz while set
        self.stream_hz = 20.0
        self._next_stream_s = 0.0
        self.run(0.0)

    # -- sending and time ------------------------------------------------------------

    def send(self, *messages: Message) -> None:
        for msg in messages:
            self.link.feed_datagram(self.codec.encode(msg))

    def run(
        self, seconds: float, until: Callable[[Gcs], bool] | None = None, dt: float = 0.02
    ) -> list[Message]:
        """Advance simulated time (streaming the setpoint); what arrived meanwhile."""
        start = len(self.received)
        end = self.t + seconds
        while True:
            if self.stream is not None and self.t >= self._next_stream_s - 1e-9:
                self.send(self.stream)
                self._next_stream_s = self.t + 1.0 / self.stream_hz
            for frame in self.link.step(self.t):
                self.received.extend((self.t, m) for m in self.codec.feed_datagram(frame))
            if (until is not None and until(self)) or self.t >= end - 1e-9:
                break
            self.t = round(self.t + dt, 9)
        return [m for _, m in self.received[start:]]

    def exchange(self, *messages: Message, seconds: float = 0.0) -> list[Message]:
        """Send, then step: the replies (and any telemetry due meanwhile)."""
        self.send(*messages)
        return self.run(seconds)

    # -- reading ---------------------------------------------------------------------

    def of_type(self, name: str, messages: Iterable[Message] | None = None) -> list[Message]:
        pool = messages if messages is not None else (m for _, m in self.received)
        return [m for m in pool if m.get_type() == name]

    def last(self, name: str) -> Message:
        found = self.of_type(name)
        assert found, f"no {name} received"
        return found[-1]

    def texts(self, messages: Iterable[Message] | None = None) -> list[str]:
        return [str(m.text) for m in self.of_type("STATUSTEXT", messages)]

    def heartbeat(self) -> Message:
        beats = [m for m in self.of_type("HEARTBEAT") if m.get_srcComponent() == 1]
        assert beats, "no autopilot heartbeat"
        return beats[-1]

    # -- commands --------------------------------------------------------------------

    def command(self, command: int, *params: float, target: int = 1) -> Message:
        """Send a COMMAND_LONG; its COMMAND_ACK."""
        replies = self.exchange(command_long(command, *params, target=target))
        acks = [m for m in self.of_type("COMMAND_ACK", replies) if m.command == command]
        assert len(acks) == 1, f"expected one ACK for {command}, got {acks}"
        return acks[0]

    def set_mode(self, name: str) -> Message:
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.personality == "px4":
            main, sub = PX4_MODES[name]
            return self.command(mav.MAV_CMD_DO_SET_MODE, base, main, sub)
        return self.command(mav.MAV_CMD_DO_SET_MODE, base, ARDUPILOT_MODES[name])

    def upload_waypoint(self, height_m: float = 3.0) -> None:
        """A one-waypoint mission above the origin (after ArduPilot's home item)."""
        frame = mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
        lat, lon = round(self.ap.origin.lat_deg * 1e7), round(self.ap.origin.lon_deg * 1e7)
        count = 2 if self.personality == "ardupilot" else 1
        self.send(mav.MAVLink_mission_count_message(1, 1, count, 0))
        for seq in range(count):
            item = mav.MAVLink_mission_item_int_message(
                1, 1, seq, frame, mav.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0, lat, lon,
                height_m, 0,
            )  # fmt: skip
            replies = self.exchange(item)
        acks = self.of_type("MISSION_ACK", replies)
        assert acks and acks[-1].type == mav.MAV_MISSION_ACCEPTED, acks

    def arm(self, force: bool = False) -> Message:
        return self.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196 if force else 0)

    def disarm(self, force: bool = False) -> Message:
        return self.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196 if force else 0)

    def set_param(self, name: str, value: float, param_type: int = 9) -> list[Message]:
        """PARAM_SET, with an integer encoded the personality's way; the PARAM_VALUEs."""
        wire = float(value)
        if param_type != mav.MAV_PARAM_TYPE_REAL32 and self.personality == "px4":
            wire = struct.unpack("<f", struct.pack("<i", int(value)))[0]  # bytewise
        msg = mav.MAVLink_param_set_message(1, 1, name.encode(), wire, param_type)
        return self.of_type("PARAM_VALUE", self.exchange(msg))

    @property
    def height_m(self) -> float:
        return -self.ap.state.down_m

    def take_off(self, height_m: float = 1.5) -> None:
        """Arm and climb to ``height_m`` the way each firmware's clients do."""
        if self.personality == "px4":
            self.set_param("MIS_TAKEOFF_ALT", height_m)
            assert self.arm().result == mav.MAV_RESULT_ACCEPTED
            ack = self.command(mav.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, NAN)
        else:
            assert self.set_mode("GUIDED").result == mav.MAV_RESULT_ACCEPTED
            assert self.arm().result == mav.MAV_RESULT_ACCEPTED
            ack = self.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, height_m)
        assert ack.result == mav.MAV_RESULT_ACCEPTED
        self.run(15.0, until=lambda g: g.ap.flight.takeoff is None and g.height_m > 1.0)
        assert abs(self.height_m - height_m) < 0.15

    def start_external(self) -> None:
        """Stream a zero velocity, then switch to OFFBOARD / GUIDED."""
        self.stream = velocity_ned(0.0)
        self.run(1.2)
        mode = "OFFBOARD" if self.personality == "px4" else "GUIDED"
        assert self.set_mode(mode).result == mav.MAV_RESULT_ACCEPTED
        assert self.ap.mode == mode
