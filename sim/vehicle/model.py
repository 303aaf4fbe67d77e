"""The vehicle: airframe, velocity loop, wind, ground and battery, stepped at a fixed rate.

:class:`VehicleModel` is pure: ``advance(state, command, n_steps, rng)`` returns a new
:class:`VehicleState` ``n_steps * dt_s`` later and touches nothing else. Simulated time is
the state's ``step_index`` times ``dt_s``; nothing reads a clock. All randomness (gusts,
lanes) comes from the ``rng`` argument, a block of standard normals per call, so the same
seed gives the same flight bit for bit, and ``advance(s, c, n)`` equals ``n`` calls of
``step`` exactly.

Each step, in order: the wind at the vehicle, then the wind advances; the command becomes a
velocity setpoint (body frame re-rotated by the current heading, position targets through
the P loops); the velocity loop gives attitude / climb / yaw-rate commands; then either the
vehicle stays landed, or the airframe flies one step and contact is resolved (a side of the
box stops it, reaching the surface below is a touchdown); last, the battery drains.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from math import cos, sin
from typing import NamedTuple

import numpy as np

from sim.vehicle.airframe import Airframe, AirframeConfig
from sim.vehicle.battery import Battery, BatteryConfig, BatteryState
from sim.vehicle.command import Hold, Idle, PositionNed, VehicleCommand, VelocityBody, VelocityNed
from sim.vehicle.errors import VehicleModelConfigError, VehicleModelError
from sim.vehicle.frames import wrap_angle_rad
from sim.vehicle.ground import Ground, GroundConfig, Touchdown
from sim.vehicle.velocity_loop import VelocityLoop, VelocityLoopConfig
from sim.vehicle.wind import WindConfig, WindModel, WindState

__all__ = ["LoopState", "VehicleModel", "VehicleModelConfig", "VehicleState"]

Pose = tuple[float, float, float, float]
_IDLE, _VEL_NED, _VEL_BODY, _POSE = 0, 1, 2, 3


@dataclass(frozen=True)
class VehicleModelConfig:
    """The whole vehicle model: one config per component and the integration rate."""

    rate_hz: float = 200.0
    airframe: AirframeConfig = field(default_factory=AirframeConfig)
    loop: VelocityLoopConfig = field(default_factory=VelocityLoopConfig)
    battery: BatteryConfig = field(default_factory=BatteryConfig)
    wind: WindConfig = field(default_factory=WindConfig)
    ground: GroundConfig = field(default_factory=GroundConfig)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and 50.0 <= self.rate_hz <= 5000.0):
            raise VehicleModelConfigError(
                f"rate_hz must be in [50, 5000] (200 is the default), got {self.rate_hz}"
            )
        for name, kind in (
            ("airframe", AirframeConfig),
            ("loop", VelocityLoopConfig),
            ("battery", BatteryConfig),
            ("wind", WindConfig),
            ("ground", GroundConfig),
        ):
            if not isinstance(getattr(self, name), kind):
                raise VehicleModelConfigError(f"{name} must be a {kind.__name__}")

    @property
    def dt_s(self) -> float:
        return 1.0 / self.rate_hz


class LoopState(NamedTuple):
    """Controller memory: velocity integrators, thrust trim, captured hold pose."""

    integral_north_m: float = 0.0
    integral_east_m: float = 0.0
    thrust_trim_m_s2: float = 0.0
    hold_target: Pose | None = None


class VehicleState(NamedTuple):
    """Everything about the vehicle at one instant (NED, foot point; see ``frames``).

    Roll and pitch rates are the Euler-angle rates (equal to the body rates at small
    angles); ``on_ground`` means resting on the floor or the box top, held in place.
    """

    step_index: int
    time_s: float
    north_m: float
    east_m: float
    down_m: float
    v_north_m_s: float
    v_east_m_s: float
    v_down_m_s: float
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    roll_rate_rad_s: float
    pitch_rate_rad_s: float
    yaw_rate_rad_s: float
    on_ground: bool
    thrust_n: float  # delivered, ground effect included
    ground_effect: float
    wind_north_m_s: float  # air velocity the vehicle flew in during the last step
    wind_east_m_s: float
    wind_down_m_s: float
    battery: BatteryState
    loop: LoopState
    wind: WindState
    touchdowns: int = 0
    last_touchdown: Touchdown | None = None

    @property
    def position_ned(self) -> tuple[float, float, float]:
        return self.north_m, self.east_m, self.down_m

    @property
    def velocity_ned(self) -> tuple[float, float, float]:
        return self.v_north_m_s, self.v_east_m_s, self.v_down_m_s

    @property
    def attitude_rad(self) -> tuple[float, float, float]:
        """(roll, pitch, yaw)."""
        return self.roll_rad, self.pitch_rad, self.yaw_rad

    @property
    def height_m(self) -> float:
        """Height of the foot point above the floor."""
        return -self.down_m

    @property
    def horizontal_speed_m_s(self) -> float:
        return math.hypot(self.v_north_m_s, self.v_east_m_s)


class _Run:
    """The mutable working copy of a state during one ``advance`` call."""

    __slots__ = (
        "ge",
        "gust",
        "integral",
        "lanes",
        "on_ground",
        "power_w",
        "rates",
        "remaining",
        "thrust",
        "touchdown",
        "touchdowns",
        "wind",
        "x",
    )

    def __init__(self, s: VehicleState) -> None:
        self.x = [
            s.north_m,
            s.east_m,
            s.down_m,
            s.v_north_m_s,
            s.v_east_m_s,
            s.v_down_m_s,
            s.roll_rad,
            s.pitch_rad,
            s.yaw_rad,
            s.yaw_rate_rad_s,
            s.loop.thrust_trim_m_s2,
        ]
        self.integral = [s.loop.integral_north_m, s.loop.integral_east_m]
        self.gust, self.lanes = list(s.wind.gust), list(s.wind.lanes)
        self.on_ground, self.touchdowns, self.touchdown = (
            s.on_ground,
            s.touchdowns,
            s.last_touchdown,
        )
        self.thrust, self.ge, self.power_w = s.thrust_n, s.ground_effect, 0.0
        self.wind = (s.wind_north_m_s, s.wind_east_m_s, s.wind_down_m_s)
        self.rates = (s.roll_rate_rad_s, s.pitch_rate_rad_s)
        self.remaining = s.battery.remaining_fraction


class VehicleModel:
    """A :class:`VehicleModelConfig` compiled for its step size; steps states purely."""

    def __init__(self, config: VehicleModelConfig | None = None) -> None:
        self.config = config if config is not None else VehicleModelConfig()
        c, dt = self.config, self.config.dt_s
        self.dt_s = dt
        self.airframe = Airframe(c.airframe, dt)
        self.loop = VelocityLoop(c.loop, c.airframe, dt)
        self.wind = WindModel(c.wind, dt)
        self.ground = Ground(c.ground)
        self.battery = Battery(c.battery, dt, c.airframe.weight_n)
        # constants the step reads, looked up once
        self._takeoff_climb_m_s = -c.loop.takeoff_climb_m_s  # climb commands are negative
        self._attitude_tau_s = c.airframe.attitude_tau_s
        self._ground_effect_landed = self.airframe.ground_effect(0.0)
        self._has_box = c.ground.box is not None

    def steps_for(self, duration_s: float) -> int:
        """Number of steps covering a duration (rounded to the nearest step)."""
        return max(0, round(duration_s / self.dt_s))

    def initial_state(
        self,
        *,
        north_m: float = 0.0,
        east_m: float = 0.0,
        yaw_rad: float = 0.0,
        height_above_surface_m: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> VehicleState:
        """At rest: landed on the surface below, or hovering above it.

        A hover starts settled if the airframe learns its thrust trim (the trim that cancels
        the ground effect at that height is preset); otherwise the motors start at the
        weight and ground effect lifts a low hover.

        ``rng`` draws the wind's initial state from its stationary law; without one the
        gusts start at zero and the lanes off.
        """
        values = (north_m, east_m, yaw_rad, height_above_surface_m)
        if not all(math.isfinite(v) for v in values) or height_above_surface_m < 0.0:
            raise VehicleModelError(f"initial pose must be finite with height >= 0, got {values}")
        airborne = height_above_surface_m > 0.0
        ge = self.airframe.ground_effect(height_above_surface_m)
        learns = self.config.airframe.thrust_trim_rate_per_s > 0.0
        trim = self.airframe.hover_trim_m_s2(height_above_surface_m) if airborne and learns else 0.0
        weight = self.config.airframe.weight_n
        motor = (weight / ge if learns else weight) if airborne else 0.0
        thrust = motor * ge
        power = self.battery.power_w(motor, True, airborne)
        wrapped_yaw = wrap_angle_rad(yaw_rad)
        down = self.ground.surface_down_m(north_m, east_m) - height_above_surface_m
        wind = self.wind.initial_state(rng)
        air = self.wind.air_velocity(north_m, east_m, list(wind.gust), list(wind.lanes))
        return VehicleState(
            step_index=0, time_s=0.0, north_m=north_m, east_m=east_m, down_m=down,
            v_north_m_s=0.0, v_east_m_s=0.0, v_down_m_s=0.0,
            roll_rad=0.0, pitch_rad=0.0, yaw_rad=wrapped_yaw,
            roll_rate_rad_s=0.0, pitch_rate_rad_s=0.0, yaw_rate_rad_s=0.0,
            on_ground=not airborne, thrust_n=thrust, ground_effect=ge,
            wind_north_m_s=air[0], wind_east_m_s=air[1], wind_down_m_s=air[2],
            battery=self.battery.state(1.0, power),
            loop=LoopState(thrust_trim_m_s2=trim),
            wind=wind,
        )  # fmt: skip

    def step(
        self, state: VehicleState, command: VehicleCommand, rng: np.random.Generator | None = None
    ) -> VehicleState:
        """One step of ``dt_s``."""
        return self.advance(state, command, 1, rng)

    def advance(
        self,
        state: VehicleState,
        command: VehicleCommand,
        n_steps: int,
        rng: np.random.Generator | None = None,
    ) -> VehicleState:
        """``n_steps`` steps under one command; ``rng`` is required when the wind is random."""
        if n_steps < 0:
            raise VehicleModelError(f"n_steps must be >= 0, got {n_steps}")
        if n_steps == 0:
            return state
        self.wind.require_rng(rng)
        per_step = self.wind.noise_per_step
        noise = rng.standard_normal(n_steps * per_step).tolist() if rng and per_step else []
        hold = self._hold_target(state, command)
        kind, setpoint = self._plan(command, hold)
        run = _Run(state)
        wind, step = self.wind, self._step
        if not per_step:  # steady wind only: the same everywhere, always
            run.wind = wind.air_velocity(0.0, 0.0, run.gust, run.lanes)
        for i in range(n_steps):
            if per_step:
                run.wind = wind.air_velocity(run.x[0], run.x[1], run.gust, run.lanes)
                wind.advance(run.gust, run.lanes, noise, i * per_step)
            step(run, kind, setpoint, state.step_index + i + 1)
        return self._pack(state, run, n_steps, hold)

    def _hold_target(self, state: VehicleState, command: VehicleCommand) -> Pose | None:
        if not isinstance(command, Hold):
            return None
        if state.loop.hold_target is not None:
            return state.loop.hold_target
        lookahead = 0.0 if state.on_ground else self.config.loop.hold_lookahead_s
        return (
            state.north_m + state.v_north_m_s * lookahead,
            state.east_m + state.v_east_m_s * lookahead,
            state.down_m,
            state.yaw_rad,
        )

    @staticmethod
    def _plan(command: VehicleCommand, hold: Pose | None) -> tuple[int, Pose]:
        if isinstance(command, VelocityNed):
            c = command
            return _VEL_NED, (c.v_north_m_s, c.v_east_m_s, c.v_down_m_s, c.yaw_rate_rad_s)
        if isinstance(command, VelocityBody):
            b = command
            return _VEL_BODY, (b.v_forward_m_s, b.v_right_m_s, b.v_down_m_s, b.yaw_rate_rad_s)
        if isinstance(command, PositionNed):
            return _POSE, (command.north_m, command.east_m, command.down_m, command.yaw_rad)
        if isinstance(command, Hold) and hold is not None:
            return _POSE, hold
        if isinstance(command, Idle):
            return _IDLE, (0.0, 0.0, 0.0, 0.0)
        raise VehicleModelError(f"not a vehicle command: {command!r}")

    def _step(self, run: _Run, kind: int, setpoint: Pose, index: int) -> None:
        x = run.x
        motors = kind != _IDLE
        heading = sy, cy = sin(x[8]), cos(x[8])
        if kind == _VEL_BODY:  # frames.heading_to_ned, inlined with the trig reused
            # limited first: turned, two commands near the float maximum would overflow
            fwd, right = self.loop.limit_speed(setpoint[0], setpoint[1])
            setpoint = (cy * fwd - sy * right, sy * fwd + cy * right, setpoint[2], setpoint[3])
        elif kind == _POSE:
            setpoint = self.loop.position_setpoint(setpoint, x)
        if motors:
            cmd = self.loop.update(setpoint, x, heading, run.integral, not run.on_ground)
        else:
            cmd = (0.0, 0.0, 0.0, 0.0)
        surface = self.ground.surface_down_m(x[0], x[1])
        if run.on_ground and not (motors and cmd[2] < self._takeoff_climb_m_s):
            self._rest(run)
        else:
            north0, east0 = x[0], x[1]
            run.thrust, run.ge = self.airframe.fly(x, cmd, motors, run.wind, surface - x[2])
            tau = self._attitude_tau_s
            run.rates = ((cmd[0] - x[6]) / tau, (cmd[1] - x[7]) / tau)
            self._contact(run, north0, east0, index)
        run.remaining, run.power_w = self.battery.drain(
            run.remaining, run.thrust / run.ge, motors, not run.on_ground
        )

    def _rest(self, run: _Run) -> None:
        """A landed step: no motion; attitude and yaw rate settle; controllers reset."""
        x = run.x
        x[6], x[7], x[8], x[9] = self.airframe.attitude(x[6], x[7], x[8], x[9], 0.0, 0.0, 0.0)
        x[3] = x[4] = x[5] = x[10] = 0.0
        run.integral[0] = run.integral[1] = 0.0
        run.thrust, run.ge = 0.0, self._ground_effect_landed
        run.rates = (-x[6] / self._attitude_tau_s, -x[7] / self._attitude_tau_s)

    def _contact(self, run: _Run, north0: float, east0: float, index: int) -> None:
        """Resolve box walls and the surface after an airborne step."""
        x, ground = run.x, self.ground
        if self._has_box and ground.hits_wall(north0, east0, x[0], x[1], x[2]):
            x[0], x[1], x[3], x[4] = north0, east0, 0.0, 0.0
        surface = ground.surface_down_m(x[0], x[1])
        if x[2] < surface:
            run.on_ground = False
            return
        if not run.on_ground:
            speed = math.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5])
            name = ground.surface_name(x[0], x[1])
            run.touchdown = Touchdown(index * self.dt_s, x[0], x[1], surface, speed, x[5], name)
            run.touchdowns += 1
            run.on_ground = True
        x[2] = surface
        self._rest(run)

    def _pack(self, s: VehicleState, run: _Run, n_steps: int, hold: Pose | None) -> VehicleState:
        x, index = run.x, s.step_index + n_steps
        return VehicleState(
            step_index=index, time_s=index * self.dt_s,
            north_m=x[0], east_m=x[1], down_m=x[2],
            v_north_m_s=x[3], v_east_m_s=x[4], v_down_m_s=x[5],
            roll_rad=x[6], pitch_rad=x[7], yaw_rad=x[8],
            roll_rate_rad_s=run.rates[0], pitch_rate_rad_s=run.rates[1], yaw_rate_rad_s=x[9],
            on_ground=run.on_ground, thrust_n=run.thrust, ground_effect=run.ge,
            wind_north_m_s=run.wind[0], wind_east_m_s=run.wind[1], wind_down_m_s=run.wind[2],
            battery=self.battery.state(run.remaining, run.power_w),
            loop=LoopState(run.integral[0], run.integral[1], x[10], hold),
            wind=WindState(tuple(run.gust), tuple(run.lanes)),
            touchdowns=run.touchdowns, last_touchdown=run.touchdown,
        )  # fmt: skip
