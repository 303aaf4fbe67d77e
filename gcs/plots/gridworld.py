"""Figures of the grid-world study: learning curves and final greedy paths.

Input is the study's record, ``helipad.gridworld.compare/1`` (what ``helipad gridworld
compare --json`` prints). Figures are drawn on :class:`matplotlib.figure.Figure` with the
Agg canvas, never through pyplot, so drawing touches no global state and needs no display.

Every algorithm keeps one colour (and the multi-objective twins a dashed line, so that MOQ
drawn over an identical Q-learning curve stays visible) across all figures. Missing
values (``None`` or NaN) in a curve leave a gap. A record without a required key raises
:class:`StudyResultError` (both a ``KeyError`` and a ``ValueError``) naming the key.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator

__all__ = [
    "DPI",
    "SCHEMA",
    "StudyResultError",
    "plot_greedy_paths",
    "plot_learning_curves",
    "write_all",
]

SCHEMA = "helipad.gridworld.compare/1"
DPI = 120
FloatArray = npt.NDArray[np.float64]

_KNOWN: dict[str, tuple[str, str, str]] = {  # name: (label, colour, line style)
    "gpfmorl": ("GPFMORL", "tab:red", "-"),
    "q": ("Q-learning", "tab:blue", "-"),
    "moq": ("MOQ", "tab:orange", "--"),
    "sarsa": ("SARSA", "tab:green", "-"),
    "mosarsa": ("MOSARSA", "tab:purple", "--"),
    "gpfmorl-dyna": ("GPFMORL-Dyna", "tab:brown", "-"),
    "q-dyna": ("Q-Dyna", "tab:cyan", ":"),
    "sarsa-dyna": ("SARSA-Dyna", "tab:olive", ":"),
    "q-lambda": ("Q(λ)", "tab:blue", "-."),
    "sarsa-lambda": ("SARSA(λ)", "tab:green", "-."),
}
_SPARE_COLOURS = ("tab:pink", "tab:gray", "gold", "navy", "teal")
_BOUNDARY_RGB = (0.86, 0.86, 0.86)
_START_RGB = (0.78, 0.91, 0.75)
_GOAL_RGB = (0.78, 0.86, 0.94)
_OPTIMAL_COLOUR = "black"
_REQUIRED_TOP = ("world", "weights", "objectives", "runs", "episodes", "optimal", "algorithms")
_REQUIRED_WORLD = ("name", "size", "start", "goal")


class StudyResultError(KeyError, ValueError):
    """The study record lacks a key the figures need, or holds a value they cannot draw."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


@dataclass(frozen=True)
class _Style:
    label: str
    colour: str
    line: str


def _get(data: Mapping[str, Any], dotted: str) -> Any:
    """``data[a][b]...`` for ``dotted = "a.b..."``, or a StudyResultError naming the key."""
    node: Any = data
    walked: list[str] = []
    for key in dotted.split("."):
        walked.append(key)
        if not isinstance(node, Mapping) or key not in node:
            raise StudyResultError(
                f"study result is missing required key {'.'.join(walked)!r} "
                f"(expected a {SCHEMA} record, as printed by `helipad gridworld compare --json`)"
            )
        node = node[key]
    return node


def _check_result(result: Mapping[str, Any]) -> None:
    if not isinstance(result, Mapping):
        raise StudyResultError(f"study result must be a mapping, got {type(result).__name__}")
    schema = result.get("schema", SCHEMA)
    if schema != SCHEMA:
        raise StudyResultError(f"study result has schema {schema!r}; these figures read {SCHEMA}")
    for key in _REQUIRED_TOP:
        _get(result, key)
    for key in _REQUIRED_WORLD:
        _get(result, f"world.{key}")
    for key in ("value", "path"):
        _get(result, f"optimal.{key}")
    size = result["world"]["size"]
    if not isinstance(size, int) or size < 1:
        raise StudyResultError(f"world.size must be a positive whole number, got {size!r}")
    if not isinstance(result["algorithms"], Mapping):
        raise StudyResultError("study result key 'algorithms' must map names to records")


