"""Figures of one flight from its log: deviation graph, top view over the pad, altitude
and velocity against time, phase timeline.

Input is a :class:`gcs.flightlog.FlightFolder` (``read_flight``). Figures are drawn on
:class:`matplotlib.figure.Figure` with the Agg canvas, never through pyplot. Missing
values (``null`` in the log) leave gaps; a flight without decisions gives figures that say
so instead of failing. Every figure against time shades the mission phases in the same
colours and marks each camera switch with a labelled dashed line; each title names the
flight (its id, and its seed when the log records one).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon
from matplotlib.transforms import blended_transform_factory

from gcs.flightlog.analysis import (
    PhaseSpan,
    camera_switches,
    deviation_entries,
    pad_corners,
    pad_position,
    phase_spans,
    touchdown_point,
    wind_vector,
)
from gcs.flightlog.reader import FlightFolder, rangefinder_sees_pad
from gcs.plots import distance_text

__all__ = [
    "DPI",
    "flight_title",
    "plot_altitude_velocity",
    "plot_deviation",
    "plot_phases",
    "plot_top_view",
    "surface_steps",
    "write_flight_plots",
]

DPI = 100
FloatArray = npt.NDArray[np.float64]
_ZONES = ("goal", "safe", "danger", "lost")
_ZONE_COLOURS = ("tab:green", "tab:blue", "tab:orange", "tab:red")
_SWITCH_COLOUR = "tab:purple"
# (light, dark) per phase, from matplotlib's tab20 pairs; light shades the background
_PHASE_TAB20 = {
    "takeoff": 14,
    "search": 2,
    "approach": 0,
    "switch": 8,
    "align": 4,
    "descend": 18,
    "land": 16,
    "lost": 6,
    "hold": 10,
    "abort": 12,
}
# a rangefinder reading that moves this much in one tick while the height above home
# does not is the surface below changing (the box's edge), not the vehicle
_STEP_M = 0.12


def _column(records: list[dict[str, Any]], *path: str) -> FloatArray:
    out = np.full(len(records), np.nan)
    for i, record in enumerate(records):
        value: Any = record
        for key in path:
            value = value.get(key) if isinstance(value, dict) else None
        if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value):
            out[i] = float(value)
    return out


def _phase_colour(phase: str, light: bool = True) -> Any:
    from matplotlib import colormaps

    index = _PHASE_TAB20.get(phase)
    if index is None:
        return "0.88" if light else "0.55"
    return colormaps["tab20"](index + 1 if light else index)


def flight_title(flight: FlightFolder, what: str) -> str:
    """``what`` followed by the flight's id and seed, as far as the log knows them."""
    summary = flight.summary or {}
    parts = [what]
    if isinstance(summary.get("flight_id"), str):
        parts.append(f"flight {summary['flight_id']}")
    seed = summary.get("seed")
    if isinstance(seed, int) and not isinstance(seed, bool):
        parts.append(f"seed {seed}")
    return " · ".join(parts)


def _empty(ax: Axes, what: str) -> None:
    ax.text(
        0.5,
        0.5,
        f"no {what} in this flight log",
        ha="center",
        va="center",
        transform=ax.transAxes,
        color="0.4",
    )


def _failsafe_lines(ax: Axes, flight: FlightFolder) -> None:
    for event in flight.events:
        t = event.get("t_s")
        if event.get("kind") == "failsafe" and isinstance(t, int | float):
            ax.axvline(float(t), color="tab:red", lw=0.8, ls=":", alpha=0.8)


def _shade_phases(ax: Axes, spans: Sequence[PhaseSpan], names: bool = True) -> None:
    """Each span as a light band behind the data; its name along the top when it fits."""
    if not spans:
        return
    total = max(spans[-1].end_s - spans[0].start_s, 1e-9)
    top = blended_transform_factory(ax.transData, ax.transAxes)
    for span in spans:
        ax.axvspan(
            span.start_s, span.end_s, color=_phase_colour(span.phase), alpha=0.5, lw=0,
            zorder=0, label=f"phase {span.phase}",
        )  # fmt: skip
        if names and (span.end_s - span.start_s) / total >= 0.07:
            ax.text(
                0.5 * (span.start_s + span.end_s), 0.985, span.phase, transform=top,
                ha="center", va="top", fontsize="x-small", color="0.25", zorder=1,
            )  # fmt: skip


