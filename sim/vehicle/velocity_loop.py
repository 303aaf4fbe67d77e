"""The autopilot's velocity loop: velocity setpoints in, attitude / climb / yaw-rate out.

As on a real multirotor the autopilot closes the outer loops and hands the airframe
attitude, climb-rate and yaw-rate commands:

- horizontal velocity: PI in NED on the velocity error, giving an acceleration demand
  whose magnitude is limited to ``g tan(max_tilt)`` and which is turned into roll and pitch
  in the heading frame. The default gains put the PI zero on the drag pole
  (``i_gain = p_gain * drag_linear_per_s``), so in the linear range the loop behaves as a
  first-order lag of about ``1 / p_gain`` behind the 0.1 s attitude lag: a step reaches 63 %
  in about 0.7 s. The integrator freezes while the demand saturates (no wind-up).
- climb rate: the airframe already tracks a climb-rate command (τ 0.71 s); the loop passes
  the setpoint through with an optional P term ``climb_p_gain * (setpoint - climb rate)``
  (0 by default, which keeps the identified τ; ``g`` shortens it to about τ / (1 + g)),
  then clamps to ``±max_climb_m_s``.
- yaw: the yaw-rate setpoint is clamped to ``±max_yaw_rate_rad_s``.

Position targets (position setpoints and hold) become velocity setpoints through P gains
on the position, altitude and heading errors, limited to ``hold_speed_m_s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from math import atan, cos, sqrt

from sim.vehicle._checks import require_non_negative, require_positive
from sim.vehicle.airframe import AirframeConfig
from sim.vehicle.errors import VehicleModelConfigError
from sim.vehicle.frames import GRAVITY_M_S2

__all__ = ["VelocityLoop", "VelocityLoopConfig"]

_G = GRAVITY_M_S2
_TWO_PI = 2.0 * math.pi
_PI = math.pi
_MAX_ERROR_M = 1.0e6  # position errors are clipped here before any arithmetic


@dataclass(frozen=True)
class VelocityLoopConfig:
    """Gains and limits of the autopilot's velocity and position loops."""

    velocity_p_gain_per_s: float = 1.43
    velocity_i_gain_per_s2: float = 0.83
    climb_p_gain: float = 0.0
    max_speed_m_s: float = 5.0
    position_p_gain_per_s: float = 0.7
    altitude_p_gain_per_s: float = 1.0
    yaw_p_gain_per_s: float = 2.0
    hold_speed_m_s: float = 2.0
    hold_lookahead_s: float = 0.7
    takeoff_climb_m_s: float = 0.05

    def __post_init__(self) -> None:
        require_positive(self, "velocity_p_gain_per_s", "max_speed_m_s", "position_p_gain_per_s",
                         "altitude_p_gain_per_s", "yaw_p_gain_per_s", "hold_speed_m_s",
                         "takeoff_climb_m_s")  # fmt: skip
        require_non_negative(self, "velocity_i_gain_per_s2", "climb_p_gain", "hold_lookahead_s")

    @classmethod
    def matched(cls, airframe: AirframeConfig, response_tau_s: float = 0.7) -> VelocityLoopConfig:
        """Gains for a velocity response of about ``response_tau_s`` on this airframe."""
        if not (math.isfinite(response_tau_s) and response_tau_s > 0.0):
            raise VehicleModelConfigError(
                f"response_tau_s must be a positive number of seconds, got {response_tau_s}"
            )
        p = 1.0 / response_tau_s
        return cls(velocity_p_gain_per_s=p, velocity_i_gain_per_s2=p * airframe.drag_linear_per_s)


def _clip(value: float, limit: float) -> float:
    return -limit if value < -limit else (limit if value > limit else value)


def _limit_norm(a: float, b: float, limit: float) -> tuple[float, float]:
    """Scale (a, b) down to at most ``limit`` long, keeping its direction."""
    norm = math.hypot(a, b)
    if norm <= limit:
        return a, b
    if math.isinf(norm):  # both near the float maximum: halve first
        a, b = 0.5 * a, 0.5 * b
        norm = math.hypot(a, b)
    scale = limit / norm  # (a * limit would overflow near the float maximum)
    return a * scale, b * scale


