"""One small mission, flown through pymavlink, and what a ground station sees of it.

The mission: take off to 3 m, a waypoint 4 m north (hold 1 s, 0.5 m radius), a speed change
to 2 m/s, a 1 s loiter 4 m north and 4 m east; no landing, so the end shows each
firmware's own ending. ArduPilot's list starts with its home item (seq 0). The same
mission and the same observations serve the bundled SITL and the real firmware.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from typing import Any

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

MAV = mavutil.mavlink
COMPLETE = 5  # MAV_MISSION_STATE_COMPLETE
# what both real firmwares report for this mission (ArduCopter 4.7, PX4 SIH, measured):
# the waypoint's MISSION_ITEM_REACHED carries the seq of the speed change after it; PX4
# sends the newest reached seq at its stream's rate, so on a loaded machine the waypoint's
# own seq comes too (seen once in a suite run beside other flights)
EXPECTED_REACHED = {"ardupilot": ([1, 3, 4],), "px4": ([0, 2, 3], [0, 1, 2, 3])}
# ArduCopter's words for it, in this order (among others)
ARDUPILOT_TEXTS = [
    "Mission: 1 Takeoff", "Mission: 2 WP", "Reached command #2", "Mission: 3 ChangeSpeed",
    "Mission: 4 LoitTime", "Reached command #4",
]  # fmt: skip
END_MODE = {"ardupilot": 3, "px4": (4 << 16) | (3 << 24)}  # AUTO stays; PX4 AUTO.LOITER


def mission_items(kind: str, lat: int, lon: int) -> list[tuple[Any, ...]]:
    """(frame, command, p1..p4, x, y, z) of the mission, around lat/lon (degE7)."""
    north = round(4.0 / 111_319.5 * 1e7)
    east = round(4.0 / (111_319.5 * math.cos(math.radians(lat / 1e7))) * 1e7)
    rel, nan = MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, math.nan if kind == "px4" else 0.0
    items: list[tuple[Any, ...]] = []
    if kind == "ardupilot":
        items.append((MAV.MAV_FRAME_GLOBAL_INT, MAV.MAV_CMD_NAV_WAYPOINT, 0, 0, 0, 0, lat, lon, 0))
    return [
        *items,
        (rel, MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, nan, lat, lon, 3.0),
        (rel, MAV.MAV_CMD_NAV_WAYPOINT, 1.0, 0.5, 0, nan, lat + north, lon, 3.0),
        (MAV.MAV_FRAME_MISSION, MAV.MAV_CMD_DO_CHANGE_SPEED, 1, 2.0, -1, 0, 0, 0, 0),
        (rel, MAV.MAV_CMD_NAV_LOITER_TIME, 1.0, 0, 0, nan, lat + north, lon + east, 3.0),
    ]


@dataclass
class Seen:
    """What the ground station saw."""

    reached: list[int] = field(default_factory=list)  # MISSION_ITEM_REACHED, repeats dropped
    current: list[tuple[int, int, int]] = field(default_factory=list)  # seq, total, state
    custom_mode: int | None = None
    armed: bool = False
    relative_alt_m: float = 0.0
    lat: int = 0
    lon: int = 0
    texts: list[str] = field(default_factory=list)


class Station:
    """A pymavlink ground station on ``url`` for autopilot ``system``."""

    def __init__(self, url: str | Any, timeout_s: float = 30.0) -> None:
        """On a URL, or on an open pymavlink connection."""
        if isinstance(url, str):
            url = mavutil.mavlink_connection(url, source_system=255, source_component=190)
        self.conn = url
        self.seen = Seen()
        self.system = 0
        deadline = time.monotonic() + timeout_s
        while self.system == 0:
            assert time.monotonic() < deadline, f"no HEARTBEAT on {url}"
            self.conn.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            hb = self.conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
            if hb is not None and hb.get_srcComponent() == 1:
                self.system = hb.get_srcSystem()
        self._beat = 0.0
        self.start = (0, 0)  # where the mission began (degE7)

    def pump(self, wall_s: float, until: Any = None) -> Any:
        end = time.monotonic() + wall_s
        while time.monotonic() < end:
            if time.monotonic() - self._beat > 0.5:
                self.conn.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                self._beat = time.monotonic()
            msg = self.conn.recv_match(blocking=True, timeout=0.05)
            if msg is None or msg.get_srcSystem() != self.system:
                continue
            self._note(msg)
            if until is not None and until(msg):
                return msg
        return None

    def _note(self, msg: Any) -> None:
        kind, s = msg.get_type(), self.seen
        if kind == "MISSION_ITEM_REACHED" and (not s.reached or s.reached[-1] != msg.seq):
            s.reached.append(int(msg.seq))
        elif kind == "MISSION_CURRENT":
            key = (int(msg.seq), int(msg.total), int(msg.mission_state))
            if not s.current or s.current[-1] != key:
                s.current.append(key)
        elif kind == "HEARTBEAT" and msg.get_srcComponent() == 1:
            s.custom_mode = int(msg.custom_mode)
            s.armed = bool(msg.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED)
        elif kind == "GLOBAL_POSITION_INT":
            s.relative_alt_m, s.lat, s.lon = msg.relative_alt / 1000.0, msg.lat, msg.lon
        elif kind == "STATUSTEXT":
            s.texts.append(str(msg.text))

    def command(self, command: int, *params: float, wall_s: float = 5.0) -> int:
        p = list(params) + [0.0] * (7 - len(params))
        self.conn.mav.command_long_send(self.system, 1, command, 0, *p)
        ack = self.pump(wall_s, lambda m: m.get_type() == "COMMAND_ACK" and m.command == command)
        assert ack is not None, f"no COMMAND_ACK for {command}"
        return int(ack.result)

    def upload(self, items: list[tuple[Any, ...]]) -> int:
        """Upload the mission item by item as asked; the MISSION_ACK type."""
        self.conn.mav.mission_count_send(self.system, 1, len(items), 0)
        while True:
            asked = self.pump(5.0, lambda m: m.get_type() in (
                "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"))  # fmt: skip
            assert asked is not None, "the upload stalled"
            if asked.get_type() == "MISSION_ACK":
                return int(asked.type)
            frame, command, p1, p2, p3, p4, x, y, z = items[asked.seq]
            self.conn.mav.mission_item_int_send(
                self.system, 1, asked.seq, frame, command, 0, 1, p1, p2, p3, p4, int(x), int(y),
                z, 0,
            )  # fmt: skip

    def position(self, wall_s: float) -> tuple[int, int]:
        got = self.pump(wall_s, lambda m: m.get_type() == "GLOBAL_POSITION_INT" and m.lat != 0)
        assert got is not None, "no GLOBAL_POSITION_INT"
        return int(got.lat), int(got.lon)

    def fly_mission(self, kind: str, wall_s: float, after_wall_s: float) -> Seen:
        """Upload the mission here, arm (ArduPilot in GUIDED), MISSION_START; watch it end."""
        lat, lon = self.position(5.0)
        assert self.upload(mission_items(kind, lat, lon)) == MAV.MAV_MISSION_ACCEPTED
        if kind == "ardupilot":
            assert self.command(MAV.MAV_CMD_DO_SET_MODE, 1, 4) == MAV.MAV_RESULT_ACCEPTED
        self.start = (lat, lon)
        assert self.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1) == MAV.MAV_RESULT_ACCEPTED
        assert self.command(MAV.MAV_CMD_MISSION_START, 0, 0) == MAV.MAV_RESULT_ACCEPTED
        ended = self.pump(wall_s, lambda m: m.get_type() == "MISSION_CURRENT"
                          and m.mission_state == COMPLETE)  # fmt: skip
        assert ended is not None, f"the mission did not end: {self.seen}"
        self.pump(after_wall_s)
        return self.seen


def check_observed(kind: str, seen: Seen, start: tuple[int, int]) -> None:
    """The sequence both real firmwares show, and their ending over the last point."""
    assert seen.reached in EXPECTED_REACHED[kind], seen
    if kind == "ardupilot":
        said = [t for t in seen.texts if t.startswith(("Mission:", "Reached command"))]
        assert _deduplicated(said) == ARDUPILOT_TEXTS, said
    assert seen.current[-1][2] == COMPLETE
    assert seen.custom_mode == END_MODE[kind] and seen.armed, seen
    assert abs(seen.relative_alt_m - 3.0) < 0.5, seen
    north = (seen.lat - start[0]) * 111_319.5 / 1e7
    east = (seen.lon - start[1]) * 111_319.5 * math.cos(math.radians(start[0] / 1e7)) / 1e7
    assert math.hypot(north - 4.0, east - 4.0) < 1.0, (north, east)


def _deduplicated(texts: list[str]) -> list[str]:
    """Without a text repeated at once (ArduCopter says "Mission: 1 Takeoff" twice)."""
    return [t for i, t in enumerate(texts) if i == 0 or texts[i - 1] != t]