def _camera_lines(
    ax: Axes, flight: FlightFolder, at: Callable[[float], float] | None = None
) -> None:
    """A dashed line at every camera switch, labelled with the cameras (``at`` maps the
    switch time to the axis' x, e.g. the transition number)."""
    for switch in camera_switches(flight.decisions):
        x = switch.t_s if at is None else at(switch.t_s)
        text = f"camera {switch.from_camera} → {switch.to_camera}"
        ax.axvline(x, color=_SWITCH_COLOUR, lw=1.3, ls="--", label=text, zorder=2)
        ax.annotate(
            text, xy=(x, 0.5), xycoords=blended_transform_factory(ax.transData, ax.transAxes),
            xytext=(-3, 0), textcoords="offset points", rotation=90, ha="right", va="center",
            fontsize="x-small", color=_SWITCH_COLOUR,
        )  # fmt: skip


def _legend_outside(ax: Axes, fontsize: str = "small", phases: bool = True) -> None:
    """The axes' legend right of it, one entry per label, phases last (or left out)."""
    handles, labels = ax.get_legend_handles_labels()
    seen: dict[str, Any] = {}
    for handle, label in zip(handles, labels, strict=True):
        if phases or not label.startswith("phase "):
            seen.setdefault(label, handle)
    order = sorted(seen, key=lambda name: name.startswith("phase "))
    ax.legend(
        [seen[k] for k in order],
        order,
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        fontsize=fontsize,
        borderaxespad=0.0,
    )


def _tick_zones(decisions: list[dict[str, Any]], first: int | None) -> FloatArray:
    """Per tick its zone (0..3; no cell is lost), NaN before ``first``, the tick that first
    saw the pad (no deviation yet: take-off and search are not "lost")."""
    zone = _column(decisions, "deviation")
    seen = np.array([type(r.get("cell")) is int for r in decisions], dtype=bool)
    zone[~seen | ~np.isin(zone, (0, 1, 2))] = 3.0
    zone[: len(zone) if first is None else first] = np.nan
    return zone


def plot_deviation(flight: FlightFolder) -> Figure:
    """The helipad deviation (zone 0 goal … 3 lost): per tick against time, and per
    transition (an entry on every change of cell or zone, as the thesis draws it), over
    the phases, with the camera switch. Before the pad is first seen there is no
    deviation: those ticks (take-off, search) are left blank, not drawn as lost."""
    fig = Figure(figsize=(9.5, 6.0), dpi=DPI)
    by_time, by_entry = fig.subplots(2, 1)
    d = flight.decisions
    log, ticks = deviation_entries(d)
    t = _column(d, "t_s")
    zone = _tick_zones(d, ticks[0] if ticks else None)
    entries = np.asarray(log.zones, dtype=float)
    index = np.arange(1, len(entries) + 1, dtype=float)
    if not np.isfinite(t).any():
        _empty(by_time, "decisions")
        _empty(by_entry, "decisions")
    else:
        spans = phase_spans(d)
        _shade_phases(by_time, spans)
        by_time.step(t, zone, where="post", color="0.3", lw=1.0)
        for k, colour in enumerate(_ZONE_COLOURS):
            mask = zone == k
            by_time.scatter(t[mask], zone[mask], s=6, color=colour, label=_ZONES[k], zorder=3)
            by_entry.scatter(
                index[entries == k], entries[entries == k], s=14, color=colour, zorder=3
            )
        _not_seen_note(by_time, t, zone)
        _camera_lines(by_time, flight)
        _failsafe_lines(by_time, flight)
        _legend_outside(by_time)
        if len(entries):
            by_entry.plot(index, entries, color="0.3", lw=1.0)
            entry_t = t[ticks]
            _shade_phases(by_entry, _entry_spans(d, ticks), names=True)
            _camera_lines(
                by_entry, flight, lambda s: float(np.searchsorted(entry_t, s, side="left")) + 0.5
            )
        else:
            _empty(by_entry, "sighting of the pad (no deviation entries)")
    for ax in (by_time, by_entry):
        ax.set_yticks(range(4), [f"{k} {name}" for k, name in enumerate(_ZONES)])
        ax.set_ylim(3.4, -0.9)  # room for the phase names above "goal"
        ax.grid(alpha=0.3)
    by_time.set_xlabel("time, s")
    by_entry.set_xlabel("transition (an entry on every change of cell or zone)")
    by_time.set_title(flight_title(flight, "helipad deviation"))
    fig.tight_layout()
    return fig


