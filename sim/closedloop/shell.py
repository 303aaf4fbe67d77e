"""What the autopilot does with a :class:`~control.signals.Decision`, in-process and pure.

The closed loop skips MAVLink: :class:`AutopilotShell` performs a decision on the vehicle
model the way the bundled PX4 personality would (``sim.autopilot``'s guidance functions,
PX4's default speeds and position gain):

- no request: stream the body-frame velocity setpoint (offboard);
- ``TAKEOFF``: arm and climb at the take-off speed to ``takeoff_altitude_m`` above the
  spot, then take the setpoints;
- ``LAND``: straight down at the land speed, holding the spot where the land began;
  resting on a surface for ``land_detect_s`` is landed, and the vehicle disarms;
- ``HOLD``: hold the stopping point.

Land detection runs in offboard too, as PX4's does (measured on PX4 SIH: a vehicle flown
down onto the ground with velocity setpoints is landed and disarms): resting on a surface
for ``land_detect_s`` while the setpoint still descends is landed.

A take-off runs to its altitude whatever else arrives; a landing goes on while the decision's
phase is a landing one (or nothing new is asked), and gives way to setpoints otherwise.
Non-finite setpoints are never flown: the shell holds instead and counts them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from control.signals import Decision, Phase, Telemetry, VehicleRequest
from sim.autopilot.guidance import (
    Gains,
    Pose,
    descend_at,
    fly_to,
    hold_pose,
    stopping_pose,
)
from sim.autopilot.px4 import POSITION_GAIN_PER_S
from sim.vehicle import Idle, VehicleCommand, VehicleModel, VehicleState, VelocityBody
from sim.vehicle.frames import ned_to_heading

__all__ = ["AutopilotShell", "ShellConfig", "telemetry_of"]

Behaviour = Literal["idle", "takeoff", "offboard", "hold", "land"]
_LANDING_PHASES = frozenset({Phase.LAND, Phase.LANDED, Phase.DESCEND})


@dataclass(frozen=True)
class ShellConfig:
    """The autopilot's automatic speeds (PX4 defaults: MPC_TKO_SPEED, MPC_LAND_SPEED)."""

    takeoff_speed_m_s: float = 1.5
    land_speed_m_s: float = 0.7
    max_horizontal_m_s: float = 5.0
    max_down_m_s: float = 1.5
    takeoff_acceptance_m: float = 0.1
    land_detect_s: float = 1.0

    def __post_init__(self) -> None:
        for name in (
            "takeoff_speed_m_s",
            "land_speed_m_s",
            "max_horizontal_m_s",
            "max_down_m_s",
            "takeoff_acceptance_m",
            "land_detect_s",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"ShellConfig.{name} must be a positive number, got {value}")


def telemetry_of(
    model: VehicleModel, state: VehicleState, origin_ne_m: tuple[float, float], armed: bool
) -> Telemetry:
    """What the vehicle reports: altitude above the surface below, position from take-off."""
    surface = model.ground.surface_down_m(state.north_m, state.east_m)
    forward, right = ned_to_heading(state.v_north_m_s, state.v_east_m_s, state.yaw_rad)
    return Telemetry(
        stamp_s=state.time_s,
        altitude_m=surface - state.down_m,
        north_m=state.north_m - origin_ne_m[0],
        east_m=state.east_m - origin_ne_m[1],
        yaw_rad=state.yaw_rad,
        v_forward_m_s=forward,
        v_right_m_s=right,
        v_down_m_s=state.v_down_m_s,
        armed=armed,
        in_air=armed and not state.on_ground,
        battery_fraction=state.battery.remaining_fraction,
        roll_rad=state.roll_rad,
        pitch_rad=state.pitch_rad,
    )


