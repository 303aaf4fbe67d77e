"""The potential-field safety layer: keep the marker in view.

Forces act on the marker's image position (normalised coordinates, see
:mod:`control.signals`), with ``e`` its offset from the camera's goal point:

- attractive ``F_att = -k_att · e`` (towards the goal);
- repulsive, from each image border b closer than ``d0``:
  ``F_rep = k_rep (1/d_b - 1/d0) / d_b²`` along the border's inward normal (``d_b`` is
  floored at ``d_min`` so the force stays finite).

The field maps to a body-frame horizontal velocity with :func:`control.geometry.
body_from_image` (image right → body right, image up → forward), scaled by
``speed_per_unit_m_s`` and the caller's ``speed_scale`` (e.g. by height; clipped to
[0, 10]), capped at
``max_field_m_s``.

**Attitude.** A strapdown camera's picture swings with the vehicle's roll and pitch (the
downward camera's by about 0.045 image units per degree along ``v``), and the move that
carries the marker away from a border first tilts the camera so that the marker moves
further out. ``shape``'s optional ``level_marker`` is where the marker would be with the
camera held level (:func:`control.guidance.level_image_offset`): given, the forces are
computed from it (the field then does not chase the swing it causes itself), while the
border constraints hold for the borders near either position.

**Motion.** The velocity loop needs most of a second to stop the vehicle, so a border is
near when the marker *will* be near it: with ``marker_rate`` (the marker's image velocity
from the vehicle's, :func:`control.guidance.marker_rate`) and ``lookahead_s`` > 0, the
position used for the forces is the level one moved on by ``marker_rate * lookahead_s``
(the field brakes before the border, not at it), and the borders near it count too.

:func:`shape` applies it to a proposed move:

- **autonomous**: a policy/controller move's component that would push the marker out
  through a border closer than ``d0`` is removed (*bent*); if less than ``veto_fraction``
  of its speed is left it is *vetoed* and the whole field flies instead; the border
  repulsion is added (``repulsion="add"``) or made the least speed the move keeps away
  from the borders (``repulsion="floor"``: a move already going inward that fast is left
  as it is, so policy and field do not stack into a lurch).
- **assistive**: the field (attraction + repulsion, times ``assist_gain``) is added to the
  pilot's command, and the pilot's components towards a border closer than ``d0`` are damped
  linearly to nothing at ``d_hard``.
- **manual**: nothing is changed.

In every mode but manual, no component towards a border closer than ``d_hard`` (autonomous:
``d0``) survives, and a clockwise yaw that would carry the marker out (forward camera: left
and right borders; downward camera: any near border) is cut. :func:`shape` never raises:
non-finite input gives a hover verdict (``safe=False``) with the reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from control.geometry import body_from_image
from control.signals import CameraName, Mode

__all__ = [
    "BORDERS",
    "HOVER_FIELD",
    "FieldConfig",
    "FieldForce",
    "Move",
    "SafetyVerdict",
    "field_force",
    "field_velocity",
    "near_borders",
    "shape",
]

_MAX_SCALE = 10.0  # speed_scale is clipped to [0, this]
_MAX_MOVE = 1e6  # move components are clipped to +-this (m/s, rad/s)


def _clip(x: float, limit: float) -> float:
    return min(max(x, -limit), limit)


# name -> outward normal in the image (du, dv)
BORDERS: dict[str, tuple[float, float]] = {
    "left": (-1.0, 0.0),
    "right": (1.0, 0.0),
    "top": (0.0, -1.0),
    "bottom": (0.0, 1.0),
}


@dataclass(frozen=True)
class FieldConfig:
    """Gains of the potential field."""

    k_att: float = 1.0
    k_rep: float = 0.05
    d0: float = 0.2
    d_hard: float = 0.1
    d_min: float = 0.02
    speed_per_unit_m_s: float = 0.6
    max_field_m_s: float = 1.0
    veto_fraction: float = 0.3
    assist_gain: float = 1.0
    repulsion: Literal["add", "floor"] = "add"  # autonomous mode (module docstring)
    lookahead_s: float = 0.0  # with a marker_rate: forces on the position this far ahead

    def __post_init__(self) -> None:
        names = ("k_att", "k_rep", "speed_per_unit_m_s", "max_field_m_s", "assist_gain")
        for name in (*names, "lookahead_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"FieldConfig.{name} must be finite and >= 0, got {value}")
        if not 0.0 < self.d_min <= self.d_hard < self.d0 < 1.0:
            raise ValueError(
                "FieldConfig needs 0 < d_min <= d_hard < d0 < 1 (image units), got "
                f"d_min={self.d_min}, d_hard={self.d_hard}, d0={self.d0}"
            )
        if self.repulsion not in ("add", "floor"):
            raise ValueError(
                f"FieldConfig.repulsion must be 'add' or 'floor', got {self.repulsion!r}"
            )
        if not 0.0 <= self.veto_fraction <= 1.0:
            raise ValueError(
                f"FieldConfig.veto_fraction must be in [0, 1], got {self.veto_fraction}"
            )


# The field for holding over the pad on the downward camera in gusts (helipad compare-modes,
# docs/autonomy.md): acting from half-way to the border, on the attitude-free position 0.7 s
# ahead (about the velocity loop's lag), the repulsion a least speed of at most 0.6 m/s
# (not stacked on a move that already goes inward; more tilts the camera out past the pad).
HOVER_FIELD = FieldConfig(d0=0.5, max_field_m_s=0.6, repulsion="floor", lookahead_s=0.7)


@dataclass(frozen=True)
class Move:
    """A horizontal move in the body frame (m/s) and a yaw rate (rad/s, clockwise)."""

    forward_m_s: float = 0.0
    right_m_s: float = 0.0
    yaw_rate_rad_s: float = 0.0

    @property
    def speed_m_s(self) -> float:
        return math.hypot(self.forward_m_s, self.right_m_s)


@dataclass(frozen=True)
class FieldForce:
    att_u: float
    att_v: float
    rep_u: float
    rep_v: float
    borders: tuple[tuple[str, float], ...]  # (border, distance) of the borders within d0


@dataclass(frozen=True)
class SafetyVerdict:
    """The shaped move and why: which borders repelled, whether the move was bent/vetoed."""

    move: Move
    repelled: tuple[str, ...] = ()
    bent: bool = False
    vetoed: bool = False
    safe: bool = True  # False: the input was unusable and the verdict is a hover
    reasons: tuple[str, ...] = ()


def near_borders(u: float, v: float, within: float) -> tuple[tuple[str, float], ...]:
    """(border, distance) for each image border closer than ``within`` to (u, v)."""
    dist = {"left": u + 1.0, "right": 1.0 - u, "top": v + 1.0, "bottom": 1.0 - v}
    return tuple((b, d) for b, d in dist.items() if d < within)


def field_force(config: FieldConfig, u: float, v: float, goal: tuple[float, float]) -> FieldForce:
    """Attractive and repulsive forces on a marker at (u, v) (finite inputs)."""
    rep_u = rep_v = 0.0
    borders = near_borders(u, v, config.d0)
    for name, d in borders:
        dd = max(d, config.d_min)
        mag = config.k_rep * (1.0 / dd - 1.0 / config.d0) / (dd * dd)
        nu, nv = BORDERS[name]
        rep_u -= mag * nu
        rep_v -= mag * nv
    return FieldForce(
        -config.k_att * (u - goal[0]), -config.k_att * (v - goal[1]), rep_u, rep_v, borders
    )


def _capped(config: FieldConfig, fu: float, fv: float, scale: float) -> tuple[float, float]:
    f, r = body_from_image(CameraName.DOWN, fu, fv)
    k = config.speed_per_unit_m_s * scale
    f, r = k * f, k * r
    norm = math.hypot(f, r)
    cap = config.max_field_m_s * scale
    if norm > cap > 0.0:
        f, r = f * cap / norm, r * cap / norm
    return f, r


def field_velocity(
    config: FieldConfig,
    camera: CameraName,
    u: float,
    v: float,
    goal: tuple[float, float],
    speed_scale: float = 1.0,
    attractive: bool = True,
) -> tuple[float, float]:
    """The field's body velocity (forward, right) in m/s, capped at max_field_m_s·scale."""
    del camera  # one mapping for both mounts (control.geometry)
    force = field_force(config, u, v, goal)
    fu = force.rep_u + (force.att_u if attractive else 0.0)
    fv = force.rep_v + (force.att_v if attractive else 0.0)
    return _capped(config, fu, fv, speed_scale)