def _not_seen_note(ax: Axes, t: FloatArray, zone: FloatArray) -> None:
    ok = np.isfinite(t)
    seen = np.flatnonzero(np.isfinite(zone))
    start = float(t[ok][0])
    end = float(t[seen[0]]) if len(seen) else float(t[ok][-1])
    text = (
        "pad not seen yet:\nno deviation" if len(seen) else "the pad was never seen:\nno deviation"
    )
    ax.annotate(
        text, xy=(0.5 * (start + end), 1.5), ha="center", va="center", fontsize="small",
        color="0.35", style="italic",
    )  # fmt: skip


def _entry_spans(decisions: list[dict[str, Any]], ticks: list[int]) -> list[PhaseSpan]:
    """The phases over the transition axis: entry k (1-based) spans k ± 0.5."""
    marks = [{"t_s": k - 0.5, "phase": decisions[i].get("phase")} for k, i in enumerate(ticks, 1)]
    if marks:
        marks.append({"t_s": len(ticks) + 0.5, "phase": marks[-1]["phase"]})
    return phase_spans(marks)


def plot_top_view(flight: FlightFolder) -> Figure:
    """The trajectory (telemetry north/east) seen from above over the pad drawn to scale,
    a zoom on the touchdown (axes labelled ``touchdown``: a 2 cm error shows), and the
    wind, seed and flight id beside them."""
    fig = Figure(figsize=(10.5, 6.0), dpi=DPI)
    grid = fig.add_gridspec(2, 2, width_ratios=(1.55, 1.0), height_ratios=(3.2, 1.0))
    ax = fig.add_subplot(grid[:, 0])
    zoom = fig.add_subplot(grid[0, 1], label="touchdown")
    info = fig.add_subplot(grid[1, 1], label="wind")
    north = _column(flight.decisions, "telemetry", "north_m")
    east = _column(flight.decisions, "telemetry", "east_m")
    ok = np.isfinite(north) & np.isfinite(east)
    pad = pad_position(flight)
    corners = pad_corners(flight)
    touchdown = touchdown_point(flight)
    end = (float(north[ok][-1]), float(east[ok][-1])) if ok.any() else None
    for axes in (ax, zoom):
        _draw_pad(axes, pad, corners)
        if ok.any():
            axes.plot(east, north, color="tab:blue", lw=1.1, label="trajectory", zorder=3)
            _switch_points(axes, flight, north, east)
            axes.plot(east[ok][0], north[ok][0], "o", color="tab:green", ms=7, label="start",
                      zorder=5)  # fmt: skip
        if end is not None:
            axes.plot(end[1], end[0], "s", mfc="none", mec="black", mew=1.6, ms=8,
                      label="end (telemetry)", zorder=6)  # fmt: skip
        if touchdown is not None:
            axes.plot(touchdown[1], touchdown[0], "o", color="tab:red", ms=5,
                      label="touchdown (simulator truth)", zorder=7)  # fmt: skip
        axes.set_aspect("equal", adjustable="datalim")
        axes.grid(alpha=0.3)
        axes.set_xlabel("east of take-off, m")
        axes.set_ylabel("north of take-off, m")
    if not ok.any():
        _empty(ax, "positions")
    _zoom_on_touchdown(ax, zoom, pad, corners, touchdown, end)
    _info_panel(info, flight)
    ax.set_title(flight_title(flight, "top view"))
    if ok.any() or pad is not None:
        ax.legend(loc="best", fontsize="small")
    fig.tight_layout()
    return fig


