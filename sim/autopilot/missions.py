"""The MAVLink mission protocol: mission, fence and rally lists kept, uploaded and read back.

What QGroundControl and MAVProxy do on every connect (``MISSION_REQUEST_LIST`` for the
mission, the fence and the rally points) is answered with the list's ``MISSION_COUNT``
and then, item by item, ``MISSION_ITEM_INT``; an upload (``MISSION_COUNT`` from the
ground, then the autopilot asking each item with ``MISSION_REQUEST_INT``) is stored and
acknowledged with ``MISSION_ACK``; ``MISSION_CLEAR_ALL`` empties a list. Items sent as the
older float ``MISSION_ITEM`` are stored as ``MISSION_ITEM_INT`` (degrees x 1e7).

The mission list is flown in ArduPilot AUTO and PX4 AUTO.MISSION (``mission_flight``);
``current`` is its current item (MISSION_SET_CURRENT moves it). An item of a command the
firmware does not know is refused with MAV_MISSION_UNSUPPORTED at that item, as both
firmwares do (ArduCopter 4.7 keeps the items before it as the new mission, PX4 keeps the
old mission: ``keep_partial``); PX4 also refuses an item without a position (DO,
CONDITION, NAV_DELAY) in a global frame (it wants MAV_FRAME_MISSION); local frames are
refused by both (MAV_MISSION_UNSUPPORTED_FRAME). ArduPilot's guided goto (an item with
``current`` 2) never reaches the store: ``handlers`` flies it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from gcs.mavlink.dialect import Message, mav

__all__ = ["MissionStore", "ardupilot_item_check", "known_command", "px4_item_check"]

_TYPES = (mav.MAV_MISSION_TYPE_MISSION, mav.MAV_MISSION_TYPE_FENCE, mav.MAV_MISSION_TYPE_RALLY)
_MAX_ITEMS = 1000  # more is refused as "no space", as a firmware's storage would
# what a firmware's mission storage knows: NAV 16-95, CONDITION 112-159, DO 176-252 and the
# camera/gimbal range 2000-2600 (ArduCopter refuses USER_1 31000 as UNSUPPORTED, measured)
_KNOWN_RANGES = ((16, 95), (112, 159), (176, 252), (2000, 2600))
# the frames each takes (measured: both refuse LOCAL_NED, LOCAL_OFFSET_NED and BODY_FRD
# items with MAV_MISSION_UNSUPPORTED_FRAME; PX4 refuses the terrain frame too)
_PX4_FRAMES = frozenset(
    {
        mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_INT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_FRAME_MISSION,
    }
)  # fmt: skip
_ARDUPILOT_FRAMES = _PX4_FRAMES | {
    mav.MAV_FRAME_GLOBAL_TERRAIN_ALT, mav.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
}  # fmt: skip
# PX4 takes only these in a global frame, every other item in MAV_FRAME_MISSION (measured:
# DO_CHANGE_SPEED and NAV_DELAY in GLOBAL_RELATIVE_ALT_INT are UNSUPPORTED)
_PX4_POSITIONED = frozenset(
    {
        mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_CMD_NAV_LOITER_UNLIM, mav.MAV_CMD_NAV_LOITER_TURNS,
        mav.MAV_CMD_NAV_LOITER_TIME, mav.MAV_CMD_NAV_RETURN_TO_LAUNCH, mav.MAV_CMD_NAV_LAND,
        mav.MAV_CMD_NAV_TAKEOFF, mav.MAV_CMD_NAV_LOITER_TO_ALT, mav.MAV_CMD_NAV_VTOL_TAKEOFF,
        mav.MAV_CMD_NAV_VTOL_LAND,
    }
)  # fmt: skip


def known_command(command: int) -> bool:
    return any(low <= command <= high for low, high in _KNOWN_RANGES)


def px4_item_check(item: Message) -> int:
    """PX4's refusal of one uploaded item (MAV_MISSION_ACCEPTED: taken)."""
    command, frame = int(item.command), int(item.frame)
    if frame not in _PX4_FRAMES:
        return int(mav.MAV_MISSION_UNSUPPORTED_FRAME)
    if not known_command(command):
        return int(mav.MAV_MISSION_UNSUPPORTED)
    if command not in _PX4_POSITIONED and frame != mav.MAV_FRAME_MISSION:
        return int(mav.MAV_MISSION_UNSUPPORTED)
    return int(mav.MAV_MISSION_ACCEPTED)


def ardupilot_item_check(item: Message) -> int:
    """ArduCopter's refusal of one uploaded item (MAV_MISSION_ACCEPTED: taken)."""
    if int(item.frame) not in _ARDUPILOT_FRAMES:
        return int(mav.MAV_MISSION_UNSUPPORTED_FRAME)
    return int(mav.MAV_MISSION_ACCEPTED if known_command(int(item.command))
               else mav.MAV_MISSION_UNSUPPORTED)  # fmt: skip


@dataclass
class _Upload:
    partner: tuple[int, int]
    count: int
    items: list[Message] = field(default_factory=list)