class AutopilotShell:
    """The autopilot's state for one flight: armed, behaviour, the targets it flies to."""

    def __init__(self, model: VehicleModel, config: ShellConfig | None = None) -> None:
        self.model = model
        self.config = config if config is not None else ShellConfig()
        loop = model.config.loop
        self.gains = Gains.of(loop, model.config.airframe.climb_tau_s)._replace(
            position_per_s=POSITION_GAIN_PER_S  # the bundled PX4's MPC_XY_P, as it flies
        )
        self._takeoff_gains = self.gains._replace(
            altitude_per_s=min(loop.altitude_p_gain_per_s, 0.5)
        )
        self.armed = False
        self.behaviour: Behaviour = "idle"
        self.target: Pose | None = None  # take-off target, land spot or hold pose
        self.ground_since_s: float | None = None
        self.landed = False  # disarmed after a landing
        self.rejected_setpoints = 0
        self.takeoffs = 0
        self._pressing = False  # the last offboard setpoint descends

    def command(self, decision: Decision, state: VehicleState) -> VehicleCommand:
        """The vehicle command until the next decision (updates the behaviour first)."""
        self._transition(decision, state)
        if not self.armed:
            return Idle()
        if self.behaviour == "takeoff" and self.target is not None:
            c = self.config
            return fly_to(state, self.target, c.max_horizontal_m_s, c.takeoff_speed_m_s,
                          c.max_down_m_s, self._takeoff_gains)  # fmt: skip
        if self.behaviour == "land" and self.target is not None:
            return descend_at(state, self.target, self.config.land_speed_m_s, self.gains)
        if self.behaviour == "offboard":
            sp = decision.setpoint
            values = (sp.forward_m_s, sp.right_m_s, sp.down_m_s, sp.yaw_rate_rad_s)
            if all(math.isfinite(v) for v in values):
                self._pressing = sp.down_m_s > 0.0
                return VelocityBody(*values)
            self.rejected_setpoints += 1
            self.behaviour, self.target = "hold", None
        if self.target is None:
            self.target = stopping_pose(state, self.gains)
        return hold_pose(self.target)

    def standing_command(self, state: VehicleState) -> VehicleCommand:
        """What the autopilot flies before any decision has reached it: nothing while
        disarmed, else a hold of the stopping point (an airborne start)."""
        if not self.armed:
            return Idle()
        if self.target is None:
            self.target = stopping_pose(state, self.gains)
        return hold_pose(self.target)

    def after_step(self, state: VehicleState) -> None:
        """Land detection and auto-disarm, once per decision after the vehicle moved."""
        if not state.on_ground:
            self.ground_since_s = None
            return
        if self.ground_since_s is None:
            self.ground_since_s = state.time_s
        rested = state.time_s - self.ground_since_s >= self.config.land_detect_s - 1e-9
        pressed = self.behaviour == "offboard" and self._pressing  # flown down onto it
        if self.armed and (self.behaviour == "land" or pressed) and rested:
            self.armed, self.behaviour, self.target, self.landed = False, "idle", None, True

    def _transition(self, decision: Decision, state: VehicleState) -> None:
        request = decision.request
        if request is VehicleRequest.TAKEOFF:
            self._takeoff(decision, state)
        elif request is VehicleRequest.LAND:
            if self.armed and self.behaviour != "land":
                self.behaviour, self.target = "land", stopping_pose(state, self.gains)
        elif request is VehicleRequest.HOLD:
            if self.armed and self.behaviour != "hold":
                self.behaviour, self.target = "hold", None
        elif self.behaviour == "takeoff":
            self._takeoff_progress(state)
        elif self.armed and not (self.behaviour == "land" and decision.phase in _LANDING_PHASES):
            self.behaviour, self.target = "offboard", None

    def _takeoff(self, decision: Decision, state: VehicleState) -> None:
        if self.behaviour == "takeoff":
            self._takeoff_progress(state)
            return
        if self.armed and not state.on_ground:
            return  # already flying: PX4 rejects a take-off in the air
        altitude = decision.takeoff_altitude_m
        if not (math.isfinite(altitude) and altitude > 0.0):
            return
        surface = self.model.ground.surface_down_m(state.north_m, state.east_m)
        self.armed, self.landed, self.behaviour = True, False, "takeoff"
        self.target = Pose(state.north_m, state.east_m, surface - altitude, state.yaw_rad)
        self.takeoffs += 1

    def _takeoff_progress(self, state: VehicleState) -> None:
        target = self.target
        if target is None:
            return
        near = abs(state.down_m - target.down_m) <= self.config.takeoff_acceptance_m
        if near and abs(state.v_down_m_s) < 0.1:
            self.behaviour = "hold"  # PX4: AUTO.LOITER at the take-off altitude