def _draw_pad(ax: Axes, pad: tuple[float, float] | None, corners: Any) -> None:
    if corners is not None:
        xy = [(e, n) for n, e in corners]
        ax.add_patch(Polygon(xy, closed=True, fc="0.9", ec="black", lw=1.2,
                             label="pad (box top), to scale", zorder=1))  # fmt: skip
    if pad is not None:
        ax.plot(pad[1], pad[0], "+", color="0.35", ms=9, mew=1.0, label="pad centre", zorder=2)


def _switch_points(ax: Axes, flight: FlightFolder, north: FloatArray, east: FloatArray) -> None:
    t = _column(flight.decisions, "t_s")
    for switch in camera_switches(flight.decisions):
        i = int(np.searchsorted(t, switch.t_s))
        if i < len(t) and np.isfinite(north[i]) and np.isfinite(east[i]):
            ax.plot(east[i], north[i], "D", color=_SWITCH_COLOUR, ms=5, zorder=4,
                    label=f"camera {switch.from_camera} → {switch.to_camera}")  # fmt: skip


def _zoom_on_touchdown(
    ax: Axes,
    zoom: Axes,
    pad: tuple[float, float] | None,
    corners: list[tuple[float, float]] | None,
    touchdown: tuple[float, float] | None,
    end: tuple[float, float] | None,
) -> None:
    """Limit ``zoom`` to the pad, the touchdown (else the telemetry's end) and the end if
    it is near (all inside, a few cm of margin), draw the error from the pad centre and
    mark the zoomed area on ``ax``."""
    mark, what = (touchdown, "touchdown") if touchdown is not None else (end, "end (telemetry)")
    centre = pad or mark
    if centre is None:
        _empty(zoom, "pad or touchdown")
        zoom.set_title("touchdown")
        return
    points = [*(corners or []), *([mark] if mark else [])]
    if end is not None and math.dist(end, centre) < 0.5:
        points.append(end)
    reach = max((max(abs(n - centre[0]), abs(e - centre[1])) for n, e in points), default=0.0)
    half = max(reach + 0.04, 0.1)
    zoom.set_xlim(centre[1] - half, centre[1] + half)
    zoom.set_ylim(centre[0] - half, centre[0] + half)
    zoom.set_aspect("equal", adjustable="box")
    title = what
    if pad is not None and mark is not None:
        error = math.dist(mark, pad)
        zoom.plot([pad[1], mark[1]], [pad[0], mark[0]], color="tab:red", lw=0.9, ls="--",
                  zorder=6)  # fmt: skip
        title = f"{what}: {distance_text(error)} from the pad centre"
    zoom.set_title(title, fontsize="medium")
    ax.indicate_inset(
        (centre[1] - half, centre[0] - half, 2 * half, 2 * half), zoom, edgecolor="0.3"
    )