class VelocityLoop:
    """A :class:`VelocityLoopConfig` bound to an airframe's limits and a step size."""

    def __init__(self, config: VelocityLoopConfig, airframe: AirframeConfig, dt_s: float) -> None:
        self.config = config
        self.dt_s = dt_s
        self._max_tilt = airframe.max_tilt_rad
        self._max_accel = _G * math.tan(airframe.max_tilt_rad)
        self._max_climb = airframe.max_climb_m_s
        self._max_yaw_rate = airframe.max_yaw_rate_rad_s
        self._kp = config.velocity_p_gain_per_s
        self._ki = config.velocity_i_gain_per_s2
        self._kp_climb = config.climb_p_gain
        self._max_speed = config.max_speed_m_s
        self._max_integral = self._max_accel / self._ki if self._ki > 0.0 else 0.0

    def position_setpoint(
        self, target: tuple[float, float, float, float], x: list[float]
    ) -> tuple[float, float, float, float]:
        """Velocity setpoint (north, east, down, yaw rate) steering ``x`` to a target pose."""
        c = self.config
        en = _clip(target[0] - x[0], _MAX_ERROR_M)
        ee = _clip(target[1] - x[1], _MAX_ERROR_M)
        gain = c.position_p_gain_per_s
        vn, ve = _limit_norm(gain * en, gain * ee, c.hold_speed_m_s)
        vd = c.altitude_p_gain_per_s * _clip(target[2] - x[2], _MAX_ERROR_M)
        heading_error = (target[3] - x[8] + _PI) % _TWO_PI - _PI
        return vn, ve, vd, c.yaw_p_gain_per_s * heading_error

    def limit_speed(self, a: float, b: float) -> tuple[float, float]:
        """A horizontal velocity (any frame) scaled down to the loop's top speed."""
        if a * a + b * b > self._max_speed * self._max_speed:  # inf near the float maximum
            return _limit_norm(a, b, self._max_speed)
        return a, b

    def update(
        self,
        setpoint: tuple[float, float, float, float],
        x: list[float],
        heading: tuple[float, float],
        integral: list[float],
        integrate: bool,
    ) -> tuple[float, float, float, float]:
        """Commands (roll, pitch, climb rate, yaw rate) for a velocity setpoint.

        ``setpoint`` is (v_north, v_east, v_down, yaw_rate); ``x`` the airframe state list
        (see :meth:`sim.vehicle.airframe.Airframe.fly`); ``heading`` its (sin, cos) of yaw;
        ``integral`` the two integrator states (north, east, in m), updated in place when
        ``integrate`` is true.
        """
        vn_sp, ve_sp = self.limit_speed(setpoint[0], setpoint[1])
        en, ee = vn_sp - x[3], ve_sp - x[4]
        kp, ki, i_n, i_e = self._kp, self._ki, integral[0], integral[1]
        a_n = kp * en + ki * i_n
        a_e = kp * ee + ki * i_e
        demand, a_max = sqrt(a_n * a_n + a_e * a_e), self._max_accel
        if demand > a_max:  # saturated: limit the tilt and freeze the integrators
            a_n, a_e = a_n * a_max / demand, a_e * a_max / demand
        elif integrate and ki > 0.0:
            i_max, dt = self._max_integral, self.dt_s
            integral[0] = min(max(i_n + en * dt, -i_max), i_max)
            integral[1] = min(max(i_e + ee * dt, -i_max), i_max)
        sy, cy = heading
        a_fwd, a_right = cy * a_n + sy * a_e, -sy * a_n + cy * a_e
        tilt = self._max_tilt
        pitch = min(max(-atan(a_fwd / _G), -tilt), tilt)
        roll = min(max(atan(a_right * cos(pitch) / _G), -tilt), tilt)
        climb_max = self._max_climb
        vd_sp = min(max(setpoint[2], -climb_max), climb_max)
        climb = min(max(vd_sp + self._kp_climb * (vd_sp - x[5]), -climb_max), climb_max)
        yaw_rate = min(max(setpoint[3], -self._max_yaw_rate), self._max_yaw_rate)
        return roll, pitch, climb, yaw_rate
