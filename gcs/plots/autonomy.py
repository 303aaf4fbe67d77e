"""Figures of the helipad autonomy: learning curves, deviation graphs, trajectories.

Drawn on :class:`matplotlib.figure.Figure` with the Agg canvas (never pyplot), so drawing
touches no global state and needs no display.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

__all__ = [
    "DPI",
    "Track",
    "deviation_graph_figure",
    "plot_deviation_graph",
    "plot_learning_curve",
    "plot_trajectories",
    "trajectories_figure",
]

DPI = 100
_ZONE_TICKS = ["0 goal", "1 safe", "2 danger", "3 lost"]


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=DPI)
    return path


def _smooth(values: np.ndarray, window: int) -> np.ndarray:
    if len(values) < window or window <= 1:
        return values
    kernel = np.ones(window) / window
    return np.convolve(values, kernel, mode="valid")


def plot_learning_curve(
    returns: Sequence[float],
    reached: Sequence[int],
    lost: Sequence[int],
    path: Path,
    title: str,
    baselines: dict[str, dict[str, float]] | None = None,
) -> Path:
    """Scalarised return per episode (raw and a moving mean) and the goal entries / losses;
    ``baselines`` (name -> {"return", "reached", "lost"}) are drawn as dashed levels."""
    fig = Figure(figsize=(8.0, 5.0))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    r = np.asarray(returns, dtype=np.float64)
    episodes = np.arange(1, len(r) + 1)
    window = max(1, len(r) // 20)
    ax1.plot(episodes, r, color="0.75", lw=0.8, label="per episode")
    sm = _smooth(r, window)
    ax1.plot(episodes[window - 1 :][: len(sm)], sm, color="C0", lw=1.8, label=f"mean of {window}")
    styles = ("--", ":", "-.")
    for k, (name, level) in enumerate((baselines or {}).items()):
        ls = styles[k % len(styles)]
        ax1.axhline(level["return"], color="k", ls=ls, lw=1.0, label=name)
        ax2.axhline(level["reached"], color="C2", ls=ls, lw=0.9)
        ax2.axhline(level["lost"], color="C3", ls=ls, lw=0.9)
    ax1.set_ylabel("scalarised return")
    ax1.legend(loc="lower right")
    ax1.set_title(title)
    for values, name, colour in ((reached, "goal entries", "C2"), (lost, "losses", "C3")):
        v = _smooth(np.asarray(values, dtype=np.float64), window)
        ax2.plot(episodes[window - 1 :][: len(v)], v, color=colour, label=name)
    ax2.set_xlabel("episode")
    ax2.set_ylabel(f"per episode (mean of {window})")
    ax2.legend(loc="upper right")
    fig.tight_layout()
    return _save(fig, path)


def deviation_graph_figure(
    lines: Mapping[str, Sequence[int]],
    title: str,
    max_transitions: int | None = None,
    ends: Mapping[str, str] | None = None,
) -> Figure:
    """Deviation (0 goal … 3 lost) against transition number, one step line per series,
    each series in its own row (sharing both axes) so that no line hides another. A
    series that ends before ``max_transitions`` is marked at its end with why it ended
    (``ends[name]``, else "its flight ended")."""
    n = max(len(lines), 1)
    fig = Figure(figsize=(9.0, 3.8 if n == 1 else 1.2 + 1.5 * n), dpi=DPI)
    axes = fig.subplots(n, 1, sharex=True, sharey=True, squeeze=False)[:, 0]
    longest = 0
    for i, (ax, (name, zones)) in enumerate(zip(axes, lines.items(), strict=False)):
        z = list(zones)[: (max_transitions + 1) if max_transitions else None]
        longest = max(longest, len(z) - 1)
        ax.step(np.arange(len(z)), z, where="post", label=name, color=f"C{i}", lw=1.4)
        ax.set_title(f"{name}: {max(len(z) - 1, 0)} transitions", loc="left", fontsize="small")
        if not z:
            ax.text(0.5, 0.5, "no transitions", transform=ax.transAxes, ha="center", color="0.4")
        elif max_transitions and len(z) - 1 < max_transitions:
            why = (ends or {}).get(name, "its flight ended")
            _mark_early_end(ax, len(z) - 1, z[-1], max_transitions, why)
    for ax in axes:
        ax.set_yticks([0, 1, 2, 3], _ZONE_TICKS)
        ax.set_ylim(3.3, -0.3)
        ax.grid(alpha=0.3)
    axes[0].set_xlim(-0.5, (max_transitions or longest) + 0.5)
    axes[-1].set_xlabel("transition")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def _mark_early_end(ax: Axes, at: int, zone: int, limit: int, why: str) -> None:
    """A cross where the series stops, the rest greyed, and why it stopped."""
    ax.plot([at], [zone], "x", color="black", ms=7, mew=1.5, zorder=4)
    ax.axvspan(at, limit + 0.5, color="0.9", lw=0, zorder=0)
    right = at > 0.6 * limit
    ax.annotate(
        f"ended after {at} transitions:\n{why}", xy=(at, 1.5), xytext=(-8 if right else 8, 0),
        textcoords="offset points", ha="right" if right else "left", va="center",
        fontsize="small", color="0.2",
    )  # fmt: skip


def plot_deviation_graph(
    lines: Mapping[str, Sequence[int]],
    path: Path,
    title: str,
    max_transitions: int | None = None,
    ends: Mapping[str, str] | None = None,
) -> Path:
    """:func:`deviation_graph_figure`, saved to ``path``."""
    return _save(deviation_graph_figure(lines, title, max_transitions, ends), path)


@dataclass(frozen=True)
class Track:
    """One flight's ground track, metres from the pad centre, and its touchdown (None:
    it never touched down). ``label`` names it in the legend, ``tag`` (short) beside its
    touchdown."""

    label: str
    north_m: Sequence[float]
    east_m: Sequence[float]
    touchdown: tuple[float, float] | None = None  # (north, east)
    tag: str = ""


def trajectories_figure(
    tracks: Sequence[Track], pad_half_m: tuple[float, float], title: str
) -> Figure:
    """Ground tracks (east right, north up, pad centre at 0), whole and over the pad, one
    colour per flight: its start (circle), its touchdown (cross, tagged over the pad) or,
    without one, its last point (square); a legend names the flights and the markers."""
    ncol = 4  # "seed 15: landed on pad, 10.2 cm" in small type: four fit across 11 in
    rows = math.ceil((5 + len(tracks)) / ncol)  # the legend below: markers, then flights
    legend_in = 0.25 * rows + 0.15
    fig = Figure(figsize=(11.0, 5.2 + legend_in), dpi=DPI)
    whole, near = fig.subplots(1, 2)
    hn, he = pad_half_m
    # the near view holds the touchdowns near the pad (within four pad widths); one far off
    # is seen in the whole view and would shrink the others to a dot
    near_m = 4.0 * 2.0 * max(hn, he)
    reach = max((r for t in tracks if t.touchdown for r in [max(map(abs, t.touchdown))]
                 if r <= near_m), default=0.0)  # fmt: skip
    span = max(0.4, 1.2 * reach, 1.3 * max(hn, he))
    colours = [f"C{i % 10}" for i in range(len(tracks))]
    for ax in (whole, near):
        ax.add_patch(Rectangle((-he, -hn), 2 * he, 2 * hn, fc="0.92", ec="k", lw=1.2, zorder=0))
        ax.plot([0.0], [0.0], "+", color="0.4", ms=9, zorder=1)
        for track, colour in zip(tracks, colours, strict=True):
            _draw_track(ax, track, colour, tagged=ax is near)
        ax.set_aspect("equal")
        ax.set_xlabel("east of pad centre, m")
        ax.set_ylabel("north of pad centre, m")
        ax.grid(alpha=0.3)
    near.set_xlim(-span, span)
    near.set_ylim(-span, span)
    whole.set_title(title)
    near.set_title("over the pad (touchdowns tagged)")
    markers = [
        Rectangle((0, 0), 1, 1, fc="0.92", ec="k", label="pad (box top)"),
        Line2D([], [], marker="+", color="0.4", ls="", ms=9, label="pad centre"),
        Line2D([], [], marker="o", color="0.4", ls="", label="start"),
        Line2D([], [], marker="X", color="0.4", mec="k", ls="", ms=8, label="touchdown"),
        Line2D([], [], marker="s", color="0.4", ls="", label="last point (no touchdown)"),
    ]
    flights = [
        Line2D([], [], color=c, lw=1.5, label=t.label) for t, c in zip(tracks, colours, strict=True)
    ]
    fig.legend(
        handles=[*markers, *flights], loc="lower center", ncol=ncol, fontsize="small",
        frameon=False,
    )  # fmt: skip
    fig.tight_layout(rect=(0.0, legend_in / (5.2 + legend_in), 1.0, 1.0))
    return fig


def _draw_track(ax: Axes, track: Track, colour: str, tagged: bool) -> None:
    north, east = np.asarray(track.north_m, float), np.asarray(track.east_m, float)
    ax.plot(east, north, color=colour, lw=0.8, alpha=0.75, zorder=2)
    if len(north):
        ax.plot(east[0], north[0], "o", color=colour, ms=5, zorder=3)
    if track.touchdown is not None:
        n, e = track.touchdown
        ax.plot(e, n, "X", color=colour, mec="k", mew=0.6, ms=8, zorder=4)
        if tagged and track.tag:
            ax.annotate(track.tag, xy=(e, n), xytext=(5, 4), textcoords="offset points",
                        fontsize="small", fontweight="bold", color=colour, zorder=5)  # fmt: skip
    elif len(north):
        ax.plot(east[-1], north[-1], "s", color=colour, mec="k", mew=0.6, ms=6, zorder=4)


def plot_trajectories(
    tracks: Sequence[Track], pad_half_m: tuple[float, float], path: Path, title: str
) -> Path:
    """:func:`trajectories_figure`, saved to ``path``."""
    return _save(trajectories_figure(tracks, pad_half_m, title), path)
