"""Setpoint-loss failsafes, each as its firmware runs it (checked once per tick).

PX4, offboard loss: armed in OFFBOARD and no setpoint for ``COM_OF_LOSS_T`` (1 s) — the
vehicle switches to AUTO.LOITER (hold) and says so; if nobody takes over (a mode change)
within ``COM_FAIL_ACT_T`` (5 s) it runs ``COM_OBL_RC_ACT``: 4 land (the SITL default),
3 return, 5 keep holding, 0 / 1 / 2 POSCTL / ALTCTL / STABILIZED, 6 / 7 disarm. The
failsafe stays latched when setpoints come back: the client re-engages OFFBOARD.
HEARTBEAT ``system_status`` is CRITICAL while it is latched.

ArduPilot, GUIDED timeout: a *velocity* target older than ``GUID_TIMEOUT`` (3 s) is
dropped; the vehicle stops and holds its position, still in GUIDED, until the next target.
Position targets never time out.

ArduPilot, GCS failsafe (``FS_GCS_ENABLE``, off by default): see ``sim.autopilot.ardupilot``.
"""

from __future__ import annotations

from gcs.mavlink.dialect import mav
from sim.autopilot.flight import ActiveFailsafe, FlightState
from sim.autopilot.modes import Behaviour

__all__ = ["check_setpoint_loss"]

_PX4_LOSS_ACTIONS = {
    0: "POSCTL",
    1: "ALTCTL",
    2: "STABILIZED",
    3: "AUTO.RTL",
    4: "AUTO.LAND",
    5: "AUTO.LOITER",
}


def check_setpoint_loss(flight: FlightState, now_s: float) -> None:
    if flight.fw.personality == "px4":
        _px4_offboard_loss(flight, now_s)
    else:
        _ardupilot_guided_timeout(flight, now_s)
        _ardupilot_gcs_failsafe(flight, now_s)


_GCS_ACTIONS = {1: "RTL", 2: "RTL", 3: "RTL", 4: "LAND", 5: "LAND", 6: "RTL", 7: "LAND"}


def _ardupilot_gcs_failsafe(flight: FlightState, now_s: float) -> None:
    """ArduCopter's GCS failsafe: the SYSID_MYGCS heartbeat silent for FS_GCS_TIMEOUT."""
    params = flight.params
    action = int(params.get("FS_GCS_ENABLE"))
    last = flight.gcs_heartbeat_s
    if action == 0 or last is None:
        return
    silent = now_s - last > params.get("FS_GCS_TIMEOUT")
    if not silent:
        if flight.gcs_failsafe:
            flight.gcs_failsafe = False
            flight.notice(mav.MAV_SEVERITY_INFO, flight.fw.text("gcs_failsafe_cleared"))
        return
    if flight.gcs_failsafe or not flight.armed or flight.landed:
        return
    flight.gcs_failsafe = True
    text = flight.fw.text("gcs_failsafe")
    flight.notice(mav.MAV_SEVERITY_CRITICAL, text)
    flight.event(now_s, "failsafe", text)
    name = _GCS_ACTIONS.get(action, "LAND")
    if name != flight.mode.name:
        flight.enter(now_s, flight.fw.mode(name))


def _px4_offboard_loss(flight: FlightState, now_s: float) -> None:
    fs = flight.failsafe
    if fs is None:
        if not (flight.armed and flight.behaviour is Behaviour.EXTERNAL):
            return
        last = flight.last_setpoint_s
        if last is not None and now_s - last <= flight.params.get("COM_OF_LOSS_T"):
            return
        delay = flight.params.get("COM_FAIL_ACT_T")
        flight.failsafe = ActiveFailsafe("offboard_loss", now_s, now_s + delay)
        text = flight.fw.text("offboard_lost")
        flight.notice(mav.MAV_SEVERITY_CRITICAL, text)
        flight.event(now_s, "failsafe", text)
        flight.enter(now_s, flight.fw.mode(flight.fw.hold_mode))
    elif fs.action_at_s is not None and now_s >= fs.action_at_s - 1e-9:
        fs.action_at_s = None
        _px4_loss_action(flight, now_s, int(flight.params.get("COM_OBL_RC_ACT")))


def _px4_loss_action(flight: FlightState, now_s: float, action: int) -> None:
    if action in (6, 7):
        flight.disarm(now_s, force=True)
        return
    name = _PX4_LOSS_ACTIONS.get(action, "AUTO.LAND")
    text = {"AUTO.LAND": "failsafe_land", "AUTO.RTL": "failsafe_rtl"}.get(name)
    if text is not None:
        flight.notice(mav.MAV_SEVERITY_CRITICAL, flight.fw.text(text))
    flight.event(now_s, "failsafe", f"offboard loss action: {name}")
    if name != flight.mode.name:
        flight.enter(now_s, flight.fw.mode(name))


def _ardupilot_guided_timeout(flight: FlightState, now_s: float) -> None:
    sp = flight.setpoint
    if not (flight.armed and flight.behaviour is Behaviour.EXTERNAL and sp is not None):
        return
    if not sp.is_velocity or now_s - sp.time_s <= flight.params.get("GUID_TIMEOUT"):
        return
    flight.setpoint, flight.hold = None, None
    text = flight.fw.text("guided_timeout")
    flight.notice(mav.MAV_SEVERITY_WARNING, text)
    flight.event(now_s, "failsafe", text)
