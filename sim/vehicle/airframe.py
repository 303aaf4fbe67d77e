"""The AR.Drone-2.0-class airframe: what the vehicle does with an attitude command.

The onboard controllers of the real vehicle are modelled by their identified closed-loop
behaviour (tum_ardrone's model constants; Dentler et al.):

- roll and pitch follow their commands with a first-order lag (``attitude_tau_s`` ≈ 0.10 s),
- yaw rate follows its command with a first-order lag (``yaw_rate_tau_s`` ≈ 0.10 s),
- climb rate follows its command with a first-order lag (``climb_tau_s`` ≈ 0.71 s).

The lags are discretised exactly (``x += (cmd - x) * (1 - exp(-dt/tau))``). The climb loop
sets the motors' thrust so that the vertical acceleration is the one the lag asks for,
assuming still air and no ground effect; an integrating thrust trim (the hover-thrust
estimator every autopilot has, ``thrust_trim_rate_per_s``) then removes what that
assumption gets wrong, such as the ground-effect cushion. The delivered thrust is the motors'
thrust times the Cheeseman–Bennett factor :func:`ground_effect_factor`.

Translation is Newtonian: thrust along the body's up axis, gravity, and drag on the
*air-relative* velocity — horizontally ``(drag_linear_per_s + drag_quadratic_per_m * |v|) v``,
vertically ``drag_vertical_per_s * v``. With the defaults the top speed at the 0.21 rad tilt
limit is ``g tan(0.21) = 0.58 v + 0.0304 v²``, i.e. 3.1 m/s. Velocities integrate with
explicit Euler and positions with the trapezoid rule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from math import cos, sin, sqrt

from sim.vehicle._checks import require_finite, require_non_negative, require_positive
from sim.vehicle.errors import VehicleModelConfigError
from sim.vehicle.frames import GRAVITY_M_S2

__all__ = ["Airframe", "AirframeConfig", "ground_effect_factor"]

_G = GRAVITY_M_S2
_MAX_TILT_LIMIT_RAD = 0.52
_TWO_PI = 2.0 * math.pi
_PI = math.pi
_MAX_TRIM = 0.5 * _G  # the thrust trim never corrects more than half the weight


@dataclass(frozen=True)
class AirframeConfig:
    """Physical constants and onboard-loop limits of the airframe."""

    mass_kg: float = 0.42
    attitude_tau_s: float = 0.10
    yaw_rate_tau_s: float = 0.10
    climb_tau_s: float = 0.71
    drag_linear_per_s: float = 0.58
    drag_quadratic_per_m: float = 0.0304
    drag_vertical_per_s: float = 0.58
    max_tilt_rad: float = 0.21
    max_climb_m_s: float = 0.7
    max_yaw_rate_rad_s: float = 1.75
    max_thrust_to_weight: float = 2.0
    rotor_radius_m: float = 0.10
    rotor_height_m: float = 0.06
    ground_effect_max_factor: float = 1.5
    ground_effect_cutoff_rotor_radii: float = 2.0
    thrust_trim_rate_per_s: float = 5.0

    def __post_init__(self) -> None:
        require_positive(self, "mass_kg", "attitude_tau_s", "yaw_rate_tau_s", "climb_tau_s",
                         "max_climb_m_s", "max_yaw_rate_rad_s", "rotor_radius_m",
                         "rotor_height_m")  # fmt: skip
        require_non_negative(self, "drag_linear_per_s", "drag_quadratic_per_m",
                             "drag_vertical_per_s", "thrust_trim_rate_per_s")  # fmt: skip
        if self.drag_linear_per_s + self.drag_quadratic_per_m <= 0.0:
            raise VehicleModelConfigError(
                "give drag_linear_per_s or drag_quadratic_per_m a positive value, "
                "or the vehicle has no top speed"
            )
        if not 0.0 < self.max_tilt_rad <= _MAX_TILT_LIMIT_RAD:
            raise VehicleModelConfigError(
                f"max_tilt_rad must be in (0, {_MAX_TILT_LIMIT_RAD}] (0.21 is the AR.Drone "
                f"default), got {self.max_tilt_rad}"
            )
        needed = 1.0 / math.cos(self.max_tilt_rad) ** 2
        if not (math.isfinite(self.max_thrust_to_weight) and self.max_thrust_to_weight > needed):
            raise VehicleModelConfigError(
                f"max_thrust_to_weight must exceed {needed:.3f} to hold altitude at "
                f"max_tilt_rad={self.max_tilt_rad}, got {self.max_thrust_to_weight}"
            )
        if not self.ground_effect_max_factor >= 1.0:
            raise VehicleModelConfigError(
                "ground_effect_max_factor must be >= 1 (1 turns ground effect off), "
                f"got {self.ground_effect_max_factor}"
            )
        if not self.ground_effect_cutoff_rotor_radii > 0.25:
            raise VehicleModelConfigError(
                "ground_effect_cutoff_rotor_radii must be > 0.25 (the formula's pole), "
                f"got {self.ground_effect_cutoff_rotor_radii}"
            )
        require_finite(self, "ground_effect_max_factor", "ground_effect_cutoff_rotor_radii")

    @property
    def weight_n(self) -> float:
        return self.mass_kg * _G

    @property
    def ground_effect_cutoff_m(self) -> float:
        """Rotor height above the surface at and above which ground effect is off."""
        return self.ground_effect_cutoff_rotor_radii * self.rotor_radius_m

    def top_speed_m_s(self, tilt_rad: float | None = None) -> float:
        """Steady still-air speed at a tilt (default the limit): g tan(tilt) balances drag."""
        tilt = self.max_tilt_rad if tilt_rad is None else tilt_rad
        push = _G * math.tan(tilt)
        k1, k2 = self.drag_linear_per_s, self.drag_quadratic_per_m
        if k2 == 0.0:
            return push / k1
        return (-k1 + math.sqrt(k1 * k1 + 4.0 * k2 * push)) / (2.0 * k2)


def ground_effect_factor(
    rotor_height_m: float, rotor_radius_m: float, max_factor: float, cutoff_m: float
) -> float:
    """Cheeseman–Bennett thrust ratio ``1 / (1 - (R / 4z)**2)`` at rotor height ``z``.

    1 at and above ``cutoff_m`` (the formula is within 1.6 % of 1 there at the default
    2 R), and at most ``max_factor`` near or below the formula's pole at ``z = R / 4``.
    """
    if rotor_height_m >= cutoff_m:
        return 1.0
    if rotor_height_m <= 0.0:
        return max_factor
    ratio = rotor_radius_m / (4.0 * rotor_height_m)
    denominator = 1.0 - ratio * ratio
    if denominator * max_factor <= 1.0:
        return max_factor
    return 1.0 / denominator


class Airframe:
    """An :class:`AirframeConfig` compiled for one step size ``dt_s``."""

    def __init__(self, config: AirframeConfig, dt_s: float) -> None:
        c = config
        self.config = c
        self.dt_s = dt_s
        self._att_keep = math.exp(-dt_s / c.attitude_tau_s)
        self._yaw_keep = math.exp(-dt_s / c.yaw_rate_tau_s)
        # the yaw angle's exact integral of a first-order yaw rate over one step
        self._yaw_lag_s = c.yaw_rate_tau_s * (1.0 - self._yaw_keep)
        self._climb_gain_per_s = -math.expm1(-dt_s / c.climb_tau_s) / dt_s
        self._max_thrust_n = c.max_thrust_to_weight * c.weight_n
        self._trim_step = c.thrust_trim_rate_per_s * dt_s
        self._cutoff_m = c.ground_effect_cutoff_m
        self._mass_kg = c.mass_kg
        self._drag_lin = c.drag_linear_per_s
        self._drag_quad = c.drag_quadratic_per_m
        self._drag_v = c.drag_vertical_per_s
        self._rotor = (c.rotor_height_m, c.rotor_radius_m, c.ground_effect_max_factor)

    def ground_effect(self, height_above_surface_m: float) -> float:
        """Ground-effect factor for the foot point at a height above the surface below."""
        rotor_height_m, radius_m, max_factor = self._rotor
        return ground_effect_factor(
            height_above_surface_m + rotor_height_m, radius_m, max_factor, self._cutoff_m
        )

    def hover_trim_m_s2(self, height_above_surface_m: float) -> float:
        """The thrust trim of a settled hover at a height (ground effect fully learnt)."""
        return _G / self.ground_effect(height_above_surface_m) - _G

    def attitude(
        self,
        roll: float,
        pitch: float,
        yaw: float,
        yaw_rate: float,
        roll_cmd: float,
        pitch_cmd: float,
        yaw_rate_cmd: float,
    ) -> tuple[float, float, float, float]:
        """One step of the attitude lags: new (roll, pitch, yaw, yaw rate)."""
        keep = self._att_keep
        roll = roll_cmd + (roll - roll_cmd) * keep
        pitch = pitch_cmd + (pitch - pitch_cmd) * keep
        yaw += yaw_rate_cmd * self.dt_s + (yaw_rate - yaw_rate_cmd) * self._yaw_lag_s
        if not -_PI <= yaw < _PI:
            yaw = (yaw + _PI) % _TWO_PI - _PI
        yaw_rate = yaw_rate_cmd + (yaw_rate - yaw_rate_cmd) * self._yaw_keep
        return roll, pitch, yaw, yaw_rate

    def fly(
        self,
        x: list[float],
        cmd: tuple[float, float, float, float],
        motors_on: bool,
        wind: tuple[float, float, float],
        height_above_surface_m: float,
    ) -> tuple[float, float]:
        """Advance the airborne state ``x`` one step in place; return (thrust N, GE factor).

        ``x`` is ``[north, east, down, v_north, v_east, v_down, roll, pitch, yaw, yaw_rate,
        thrust_trim]`` (m, m/s, rad, rad/s, m/s²); ``cmd`` is (roll, pitch, climb rate,
        yaw rate) from the velocity loop.
        """
        dt = self.dt_s
        n, e, d, vn, ve, vd, roll, pitch, yaw, yaw_rate, trim = x
        roll, pitch, yaw, yaw_rate = self.attitude(
            roll, pitch, yaw, yaw_rate, cmd[0], cmd[1], cmd[3]
        )
        sr, cr, sp, cp, sy, cy = sin(roll), cos(roll), sin(pitch), cos(pitch), sin(yaw), cos(yaw)
        tilt_cos = cr * cp
        # the climb loop: motor thrust (out of ground effect) for the lag's acceleration
        a_want = (cmd[2] - vd) * self._climb_gain_per_s
        motor = 0.0
        if motors_on:
            motor = self._mass_kg * (_G - self._drag_v * vd - a_want + trim) / tilt_cos
            motor = 0.0 if motor < 0.0 else min(motor, self._max_thrust_n)
        rotor_height_m = height_above_surface_m + self._rotor[0]
        ge = 1.0 if rotor_height_m >= self._cutoff_m else self.ground_effect(height_above_surface_m)
        f = motor * ge / self._mass_kg
        rn, re = vn - wind[0], ve - wind[1]
        drag = self._drag_lin + self._drag_quad * sqrt(rn * rn + re * re)
        a_n = -f * (cy * sp * cr + sy * sr) - drag * rn
        a_e = -f * (sy * sp * cr - cy * sr) - drag * re
        a_d = _G - f * tilt_cos - self._drag_v * (vd - wind[2])
        if motors_on and 0.0 < motor < self._max_thrust_n:  # the hover-thrust estimator
            trim = min(max(trim + self._trim_step * (a_d - a_want), -_MAX_TRIM), _MAX_TRIM)
        vn2, ve2, vd2 = vn + a_n * dt, ve + a_e * dt, vd + a_d * dt
        half = 0.5 * dt
        x[:] = (n + half * (vn + vn2), e + half * (ve + ve2), d + half * (vd + vd2),
                vn2, ve2, vd2, roll, pitch, yaw, yaw_rate, trim)  # fmt: skip
        return motor * ge, ge