def _info_panel(ax: Axes, flight: FlightFolder) -> None:
    """The wind as an arrow (where the air moves, north up), the seed and the flight id."""
    summary = flight.summary or {}
    ax.set_xlim(-1.0, 4.0)
    ax.set_ylim(-1.0, 1.0)
    ax.set_aspect("equal", adjustable="box")
    ax.axis("off")
    wind = wind_vector(flight)
    lines = []
    if wind is not None:
        wn, we, gusts = wind
        speed = math.hypot(wn, we)
        if speed > 1e-6:
            tip = (0.8 * we / speed, 0.8 * wn / speed)
            ax.annotate(
                "", xy=tip, xytext=(-tip[0], -tip[1]),
                arrowprops={"arrowstyle": "-|>", "color": "tab:cyan", "lw": 2.0},
            )  # fmt: skip
        ax.text(0.0, 0.95, "N", ha="center", va="bottom", fontsize="x-small", color="0.4")
        towards = math.degrees(math.atan2(we, wn)) % 360.0
        lines.append(f"wind {speed:.2f} m/s toward {towards:.0f}°")
        lines.append(f"(from {(towards + 180.0) % 360.0:.0f}°)")
        if gusts is not None:
            lines.append(f"gusts σ {gusts:g} m/s")
    elif isinstance(summary.get("wind"), str):
        lines.append(f"wind {summary['wind']}")
    else:
        lines.append("wind not in the log")
    seed = summary.get("seed")
    lines.append(f"seed {seed}" if isinstance(seed, int) else "seed not in the log")
    lines.append(f"flight {summary.get('flight_id', 'unknown')}")
    ax.text(1.2, 0.0, "\n".join(lines), ha="left", va="center", fontsize="small")


def surface_steps(
    t: FloatArray, altitude: FloatArray, home: FloatArray | None
) -> list[tuple[float, float]]:
    """(time, step) where ``altitude`` (above the surface below) jumps by more than
    ``_STEP_M`` in one tick while the height above home moves less than half as much
    (without ``home``: every such jump): the surface below changed, the vehicle did not.
    The step is the rangefinder's, less what the vehicle moved when ``home`` says it."""
    steps = []
    for i in range(1, len(t)):
        step = altitude[i] - altitude[i - 1]
        if not (np.isfinite(step) and abs(step) > _STEP_M and t[i] - t[i - 1] < 1.0):
            continue
        moved = np.nan if home is None else home[i] - home[i - 1]
        if np.isfinite(moved) and abs(moved) >= 0.5 * abs(step):
            continue
        steps.append((float(t[i]), float(step - moved) if np.isfinite(moved) else float(step)))
    return steps


def plot_altitude_velocity(flight: FlightFolder) -> Figure:
    """Height (above the surface below, and above the take-off point when the log has
    it), and measured and commanded body velocities, against time, over the phases. A
    step of the rangefinder's height where the vehicle did not move (crossing onto or off
    the box) is annotated."""
    fig = Figure(figsize=(9.5, 6.2), dpi=DPI)
    top, bottom = fig.subplots(2, 1, sharex=True)
    d = flight.decisions
    t = _column(d, "t_s")
    if not np.isfinite(t).any():
        _empty(top, "decisions")
        _empty(bottom, "decisions")
    else:
        spans = phase_spans(d)
        _shade_phases(top, spans)
        _shade_phases(bottom, spans, names=False)
        _heights(top, flight, t)
        axes = (("forward", "tab:blue"), ("right", "tab:orange"), ("down", "tab:green"))
        for name, colour in axes:
            bottom.plot(
                t, _column(d, "telemetry", f"v_{name}_m_s"), color=colour, lw=1.0, label=f"v {name}"
            )
            bottom.plot(
                t,
                _column(d, "setpoint", f"{name}_m_s"),
                color=colour,
                lw=0.8,
                ls="--",
                label=f"setpoint {name}",
            )
        for ax in (top, bottom):
            _camera_lines(ax, flight)
            _failsafe_lines(ax, flight)
        _legend_outside(top, "x-small")
        _legend_outside(bottom, "x-small", phases=False)
    top.set_ylabel("height, m")
    bottom.set_ylabel("velocity (body), m/s")
    bottom.set_xlabel("time, s")
    top.set_title(flight_title(flight, "height and velocity"))
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def height_label(ranged: bool, sees_pad: bool) -> str:
    """What the logged altitude is above, for the height plot's legend."""
    if not ranged:
        return "the autopilot's altitude\n(no rangefinder)"
    if not sees_pad:
        return "above the floor\n(rangefinder: it reads\npast the box to the floor)"
    return "above the surface below\n(rangefinder: over the box,\nabove its top)"


