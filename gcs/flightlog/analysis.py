"""The numbers of a flight, from its decision and event logs (what ``helipad report`` and
``helipad fly`` print).

Deviation counts use :class:`control.grid.DeviationLog` on the per-tick ``cell`` and
``deviation`` (entries on every change of cell or zone), so they are the same measures
the simulator reports: reached (runs of goal entries), lost (runs of lost entries), flat
ridges (runs of at least two entries in one zone).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from control.grid import DeviationLog, Zone
from gcs.flightlog.reader import FlightFolder

__all__ = [
    "CameraSwitch",
    "FlightStats",
    "PhaseSpan",
    "camera_switches",
    "deviation_entries",
    "deviation_log",
    "first_sighting",
    "flight_stats",
    "pad_corners",
    "pad_position",
    "phase_spans",
    "touchdown_point",
    "wind_vector",
]


@dataclass(frozen=True)
class PhaseSpan:
    phase: str
    start_s: float
    end_s: float


@dataclass(frozen=True)
class CameraSwitch:
    t_s: float
    from_camera: str
    to_camera: str


@dataclass(frozen=True)
class FlightStats:
    """A flight in numbers (``None`` where the log does not say)."""

    flight_s: float
    ticks: int
    transitions: int
    first_reach: int | None
    reached: int
    lost: int
    flat_ridges: int
    zone_share: tuple[float, float, float, float]
    landed: bool
    landed_on_pad: bool | None
    touchdown_error_m: float | None
    max_altitude_m: float | None
    pad_north_m: float | None
    pad_east_m: float | None
    failsafes: tuple[str, ...]  # failsafe names in order
    final_phase: str | None
    torn_lines: int
    stopped_by: str | None = None  # a stop request ended the flight: who asked (SIGTERM…)
    end_altitude_m: float | None = None  # where the vehicle was at the last tick
    end_from_pad_m: float | None = None  # ... horizontally from the pad centre (if known)

    def as_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data["zone_share"] = list(self.zone_share)
        data["failsafes"] = list(self.failsafes)
        return data


def _num(value: object) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(value) else None


def phase_spans(decisions: list[dict[str, Any]]) -> list[PhaseSpan]:
    """Consecutive ticks of one phase, as (phase, first t_s, next phase's first t_s)."""
    spans: list[PhaseSpan] = []
    for record in decisions:
        t, phase = _num(record.get("t_s")), str(record.get("phase"))
        if t is None:
            continue
        if spans and spans[-1].phase == phase:
            spans[-1] = PhaseSpan(phase, spans[-1].start_s, t)
        else:
            if spans:
                spans[-1] = PhaseSpan(spans[-1].phase, spans[-1].start_s, t)
            spans.append(PhaseSpan(phase, t, t))
    return spans


def pad_position(flight: FlightFolder) -> tuple[float, float] | None:
    """The pad's north/east (m from take-off) if the log records it (summary or event)."""
    pad = _point((flight.summary or {}).get("pad"))
    if pad is not None:
        return pad
    for event in reversed(flight.events):
        if event.get("kind") == "pad" and (pad := _point(event)) is not None:
            return pad
    return None


def deviation_entries(decisions: list[dict[str, Any]]) -> tuple[DeviationLog, list[int]]:
    """The deviation entries of a decision log (a tick without a cell counts as lost), as
    the autonomy keeps them in flight: from the first sighting on (the ticks before it are
    no loss, the pad was never seen); and for each entry the index of the tick that made
    it."""
    log = DeviationLog()
    ticks: list[int] = []
    for i, record in enumerate(decisions):
        cell = record.get("cell")
        deviation = record.get("deviation")
        seen = isinstance(cell, int) and not isinstance(cell, bool)
        if seen and isinstance(deviation, int) and deviation in (0, 1, 2):
            appended = log.record(cell, Zone(deviation))
        else:
            appended = bool(len(log)) and log.record(None, Zone.LOST)
        if appended:
            ticks.append(i)
    return log, ticks


def deviation_log(decisions: list[dict[str, Any]]) -> DeviationLog:
    """The deviation entries of a decision log (see :func:`deviation_entries`)."""
    return deviation_entries(decisions)[0]


def first_sighting(decisions: list[dict[str, Any]]) -> int | None:
    """The index of the first tick that saw the pad (had a cell), if any."""
    _, ticks = deviation_entries(decisions)
    return ticks[0] if ticks else None


def camera_switches(decisions: list[dict[str, Any]]) -> list[CameraSwitch]:
    """Every change of the camera in use, in order (the first tick sets no switch)."""
    switches: list[CameraSwitch] = []
    previous: str | None = None
    for record in decisions:
        t, camera = _num(record.get("t_s")), record.get("camera")
        if t is None or not isinstance(camera, str):
            continue
        if previous is not None and camera != previous:
            switches.append(CameraSwitch(t, previous, camera))
        previous = camera
    return switches


def _point(value: object) -> tuple[float, float] | None:
    if isinstance(value, dict):
        north, east = _num(value.get("north_m")), _num(value.get("east_m"))
    elif isinstance(value, list | tuple) and len(value) == 2:
        north, east = _num(value[0]), _num(value[1])
    else:
        return None
    return None if north is None or east is None else (north, east)


def pad_corners(flight: FlightFolder) -> list[tuple[float, float]] | None:
    """The pad's corners (north, east from take-off) if the summary records them."""
    corners = (flight.summary or {}).get("pad_corners_m")
    if not isinstance(corners, list) or len(corners) < 3:
        return None
    points = [_point(c) for c in corners]
    return None if any(p is None for p in points) else [p for p in points if p is not None]


def touchdown_point(flight: FlightFolder) -> tuple[float, float] | None:
    """Where the vehicle touched down (north, east from take-off) by the simulator's
    truth, if the summary records it."""
    return _point((flight.summary or {}).get("touchdown"))


def wind_vector(flight: FlightFolder) -> tuple[float, float, float | None] | None:
    """The steady wind (north, east m/s: where the air moves) and the gusts' sigma, if the
    summary records them."""
    wind = (flight.summary or {}).get("wind_m_s")
    if not isinstance(wind, dict):
        return None
    north, east = _num(wind.get("north")), _num(wind.get("east"))
    if north is None or east is None:
        return None
    return north, east, _num(wind.get("gusts"))


def _max_altitude(decisions: list[dict[str, Any]]) -> float | None:
    values = [
        _num((r.get("telemetry") or {}).get("altitude_m"))
        for r in decisions
        if isinstance(r.get("telemetry"), dict)
    ]
    known = [v for v in values if v is not None]
    return max(known) if known else None


def _end(
    decisions: list[dict[str, Any]], pad: tuple[float, float] | None
) -> tuple[float | None, float | None]:
    """(altitude, horizontal distance from the pad) at the last tick that knew them."""
    for record in reversed(decisions):
        tel = record.get("telemetry")
        if not isinstance(tel, dict):
            continue
        altitude = _num(tel.get("altitude_m"))
        north, east = _num(tel.get("north_m")), _num(tel.get("east_m"))
        if altitude is None and north is None:
            continue
        away = None
        if pad is not None and north is not None and east is not None:
            away = math.hypot(north - pad[0], east - pad[1])
        return altitude, away
    return None, None


def flight_stats(flight: FlightFolder) -> FlightStats:
    """The numbers of ``flight`` (see the module docstring)."""
    summary = flight.summary or {}
    decisions = flight.decisions
    times = [t for t in (_num(r.get("t_s")) for r in decisions) if t is not None]
    flight_s = _num(summary.get("flight_s"))
    if flight_s is None:
        flight_s = times[-1] - times[0] if len(times) >= 2 else 0.0
    deviation = deviation_log(decisions).summary()
    final_phase = str(decisions[-1].get("phase")) if decisions else None
    landed = summary.get("landed")
    pad = pad_position(flight)
    end_altitude, end_away = _end(decisions, pad)
    on_pad = summary.get("landed_on_pad")
    return FlightStats(
        flight_s=flight_s,
        ticks=len(decisions),
        transitions=deviation.transitions,
        first_reach=deviation.first_reach,
        reached=deviation.reached,
        lost=deviation.lost,
        flat_ridges=deviation.flat_ridges,
        zone_share=deviation.zone_share,
        landed=bool(landed) if isinstance(landed, bool) else final_phase == "landed",
        landed_on_pad=on_pad if isinstance(on_pad, bool) else None,
        touchdown_error_m=_num(summary.get("touchdown_error_m")),
        max_altitude_m=_max_altitude(decisions),
        pad_north_m=None if pad is None else pad[0],
        pad_east_m=None if pad is None else pad[1],
        failsafes=tuple(
            str(e.get("name", e.get("message", "")))
            for e in flight.events
            if e.get("kind") == "failsafe"
        ),
        final_phase=final_phase,
        torn_lines=flight.torn_lines,
        stopped_by=_stopped_by(summary),
        end_altitude_m=end_altitude,
        end_from_pad_m=end_away,
    )


def _stopped_by(summary: dict[str, Any]) -> str | None:
    by = summary.get("stopped_by")
    if isinstance(by, str) and by:
        return by
    return "a stop request" if summary.get("stopped_by_signal") is True else None
