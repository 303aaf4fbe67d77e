"""The daemon's own failsafes, as a pure state machine (the third safety layer; the
autopilot's own failsafes are the fourth).

The daemon calls :meth:`Watchdog.assess` once per tick with the time, when the last frame
arrived and the vehicle's latest telemetry; the verdict says whether the autonomy's setpoint
stands or is overridden, and which failsafes began or ended (each one an event and a log
line). Rules, only while airborne:

- no new frame for ``no_frame_zero_s`` (0.5 s) → zero velocity; after ``no_frame_climb_s``
  (2 s) → climb to ``safe_altitude_m`` and hold there. Not in manual mode (the pilot flies
  without the camera).
- the link lost (see ``gcs.vehicle.state``) → zero velocity; what happens to the vehicle is
  the flight supervisor's (``gcs.supervisor``) and the autopilot's own failsafe's. The
  watchdog never asks to arm or take off.
- beyond the geofence radius or the altitude ceiling → hold.
- battery below ``low_battery_fraction`` → land (latched: the flight does not resume).

Marker loss is not a failsafe here: the mission's own search handles it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from control.signals import Setpoint, Telemetry, VehicleRequest
from gcs.config import EnvelopeSection, FailsafeSection

__all__ = ["Failsafe", "Verdict", "Watchdog"]


class Failsafe(StrEnum):
    NO_FRAME_STOP = "no_frame_stop"
    NO_FRAME_CLIMB = "no_frame_climb"
    LINK_LOST = "link_lost"
    GEOFENCE = "geofence"
    ALTITUDE = "altitude"
    LOW_BATTERY = "low_battery"


@dataclass(frozen=True)
class Verdict:
    """What the tick must do instead of (or as well as) the autonomy's decision."""

    active: frozenset[Failsafe]
    setpoint: Setpoint | None = None  # replaces the autonomy's setpoint when set
    request: VehicleRequest | None = None  # hold / land to perform once
    started: tuple[Failsafe, ...] = ()
    ended: tuple[Failsafe, ...] = ()

    @property
    def overrides(self) -> bool:
        return self.setpoint is not None or self.request is not None


class Watchdog:
    """Tracks which failsafes are active; ``assess`` is the only entry point."""

    def __init__(self, failsafe: FailsafeSection, envelope: EnvelopeSection) -> None:
        self.failsafe = failsafe
        self.envelope = envelope
        self._active: frozenset[Failsafe] = frozenset()
        self._requested: set[Failsafe] = set()

    @property
    def active(self) -> frozenset[Failsafe]:
        return self._active

    def assess(
        self,
        now_s: float,
        last_frame_s: float | None,
        telemetry: Telemetry,
        *,
        airborne: bool,
        camera_needed: bool,
    ) -> Verdict:
        """``last_frame_s``: capture time of the newest frame, or the take-off if later (the
        frame clock starts there); None: no frame yet, which while airborne is as old as a
        frame can be."""
        active = self._conditions(now_s, last_frame_s, telemetry, airborne, camera_needed)
        started = tuple(sorted(active - self._active))
        ended = tuple(sorted(self._active - active))
        self._active = active
        self._requested &= active
        verdict = self._verdict(active, telemetry)
        return Verdict(
            active=active,
            setpoint=verdict[0],
            request=verdict[1],
            started=started,
            ended=ended,
        )

    def _conditions(
        self,
        now_s: float,
        last_frame_s: float | None,
        t: Telemetry,
        airborne: bool,
        camera_needed: bool,
    ) -> frozenset[Failsafe]:
        found: set[Failsafe] = set()
        if Failsafe.LOW_BATTERY in self._active:
            found.add(Failsafe.LOW_BATTERY)  # latched
        if not t.link_ok:
            found.add(Failsafe.LINK_LOST)
        if not airborne:
            return frozenset(found)
        fs = self.failsafe
        if camera_needed:
            age = math.inf if last_frame_s is None else now_s - last_frame_s
            if age >= fs.no_frame_climb_s:
                found.add(Failsafe.NO_FRAME_CLIMB)
            elif age >= fs.no_frame_zero_s:
                found.add(Failsafe.NO_FRAME_STOP)
        if math.isfinite(t.altitude_m) and t.altitude_m > self.envelope.max_altitude_m:
            found.add(Failsafe.ALTITUDE)
        distance = math.hypot(t.north_m, t.east_m)
        if math.isfinite(distance) and distance > self.envelope.geofence_radius_m:
            found.add(Failsafe.GEOFENCE)
        battery = t.battery_fraction
        low = fs.low_battery_fraction
        if low > 0 and math.isfinite(battery) and battery < low:
            found.add(Failsafe.LOW_BATTERY)
        return frozenset(found)

    def _verdict(
        self, active: frozenset[Failsafe], t: Telemetry
    ) -> tuple[Setpoint | None, VehicleRequest | None]:
        if Failsafe.LINK_LOST in active:
            return Setpoint(), None
        if Failsafe.LOW_BATTERY in active:
            return Setpoint(), self._once(Failsafe.LOW_BATTERY, VehicleRequest.LAND)
        for kind in (Failsafe.GEOFENCE, Failsafe.ALTITUDE):
            if kind in active:
                return Setpoint(), self._once(kind, VehicleRequest.HOLD)
        if Failsafe.NO_FRAME_CLIMB in active:
            return self._climb_and_hold(t)
        if Failsafe.NO_FRAME_STOP in active:
            return Setpoint(), None
        return None, None

    def _climb_and_hold(self, t: Telemetry) -> tuple[Setpoint, VehicleRequest | None]:
        target = self.failsafe.safe_altitude_m
        if math.isfinite(t.altitude_m) and t.altitude_m < target - 0.1:
            climb = min(self.envelope.max_climb_m_s, 0.5)
            return Setpoint(down_m_s=-climb), None
        return Setpoint(), self._once(Failsafe.NO_FRAME_CLIMB, VehicleRequest.HOLD)

    def _once(self, kind: Failsafe, request: VehicleRequest) -> VehicleRequest | None:
        if kind in self._requested:
            return None
        self._requested.add(kind)
        return request
