"""Per-phase guidance laws: what the autonomy asks for before the safety layer and envelope.

All functions are pure (state such as the centring integrator is passed in and returned).

- **search**: hover at the search altitude and yaw-scan; with a pad estimate, turn to it.
- **approach** (forward camera): the potential field's direction towards the lower-middle
  goal, the fuzzy speed controller's magnitude (slower when near), and a yaw rate that turns
  the nose towards the marker.
- **switch**: fly to the estimated pad position (from the forward camera's ground-plane
  projection) with the downward camera on.
- **centring** (downward camera, align/descend/land): continuous offset control on the pad's
  metric offset from the foot point (PI plus velocity damping), its speed capped by the fuzzy
  speed controller and gentler near the pad (the cap shrinks with height below
  ``near_pad_height_m``).
- **hover helpers** (downward camera): :func:`level_image_offset` removes the vehicle's
  roll and pitch from the marker's image position (the strapdown camera's picture swings
  with the attitude: at the 0.21 rad tilt limit by about half the image height), and
  :func:`marker_rate` is the marker's image velocity from the vehicle's (both for the
  safety layer, :func:`control.safety.shape`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from control.fuzzy_control import SpeedConfig, speed_m_s
from control.geometry import DOWN_GEOMETRY, CameraGeometry, body_from_image, pad_offset_level
from control.safety import FieldConfig, Move, field_force
from control.signals import CameraName

__all__ = [
    "CentringConfig",
    "GuidanceConfig",
    "approach_integral",
    "approach_move",
    "body_from_local",
    "centring_move",
    "final_weight",
    "level_image_offset",
    "local_from_body",
    "marker_rate",
    "search_yaw_rate",
    "toward_move",
    "wrap_pi",
]


def _check(cls: str, obj: object, names: tuple[str, ...], allow_zero: bool = False) -> None:
    for name in names:
        value = getattr(obj, name)
        ok = math.isfinite(value) and (value >= 0.0 if allow_zero else value > 0.0)
        if not ok:
            bound = ">= 0" if allow_zero else "> 0"
            raise ValueError(f"{cls}.{name} must be finite and {bound}, got {value!r}")


@dataclass(frozen=True)
class CentringConfig:
    kp_per_s: float = 1.2
    ki_per_s2: float = 0.4  # integral against the steady wind and slow gusts
    kd: float = 0.2  # fraction of the measured velocity subtracted (damping)
    integral_limit_m_s: float = 0.4
    max_speed_m_s: float = 0.8
    near_pad_height_m: float = 0.7
    min_speed_scale: float = 0.6
    # the setpoint minus the downward camera's measure of how wrong the autopilot's velocity
    # estimate is (control.history.OffsetRate), at most this much; 0: off
    estimate_feedforward_max_m_s: float = 0.5

    def __post_init__(self) -> None:
        _check("CentringConfig", self, ("kp_per_s", "max_speed_m_s", "near_pad_height_m"))
        _check(
            "CentringConfig",
            self,
            ("ki_per_s2", "kd", "integral_limit_m_s", "estimate_feedforward_max_m_s"),
            True,
        )
        if not 0.0 < self.min_speed_scale <= 1.0:
            raise ValueError("CentringConfig.min_speed_scale must be in (0, 1]")


@dataclass(frozen=True)
class GuidanceConfig:
    approach_yaw_gain_rad_s: float = 0.8  # per unit of u
    approach_max_yaw_rad_s: float = 0.6
    approach_lateral_weight: float = 0.5  # strafe share (the yaw turns towards the pad too)
    # The approach flies low: the altitude blends from cruise to final as the marker moves
    # from this image row to the goal row (or as P(near) rises, whichever is further).
    approach_low_from_v: float = 0.3
    # integral on the vertical image error (goal row - marker row): a steady drift that the
    # P law only balances short of the goal row still closes in (forward speed, m/s)
    approach_ki_per_s: float = 0.0  # off: 0.3 overshot the goal row (seeds 2, 19 lost the pad)
    approach_integral_limit_m_s: float = 0.3
    approach_integral_band: float = 0.3  # integrate only while |error| is below this
    switch_gain_per_s: float = 0.8
    switch_max_m_s: float = 0.6
    switch_blind_m_s: float = 0.3  # no position: fly forward this fast
    lost_max_m_s: float = 0.3
    search_turn_gain_per_s: float = 1.5
    field_height_ref_m: float = 1.2  # downward field speeds scale with height / this
    max_observation_age_s: float = 0.5
    # no new position report for this long (a link going silent, before it counts as lost):
    # frames no longer move the pad estimate
    max_pose_age_s: float = 0.5
    pad_height_m: float = 0.3  # the pad's plane above the floor (landing box top)
    # False: the downward rangefinder measures past the pad to the floor (a firmware SITL,
    # whose physics has no box), so over the pad its range is the pad's height more too
    rangefinder_sees_pad: bool = True
    estimate_blend: float = 0.3  # weight of a new forward-camera pad estimate
    lost_grace_s: float = 0.25  # a detection gap shorter than this is not "lost"
    # assistive mode: the field keeps acting on the last marker position this long after a
    # detection gap (the pad is most likely just beyond the border it was last seen near)
    assist_memory_s: float = 2.0

    def __post_init__(self) -> None:
        _check(
            "GuidanceConfig",
            self,
            (
                "approach_yaw_gain_rad_s",
                "approach_max_yaw_rad_s",
                "switch_gain_per_s",
                "switch_max_m_s",
                "switch_blind_m_s",
                "lost_max_m_s",
                "search_turn_gain_per_s",
                "field_height_ref_m",
                "max_observation_age_s",
                "max_pose_age_s",
            ),
        )
        _check(
            "GuidanceConfig",
            self,
            (
                "pad_height_m",
                "lost_grace_s",
                "assist_memory_s",
                "approach_ki_per_s",
                "approach_integral_limit_m_s",
                "approach_integral_band",
            ),
            True,
        )
        for name in ("approach_lateral_weight", "estimate_blend"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"GuidanceConfig.{name} must be in [0, 1]")

    def face_height_m(self, altitude_m: float, ranged: bool) -> float:
        """A reported altitude as the height above the pad's face, over the pad: a
        rangefinder that sees the pad measures that; an altitude above the take-off point
        (``ranged`` False) or a range that passes the pad (``rangefinder_sees_pad`` False)
        is the pad's height more."""
        if ranged and self.rangefinder_sees_pad:
            return altitude_m
        return altitude_m - self.pad_height_m


