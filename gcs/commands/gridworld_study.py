"""``helipad gridworld compare`` and ``study``: train, tabulate, write JSON and plots."""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gcs.commands.args import seed
from gcs.commands.gridworld import (
    ALGORITHMS,
    STUDY_SETTINGS,
    output_dir,
    positive_int,
    set_arg,
    setting_from_args,
    study_config,
)
from gcs.output import staged_output

if TYPE_CHECKING:
    from rich.table import Table

    from sim.gridworld.study import StudyConfig

__all__ = ["add_run_args", "compare", "render_markdown", "run_configs", "study", "verdict"]

COLUMNS = (
    "algorithm",
    "converged",
    "median ep. to converge",
    "final steps",
    "final greedy V",
    "final return (per objective)",
    "boundary hits",
    "training s",
)
# The same columns, short enough for an 80-column terminal.
TERMINAL_COLUMNS = (
    "learner", "conv.", "med. ep", "steps", "greedy V", "return", "edge hits", "time s",
)  # fmt: skip
# What the short columns mean, under the terminal's table.
TERMINAL_CAPTION = (
    "conv.: runs whose greedy policy came within the tolerance of V* (2 %) and stayed; "
    "med. ep: median episodes until it did; steps, return: means over the last tenth of "
    "the episodes; "
    "greedy V: the final greedy policy's exact value; edge hits: pushes into the world's "
    "edge per run; time s: wall-clock seconds of training"
)


