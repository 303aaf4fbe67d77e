"""Figures of one flight from its log: deviation graph, top view over the pad, altitude
and velocity against time, phase timeline.

Input is a :class:`gcs.flightlog.FlightFolder` (``read_flight``). Figures are drawn on
:class:`matplotlib.figure.Figure` with the Agg canvas, never through pyplot. Missing
values (``null`` in the log) leave gaps; a flight without decisions gives figures that say
so instead of failing.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from gcs.flightlog.analysis import deviation_log, pad_position, phase_spans
from gcs.flightlog.reader import FlightFolder

__all__ = [
    "DPI",
    "plot_altitude_velocity",
    "plot_deviation",
    "plot_phases",
    "plot_top_view",
    "write_flight_plots",
]

DPI = 110
FloatArray = npt.NDArray[np.float64]
_ZONES = ("goal", "safe", "danger", "lost")
_ZONE_COLOURS = ("tab:green", "tab:blue", "tab:orange", "tab:red")


def _column(records: list[dict[str, Any]], *path: str) -> FloatArray:
    out = np.full(len(records), np.nan)
    for i, record in enumerate(records):
        value: Any = record
        for key in path:
            value = value.get(key) if isinstance(value, dict) else None
        if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value):
            out[i] = float(value)
    return out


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


def plot_deviation(flight: FlightFolder) -> Figure:
    """The helipad deviation (zone 0 goal … 3 lost): per tick against time, and per
    transition (an entry on every change of cell or zone, as the thesis draws it)."""
    fig = Figure(figsize=(8, 5.2), dpi=DPI)
    by_time, by_entry = fig.subplots(2, 1)
    t = _column(flight.decisions, "t_s")
    zone = _column(flight.decisions, "deviation")
    entries = np.asarray(deviation_log(flight.decisions).zones, dtype=float)
    if not np.isfinite(t).any():
        _empty(by_time, "decisions")
        _empty(by_entry, "decisions")
    else:
        by_time.step(t, zone, where="post", color="0.3", lw=1.0)
        index = np.arange(1, len(entries) + 1)
        by_entry.plot(index, entries, color="0.3", lw=1.0)
        for k, colour in enumerate(_ZONE_COLOURS):
            mask = zone == k
            by_time.scatter(t[mask], zone[mask], s=6, color=colour, label=_ZONES[k], zorder=3)
            by_entry.scatter(
                index[entries == k], entries[entries == k], s=14, color=colour, zorder=3
            )
        by_time.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize="small")
        _failsafe_lines(by_time, flight)
    for ax in (by_time, by_entry):
        ax.set_yticks(range(4), [f"{k} {name}" for k, name in enumerate(_ZONES)])
        ax.set_ylim(3.4, -0.4)
        ax.grid(alpha=0.3)
    by_time.set_xlabel("time, s")
    by_entry.set_xlabel("transition")
    by_time.set_title("helipad deviation")
    fig.tight_layout()
    return fig


def plot_top_view(flight: FlightFolder) -> Figure:
    """The trajectory (telemetry north/east) seen from above, with the pad if known."""
    fig = Figure(figsize=(5.5, 5.5), dpi=DPI)
    ax = fig.add_subplot()
    north = _column(flight.decisions, "telemetry", "north_m")
    east = _column(flight.decisions, "telemetry", "east_m")
    ok = np.isfinite(north) & np.isfinite(east)
    pad = pad_position(flight)
    if ok.any():
        ax.plot(east, north, color="tab:blue", lw=1.2, label="trajectory")
        ax.plot(east[ok][0], north[ok][0], "o", color="tab:green", label="start")
        ax.plot(east[ok][-1], north[ok][-1], "s", color="black", label="end")
    else:
        _empty(ax, "positions")
    if pad is not None:
        ax.plot(pad[1], pad[0], "X", ms=12, color="tab:red", label="pad")
    ax.set_xlabel("east, m")
    ax.set_ylabel("north, m")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("top view")
    ax.grid(alpha=0.3)
    if ok.any() or pad is not None:
        ax.legend(loc="best", fontsize="small")
    fig.tight_layout()
    return fig


def plot_altitude_velocity(flight: FlightFolder) -> Figure:
    """Altitude, and measured and commanded body velocities, against time."""
    fig = Figure(figsize=(8, 5.5), dpi=DPI)
    top, bottom = fig.subplots(2, 1, sharex=True)
    d = flight.decisions
    t = _column(d, "t_s")
    if not np.isfinite(t).any():
        _empty(top, "decisions")
        _empty(bottom, "decisions")
    else:
        top.plot(t, _column(d, "telemetry", "altitude_m"), color="tab:blue", label="altitude")
        top.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize="small")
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
        bottom.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize="x-small")
        _failsafe_lines(top, flight)
        _failsafe_lines(bottom, flight)
    top.set_ylabel("altitude, m")
    bottom.set_ylabel("velocity (body), m/s")
    bottom.set_xlabel("time, s")
    top.set_title("altitude and velocity")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def plot_phases(flight: FlightFolder) -> Figure:
    """Which mission phase the autonomy was in, against time, with failsafe events."""
    spans = phase_spans(flight.decisions)
    names = list(dict.fromkeys(span.phase for span in spans))
    fig = Figure(figsize=(8, 1.0 + 0.35 * max(len(names), 2)), dpi=DPI)
    ax = fig.add_subplot()
    if not spans:
        _empty(ax, "decisions")
    colours = [f"C{i % 10}" for i in range(len(names))]
    for span in spans:
        row = names.index(span.phase)
        width = max(span.end_s - span.start_s, 1e-3)
        ax.broken_barh([(span.start_s, width)], (row - 0.4, 0.8), color=colours[row])
    _failsafe_lines(ax, flight)
    ax.set_yticks(range(len(names)), names)
    ax.set_ylim(len(names) - 0.5, -0.5)
    ax.set_xlabel("time, s")
    ax.set_title("phases (dotted red: failsafes)")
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
