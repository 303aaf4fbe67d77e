"""What the vehicle is told to do each tick, and how automatic behaviours progress.

:func:`progress` moves the automatic behaviours on (take-off reached → hold; the legs of
a return); :func:`vehicle_command` turns the flight state into the one
:data:`~sim.vehicle.VehicleCommand` the model flies until the next tick:

- disarmed: motors idle;
- a take-off in progress: climb at the take-off speed to the target above the spot;
- HOLD: the hold pose (stopping point, captured when the hold began);
- LAND: straight down at the land speed; a precision landing (PX4 AUTO.PRECLAND,
  ArduPilot LAND with PLND_ENABLED and PLND_TYPE 1) over the newest landing target while
  it is fresh;
- RTL: climb, return at the cruise speed, hover, land;
- MISSION: the current leg of the uploaded mission (:mod:`sim.autopilot.mission_flight`);
- EXTERNAL: the offboard / guided setpoint, or a hold without one;
- MANUAL: the sticks as a velocity in the heading frame, a hold when centred.
"""

from __future__ import annotations

import dataclasses
import math

from sim.autopilot import mission_flight
from sim.autopilot.flight import FlightState
from sim.autopilot.guidance import (
    Gains,
    Pose,
    altitude_hold_m_s,
    descend_at,
    fly_to,
    hold_pose,
    stopping_down_m,
    stopping_pose,
)
from sim.autopilot.inputs import stick_command
from sim.autopilot.modes import Behaviour
from sim.autopilot.setpoints import setpoint_command
from sim.vehicle import Idle, VehicleCommand

__all__ = ["progress", "vehicle_command"]

_SETTLED_M_S = 0.3  # a return leg ends below this speed near home
_SETTLED_CLIMB_M_S = 0.1  # a take-off ends below this climb rate near its altitude
_TAKEOFF_ALTITUDE_GAIN_PER_S = 0.5  # gentler than a hold: no overshoot over the climb lag


def progress(flight: FlightState, now_s: float) -> None:
    """Advance take-off and return-to-launch (once per tick, after land detection)."""
    if not flight.armed:
        return
    if flight.takeoff is not None:
        _takeoff_progress(flight, now_s, flight.takeoff)
    if flight.behaviour is Behaviour.RTL:
        _rtl_progress(flight, now_s)
    if flight.behaviour is Behaviour.MISSION:
        mission_flight.mission_progress(flight, now_s, _rtl_progress)


def _takeoff_progress(flight: FlightState, now_s: float, target: Pose) -> None:
    """At the take-off altitude and no longer climbing: hold there (PX4: AUTO.LOITER)."""
    s = flight.state
    near = abs(s.down_m - target.down_m) <= flight.config.takeoff_acceptance_m
    if not (near and abs(s.v_down_m_s) < _SETTLED_CLIMB_M_S):
        return
    flight.takeoff = None
    flight.event(now_s, "takeoff", f"reached {-target.down_m:.2f} m")
    if flight.behaviour is Behaviour.TAKEOFF:
        flight.enter(now_s, flight.fw.mode(flight.fw.hold_mode), hold=target)
    else:
        flight.hold = target


def _rtl_progress(flight: FlightState, now_s: float) -> None:
    plan, s, home, c = flight.rtl, flight.state, flight.home, flight.config
    if plan is None:
        return
    if plan.phase == "climb" and abs(s.down_m - plan.down_m) <= c.takeoff_acceptance_m:
        plan.phase = "return"
    elif plan.phase == "return":
        distance = math.hypot(s.north_m - home.north_m, s.east_m - home.east_m)
        if distance <= c.waypoint_acceptance_m and s.horizontal_speed_m_s < _SETTLED_M_S:
            plan.phase = "loiter"
            plan.loiter_until_s = now_s + flight.fw.rtl_loiter_s(flight.params)
    elif plan.phase == "loiter" and now_s >= plan.loiter_until_s - 1e-9:
        plan.phase = "land"
        flight.event(now_s, "mode", "return: landing at home")


def _hold(flight: FlightState) -> VehicleCommand:
    if flight.hold is None:
        flight.hold = stopping_pose(flight.state, flight.gains)
    return hold_pose(flight.hold)


def _climb_to(
    flight: FlightState, target: Pose, up_m_s: float, gains: Gains | None = None
) -> VehicleCommand:
    fw, params = flight.fw, flight.params
    limits = fw.setpoint_limits(params)
    gains = gains or flight.gains
    return fly_to(flight.state, target, fw.cruise_speed_m_s(params), up_m_s, limits.down_m_s, gains)


