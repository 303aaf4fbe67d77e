"""The arbiter: who flies (mode and authority), the pilot's deadman, and the safety envelope.

**Modes** (:class:`control.signals.Mode`): autonomous (the autonomy flies, the pilot may
take over), assistive (the pilot flies, the potential field assists) and manual (the pilot
alone). **Authority** is who the setpoint comes from this tick.

- A pilot sample whose largest stick deflection exceeds ``takeover_threshold`` takes
  authority *in that very tick* (event ``authority autonomy->pilot``); an autonomous mode
  becomes assistive, so the field keeps helping.
- Authority returns to the autonomy only by an explicit command (:meth:`Arbiter.resume` /
  ``set_mode autonomous``) or a pilot sample with ``resume_autonomy`` set (a deflection
  above the threshold in the same sample wins over the button).
- **Deadman**: while the pilot has authority, no fresh pilot sample (stamp not older than
  ``deadman_s``, received within ``deadman_s``) for ``deadman_s`` means hover.

**Envelope** (:func:`clamp_setpoint`): non-finite components become 0; horizontal speed
≤ ``max_horizontal_m_s``; climb ≤ ``max_climb_m_s`` and descent ≤ ``max_descent_m_s``,
both tapering to 0 within ``taper_m`` of the ceiling and floor (nothing climbs at or above
the ceiling, nothing descends at or below the floor, but a touchdown flown with velocity
setpoints); yaw rate ≤ ``max_yaw_rate_rad_s``;
at or beyond ``geofence_radius_m`` from the take-off point the outward horizontal
component is removed and ``fence_return_m_s`` inward is added; an unknown position caps
the horizontal speed at ``unknown_position_max_m_s``; an unknown altitude holds altitude.
Nothing leaves :mod:`control` outside this envelope.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from control.signals import Authority, Mode, PilotInput, Setpoint, Telemetry

__all__ = [
    "Arbiter",
    "ArbiterConfig",
    "EnvelopeConfig",
    "clamp_setpoint",
    "deflection",
    "pilot_setpoint",
]


def _require(cls: str, name: str, value: float, lo: float = 0.0) -> None:
    if not (math.isfinite(value) and value > lo):
        raise ValueError(f"{cls}.{name} must be a finite number > {lo}, got {value!r}")


@dataclass(frozen=True)
class EnvelopeConfig:
    max_horizontal_m_s: float = 1.5
    max_climb_m_s: float = 0.7
    max_descent_m_s: float = 0.5
    max_yaw_rate_rad_s: float = 1.0
    altitude_floor_m: float = 0.15
    altitude_ceiling_m: float = 5.0
    taper_m: float = 0.3
    geofence_radius_m: float = 15.0
    fence_return_m_s: float = 0.3
    unknown_position_max_m_s: float = 0.5

    def __post_init__(self) -> None:
        for name in (
            "max_horizontal_m_s",
            "max_climb_m_s",
            "max_descent_m_s",
            "max_yaw_rate_rad_s",
            "taper_m",
            "geofence_radius_m",
        ):
            _require("EnvelopeConfig", name, getattr(self, name))
        for name in ("altitude_floor_m", "fence_return_m_s", "unknown_position_max_m_s"):
            _require("EnvelopeConfig", name, getattr(self, name), -1e-12)
        if not self.altitude_floor_m < self.altitude_ceiling_m:
            raise ValueError(
                "EnvelopeConfig needs altitude_floor_m < altitude_ceiling_m, got "
                f"{self.altitude_floor_m} and {self.altitude_ceiling_m}"
            )
        if self.fence_return_m_s > self.max_horizontal_m_s:
            raise ValueError("EnvelopeConfig.fence_return_m_s must not exceed max_horizontal_m_s")
        if self.unknown_position_max_m_s > self.max_horizontal_m_s:
            raise ValueError(
                "EnvelopeConfig.unknown_position_max_m_s must not exceed max_horizontal_m_s"
            )


def _finite(x: float) -> float:
    return x if math.isfinite(x) else 0.0


def _clamp(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


def _vertical(
    env: EnvelopeConfig, down: float, altitude: float, reasons: list[str], touchdown: bool
) -> float:
    if not math.isfinite(altitude):
        if down != 0.0:
            reasons.append("envelope: altitude unknown, holding altitude")
        return 0.0
    descent_room = 1.0 if touchdown else (altitude - env.altitude_floor_m) / env.taper_m
    climb_room = (env.altitude_ceiling_m - altitude) / env.taper_m
    hi = env.max_descent_m_s * _clamp(descent_room, 0.0, 1.0)
    lo = -env.max_climb_m_s * _clamp(climb_room, 0.0, 1.0)
    out = _clamp(down, lo, hi)
    if out != down:
        reasons.append(f"envelope: vertical {down:+.2f} -> {out:+.2f} m/s (down)")
    return out


def _fence(
    env: EnvelopeConfig, f: float, r: float, tel: Telemetry, reasons: list[str]
) -> tuple[float, float]:
    n, e, yaw = tel.north_m, tel.east_m, tel.yaw_rad
    # a distance that overflows is no position either
    if not (math.isfinite(n) and math.isfinite(e) and math.isfinite(yaw)) or not math.isfinite(
        math.hypot(n, e)
    ):
        cap = env.unknown_position_max_m_s
        speed = math.hypot(f, r)
        if speed > cap:
            reasons.append(f"envelope: position unknown, speed capped at {cap:.2f} m/s")
            f, r = f / speed * cap, r / speed * cap
        return f, r
    dist = math.hypot(n, e)
    if dist < env.geofence_radius_m:
        return f, r
    cy, sy = math.cos(yaw), math.sin(yaw)
    # outward unit vector (north, east) -> body (forward, right)
    on, oe = n / dist, e / dist
    of, orr = cy * on + sy * oe, -sy * on + cy * oe
    c = f * of + r * orr
    if c > 0.0:
        f, r = f - c * of, r - c * orr
    f, r = f - env.fence_return_m_s * of, r - env.fence_return_m_s * orr
    reasons.append(f"envelope: geofence ({dist:.1f} m >= {env.geofence_radius_m:.1f} m), inward")
    return f, r


def clamp_setpoint(
    env: EnvelopeConfig, sp: Setpoint, tel: Telemetry, touchdown: bool = False
) -> tuple[Setpoint, tuple[str, ...]]:
    """The setpoint inside the envelope, and the reasons for each change; ``touchdown``: a
    landing flown to the ground with velocity setpoints, which the floor does not stop."""
    reasons: list[str] = []
    raw = (sp.forward_m_s, sp.right_m_s, sp.down_m_s, sp.yaw_rate_rad_s)
    f, r, d, y = (_finite(x) for x in raw)
    if (f, r, d, y) != raw:
        reasons.append("envelope: non-finite setpoint component set to 0")
    d = _vertical(env, d, tel.altitude_m, reasons, touchdown)
    cap = env.max_horizontal_m_s
    speed = math.hypot(f, r)
    if speed > cap:  # first, so the fence arithmetic works on bounded numbers
        f, r = f / speed * cap, r / speed * cap
        reasons.append(f"envelope: horizontal {speed:.2f} -> {cap:.2f} m/s")
    f, r = _fence(env, f, r, tel, reasons)
    speed = math.hypot(f, r)
    if speed > cap:
        f, r = f / speed * cap, r / speed * cap
    y2 = _clamp(y, -env.max_yaw_rate_rad_s, env.max_yaw_rate_rad_s)
    if y2 != y:
        reasons.append(f"envelope: yaw rate {y:+.2f} -> {y2:+.2f} rad/s")
    return Setpoint(f, r, d, y2), tuple(reasons)


@dataclass(frozen=True)
class ArbiterConfig:
    envelope: EnvelopeConfig = EnvelopeConfig()
    takeover_threshold: float = 0.15
    deadman_s: float = 0.5
    pilot_max_horizontal_m_s: float = 1.2
    pilot_max_climb_m_s: float = 0.5
    pilot_max_yaw_rate_rad_s: float = 0.8
    initial_mode: Mode = Mode.AUTONOMOUS

    def __post_init__(self) -> None:
        if not 0.0 < self.takeover_threshold < 1.0:
            raise ValueError(
                f"ArbiterConfig.takeover_threshold must be in (0, 1), got {self.takeover_threshold}"
            )
        for name in (
            "deadman_s",
            "pilot_max_horizontal_m_s",
            "pilot_max_climb_m_s",
            "pilot_max_yaw_rate_rad_s",
        ):
            _require("ArbiterConfig", name, getattr(self, name))
        if not isinstance(self.initial_mode, Mode):
            raise ValueError(f"ArbiterConfig.initial_mode must be a Mode, got {self.initial_mode}")


def _stick(x: float) -> float:
    return _clamp(x, -1.0, 1.0) if math.isfinite(x) else 0.0


def deflection(pilot: PilotInput) -> float:
    """The largest stick deflection of a sample (non-finite sticks count as 0)."""
    return max(abs(_stick(x)) for x in (pilot.forward, pilot.right, pilot.up, pilot.yaw))


def pilot_setpoint(config: ArbiterConfig, pilot: PilotInput) -> Setpoint:
    """Sticks to a body setpoint (up stick → climb); non-finite sticks read as centred."""
    return Setpoint(
        _stick(pilot.forward) * config.pilot_max_horizontal_m_s,
        _stick(pilot.right) * config.pilot_max_horizontal_m_s,
        -_stick(pilot.up) * config.pilot_max_climb_m_s,
        _stick(pilot.yaw) * config.pilot_max_yaw_rate_rad_s,
    )


class Arbiter:
    """Mode, authority and the pilot's deadman (see the module docstring)."""

    def __init__(self, config: ArbiterConfig) -> None:
        self.config = config
        self.mode = config.initial_mode
        self.authority = Authority.AUTONOMY if self.mode == Mode.AUTONOMOUS else Authority.PILOT
        self._pilot_seen_s: float | None = None
        self._pilot: PilotInput | None = None

    def set_mode(self, mode: Mode, now_s: float) -> tuple[str, ...]:
        """Switch mode (explicit command); autonomous gives authority back to the autonomy."""
        events: list[str] = []
        if mode != self.mode:
            events.append(f"mode {self.mode}->{mode}: command")
            self.mode = mode
        authority = Authority.AUTONOMY if mode == Mode.AUTONOMOUS else Authority.PILOT
        if authority != self.authority:
            events.append(f"authority {self.authority}->{authority}: command")
            self.authority = authority
        if authority == Authority.PILOT and self._pilot_seen_s is None:
            self._pilot_seen_s = now_s  # the deadman counts from the switch
        return tuple(events)

    def resume(self, now_s: float) -> tuple[str, ...]:
        return self.set_mode(Mode.AUTONOMOUS, now_s)

    def _accept(self, pilot: PilotInput, now_s: float) -> bool:
        """Keep a fresh sample (stamp within deadman_s of now; no stamp: trust arrival)."""
        stamp = pilot.stamp_s
        if math.isfinite(stamp):
            if now_s - stamp > self.config.deadman_s:
                return False
            last = self._pilot.stamp_s if self._pilot is not None else -math.inf
            if math.isfinite(last) and stamp < last:
                return False
        self._pilot, self._pilot_seen_s = pilot, now_s
        return True

    def update(self, pilot: PilotInput | None, now_s: float) -> tuple[str, ...]:
        """Take a pilot sample (or None); returns this tick's events.

        Only a fresh sample (see the module docstring) can take over or resume.
        """
        if pilot is None or not self._accept(pilot, now_s):
            return ()
        events: list[str] = []
        amount = deflection(pilot)
        if amount > self.config.takeover_threshold:
            if self.authority == Authority.AUTONOMY:
                events.append(
                    f"authority autonomy->pilot: stick {amount:.2f} > "
                    f"{self.config.takeover_threshold:.2f}"
                )
                self.authority = Authority.PILOT
            if self.mode == Mode.AUTONOMOUS:
                events.append("mode autonomous->assistive: pilot took over")
                self.mode = Mode.ASSISTIVE
        elif pilot.resume_autonomy and self.authority == Authority.PILOT:
            resumed = self.set_mode(Mode.AUTONOMOUS, now_s)
            events.extend(e.replace(": command", ": pilot resume button") for e in resumed)
        return tuple(events)

    def pilot_command(self, now_s: float) -> Setpoint | None:
        """The pilot's setpoint, or None when the deadman has fired (hover)."""
        if self._pilot is None or self._pilot_seen_s is None:
            return None
        if now_s - self._pilot_seen_s > self.config.deadman_s:
            return None
        return pilot_setpoint(self.config, self._pilot)

    def deadman_fired(self, now_s: float) -> bool:
        return self.authority == Authority.PILOT and self.pilot_command(now_s) is None
