"""COMMAND_LONG (#76) and COMMAND_INT (#75): every command gets a COMMAND_ACK.

Supported commands and their results:

- COMPONENT_ARM_DISARM (400): param1 1 arm / 0 disarm, param2 21196 forces.
- DO_SET_MODE (176): param1 must have MAV_MODE_FLAG_CUSTOM_MODE_ENABLED; param2 (and for
  PX4 param3) select the mode; modes the SITL lacks are DENIED.
- MISSION_START (300): the mission mode (ArduPilot AUTO, PX4 AUTO.MISSION), from item
  param1 when > 0; DO_SET_MISSION_CURRENT (224): the current mission item.
- NAV_TAKEOFF (22): COMMAND_LONG param7 in the firmware's default frame (PX4 AMSL,
  ArduPilot above home); COMMAND_INT ``z`` in its frame (global = AMSL, relative = above
  home). NAV_LAND (21), NAV_RETURN_TO_LAUNCH (20).
- SET_MESSAGE_INTERVAL (511), GET_MESSAGE_INTERVAL (510, answered with MESSAGE_INTERVAL),
  REQUEST_MESSAGE (512: AUTOPILOT_VERSION, HOME_POSITION or any streamed message),
  REQUEST_AUTOPILOT_CAPABILITIES (520).

ACCEPTED when done; DENIED (with a STATUSTEXT saying why) when the command is invalid in the
current state or has invalid parameters; TEMPORARILY_REJECTED for PX4 OFFBOARD before the
setpoint stream; UNSUPPORTED for any other command. (Real ArduPilot answers most refusals
with FAILED; the SITL uses DENIED for both personalities.)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple

from gcs.mavlink.dialect import Message, mav
from sim.autopilot.firmware import AltitudeFrame
from sim.autopilot.flight import CommandVerdict
from sim.autopilot.mission_flight import set_current
from sim.autopilot.telemetry import STREAMS, autopilot_version, home_position

if TYPE_CHECKING:
    from sim.autopilot.autopilot import Autopilot

__all__ = ["CommandArgs", "handle_command"]

_FORCE_MAGIC = 21196
_ACCEPTED, _DENIED = mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_DENIED
_STREAM_NAMES = {msg_id: name for name, (msg_id, _) in STREAMS.items()}
_AMSL_FRAMES = frozenset({mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_INT})
_RELATIVE_FRAMES = frozenset(
    {
        mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        mav.MAV_FRAME_GLOBAL_TERRAIN_ALT, mav.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    }
)  # fmt: skip


class CommandArgs(NamedTuple):
    """A command from either message: param1..7 (COMMAND_INT x, y, z as 5, 6, 7)."""

    command: int
    params: tuple[float, ...]  # seven of them
    frame: int | None  # COMMAND_INT's frame; None for COMMAND_LONG

    @classmethod
    def of(cls, msg: Message) -> CommandArgs:
        if msg.get_msgId() == mav.MAVLINK_MSG_ID_COMMAND_INT:
            p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z)
            return cls(int(msg.command), tuple(float(v) for v in p), int(msg.frame))
        p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        return cls(int(msg.command), tuple(float(v) for v in p), None)


Reply = tuple[CommandVerdict, list[Message]]


def _invalid(ap: Autopilot, what: str) -> Reply:
    return ap.flight.refuse(ap.time_s, f"Command rejected: {what}"), []


def _arm_disarm(ap: Autopilot, req: CommandArgs) -> Reply:
    p1, p2 = req.params[0], req.params[1]
    force = math.isfinite(p2) and round(p2) == _FORCE_MAGIC
    if p1 == 1.0:
        return ap.flight.arm(ap.time_s, force), []
    if p1 == 0.0:
        return ap.flight.disarm(ap.time_s, force), []
    return _invalid(ap, "arm param1 must be 0 or 1")


def _set_mode(ap: Autopilot, req: CommandArgs) -> Reply:
    p1, p2, p3 = req.params[:3]
    fw = ap.firmware
    if not (math.isfinite(p1) and int(p1) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED):
        return ap.flight.refuse(ap.time_s, fw.text("mode_custom_only")), []
    if not (math.isfinite(p2) and 0.0 <= p2 < 2.0**32):
        return ap.flight.refuse(ap.time_s, fw.text("mode_unknown")), []
    spec = fw.mode_for_command(p2, p3 if math.isfinite(p3) and 0.0 <= p3 < 256.0 else 0.0)
    if spec is None:
        return ap.flight.refuse(ap.time_s, fw.text("mode_unknown")), []
    return ap.flight.request_mode(ap.time_s, spec), []


def _takeoff(ap: Autopilot, req: CommandArgs) -> Reply:
    frame: AltitudeFrame = "default"
    if req.frame is not None:
        if req.frame in _AMSL_FRAMES:
            frame = "amsl"
        elif req.frame in _RELATIVE_FRAMES:
            frame = "relative"
        else:
            return _invalid(ap, f"take-off frame {req.frame}")
    altitude = req.params[6]
    if math.isfinite(altitude) and abs(altitude) > 20_000.0:
        return _invalid(ap, "take-off altitude out of range")
    return ap.flight.request_takeoff(ap.time_s, altitude, frame), []


def _land(ap: Autopilot, req: CommandArgs) -> Reply:
    return ap.flight.request_land(ap.time_s), []


def _rtl(ap: Autopilot, req: CommandArgs) -> Reply:
    return ap.flight.request_rtl(ap.time_s), []


def _mission_start(ap: Autopilot, req: CommandArgs) -> Reply:
    """MISSION_START (300): the mission mode, from item param1 when it is given (> 0)."""
    first = req.params[0]
    if math.isfinite(first) and first > 0 and set_current(ap.flight, ap.time_s, int(first)):
        return _invalid(ap, f"no mission item {first:g}")
    mode = ap.firmware.mode(ap.firmware.mission_mode)
    return ap.flight.request_mode(ap.time_s, mode), []


def _set_mission_current(ap: Autopilot, req: CommandArgs) -> Reply:
    """DO_SET_MISSION_CURRENT (224): as MISSION_SET_CURRENT, acknowledged."""
    seq = req.params[0]
    refusal = set_current(ap.flight, ap.time_s, int(seq)) if math.isfinite(seq) else "bad seq"
    if refusal is not None:
        return ap.flight.refuse(ap.time_s, refusal), []
    return CommandVerdict(_ACCEPTED), []


def _message_id(value: float) -> int | None:
    if math.isfinite(value) and 0.0 <= value < 2.0**24 and value == int(value):
        return int(value)
    return None


def _stream_name(ap: Autopilot, msg_id: int | None) -> str | None:
    """The streamable message of ``msg_id`` that this firmware has (None: none)."""
    name = _STREAM_NAMES.get(msg_id) if msg_id is not None else None
    return None if name in ap.firmware.missing_streams else name


def _set_interval(ap: Autopilot, req: CommandArgs) -> Reply:
    msg_id, interval = _message_id(req.params[0]), req.params[1]
    name = _stream_name(ap, msg_id)
    if name is None:
        return _invalid(ap, f"cannot stream message {req.params[0]:g}")
    if not (math.isfinite(interval) and (interval >= 0.0 or interval == -1.0)):
        return _invalid(ap, "interval must be > 0, 0 or -1")
    ap.streams.set_interval_us(name, interval, ap.time_s)
    return CommandVerdict(_ACCEPTED), []


def _get_interval(ap: Autopilot, req: CommandArgs) -> Reply:
    msg_id = _message_id(req.params[0])
    if msg_id is None:
        return _invalid(ap, "bad message id")
    name = _stream_name(ap, msg_id)
    interval_us = 0  # not available
    if name is not None:
        interval = ap.streams.interval_s(name)
        interval_us = -1 if math.isinf(interval) else round(interval * 1e6)
    return CommandVerdict(_ACCEPTED), [mav.MAVLink_message_interval_message(msg_id, interval_us)]


def _request_message(ap: Autopilot, req: CommandArgs) -> Reply:
    msg_id = _message_id(req.params[0])
    snapshot = ap.snapshot()
    if msg_id == mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
        return CommandVerdict(_ACCEPTED), [autopilot_version(snapshot)]
    if msg_id == mav.MAVLINK_MSG_ID_HOME_POSITION:
        return CommandVerdict(_ACCEPTED), [home_position(snapshot)]
    name = _stream_name(ap, msg_id)
    if name is None:
        return CommandVerdict(_DENIED, "message not available"), []
    return CommandVerdict(_ACCEPTED), [STREAMS[name][1](snapshot)]


def _capabilities(ap: Autopilot, req: CommandArgs) -> Reply:
    if req.params[0] != 1.0:
        return _invalid(ap, "param1 must be 1")
    return CommandVerdict(_ACCEPTED), [autopilot_version(ap.snapshot())]


_HANDLERS: dict[int, Callable[[Autopilot, CommandArgs], Reply]] = {
    mav.MAV_CMD_COMPONENT_ARM_DISARM: _arm_disarm,
    mav.MAV_CMD_DO_SET_MODE: _set_mode,
    mav.MAV_CMD_NAV_TAKEOFF: _takeoff,
    mav.MAV_CMD_NAV_LAND: _land,
    mav.MAV_CMD_NAV_RETURN_TO_LAUNCH: _rtl,
    mav.MAV_CMD_MISSION_START: _mission_start,
    mav.MAV_CMD_DO_SET_MISSION_CURRENT: _set_mission_current,
    mav.MAV_CMD_SET_MESSAGE_INTERVAL: _set_interval,
    mav.MAV_CMD_GET_MESSAGE_INTERVAL: _get_interval,
    mav.MAV_CMD_REQUEST_MESSAGE: _request_message,
    mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: _capabilities,
}


def handle_command(ap: Autopilot, req: CommandArgs, sender: tuple[int, int]) -> list[Message]:
    """Run a command; the COMMAND_ACK (to ``sender``) first, then any answer."""
    handler = _HANDLERS.get(req.command)
    verdict, extra = (
        (CommandVerdict(mav.MAV_RESULT_UNSUPPORTED), []) if handler is None else handler(ap, req)
    )
    ack = mav.MAVLink_command_ack_message(req.command, verdict.result, 0, 0, *sender)
    return [ack, *extra]