def wrap_pi(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def body_from_local(dn: float, de: float, yaw_rad: float) -> tuple[float, float]:
    """A (north, east) vector in the heading frame (forward, right)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return c * dn + s * de, -s * dn + c * de


def local_from_body(f: float, r: float, yaw_rad: float) -> tuple[float, float]:
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return c * f - s * r, s * f + c * r


def _cap(f: float, r: float, cap: float) -> tuple[float, float]:
    n = math.hypot(f, r)
    if n > cap:
        return f * cap / n, r * cap / n
    return f, r


def level_image_offset(
    u: float,
    v: float,
    roll_rad: float,
    pitch_rad: float,
    geometry: CameraGeometry = DOWN_GEOMETRY,
) -> tuple[float, float] | None:
    """Where a downward camera held level would see the image point (u, v).

    The ray through (u, v) is rotated by the roll and pitch (NaN: taken as level) and cut
    with a plane; its level-frame (forward, right) slope is expressed in the image's
    normalised units again (right → +u, forward → -v). None for non-finite input or a ray
    that does not point down.
    """
    depth = 1.0  # any plane below: the slope does not depend on it
    off = pad_offset_level(geometry, u, v, depth + geometry.position_body_m[2], roll_rad, pitch_rad)
    if off is None:
        return None
    fwd = (off[0] - geometry.position_body_m[0]) / depth
    right = (off[1] - geometry.position_body_m[1]) / depth
    return right / geometry.tan_half_u, -fwd / geometry.tan_half_v


def marker_rate(
    v_forward_m_s: float,
    v_right_m_s: float,
    altitude_m: float,
    geometry: CameraGeometry = DOWN_GEOMETRY,
) -> tuple[float, float] | None:
    """The image velocity (du/dt, dv/dt, normalised units per second) of a ground point
    below a downward camera while the vehicle flies level at this body velocity (flying
    right moves it left, forward moves it down); None for unusable input."""
    depth = altitude_m - geometry.position_body_m[2]
    values = (v_forward_m_s, v_right_m_s, altitude_m)
    if not all(math.isfinite(x) for x in values) or depth < 0.05:
        return None
    du = -v_right_m_s / (depth * geometry.tan_half_u)
    return du, v_forward_m_s / (depth * geometry.tan_half_v)


def moved_on(
    uv: tuple[float, float] | None, rate: tuple[float, float] | None, age_s: float
) -> tuple[float, float] | None:
    """An image position seen ``age_s`` ago, moved on by the image velocity ``rate``
    (``marker_rate``) for at most half a second (older positions are held as they are)."""
    if uv is None or rate is None:
        return uv
    dt = min(max(age_s, 0.0), 0.5)
    return uv[0] + rate[0] * dt, uv[1] + rate[1] * dt


def final_weight(
    config: GuidanceConfig, marker_v: float | None, goal_v: float, p_near: float
) -> float:
    """Weight of the final-approach altitude mode in the approach (0 cruise .. 1 final)."""
    p = p_near if math.isfinite(p_near) else 0.0
    if marker_v is None or not math.isfinite(marker_v) or goal_v <= config.approach_low_from_v:
        return min(max(p, 0.0), 1.0)
    closeness = (marker_v - config.approach_low_from_v) / (goal_v - config.approach_low_from_v)
    return min(max(max(p, closeness), 0.0), 1.0)


def search_yaw_rate(
    config: GuidanceConfig, scan_rate: float, bearing_error_rad: float | None
) -> float:
    """Scan at ``scan_rate``, or turn towards a known pad bearing."""
    if bearing_error_rad is None or not math.isfinite(bearing_error_rad):
        return scan_rate
    turn = config.search_turn_gain_per_s * wrap_pi(bearing_error_rad)
    return min(max(turn, -scan_rate), scan_rate)


def approach_move(
    guidance: GuidanceConfig,
    field: FieldConfig,
    speed: SpeedConfig,
    marker: tuple[float, float],
    goal: tuple[float, float],
    p_near: float,
    forward_bias_m_s: float = 0.0,
) -> Move:
    """The approach on the forward camera: field direction, fuzzy speed, turn to the pad.

    ``forward_bias_m_s`` (the integral of :func:`approach_integral`) is added forward.
    """
    u, v = marker
    force = field_force(field, u, v, goal)
    f, r = body_from_image(CameraName.FORWARD, force.att_u + force.rep_u, force.att_v + force.rep_v)
    r *= guidance.approach_lateral_weight
    norm = math.hypot(f, r)
    error = math.hypot(u - goal[0], v - goal[1])
    mag = speed_m_s(speed, error, p_near if math.isfinite(p_near) else 0.0)
    if norm > 1e-9:
        f, r = f * mag / norm, r * mag / norm
    else:
        f = r = 0.0
    if math.isfinite(forward_bias_m_s):
        f += forward_bias_m_s
    cap = guidance.approach_max_yaw_rad_s
    yaw = min(max(guidance.approach_yaw_gain_rad_s * u, -cap), cap)
    return Move(f, r, yaw)


def approach_integral(
    guidance: GuidanceConfig, integral_m_s: float, marker_v: float, goal_v: float, dt_s: float
) -> float:
    """The approach's forward integral after ``dt_s`` more of vertical image error.

    Positive error (the marker above the goal row: the pad still ahead) adds forward speed;
    frozen while the error is beyond ``approach_integral_band`` (the P law flies there);
    a forward integral is dropped as soon as the marker is past the goal row;
    clamped to ``approach_integral_limit_m_s``; non-finite input leaves it unchanged.
    """
    if not all(math.isfinite(x) for x in (integral_m_s, marker_v, goal_v, dt_s)):
        return integral_m_s if math.isfinite(integral_m_s) else 0.0
    if marker_v > goal_v:  # past the goal row (the pad closer than wanted): no forward push
        integral_m_s = min(integral_m_s, 0.0)
    if abs(goal_v - marker_v) > guidance.approach_integral_band:
        return integral_m_s
    dt = min(max(dt_s, 0.0), 0.2)
    lim = guidance.approach_integral_limit_m_s
    i = integral_m_s + guidance.approach_ki_per_s * (goal_v - marker_v) * dt
    return min(max(i, -lim), lim)


def toward_move(dn: float, de: float, yaw_rad: float, gain_per_s: float, max_m_s: float) -> Move:
    """P control towards a local (north, east) offset, capped; zero if anything is unknown."""
    if not all(math.isfinite(x) for x in (dn, de, yaw_rad)):
        return Move()
    f, r = body_from_local(dn, de, yaw_rad)
    f, r = _cap(gain_per_s * f, gain_per_s * r, max_m_s)
    return Move(f, r, 0.0)


def centring_move(
    config: CentringConfig,
    offset_m: tuple[float, float],
    velocity_m_s: tuple[float, float],
    integral_m_s: tuple[float, float],
    dt_s: float,
    height_m: float,
    speed_cap_m_s: float,
) -> tuple[Move, tuple[float, float]]:
    """Continuous offset control towards the pad; returns the move and the new integral.

    ``offset_m`` is the pad relative to the foot point (forward, right); ``velocity_m_s``
    the measured body velocity (NaN = unknown, no damping); the integral is clamped to
    ``integral_limit_m_s`` and frozen while the command saturates (no wind-up).
    """
    of, orr = offset_m
    vf, vr = (x if math.isfinite(x) else 0.0 for x in velocity_m_s)
    h = height_m if math.isfinite(height_m) else config.near_pad_height_m
    scale = min(max(h / config.near_pad_height_m, config.min_speed_scale), 1.0)
    cap = min(config.max_speed_m_s, max(speed_cap_m_s, 0.0)) * scale
    dt = min(max(dt_s, 0.0), 0.2) if math.isfinite(dt_s) else 0.0
    lim = config.integral_limit_m_s
    i_f, i_r = integral_m_s
    raw_f = config.kp_per_s * of + i_f - config.kd * vf
    raw_r = config.kp_per_s * orr + i_r - config.kd * vr
    f, r = _cap(raw_f, raw_r, cap)
    if (f, r) == (raw_f, raw_r):  # not saturated: integrate
        i_f = min(max(i_f + config.ki_per_s2 * of * dt, -lim), lim)
        i_r = min(max(i_r + config.ki_per_s2 * orr * dt, -lim), lim)
    return Move(f, r, 0.0), (i_f, i_r)