@dataclass
class MissionStore:
    """The three lists and the upload in progress (one at a time, per list)."""

    lists: dict[int, list[Message]] = field(default_factory=lambda: {t: [] for t in _TYPES})
    uploads: dict[int, _Upload] = field(default_factory=dict)
    current: int = 0  # the mission's current item
    item_check: Callable[[Message], int] = ardupilot_item_check
    keep_partial: bool = True  # a refused item leaves the items before it as the mission

    def handle(self, msg: Message, sender: tuple[int, int]) -> list[Message]:
        """The replies to one mission-protocol message from ``sender`` (system, component)."""
        kind = msg.get_type()
        mission_type = int(getattr(msg, "mission_type", 0))
        if kind == "MISSION_ACK":
            return []  # the end of a download: nothing to answer
        if mission_type not in self.lists and mission_type != mav.MAV_MISSION_TYPE_ALL:
            return [_ack(sender, mav.MAV_MISSION_UNSUPPORTED, mission_type)]
        if kind == "MISSION_CLEAR_ALL":
            for t in _TYPES if mission_type == mav.MAV_MISSION_TYPE_ALL else (mission_type,):
                self.lists[t] = []
                self.uploads.pop(t, None)
            self.current = 0
            return [_ack(sender, mav.MAV_MISSION_ACCEPTED, mission_type)]
        if mission_type == mav.MAV_MISSION_TYPE_ALL:
            return [_ack(sender, mav.MAV_MISSION_UNSUPPORTED, mission_type)]
        if kind == "MISSION_REQUEST_LIST":
            count = len(self.lists[mission_type])
            return [mav.MAVLink_mission_count_message(*sender, count, mission_type)]
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            return [self._item(sender, int(msg.seq), mission_type)]
        if kind == "MISSION_COUNT":
            return self._start_upload(sender, int(msg.count), mission_type)
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            return self._take_item(sender, msg, mission_type)
        return []

    def _item(self, sender: tuple[int, int], seq: int, mission_type: int) -> Message:
        current = self.current if mission_type == mav.MAV_MISSION_TYPE_MISSION else 0
        items = self.lists[mission_type]
        if not 0 <= seq < len(items):
            return _ack(sender, mav.MAV_MISSION_INVALID_SEQUENCE, mission_type)
        item = items[seq]
        return mav.MAVLink_mission_item_int_message(
            *sender, seq, item.frame, item.command, int(seq == current), item.autocontinue,
            item.param1, item.param2, item.param3, item.param4, item.x, item.y, item.z,
            mission_type,
        )  # fmt: skip

    def _start_upload(
        self, sender: tuple[int, int], count: int, mission_type: int
    ) -> list[Message]:
        if count > _MAX_ITEMS:
            return [_ack(sender, mav.MAV_MISSION_NO_SPACE, mission_type)]
        if count <= 0:
            self.lists[mission_type] = []
            self.uploads.pop(mission_type, None)
            return [_ack(sender, mav.MAV_MISSION_ACCEPTED, mission_type)]
        self.uploads[mission_type] = _Upload(sender, count)
        return [mav.MAVLink_mission_request_int_message(*sender, 0, mission_type)]

    def _take_item(self, sender: tuple[int, int], msg: Message, mission_type: int) -> list[Message]:
        upload = self.uploads.get(mission_type)
        if upload is None or upload.partner != sender:
            return [_ack(sender, mav.MAV_MISSION_DENIED, mission_type)]  # no upload of theirs
        expected = len(upload.items)
        if int(msg.seq) != expected:  # a repeat or a gap: ask again for the one we need
            return [mav.MAVLink_mission_request_int_message(*sender, expected, mission_type)]
        item = _as_int(msg)
        verdict = self.item_check(item) if mission_type == mav.MAV_MISSION_TYPE_MISSION else 0
        if verdict != mav.MAV_MISSION_ACCEPTED:
            del self.uploads[mission_type]
            if self.keep_partial:
                self.lists[mission_type], self.current = upload.items, 0
            return [_ack(sender, verdict, mission_type)]
        upload.items.append(item)
        if len(upload.items) < upload.count:
            return [mav.MAVLink_mission_request_int_message(*sender, expected + 1, mission_type)]
        self.lists[mission_type] = upload.items
        del self.uploads[mission_type]
        if mission_type == mav.MAV_MISSION_TYPE_MISSION:
            self.current = 0
        return [_ack(sender, mav.MAV_MISSION_ACCEPTED, mission_type)]


def _ack(sender: tuple[int, int], result: int, mission_type: int) -> Message:
    return mav.MAVLink_mission_ack_message(*sender, result, mission_type)


def _as_int(msg: Message) -> Message:
    """A MISSION_ITEM's coordinates as MISSION_ITEM_INT's (degrees x 1e7 in a global frame)."""
    if msg.get_type() == "MISSION_ITEM_INT":
        return msg
    x, y = msg.x, msg.y
    if msg.frame in (mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                     mav.MAV_FRAME_GLOBAL_TERRAIN_ALT):  # fmt: skip
        x, y = round(x * 1e7), round(y * 1e7)
    else:
        x, y = round(x * 1e4), round(y * 1e4)  # local frames: metres x 1e4
    return mav.MAVLink_mission_item_int_message(
        msg.target_system, msg.target_component, msg.seq, msg.frame, msg.command, msg.current,
        msg.autocontinue, msg.param1, msg.param2, msg.param3, msg.param4, x, y, msg.z,
        msg.mission_type,
    )  # fmt: skip