def _heights(ax: Axes, flight: FlightFolder, t: FloatArray) -> None:
    d = flight.decisions
    altitude = _column(d, "telemetry", "altitude_m")
    home = _column(d, "altitude_home_m")
    has_home = bool(np.isfinite(home).any())
    # logs from before the field was written were all over a rangefinder's range
    ranged = any(r.get("telemetry", {}).get("ranged", True) is not False for r in d)
    sees_pad = rangefinder_sees_pad(flight.config_text)
    ax.plot(t, altitude, color="tab:blue", label=height_label(ranged, sees_pad), zorder=3)
    if has_home:
        ax.plot(t, home, color="0.2", lw=1.0, ls="-.", label="above the take-off point", zorder=3)
        box = (flight.summary or {}).get("pad_height_m")
        if isinstance(box, int | float) and not isinstance(box, bool):
            drawn = "" if sees_pad else ",\nthe cameras' world only"  # not the physics'
            ax.axhline(
                float(box), color="0.5", lw=0.8, ls=":", label=f"box top ({box:.2f} m{drawn})"
            )
    # without a rangefinder that sees the box the altitude never meets it: no steps
    steps = surface_steps(t, altitude, home if has_home else None) if ranged and sees_pad else []
    for k, (at, step) in enumerate(steps[:3]):
        onto = step < 0
        text = (
            f"{abs(step):.2f} m {'lower' if onto else 'higher'}: the surface below\n"
            f"{'rose (onto the box)' if onto else 'fell (off the box)'}, not the vehicle"
        )
        i = int(np.searchsorted(t, at))
        ax.annotate(
            text, xy=(at, altitude[i]), xytext=(0.15, 0.45 - 0.16 * k),
            textcoords="axes fraction", ha="left", va="center", fontsize="x-small",
            arrowprops={"arrowstyle": "->", "color": "0.3"}, zorder=5,
        )  # fmt: skip
    finite = altitude[np.isfinite(altitude)]
    if len(finite):
        ax.set_ylim(min(0.0, float(finite.min())) - 0.05, float(finite.max()) * 1.25 + 0.1)


def plot_phases(flight: FlightFolder) -> Figure:
    """Which mission phase the autonomy was in, against time, with failsafe events and
    camera switches."""
    spans = phase_spans(flight.decisions)
    names = list(dict.fromkeys(span.phase for span in spans))
    fig = Figure(figsize=(9.5, 1.3 + 0.35 * max(len(names), 2)), dpi=DPI)
    ax = fig.add_subplot()
    if not spans:
        _empty(ax, "decisions")
    for span in spans:
        row = names.index(span.phase)
        width = max(span.end_s - span.start_s, 1e-3)
        ax.broken_barh(
            [(span.start_s, width)], (row - 0.4, 0.8), color=_phase_colour(span.phase, light=False)
        )
    _failsafe_lines(ax, flight)
    _camera_lines(ax, flight)
    ax.set_yticks(range(len(names)), names)
    ax.set_ylim(max(len(names), 1) - 0.5, -0.5)
    ax.set_xlabel("time, s")
    ax.set_title(
        flight_title(flight, "phases") + " (dotted red: failsafes; dashed purple: camera switch)"
    )
    ax.grid(alpha=0.3, axis="x")
    fig.tight_layout()
    return fig


_PLOTS: dict[str, Callable[[FlightFolder], Figure]] = {
    "deviation.png": plot_deviation,
    "top_view.png": plot_top_view,
    "altitude_velocity.png": plot_altitude_velocity,
    "phases.png": plot_phases,
}


def write_flight_plots(flight: FlightFolder, out_dir: Path) -> list[Path]:
    """Draw every figure into ``out_dir`` (which must exist); the paths written."""
    written = []
    for name, draw in _PLOTS.items():
        fig = draw(flight)
        FigureCanvasAgg(fig)
        path = out_dir / name
        fig.savefig(path)
        written.append(path)
    return written