def _outward_body(camera: CameraName, border: str) -> tuple[float, float]:
    nu, nv = BORDERS[border]
    return body_from_image(camera, nu, nv)


def _remove_outward(
    camera: CameraName, f: float, r: float, borders: tuple[tuple[str, float], ...]
) -> tuple[float, float, float]:
    """Remove the components towards the given borders; returns (f, r, speed removed)."""
    removed = 0.0
    for name, _ in borders:
        bf, br = _outward_body(camera, name)
        c = f * bf + r * br
        if c > 0.0:
            f, r = f - c * bf, r - c * br
            removed += c
    return f, r, removed


def _safe_yaw(
    camera: CameraName, yaw: float, borders: tuple[tuple[str, float], ...]
) -> tuple[float, str | None]:
    """Cut a yaw rate that would carry the marker out through a near border."""
    if yaw == 0.0 or not borders:
        return yaw, None
    names = {b for b, _ in borders}
    if camera == CameraName.DOWN:
        return 0.0, f"yaw vetoed: the marker is near the {'/'.join(sorted(names))} border"
    # forward camera: a clockwise yaw moves the marker left (du = -yaw)
    if (yaw > 0.0 and "left" in names) or (yaw < 0.0 and "right" in names):
        return 0.0, "yaw vetoed: it would turn the marker out of view"
    return yaw, None