def _algorithms(result: Mapping[str, Any]) -> list[str]:
    """Algorithm names in a fixed order (known ones first), whatever the record's order."""
    names = list(result["algorithms"])
    known = [n for n in _KNOWN if n in names]
    return known + sorted(n for n in names if n not in _KNOWN)


def _styles(result: Mapping[str, Any]) -> dict[str, _Style]:
    styles: dict[str, _Style] = {}
    spare = iter(_SPARE_COLOURS * (1 + len(result["algorithms"]) // len(_SPARE_COLOURS)))
    for name in _algorithms(result):
        label, colour, line = _KNOWN.get(name, (name, "", "-"))
        styles[name] = _Style(label, colour or next(spare), line)
    return styles


def _fmt(x: Any) -> str:
    return "?" if x is None else f"{float(x):g}"


def _context(result: Mapping[str, Any]) -> str:
    """One title line: world, wind, weights, runs."""
    world = result["world"]
    n = world["size"]
    mode, prob = world.get("wind_mode", "none"), world.get("wind_prob", 0.0)
    wind = "no wind" if mode in (None, "none") or not prob else f"wind {mode} p={_fmt(prob)}"
    weights = ", ".join(_fmt(w) for w in result["weights"])
    objectives = "/".join(str(o) for o in result["objectives"])
    return (
        f"{world['name']} {n}×{n}, {wind}, weights ({weights}) on {objectives}, "
        f"{result['runs']} runs × {result['episodes']} episodes"
    )


def _new_figure(nrows: int, ncols: int, size_in: tuple[float, float]) -> tuple[Figure, list[Axes]]:
    fig = Figure(figsize=size_in, dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.subplots(nrows, ncols, squeeze=False)
    return fig, [ax for ax in grid.flat]


def _save(fig: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    return path


# --- learning curves ----------------------------------------------------------------------


def _floats(values: Any) -> FloatArray:
    if values is None:
        return np.zeros(0, dtype=np.float64)
    out = [math.nan if v is None else float(v) for v in values]
    return np.asarray(out, dtype=np.float64)


def _band(ax: Axes, curve: Any, style: _Style, label: str | None = None, band: bool = True) -> bool:
    """Mean line and 10–90 % band of one curve; False if it has nothing finite to draw."""
    if not isinstance(curve, Mapping):
        curve = {}
    mean, lo, hi = (_floats(curve.get(k)) for k in ("mean", "lo", "hi"))
    if not np.isfinite(mean).any():
        if label is not None:  # keep the algorithm in the legend, saying why it has no line
            ax.plot([], [], color=style.colour, linestyle=style.line, label=f"{label} (no data)")
        return False
    n = min(lo.size, hi.size) if band else 0
    if n:
        x_band = np.arange(1, n + 1)
        ok = np.isfinite(lo[:n]) & np.isfinite(hi[:n])
        ax.fill_between(
            x_band, lo[:n], hi[:n], where=ok, color=style.colour, alpha=0.15, linewidth=0
        )
    x = np.arange(1, mean.size + 1)
    ax.plot(x, mean, color=style.colour, linestyle=style.line, linewidth=1.6, label=label)
    return True


def _curve(result: Mapping[str, Any], name: str, key: str) -> Any:
    return _get(result, f"algorithms.{name}.curves.{key}")


def _check_curves(result: Mapping[str, Any]) -> None:
    """Every curve the figures read is present (its values may be None or NaN)."""
    keys = ["steps", "scalarised_return", "greedy_value"]
    keys += [f"objective_returns.{o}" for o in result["objectives"]]
    for name in result["algorithms"]:
        for key in keys:
            _curve(result, name, key)


def _finish_axes(ax: Axes, title: str, ylabel: str) -> None:
    ax.set_title(title, fontsize=11)
    ax.set_xlabel("episode", fontsize=10)
    ax.set_ylabel(ylabel, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.tick_params(labelsize=9)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))


def _legend(fig: Figure, axes: Sequence[Axes], ncols: int = 4) -> None:
    handles, labels = axes[0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncols=ncols, fontsize=9)


def _plot_metric(
    result: Mapping[str, Any], key: str, path: Path, titles: tuple[str, str], log_y: bool
) -> Path:
    """One curve kind (steps or scalarised return), every algorithm on one axes."""
    fig, (ax,) = _new_figure(1, 1, (9.0, 5.4))
    styles = _styles(result)
    drawn = [_band(ax, _curve(result, n, key), s, s.label) for n, s in styles.items()]
    if log_y and any(drawn):
        ax.set_yscale("log")
    _finish_axes(ax, titles[0], titles[1])
    fig.suptitle(_context(result), fontsize=10)
    _legend(fig, [ax])
    return _save(fig, path)


def _plot_objectives(result: Mapping[str, Any], path: Path) -> Path:
    """One panel per objective: the undiscounted per-episode return on that objective."""
    objectives = [str(o) for o in result["objectives"]]
    if not objectives:
        raise StudyResultError("study result key 'objectives' lists no objectives")
    fig, axes = _new_figure(1, len(objectives), (4.6 * len(objectives), 4.8))
    styles = _styles(result)
    weights = list(result["weights"])
    for k, (ax, objective) in enumerate(zip(axes, objectives, strict=True)):
        for name, style in styles.items():
            curve = _curve(result, name, f"objective_returns.{objective}")
            _band(ax, curve, style, style.label)
        w = f" (w = {_fmt(weights[k])})" if k < len(weights) else ""
        _finish_axes(ax, f"{objective}{w}", "return per episode" if k == 0 else "")
    fig.suptitle(f"Return on each objective\n{_context(result)}", fontsize=10)
    _legend(fig, axes)
    return _save(fig, path)


def _convergence_note(record: Mapping[str, Any]) -> str:
    frac, median = record.get("converged_fraction"), record.get("median_episodes_to_converge")
    if frac is None:
        return ""
    note = f" — {float(frac):.0%} converged"
    return note + (f", median {float(median):g} ep." if median is not None else "")


def _v_star_lines(axes: Iterable[Axes], v_star: float, tolerance: float) -> float:
    band = tolerance * abs(v_star) if v_star else tolerance
    for ax in axes:
        ax.axhline(v_star, color=_OPTIMAL_COLOUR, linewidth=1.2, label=f"V* = {v_star:.4g}")
        ax.axhspan(
            v_star - band, v_star, color="0.6", alpha=0.3, label=f"within {tolerance:.0%} of V*"
        )
    return band


def _zoom_limits(result: Mapping[str, Any], v_star: float, band: float) -> tuple[float, float]:
    """From a little below the lowest final mean (last tenth of episodes) to just above V*."""
    lowest = v_star - 5 * band
    for name in result["algorithms"]:
        curve = _curve(result, name, "greedy_value")
        mean = _floats(curve.get("mean") if isinstance(curve, Mapping) else None)
        tail = mean[-max(1, mean.size // 10) :]
        if np.isfinite(tail).any():
            lowest = min(lowest, float(np.nanmin(tail)) - 2 * band)
    floor = v_star - max(0.5 * abs(v_star), 25 * band)  # a zoom, not the whole range again
    return max(lowest, floor), v_star + 1.5 * band


def _plot_greedy_value(result: Mapping[str, Any], path: Path) -> Path:
    """Exact value at start of the greedy policy: the whole range, and a zoom on V*."""
    fig, (full, zoom) = _new_figure(2, 1, (9.0, 8.0))
    styles = _styles(result)
    for name, style in styles.items():
        record = result["algorithms"][name]
        label = style.label + _convergence_note(record)
        curve = _curve(result, name, "greedy_value")
        _band(full, curve, style, label)
        _band(zoom, curve, style, band=False)  # stacked bands would hide the lines
    v_star = result["optimal"]["value"]
    known = v_star is not None and math.isfinite(float(v_star))
    if known:
        tolerance = float(result.get("tolerance", 0.02))
        band = _v_star_lines((full, zoom), float(v_star), tolerance)
        zoom.set_ylim(*_zoom_limits(result, float(v_star), band))
    _finish_axes(full, "Exact value of the greedy policy at the start state", r"$V^{\pi}$(start)")
    zoom_title = "Zoom near V* (means only)" if known else "No V* in the record: no zoom"
    _finish_axes(zoom, zoom_title, r"$V^{\pi}$(start)")
    fig.suptitle(_context(result), fontsize=10)
    _legend(fig, [full], ncols=2)
    return _save(fig, path)


def plot_learning_curves(result: Mapping[str, Any], out_dir: Path) -> list[Path]:
    """Write the four learning-curve figures into ``out_dir``; return their paths.

    ``curves_steps.png``, ``curves_return.png``, ``curves_objectives.png`` and
    ``curves_greedy_value.png``: per-episode mean over runs with the 10–90 % band.
    """
    _check_result(result)
    _check_curves(result)
    out_dir = Path(out_dir)
    return [
        _plot_metric(
            result,
            "steps",
            out_dir / "curves_steps.png",
            ("Steps per episode", "steps (log scale)"),
            log_y=True,
        ),
        _plot_metric(
            result,
            "scalarised_return",
            out_dir / "curves_return.png",
            ("Scalarised return per episode", "w · return"),
            log_y=False,
        ),
        _plot_objectives(result, out_dir / "curves_objectives.png"),
        _plot_greedy_value(result, out_dir / "curves_greedy_value.png"),
    ]


# --- greedy paths -------------------------------------------------------------------------


def _cell(state: int, size: int) -> tuple[int, int]:
    """(x, y) = (column, row), 0-based, of a 1-based state id."""
    row, col = divmod(int(state) - 1, size)
    return col, row


def _check_path(path: Any, size: int, where: str) -> list[int]:
    states = [int(s) for s in path]
    bad = [s for s in states if not 1 <= s <= size * size]
    if bad:
        raise StudyResultError(f"{where} has state ids outside 1..{size * size}: {bad[:5]}")
    return states


def _greedy_paths(result: Mapping[str, Any], name: str) -> list[tuple[list[int], Any]]:
    """An algorithm's checked (path, runs) outcomes, most common first; empty paths dropped."""
    where = f"algorithms.{name}.greedy_paths"
    outcomes = _get(result, where) or []
    size = int(result["world"]["size"])
    checked = []
    for i, outcome in enumerate(outcomes):
        states = _check_path(_get(outcome, "path") if outcome else [], size, f"{where}[{i}]")
        if states:
            checked.append((states, outcome.get("runs")))
    return checked


def _hills(world: Mapping[str, Any]) -> dict[int, float]:
    return {int(s): float(c) for s, c in world.get("hills") or []}


def _world_image(world: Mapping[str, Any]) -> FloatArray:
    """RGB background: white interior, grey boundary ring, hills darker with their cost."""
    n = int(world["size"])
    image = np.ones((n, n, 3), dtype=np.float64)
    image[[0, -1], :] = _BOUNDARY_RGB
    image[:, [0, -1]] = _BOUNDARY_RGB
    hills = _hills(world)
    worst = max((abs(c) for c in hills.values()), default=0.0) or 1.0
    cmap = colormaps["YlOrBr"]
    for state, cost in hills.items():
        x, y = _cell(state, n)
        image[y, x] = cmap(0.15 + 0.8 * abs(cost) / worst)[:3]
    for key, rgb in (("start", _START_RGB), ("goal", _GOAL_RGB)):
        x, y = _cell(world[key], n)
        image[y, x] = rgb
    return image


def _font_pt(size: int, panel_in: float, share: float) -> float:
    cell_pt = 72.0 * panel_in / size
    return float(np.clip(share * cell_pt, 3.5, 10.0))


def _ink(image: FloatArray, x: int, y: int, light: str) -> str:
    """Text colour that reads on the cell's background."""
    return "white" if image[y, x].mean() < 0.5 else light


def _draw_ids(ax: Axes, world: Mapping[str, Any], image: FloatArray, font_pt: float) -> None:
    """State ids in the cells' top-left corners, hill costs at the bottom of their cells."""
    n = int(world["size"])
    for s in range(1, n * n + 1):
        x, y = _cell(s, n)
        ax.text(
            x - 0.44,
            y - 0.42,
            str(s),
            fontsize=font_pt,
            ha="left",
            va="top",
            color=_ink(image, x, y, "0.35"),
            zorder=2,
        )
    for s, cost in _hills(world).items():
        x, y = _cell(s, n)
        ax.text(
            x,
            y + 0.44,
            f"{cost:g}",
            fontsize=font_pt,
            ha="center",
            va="bottom",
            color=_ink(image, x, y, "black"),
            fontweight="bold",
            zorder=2,
        )


def _draw_start_goal(ax: Axes, world: Mapping[str, Any], font_pt: float) -> None:
    """'S' and 'H' in circles on top of the paths that start and end there."""
    n = int(world["size"])
    for key, letter, rgb in (("start", "S", _START_RGB), ("goal", "H", _GOAL_RGB)):
        x, y = _cell(world[key], n)
        box = {"boxstyle": "circle,pad=0.2", "facecolor": rgb, "edgecolor": "black", "lw": 0.8}
        ax.text(
            x,
            y,
            letter,
            fontsize=font_pt,
            ha="center",
            va="center",
            fontweight="bold",
            zorder=6,
            bbox=box,
        )


def _draw_world(ax: Axes, world: Mapping[str, Any], panel_in: float) -> None:
    n = int(world["size"])
    image = _world_image(world)
    ax.imshow(image, extent=(-0.5, n - 0.5, n - 0.5, -0.5), interpolation="nearest", zorder=0)
    edges = np.arange(n + 1) - 0.5
    ax.vlines(edges, -0.5, n - 0.5, colors="0.7", linewidth=0.5, zorder=1)
    ax.hlines(edges, -0.5, n - 0.5, colors="0.7", linewidth=0.5, zorder=1)
    if n <= 30:  # beyond that the ids would be unreadable
        _draw_ids(ax, world, image, _font_pt(n, panel_in, 0.24))
    _draw_start_goal(ax, world, _font_pt(n, panel_in, 0.36))
    ax.set_xlim(-0.5, n - 0.5)
    ax.set_ylim(n - 0.5, -0.5)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def _draw_path(ax: Axes, states: Sequence[int], size: int, colour: str, dashed: bool) -> None:
    """A path through cell centres; solid paths get an arrowhead on each distinct step."""
    cells = [_cell(s, size) for s in states]
    xs, ys = [x for x, _ in cells], [y for _, y in cells]
    if dashed:
        ax.plot(xs, ys, color=colour, linestyle=(0, (4, 3)), linewidth=1.4, zorder=4)
        return
    ax.plot(xs, ys, color=colour, linewidth=3.2, alpha=0.85, zorder=3, solid_capstyle="round")
    arrow = {"arrowstyle": "-|>", "color": colour, "lw": 1.5, "mutation_scale": 14}
    for (xa, ya), (xb, yb) in set(itertools.pairwise(cells)):
        if (xa, ya) == (xb, yb):
            continue  # a bump into the outer wall
        tail = (xa + 0.35 * (xb - xa), ya + 0.35 * (yb - ya))
        head = (xa + 0.65 * (xb - xa), ya + 0.65 * (yb - ya))
        ax.annotate(
            "", xy=head, xytext=tail, zorder=5, arrowprops={**arrow, "shrinkA": 0, "shrinkB": 0}
        )


def _path_note(states: Sequence[int], goal: int) -> str:
    moves = f"{len(states) - 1} moves"
    if states and states[-1] == goal:
        return moves
    return f"{moves}, never reaches H (loops at {states[-1]})" if states else "empty path"


def _algorithm_panel(
    ax: Axes, result: Mapping[str, Any], name: str, style: _Style, optimal: Sequence[int]
) -> None:
    world = result["world"]
    size, goal = int(world["size"]), int(world["goal"])
    outcomes = _greedy_paths(result, name)
    if optimal:
        _draw_path(ax, optimal, size, _OPTIMAL_COLOUR, dashed=True)
    if not outcomes:
        ax.set_title(f"{style.label}\nno greedy path recorded", fontsize=10)
        return
    states, runs = outcomes[0]
    _draw_path(ax, states, size, style.colour, dashed=False)
    if states[-1] != goal:  # a policy that never arrives: mark where it starts looping
        x, y = _cell(states[-1], size)
        ax.plot([x], [y], marker="X", markersize=12, color=style.colour, mec="white", zorder=6)
    share = f"{'?' if runs is None else runs}/{result['runs']} runs"
    others = f", {len(outcomes)} distinct paths" if len(outcomes) > 1 else ""
    ax.set_title(f"{style.label}: {share}{others}\n{_path_note(states, goal)}", fontsize=10)


def _paths_legend(fig: Figure, world: Mapping[str, Any]) -> None:
    handles: list[Line2D | Patch] = [
        Line2D([], [], color=_OPTIMAL_COLOUR, linestyle=(0, (4, 3)), label="optimal path"),
        Patch(facecolor=_BOUNDARY_RGB, edgecolor="0.6", label="boundary ring"),
    ]
    if _hills(world):
        hill = colormaps["YlOrBr"](0.6)
        handles.append(Patch(facecolor=hill, edgecolor="0.6", label="hill (cost printed)"))
    handles += [
        Patch(facecolor=_START_RGB, edgecolor="black", label="S start"),
        Patch(facecolor=_GOAL_RGB, edgecolor="black", label="H helipad"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), fontsize=9)


def plot_greedy_paths(result: Mapping[str, Any], out_dir: Path) -> Path:
    """Write ``greedy_paths.png``: the grid, the optimal path, each algorithm's usual path."""
    _check_result(result)
    world, size = result["world"], int(result["world"]["size"])
    optimal = _check_path(result["optimal"]["path"] or [], size, "optimal.path")
    styles = _styles(result)
    for name in styles:
        _greedy_paths(result, name)  # fail before drawing anything
    n_panels = 1 + len(styles)
    ncols = 2 if n_panels == 4 else min(3, n_panels)
    nrows = math.ceil(n_panels / ncols)
    panel_in = float(np.clip(0.42 * size, 3.6, 8.0))
    fig, axes = _new_figure(nrows, ncols, (ncols * panel_in, nrows * (panel_in + 0.6) + 1.0))
    for ax in axes:
        ax.set_axis_off()
    for ax in axes[:n_panels]:
        ax.set_axis_on()
        _draw_world(ax, world, panel_in)
    _draw_path(axes[0], optimal, size, _OPTIMAL_COLOUR, dashed=False)
    moves = f"{len(optimal) - 1} moves" if optimal else "no optimal path recorded"
    axes[0].set_title(f"Optimal: V* = {_fmt(result['optimal']['value'])}\n{moves}", fontsize=10)
    for ax, (name, style) in zip(axes[1:], styles.items(), strict=False):
        _algorithm_panel(ax, result, name, style, optimal)
    fig.suptitle(f"Most common final greedy paths\n{_context(result)}", fontsize=11)
    _paths_legend(fig, world)
    return _save(fig, Path(out_dir) / "greedy_paths.png")


def write_all(result: Mapping[str, Any], out_dir: Path) -> list[Path]:
    """Every figure of the study into ``out_dir`` (created if missing); return the paths."""
    return [*plot_learning_curves(result, out_dir), plot_greedy_paths(result, out_dir)]
