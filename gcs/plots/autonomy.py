"""Figures of the helipad autonomy: learning curves, deviation graphs, trajectories.

Drawn on :class:`matplotlib.figure.Figure` with the Agg canvas (never pyplot), so drawing
touches no global state and needs no display.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["DPI", "plot_deviation_graph", "plot_learning_curve", "plot_trajectories"]

DPI = 110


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


def plot_deviation_graph(
    lines: Mapping[str, Sequence[int]], path: Path, title: str, max_transitions: int | None = None
) -> Path:
    """Deviation (0 goal … 3 lost) against transition number, one step line per series."""
    fig = Figure(figsize=(9.0, 3.8))
    ax = fig.subplots()
    for i, (name, zones) in enumerate(lines.items()):
        z = list(zones)[: (max_transitions + 1) if max_transitions else None]
        ax.step(np.arange(len(z)), z, where="post", label=name, color=f"C{i}", lw=1.4)
    ax.set_yticks([0, 1, 2, 3], ["0 goal", "1 safe", "2 danger", "3 lost"])
    ax.set_ylim(-0.2, 3.2)
    ax.invert_yaxis()
    ax.set_xlabel("transition")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize="small")
    fig.tight_layout()
    return _save(fig, path)


def plot_trajectories(
    tracks: Sequence[tuple[np.ndarray, np.ndarray]],
    touchdowns: Sequence[tuple[float, float]],
    pad_half_m: tuple[float, float],
    path: Path,
    title: str,
) -> Path:
    """Ground tracks (east right, north up, pad centre at 0) and the touchdown points."""
    fig = Figure(figsize=(11.0, 5.2))
    ax1, ax2 = fig.subplots(1, 2)
    hn, he = pad_half_m
    for ax, span in ((ax1, None), (ax2, 0.4)):
        for north, east in tracks:
            ax.plot(east, north, lw=0.7, alpha=0.6)
        ax.add_patch(_pad(hn, he))
        if touchdowns:
            td = np.array(touchdowns)
            ax.plot(td[:, 1], td[:, 0], "kx", ms=5, label="touchdown")
        ax.set_aspect("equal")
        ax.set_xlabel("east of pad (m)")
        ax.set_ylabel("north of pad (m)")
        if span is not None:
            ax.set_xlim(-span, span)
            ax.set_ylim(-span, span)
    ax1.set_title(title)
    ax2.set_title("over the pad")
    fig.tight_layout()
    return _save(fig, path)


def _pad(hn: float, he: float):  # type: ignore[no-untyped-def]
    from matplotlib.patches import Rectangle

    return Rectangle((-he, -hn), 2 * he, 2 * hn, fill=False, color="k", lw=1.2)