def _takeoff(flight: FlightState, target: Pose) -> VehicleCommand:
    gain = min(flight.gains.altitude_per_s, _TAKEOFF_ALTITUDE_GAIN_PER_S)
    gains = flight.gains._replace(altitude_per_s=gain)
    return _climb_to(flight, target, flight.fw.takeoff_speed_m_s(flight.params), gains)


def _rtl(flight: FlightState) -> VehicleCommand:
    plan, home = flight.rtl, flight.home
    if plan is None:
        return _hold(flight)
    up = flight.fw.setpoint_limits(flight.params).up_m_s
    if plan.phase == "climb":
        return _climb_to(flight, plan.start._replace(down_m=plan.down_m), up)
    over_home = Pose(home.north_m, home.east_m, plan.down_m, plan.start.yaw_rad)
    if plan.phase == "return":
        return _climb_to(flight, over_home, up)
    if plan.phase == "loiter":
        return hold_pose(over_home)
    return descend_at(
        flight.state, over_home, flight.fw.land_speed_m_s(flight.params), flight.gains
    )


def _external(flight: FlightState) -> VehicleCommand:
    if flight.setpoint is None or flight.hold is not None:
        return _hold(flight)
    return setpoint_command(flight.setpoint, flight.state, flight.gains.yaw_per_s)


def _manual(flight: FlightState, now_s: float) -> VehicleCommand:
    sticks = flight.sticks
    if sticks is None or now_s - sticks.time_s > flight.config.manual_timeout_s:
        return _hold(flight)
    limits = flight.fw.manual_limits(flight.params)
    command = stick_command(sticks, limits)
    if command is None:
        return _hold(flight)
    flight.hold = None
    if sticks.climb:
        flight.manual_down_m = None
        return command
    if flight.manual_down_m is None:  # throttle centred: hold this altitude
        flight.manual_down_m = stopping_down_m(flight.state, flight.gains)
    vd = altitude_hold_m_s(flight.state, flight.manual_down_m, limits.up_m_s, flight.gains)
    return dataclasses.replace(command, v_down_m_s=vd)


def _precision_over(flight: FlightState, now_s: float) -> Pose | None:
    """A precision landing's point: over the newest landing target while it is fresh."""
    keep_s = flight.fw.precision_landing_s(flight.mode.name, flight.params)
    target = flight.landing_target
    if keep_s is None or target is None or target.ground_ne is None:
        return None
    if not now_s - target.time_s <= keep_s:
        return None
    if not flight.precision_over:
        flight.precision_over = True
        north, east = target.ground_ne
        flight.event(now_s, "precland", f"over the landing target at {north:.2f}, {east:.2f} m")
    yaw = flight.land_over.yaw_rad if flight.land_over is not None else flight.state.yaw_rad
    return Pose(target.ground_ne[0], target.ground_ne[1], flight.state.down_m, yaw)


def _precision_descent(flight: FlightState, target: Pose) -> bool:
    """Whether a precision landing over ``target`` descends yet: at once where the
    firmware corrects on the way down, else from the first time it is within its radius."""
    radius = flight.fw.precision_descent_radius_m(flight.params)
    if radius is None or flight.precision_descending:
        return True
    off = math.hypot(target.north_m - flight.state.north_m, target.east_m - flight.state.east_m)
    flight.precision_descending = off <= radius
    return flight.precision_descending


def vehicle_command(flight: FlightState, now_s: float) -> VehicleCommand:
    """The command for the vehicle until the next tick (may capture a hold pose)."""
    if not flight.armed:
        return Idle()
    behaviour = flight.behaviour
    if flight.takeoff is not None and behaviour in (
        Behaviour.TAKEOFF, Behaviour.EXTERNAL, Behaviour.MANUAL,
    ):  # fmt: skip
        return _takeoff(flight, flight.takeoff)
    if behaviour is Behaviour.LAND:
        target = _precision_over(flight, now_s)
        over = target or flight.land_over or stopping_pose(flight.state, flight.gains)
        speed = flight.fw.land_speed_m_s(flight.params)
        if target is not None and not _precision_descent(flight, target):
            speed = 0.0  # the horizontal approach: over the target first, at its height
        return descend_at(flight.state, over, speed, flight.gains)
    if behaviour is Behaviour.RTL:
        return _rtl(flight)
    if behaviour is Behaviour.EXTERNAL:
        return _external(flight)
    if behaviour is Behaviour.MANUAL:
        return _manual(flight, now_s)
    if behaviour is Behaviour.MISSION:
        command = mission_flight.mission_command(flight, _rtl)
        if command is not None:
            flight.hold = None
            return command
    return _hold(flight)
