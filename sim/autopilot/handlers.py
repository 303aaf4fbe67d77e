"""What the autopilot does with each incoming message (commands are in ``commands``).

Addressing: a message that names a target system other than the autopilot's is ignored,
as is one for another component (0 and the autopilot's own component are both accepted).
Target system 0 (broadcast) is for every vehicle, as real ArduPilot and PX4 take it:
DroneKit, for one, addresses its take-off, velocity and goto commands to system 0.
Messages with no target (TIMESYNC, LANDING_TARGET, HEARTBEAT) are taken from anyone.
Messages of types the autopilot does not handle are ignored.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from gcs.mavlink.dialect import Message, mav, source_component, source_system
from sim.autopilot.commands import CommandArgs, handle_command
from sim.autopilot.geo import geodetic_to_ned
from sim.autopilot.inputs import decode_landing_target, decode_sticks, target_ground_ne
from sim.autopilot.mission_flight import mission_current, mission_status, set_current
from sim.autopilot.setpoints import decode_setpoint

if TYPE_CHECKING:
    from sim.autopilot.autopilot import Autopilot

__all__ = ["addressed", "handle_message"]


def addressed(msg: Message, system_id: int, component_id: int) -> bool:
    """Whether a message is for this autopilot (see the module docstring)."""
    target = getattr(msg, "target_system", getattr(msg, "target", None))
    if target is None:
        return True
    component = getattr(msg, "target_component", 0)
    if component not in (0, component_id):
        return False
    return target in (0, system_id)


def _sender(msg: Message) -> tuple[int, int]:
    return source_system(msg), source_component(msg)


def _command(ap: Autopilot, msg: Message) -> list[Message]:
    return handle_command(ap, CommandArgs.of(msg), _sender(msg))


def _set_mode(ap: Autopilot, msg: Message) -> list[Message]:
    """SET_MODE (#11, deprecated but still sent by pymavlink's ``set_mode``)."""
    result = mav.MAV_RESULT_DENIED
    spec = ap.firmware.mode_for_custom(int(msg.custom_mode))
    if not int(msg.base_mode) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        ap.flight.refuse(ap.time_s, ap.firmware.text("mode_custom_only"))
    elif spec is None:
        ap.flight.refuse(ap.time_s, ap.firmware.text("mode_unknown"))
    else:
        result = ap.flight.request_mode(ap.time_s, spec).result
    ack = mav.MAVLink_command_ack_message(mav.MAVLINK_MSG_ID_SET_MODE, result, 0, 0, *_sender(msg))
    return [ack]


def _setpoint(ap: Autopilot, msg: Message) -> list[Message]:
    fw = ap.firmware
    sp = decode_setpoint(
        msg, ap.time_s, ap.state, fw.setpoint_frames, fw.setpoint_limits(ap.params),
        ap.setpoint_bounds,
    )  # fmt: skip
    ap.flight.on_setpoint(ap.time_s, sp)
    return []


_RELATIVE_ALT = frozenset(
    {mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT}
)


def _global_setpoint(ap: Autopilot, msg: Message) -> list[Message]:
    """SET_POSITION_TARGET_GLOBAL_INT (DroneKit's ``simple_goto``): the same setpoint in
    the local NED frame (altitude AMSL, or above home for the relative and terrain
    frames: the SITL's floor is flat), then handled as SET_POSITION_TARGET_LOCAL_NED."""
    frame = int(msg.coordinate_frame)
    if frame not in (mav.MAV_FRAME_GLOBAL_INT, *_RELATIVE_ALT):
        ap.flight.on_setpoint(ap.time_s, f"frame {frame} unsupported")
        return []
    alt = float(msg.alt) + (
        ap.origin.alt_m - ap.flight.home.down_m if frame in _RELATIVE_ALT else 0.0
    )
    north, east, down = geodetic_to_ned(ap.origin, msg.lat_int / 1e7, msg.lon_int / 1e7, alt)
    local = mav.MAVLink_set_position_target_local_ned_message(
        msg.time_boot_ms, msg.target_system, msg.target_component, mav.MAV_FRAME_LOCAL_NED,
        msg.type_mask, north, east, down, msg.vx, msg.vy, msg.vz, msg.afx, msg.afy, msg.afz,
        msg.yaw, msg.yaw_rate,
    )  # fmt: skip
    return _setpoint(ap, local)


def _manual(ap: Autopilot, msg: Message) -> list[Message]:
    ap.flight.sticks = decode_sticks(msg, ap.time_s, ap.config.manual_deadzone)
    return []


def _landing_target(ap: Autopilot, msg: Message) -> list[Message]:
    target = decode_landing_target(msg, ap.time_s)
    if target is not None:
        flight = ap.flight
        ground = target_ground_ne(target, flight.fw.personality, flight.state)
        flight.landing_target = target._replace(ground_ne=ground)
    return []


def _param_read(ap: Autopilot, msg: Message) -> list[Message]:
    index = int(msg.param_index)
    if index < 0:
        found = ap.params.index_of(str(msg.param_id))
        index = found if found is not None else -1
    if not 0 <= index < len(ap.params):
        return []  # unknown parameter: no answer, as the firmware does
    return [ap.params.value_message(index)]


def _param_list(ap: Autopilot, msg: Message) -> list[Message]:
    return [ap.params.value_message(i) for i in range(len(ap.params))]


def _param_set(ap: Autopilot, msg: Message) -> list[Message]:
    name, value = ap.params.decode_set(msg)
    index = ap.params.index_of(name)
    spec = ap.params.spec(name)
    if ap.personality == "px4" and spec is not None and int(msg.param_type) != spec.param_type:
        # PX4 ignores a set of the wrong type and answers the value it has (measured)
        ap.flight.event(ap.time_s, "rejected", f"Param {name}: type {msg.param_type} ignored")
        return [ap.params.value_message(index)] if index is not None else []
    refusal = ap.params.set(name, value)
    if refusal is not None:
        ap.flight.refuse(ap.time_s, refusal)
    else:
        ap.flight.event(ap.time_s, "param", f"{name} = {ap.params.get(name):g}")
    return [] if index is None else [ap.params.value_message(index)]


def _ping(ap: Autopilot, msg: Message) -> list[Message]:
    if msg.target_system != 0 or msg.target_component != 0:
        return []  # a reply to someone's ping, not a request
    return [mav.MAVLink_ping_message(msg.time_usec, msg.seq, *_sender(msg))]


def _timesync(ap: Autopilot, msg: Message) -> list[Message]:
    if msg.tc1 != 0:
        return []  # a reply, not a request
    return [mav.MAVLink_timesync_message(round(ap.time_s * 1e9), msg.ts1)]


def _heartbeat(ap: Autopilot, msg: Message) -> list[Message]:
    ap.peers[_sender(msg)] = ap.time_s
    if "SYSID_MYGCS" in ap.params and source_system(msg) == int(ap.params.get("SYSID_MYGCS")):
        ap.flight.gcs_heartbeat_s = ap.time_s  # ArduPilot's GCS failsafe watches this one
    return []


_HANDLERS: dict[int, Callable[[Autopilot, Message], list[Message]]] = {
    mav.MAVLINK_MSG_ID_HEARTBEAT: _heartbeat,
    mav.MAVLINK_MSG_ID_COMMAND_LONG: _command,
    mav.MAVLINK_MSG_ID_COMMAND_INT: _command,
    mav.MAVLINK_MSG_ID_SET_MODE: _set_mode,
    mav.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED: _setpoint,
    mav.MAVLINK_MSG_ID_SET_POSITION_TARGET_GLOBAL_INT: _global_setpoint,
    mav.MAVLINK_MSG_ID_MANUAL_CONTROL: _manual,
    mav.MAVLINK_MSG_ID_LANDING_TARGET: _landing_target,
    mav.MAVLINK_MSG_ID_PARAM_REQUEST_READ: _param_read,
    mav.MAVLINK_MSG_ID_PARAM_REQUEST_LIST: _param_list,
    mav.MAVLINK_MSG_ID_PARAM_SET: _param_set,
    mav.MAVLINK_MSG_ID_PING: _ping,
    mav.MAVLINK_MSG_ID_TIMESYNC: _timesync,
}


def _set_current(ap: Autopilot, msg: Message) -> list[Message]:
    """MISSION_SET_CURRENT (#41): the current item, answered with MISSION_CURRENT."""
    refusal = set_current(ap.flight, ap.time_s, int(msg.seq))
    if refusal is not None:
        ap.flight.refuse(ap.time_s, refusal)
        return [mission_current(mission_status(ap.flight))]
    return []


def _mission(ap: Autopilot, msg: Message) -> list[Message]:
    if ap.personality == "ardupilot" and _is_guided_goto(msg):
        return _guided_goto(ap, msg)
    return ap.missions.handle(msg, _sender(msg))


def _is_guided_goto(msg: Message) -> bool:
    kind = msg.get_type()
    return kind in ("MISSION_ITEM_INT", "MISSION_ITEM") and int(msg.current) == 2


# a guided goto's frame -> SET_POSITION_TARGET_GLOBAL_INT's
_GOTO_FRAMES = {
    mav.MAV_FRAME_GLOBAL: mav.MAV_FRAME_GLOBAL_INT,
    mav.MAV_FRAME_GLOBAL_INT: mav.MAV_FRAME_GLOBAL_INT,
    mav.MAV_FRAME_GLOBAL_RELATIVE_ALT: mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    mav.MAV_FRAME_GLOBAL_TERRAIN_ALT: mav.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    mav.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: mav.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
}
_POSITION_ONLY = 0x0DF8  # position bits used; velocity, acceleration, yaw, yaw rate ignored


def _guided_goto(ap: Autopilot, msg: Message) -> list[Message]:
    """ArduPilot's guided goto: a MISSION_ITEM(_INT) with ``current`` 2 (DroneKit's
    ``simple_goto`` on ArduPilot, MAVProxy's ``guided``) flies to the item in GUIDED,
    answered by MISSION_ACK (ACCEPTED; outside GUIDED or in another frame, ERROR)."""
    sender, mission_type = _sender(msg), int(getattr(msg, "mission_type", 0))
    frame = _GOTO_FRAMES.get(int(msg.frame))
    if ap.mode != "GUIDED" or frame is None:
        return [mav.MAVLink_mission_ack_message(*sender, mav.MAV_MISSION_ERROR, mission_type)]
    scale = 1 if msg.get_type() == "MISSION_ITEM_INT" else 1e7
    target = mav.MAVLink_set_position_target_global_int_message(
        int(ap.time_s * 1000), msg.target_system, msg.target_component, frame, _POSITION_ONLY,
        round(msg.x * scale), round(msg.y * scale), float(msg.z), 0, 0, 0, 0, 0, 0, 0, 0,
    )  # fmt: skip
    _global_setpoint(ap, target)
    return [mav.MAVLink_mission_ack_message(*sender, mav.MAV_MISSION_ACCEPTED, mission_type)]


_HANDLERS.update(
    dict.fromkeys(
        (
            mav.MAVLINK_MSG_ID_MISSION_REQUEST_LIST, mav.MAVLINK_MSG_ID_MISSION_REQUEST_INT,
            mav.MAVLINK_MSG_ID_MISSION_REQUEST, mav.MAVLINK_MSG_ID_MISSION_COUNT,
            mav.MAVLINK_MSG_ID_MISSION_ITEM_INT, mav.MAVLINK_MSG_ID_MISSION_ITEM,
            mav.MAVLINK_MSG_ID_MISSION_ACK, mav.MAVLINK_MSG_ID_MISSION_CLEAR_ALL,
        ),
        _mission,
    )
)  # fmt: skip
_HANDLERS[mav.MAVLINK_MSG_ID_MISSION_SET_CURRENT] = _set_current


def handle_message(ap: Autopilot, msg: Message) -> list[Message]:
    """The autopilot's replies to one message (empty when it is ignored)."""
    handler = _HANDLERS.get(msg.get_msgId())
    if handler is None:
        return []
    if (source_system(msg), source_component(msg)) == (ap.config.system_id, ap.config.component_id):
        return []  # our own message, looped back
    if not addressed(msg, ap.config.system_id, ap.config.component_id):
        return []
    return handler(ap, msg)