def _hover(reason: str) -> SafetyVerdict:
    return SafetyVerdict(Move(), safe=False, reasons=(reason,))


def shape(
    config: FieldConfig,
    camera: CameraName,
    mode: Mode,
    move: Move,
    marker: tuple[float, float] | None,
    goal: tuple[float, float],
    speed_scale: float = 1.0,
    level_marker: tuple[float, float] | None = None,
    marker_rate: tuple[float, float] | None = None,
) -> SafetyVerdict:
    """Shape a proposed move (autonomous: policy/controller; assistive: pilot). Never raises.

    ``level_marker`` (optional): the marker's position with the attitude removed;
    ``marker_rate``: its image velocity (units/s). The forces use the level position moved
    on by ``marker_rate * lookahead_s``; the border constraints hold for every position
    (module docstring).
    """
    try:
        values = (move.forward_m_s, move.right_m_s, move.yaw_rate_rad_s, speed_scale, *goal)
        if not all(math.isfinite(x) for x in values):
            return _hover("non-finite move, goal or scale: hover")
        speed_scale = min(max(speed_scale, 0.0), _MAX_SCALE)
        goal = (_clip(goal[0], 1.0), _clip(goal[1], 1.0))
        move = Move(*(_clip(x, _MAX_MOVE) for x in values[:3]))
        if mode == Mode.MANUAL:
            return SafetyVerdict(move, reasons=("manual: field off",))
        if marker is None:
            return SafetyVerdict(move, reasons=("no marker: field inactive",))
        if not (math.isfinite(marker[0]) and math.isfinite(marker[1])):
            return _hover("non-finite marker position: hover")
        u, v = _clip(marker[0], 1.0), _clip(marker[1], 1.0)  # the marker is in the image
        level = (u, v)
        if level_marker is not None and all(math.isfinite(x) for x in level_marker):
            level = (_clip(level_marker[0], 1.0), _clip(level_marker[1], 1.0))
        if marker_rate is not None and all(math.isfinite(x) for x in marker_rate):
            ahead = config.lookahead_s
            level = (
                _clip(level[0] + ahead * _clip(marker_rate[0], 100.0), 1.0),
                _clip(level[1] + ahead * _clip(marker_rate[1], 100.0), 1.0),
            )
        if mode == Mode.AUTONOMOUS:
            return _shape_autonomous(config, camera, move, (u, v), level, goal, speed_scale)
        return _shape_assistive(config, camera, move, (u, v), level, goal, speed_scale)
    except Exception as err:  # the safety layer must never raise mid-flight
        return _hover(f"safety layer error ({type(err).__name__}: {err}): hover")


