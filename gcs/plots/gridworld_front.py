"""Figures of the front study: the exact and learned fronts, and their routes on the grid.

Input is the record of ``helipad gridworld front`` (``helipad.gridworld.front/1``). Drawn
on :class:`matplotlib.figure.Figure` with the Agg canvas, as the study's other figures.
"""

from __future__ import annotations

import itertools
from collections import Counter
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from gcs.plots.gridworld import _draw_path, _draw_world, _new_figure, _save

__all__ = ["plot_front", "plot_front_paths", "write_front_figures"]

_FAMILY_COLOURS = ("tab:green", "tab:blue", "tab:red", "tab:purple", "tab:brown", "tab:cyan")
_NEVER = "never arrives"
_OFF = "a route of no exact point"


def _cost(family: str, world: Mapping[str, Any]) -> float:
    """The largest hill cost a family's route crosses (0 around the hills)."""
    costs = {int(h): abs(float(c)) for h, c in world["hills"]}
    crossed = [int(x) for x in family.removeprefix("over ").split(", ") if x.isdigit()]
    return max((costs.get(h, 0.0) for h in crossed), default=0.0)


def _colours(record: Mapping[str, Any]) -> dict[str, str]:
    """One colour per family of the exact front, by the steepest hill crossed (so green,
    blue, red are the thesis's around, small hill, tall hill); routes of no exact point
    share one colour."""
    exact = {p["family"] for p in record["exact"]["points"]} - {_NEVER}
    names = sorted(exact, key=lambda f: (_cost(f, record["world"]), f))
    out = {n: c for n, c in zip(names, itertools.cycle(_FAMILY_COLOURS), strict=False)}
    out[_NEVER] = "0.55"
    out[_OFF] = "tab:orange"
    return out


def _family(name: str, colours: Mapping[str, str]) -> str:
    return name if name in colours else _OFF


def _learned(record: Mapping[str, Any]) -> tuple[np.ndarray, list[str]]:
    """Each weight's mean final value and the family of its most common learned path."""
    values = [w["value_mean"] for w in record["per_weight"]]
    families = [w["paths"][0]["family"] if w["paths"] else _NEVER for w in record["per_weight"]]
    return np.array(values), families


def plot_front(record: Mapping[str, Any], out_dir: Path) -> Path:
    """``front.png``: each pair of objectives, the exact CCS and the learned mean values."""
    names = list(record["objectives"])
    exact = np.array([p["value"] for p in record["exact"]["points"]])
    exact_fam = [p["family"] for p in record["exact"]["points"]]
    learned, learned_fam = _learned(record)
    colours = _colours(record)
    learned_fam = [_family(f, colours) for f in learned_fam]
    margin = 0.08 * (exact.max(axis=0) - exact.min(axis=0)) + 0.02
    lo, hi = exact.min(axis=0) - margin, exact.max(axis=0) + margin
    outside = int(np.sum(np.any((learned < lo) | (learned > hi), axis=1)))
    pairs = list(itertools.combinations(range(len(names)), 2))
    fig, axes = _new_figure(1, len(pairs), (max(4.6 * len(pairs), 10.0), 4.8))  # room for the title
    for ax, (i, j) in zip(axes, pairs, strict=True):
        for fam in colours:
            e = [k for k, f in enumerate(exact_fam) if f == fam]
            if e:
                ax.scatter(exact[e, i], exact[e, j], s=28, color=colours[fam], edgecolor="black",
                           linewidth=0.5, label=f"exact: {fam}", zorder=2)  # fmt: skip
            lf = [k for k, f in enumerate(learned_fam) if f == fam]
            if lf:
                ax.scatter(learned[lf, i], learned[lf, j], s=70, marker="x", color=colours[fam],
                           linewidth=1.8, label=f"learned: {fam}", zorder=3)  # fmt: skip
        ax.set_xlim(lo[i], hi[i])
        ax.set_ylim(lo[j], hi[j])
        ax.set_xlabel(f"V {names[i]}")
        ax.set_ylabel(f"V {names[j]}")
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    seen = dict(zip(labels, handles, strict=True))
    fig.legend(list(seen.values()), list(seen.keys()), loc="outside lower center", ncols=4,
               fontsize=8)  # fmt: skip
    s = record["summary"]
    fig.suptitle(
        f"{record['world']['name']}, wind {record['world']['wind_prob']:g}, γ {record['gamma']:g}: "
        f"exact CCS ({s['exact_points']} points) and {record['algorithm']}'s mean greedy value "
        f"per weight\n({s['weights']} weights, {record['runs']} runs, warm start "
        f"{record['warm']}; {100 * s['solved_fraction']:.0f} % within "
        f"{100 * record['tolerance']:g} %)"
        + (f"\n{outside} learned value(s) lie outside the exact front's range shown" if outside
           else ""),
        fontsize=10,
    )  # fmt: skip
    return _save(fig, Path(out_dir) / "front.png")


def plot_front_paths(record: Mapping[str, Any], out_dir: Path) -> Path:
    """``front_paths.png``: per family of the exact front, its routes and the learned one."""
    world, size = record["world"], int(record["world"]["size"])
    colours = _colours(record)
    exact = [p for p in record["exact"]["points"] if p["family"] != _NEVER]
    families = [f for f in colours if any(p["family"] == f for p in exact)]
    learned_paths: Counter[tuple[int, ...]] = Counter()
    family_of: dict[tuple[int, ...], str] = {}
    for weight in record["per_weight"]:
        for outcome in weight["paths"]:
            learned_paths[tuple(outcome["path"])] += int(outcome["runs"])
            family_of[tuple(outcome["path"])] = outcome["family"]
    panel_in = 4.2
    fig, axes = _new_figure(1, max(1, len(families)), (panel_in * max(1, len(families)), 5.2))
    for ax, fam in zip(axes, families, strict=False):
        _draw_world(ax, world, panel_in)
        routes = Counter(tuple(p["path"]) for p in exact if p["family"] == fam)
        for route, _ in routes.most_common(3):
            _draw_path(ax, list(route), size, "black", dashed=True)
        mine = [(p, n) for p, n in learned_paths.items() if family_of[p] == fam]
        note = "not learned"
        if mine:
            best = max(mine, key=lambda pn: pn[1])[0]
            _draw_path(ax, list(best), size, colours[fam], dashed=False)
            note = f"learned {sum(n for _, n in mine)}× ({len(best) - 1} moves shown)"
        ax.set_title(f"{fam}: {sum(routes.values())} exact points\n{note}", fontsize=10)
    fig.suptitle(
        "Routes of the exact front's families (dashed: up to 3 most likely exact paths) and "
        f"the most common learned path of each (solid), {record['algorithm']}",
        fontsize=10,
    )
    return _save(fig, Path(out_dir) / "front_paths.png")


def write_front_figures(record: Mapping[str, Any], out_dir: Path) -> list[Path]:
    return [plot_front(record, out_dir), plot_front_paths(record, out_dir)]