def add_run_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--runs", type=positive_int, default=100, help="independent runs per learner")
    p.add_argument("--episodes", type=positive_int, default=300, help="episodes per run")
    p.add_argument("--seed", type=seed, default=0, help="root seed (run r uses child seed r)")
    p.add_argument(
        "--engine",
        choices=("threads", "loop"),
        default="threads",
        help="compiled per-run loop on every core (threads) or one run after another "
        "(loop); same results",
    )
    p.add_argument(
        "--reproduce",
        action="store_true",
        help="the thesis's comparison exactly: its five learners (GPFMORL, MOQ, MOSARSA, "
        "Q-learning, SARSA) with their published settings (no --set, no --learners)",
    )
    p.add_argument(
        "--learners",
        type=_learner_list,
        default=None,
        metavar="A,B,…",
        help=f"which learners (default all: {', '.join(ALGORITHMS)})",
    )
    set_arg(p)
    p.add_argument("--out", default=None, help="output folder for JSON, table and plots")
    p.add_argument(
        "--json",
        action="store_true",
        help="print the summary as JSON (the file in --out also has the curves)",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")


def _learner_list(text: str) -> tuple[str, ...]:
    names = tuple(x.strip() for x in text.split(",") if x.strip())
    unknown = [n for n in names if n not in ALGORITHMS]
    if unknown or not names:
        which = ", ".join(unknown) or repr(text)
        raise argparse.ArgumentTypeError(
            f"unknown learner(s) {which}; choose from {', '.join(ALGORITHMS)}"
        )
    return names


def _fmt(x: Any) -> str:
    if x is None:
        return "—"
    if isinstance(x, float):
        return f"{x:.4g}"
    if isinstance(x, list):
        return "/".join(f"{v:+.2f}" for v in x)
    return str(x)


def _row(name: str, rec: dict[str, Any]) -> list[str]:
    return [
        name,
        _pct(rec["converged_fraction"]),
        _fmt(rec["median_episodes_to_converge"]),
        _fmt(rec["final_steps_mean"]),
        _fmt(rec["final_greedy_value_mean"]),
        _fmt(rec["final_return_vector"]),
        _fmt(rec["boundary_hits_mean"]),
        _fmt(rec["wall_s"]),
    ]


def _title(result: dict[str, Any]) -> str:
    w = result["world"]
    weights = ",".join(f"{x:g}" for x in result["weights"])
    return (
        f"{w['name']}, wind {w['wind_prob']:g}, weights {weights}: V* = "
        f"{result['optimal']['value']:.4f} ({result['optimal']['moves']} moves), "
        f"{result['runs']} runs × {result['episodes']} episodes, seed {result['seed']}"
    )


def _table(result: dict[str, Any]) -> Table:
    from rich.table import Table

    table = Table(title=_title(result), caption=TERMINAL_CAPTION)
    for col in TERMINAL_COLUMNS:
        table.add_column(col, justify="left" if col == "learner" else "right", overflow="fold")
    for name, rec in result["algorithms"].items():
        table.add_row(*_row(name, rec))
    return table


def _wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The 95 % Wilson score interval of a fraction ``successes / n``."""
    if n <= 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def _pct(x: float) -> str:
    return f"{100 * x:.0f} %"


def _how_often(g: float, o: float, runs: int) -> str:
    (gl, gh), (ol, oh) = _wilson(round(g * runs), runs), _wilson(round(o * runs), runs)
    if gl > oh:
        word = "converges more often"
    elif gh < ol:
        word = "converges less often"
    else:
        word = "no clear difference in how often it converges"
    return (
        f"{word} ({_pct(g)} vs {_pct(o)} of {runs} runs; 95 % intervals "
        f"{_pct(gl)}–{_pct(gh)} and {_pct(ol)}–{_pct(oh)})"
    )


def verdict(
    result: dict[str, Any], learner: str = "gpfmorl", others: Sequence[str] = ("moq", "mosarsa")
) -> str:
    """How ``learner`` compares with ``others`` here: how often each converges, with the
    fractions' 95 % intervals (a difference is claimed only when they do not overlap), and
    the median episodes to converge (of the runs that did)."""
    algs = result["algorithms"]
    if not {learner, *others} <= algs.keys():
        return f"needs {', '.join([learner, *others])}"
    g = algs[learner]
    runs = int(result["runs"])
    parts = []
    for other in others:
        o = algs[other]
        g_med, o_med = g["median_episodes_to_converge"], o["median_episodes_to_converge"]
        speed = (
            f"median episodes to converge {_fmt(g_med)} vs {_fmt(o_med)}"
            if g_med is not None and o_med is not None
            else "no median episodes to compare (a learner never converged)"
        )
        often = _how_often(g["converged_fraction"], o["converged_fraction"], runs)
        parts.append(f"vs {other}: {often}, {speed}")
    return "; ".join(parts)


def verdicts(result: dict[str, Any]) -> list[str]:
    """The thesis's GPFMORL against MOQ and MOSARSA, and, when it ran, GPFMORL-Dyna
    against every other learner that ran (one sentence each)."""
    ran = result["algorithms"].keys()
    lines = [f"GPFMORL {verdict(result)}."] if {"gpfmorl", "moq", "mosarsa"} <= ran else []
    if "gpfmorl-dyna" in ran and len(ran) > 1:
        others = [a for a in result["algorithms"] if a != "gpfmorl-dyna"]
        lines.append(f"GPFMORL-Dyna {verdict(result, 'gpfmorl-dyna', others)}.")
    return lines


def render_markdown(results: Sequence[dict[str, Any]]) -> str:
    lines = []
    for result in results:
        lines += [
            f"### {_title(result)}",
            "",
            "| " + " | ".join(COLUMNS) + " |",
            "|" + "---|" * len(COLUMNS),
        ]
        for name, rec in result["algorithms"].items():
            lines.append("| " + " | ".join(_row(name, rec)) + " |")
        lines += ["", *verdicts(result), ""]
    return "\n".join(lines)


def _summary(result: dict[str, Any]) -> dict[str, Any]:
    out = dict(result)
    out["algorithms"] = {
        k: {kk: vv for kk, vv in v.items() if kk != "curves"}
        for k, v in result["algorithms"].items()
    }
    return out


def _write(result: dict[str, Any], folder: Path, plots: bool) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "compare.json").write_text(json.dumps(result, indent=1) + "\n")
    (folder / "table.md").write_text(render_markdown([result]))
    if plots:
        from gcs.plots.gridworld import write_all

        write_all(result, folder)


def run_configs(cfgs: Sequence[StudyConfig], quiet: bool) -> list[dict[str, Any]]:
    from gcs.commands.progress import progress_bar
    from sim.gridworld.study import run_study

    total = sum(c.runs * len(c.algorithms) for c in cfgs)
    with progress_bar(total, "training", quiet=quiet) as bar:

        def advance(algorithm: str, runs: int) -> None:
            bar(runs, description=algorithm)

        return [run_study(c, time.perf_counter, advance) for c in cfgs]


def compare(args: argparse.Namespace) -> int:
    from rich.console import Console

    world, weights = setting_from_args(args)
    cfg = study_config(world, weights, args)
    wtag = ",".join(f"{w:g}" for w in weights)
    out = output_dir(args, f"compare-{world.name}-wind{world.wind_prob:g}-w{wtag}")
    with staged_output(out) as stage:
        (result,) = run_configs([cfg], quiet=args.json)
        _write(result, stage, plots=not args.no_plots)
    if args.json:
        print(json.dumps(_summary(result), indent=1))
    else:
        console = Console()
        console.print(_table(result))
        for line in verdicts(result):
            console.print(line)
        console.print(f"{'JSON and table' if args.no_plots else 'JSON, table and plots'} in {out}")
    return 0


def _setting_dir(cfg: StudyConfig) -> str:
    return f"wind{cfg.world.wind_prob:g}-w{','.join(f'{w:g}' for w in cfg.weights)}"


def study(args: argparse.Namespace) -> int:
    from rich.console import Console

    from sim.gridworld.world import windy_hill

    cfgs = [study_config(windy_hill(wind), weights, args) for wind, weights in STUDY_SETTINGS]
    out = output_dir(args, "study")
    with staged_output(out) as stage:
        results = run_configs(cfgs, quiet=args.json)
        for cfg, result in zip(cfgs, results, strict=True):
            _write(result, stage / _setting_dir(cfg), plots=not args.no_plots)
        (stage / "study.md").write_text(render_markdown(results))
    if args.json:
        print(json.dumps([_summary(r) for r in results], indent=1))
    else:
        console = Console()
        for result in results:
            console.print(_table(result))
            for line in verdicts(result):
                console.print(line)
            console.print()
        console.print(f"Tables (study.md), JSON{'' if args.no_plots else ' and plots'} in {out}")
    return 0