def _repelled_reasons(borders: tuple[tuple[str, float], ...]) -> tuple[str, ...]:
    return tuple(f"repelled from the {b} border (d={d:.2f})" for b, d in borders)


def _near_either(
    marker: tuple[float, float], level: tuple[float, float], within: float
) -> tuple[tuple[str, float], ...]:
    """The borders closer than ``within`` to the marker or its level position (the
    smaller distance of the two)."""
    dist: dict[str, float] = {}
    for name, d in (*near_borders(*marker, within), *near_borders(*level, within)):
        dist[name] = min(d, dist.get(name, math.inf))
    return tuple(dist.items())


def _floored(f: float, r: float, rf: float, rr: float) -> tuple[float, float]:
    """(f, r) with at least the speed of (rf, rr) along (rf, rr)'s direction."""
    norm = math.hypot(rf, rr)
    if norm <= 0.0:
        return f, r
    nf, nr = rf / norm, rr / norm
    short = norm - (f * nf + r * nr)
    if short > 0.0:
        f, r = f + short * nf, r + short * nr
    return f, r


def _shape_autonomous(
    config: FieldConfig,
    camera: CameraName,
    move: Move,
    marker: tuple[float, float],
    level: tuple[float, float],
    goal: tuple[float, float],
    scale: float,
) -> SafetyVerdict:
    u, v = level
    borders = _near_either(marker, level, config.d0)
    reasons = list(_repelled_reasons(borders))
    f, r, removed = _remove_outward(camera, move.forward_m_s, move.right_m_s, borders)
    bent = removed > 1e-12
    vetoed = False
    before = move.speed_m_s
    if bent and math.hypot(f, r) < config.veto_fraction * before:
        vetoed = True
        f, r = field_velocity(config, camera, u, v, goal, scale)
        reasons.append(f"vetoed: the move ({before:.2f} m/s) pushed the marker out; field flies")
    elif bent:
        reasons.append(f"bent: removed {removed:.2f} m/s towards the border")
    if borders and not vetoed:
        rf, rr = field_velocity(config, camera, u, v, goal, scale, attractive=False)
        f, r = _floored(f, r, rf, rr) if config.repulsion == "floor" else (f + rf, r + rr)
    f, r, _ = _remove_outward(camera, f, r, borders)
    yaw, yaw_reason = _safe_yaw(camera, move.yaw_rate_rad_s, borders)
    if yaw_reason:
        reasons.append(yaw_reason)
    return SafetyVerdict(
        Move(f, r, yaw), tuple(b for b, _ in borders), bent, vetoed, True, tuple(reasons)
    )


def _shape_assistive(
    config: FieldConfig,
    camera: CameraName,
    move: Move,
    marker: tuple[float, float],
    level: tuple[float, float],
    goal: tuple[float, float],
    scale: float,
) -> SafetyVerdict:
    u, v = level
    borders = _near_either(marker, level, config.d0)
    reasons = list(_repelled_reasons(borders))
    f, r = move.forward_m_s, move.right_m_s
    damped = False
    for name, d in borders:
        bf, br = _outward_body(camera, name)
        c = f * bf + r * br
        if c > 0.0:
            keep = min(max((d - config.d_hard) / (config.d0 - config.d_hard), 0.0), 1.0)
            f, r = f - (1.0 - keep) * c * bf, r - (1.0 - keep) * c * br
            damped = True
            reasons.append(f"damped the pilot towards the {name} border to {keep:.0%}")
    ff, fr = field_velocity(config, camera, u, v, goal, scale * config.assist_gain)
    f, r = f + ff, r + fr
    hard = tuple((b, d) for b, d in borders if d < config.d_hard)
    f, r, _ = _remove_outward(camera, f, r, hard)
    yaw, yaw_reason = _safe_yaw(camera, move.yaw_rate_rad_s, hard)
    if yaw_reason:
        reasons.append(yaw_reason)
    reasons.append("assist: field added to the pilot")
    return SafetyVerdict(
        Move(f, r, yaw), tuple(b for b, _ in borders), damped, False, True, tuple(reasons)
    )
