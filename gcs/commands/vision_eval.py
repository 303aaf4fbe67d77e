"""``helipad vision eval``: score the detector on the rendered evaluation set.

Renders the set (``vision.evalset``: 2,000 frames by default, a quarter without the pad)
and scores every frame (``vision.evaluate``) in worker processes, one OpenCV thread
each; the frames are independent, so the results do not depend on the number of
workers. ``--renderer sitl`` (the default) draws the frames with the SITL's scene
renderer (``sim.render.evalset_renderer``: floor, decals, the landing box and its walls);
``--renderer synth`` with ``vision.synth``'s plane homographies of the marker art.
Prints the issue's metrics against their goals; ``--out`` writes metrics.json and
frames.jsonl (one line per frame); ``--check`` exits 1 if a goal is missed.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gcs.commands.args import positive_int, seed
from gcs.output import check_output_dir, staged_output
from vision.defaults import DEFAULT_FRAMES

if TYPE_CHECKING:
    from rich.table import Table

    from vision.evalset import FrameRenderer, FrameSpec
    from vision.evaluate import EvalMetrics, Evaluator, FrameResult, GroupMetrics

__all__ = ["RENDERERS", "default_workers", "evaluate_parallel", "register", "vision_eval"]

_CHUNK = 25


def _sitl_renderer() -> FrameRenderer:
    from sim.render.evalset_renderer import SitlEvalRenderer

    return SitlEvalRenderer()


def _synth_renderer() -> FrameRenderer:
    from vision.evalset import SynthRenderer

    return SynthRenderer()


# name -> a new renderer (each loads its libraries when called, not when the CLI starts)
RENDERERS: dict[str, Callable[[], FrameRenderer]] = {
    "sitl": _sitl_renderer,
    "synth": _synth_renderer,
}


def register(vsub: Any) -> None:
    p = vsub.add_parser(
        "eval",
        help="detection rate, false positives, centre and pose errors on rendered frames",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--frames", type=positive_int, default=DEFAULT_FRAMES, help="frames in the set")
    p.add_argument("--seed", type=seed, default=0, help="the set's root seed")
    p.add_argument("--renderer", choices=tuple(RENDERERS), default="sitl",
                   help="who draws the frames: the SITL's scene renderer (default) or "
                   "vision.synth's plane homographies")  # fmt: skip
    p.add_argument("--workers", type=positive_int, default=None, help="processes (all cores)")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    p.add_argument("--out", default=None, help="folder for metrics.json and frames.jsonl")
    p.add_argument("--check", action="store_true", help="exit 1 if any goal is missed")
    p.set_defaults(handler=vision_eval)


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)))


def evaluate_parallel(
    specs: Sequence[FrameSpec],
    workers: int,
    advance: Callable[[int], None] | None = None,
    renderer: str = "sitl",
) -> list[FrameResult]:
    """Every spec scored, in index order, over ``workers`` processes (1: in this one)."""
    from vision.evaluate import Evaluator

    chunks = [list(specs[i : i + _CHUNK]) for i in range(0, len(specs), _CHUNK)]
    results: list[FrameResult] = []
    if workers == 1:
        evaluator = Evaluator(RENDERERS[renderer]())
        for chunk in chunks:
            results += evaluator.evaluate(chunk)
            if advance is not None:
                advance(len(chunk))
        return results
    context = multiprocessing.get_context("spawn")  # no fork of a process holding threads
    with ProcessPoolExecutor(
        workers, mp_context=context, initializer=_init_worker, initargs=(renderer,)
    ) as pool:
        futures = [pool.submit(_evaluate_chunk, chunk) for chunk in chunks]
        for future in as_completed(futures):
            part = future.result()
            results += part
            if advance is not None:
                advance(len(part))
    return sorted(results, key=lambda r: r.index)


_WORKER: dict[str, Evaluator] = {}


def _init_worker(renderer: str) -> None:
    import cv2

    from vision.evaluate import Evaluator

    cv2.setNumThreads(1)
    _WORKER["evaluator"] = Evaluator(RENDERERS[renderer]())


def _evaluate_chunk(chunk: list[FrameSpec]) -> list[FrameResult]:
    return _WORKER["evaluator"].evaluate(chunk)


def vision_eval(args: argparse.Namespace) -> int:
    from vision.evalset import eval_specs
    from vision.evaluate import metrics_to_dict, result_to_dict, summarise

    out = check_output_dir(Path(args.out)) if args.out else None
    workers = args.workers or default_workers()
    specs = eval_specs(args.frames, args.seed)
    start = time.perf_counter()
    with _Progress(len(specs), quiet=args.json) as advance:
        results = evaluate_parallel(specs, min(workers, len(specs)), advance, args.renderer)
    wall_s = time.perf_counter() - start
    metrics = summarise(results)
    record = {
        "frames": len(specs),
        "seed": args.seed,
        "renderer": args.renderer,
        "workers": workers,
        "wall_s": round(wall_s, 2),
        **metrics_to_dict(metrics),
    }
    if out is not None:
        with staged_output(out) as stage:
            (stage / "metrics.json").write_text(json.dumps(record, indent=1) + "\n")
            lines = (json.dumps(result_to_dict(r)) for r in results)
            (stage / "frames.jsonl").write_text("\n".join(lines) + "\n")
    if args.json:
        print(json.dumps(record, indent=1))
    else:
        _print(metrics, record, out)
    return 1 if args.check and not metrics.all_met else 0


class _Progress:
    """A rich progress bar on stderr; yields a callback advancing it by n frames."""

    def __init__(self, total: int, quiet: bool) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
        )

        columns = (TextColumn("frames"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
        self._bar = Progress(*columns, console=Console(stderr=True), disable=quiet)
        self._task = self._bar.add_task("frames", total=total)

    def __enter__(self) -> Callable[[int], None]:
        self._bar.start()
        return lambda n: self._bar.update(self._task, advance=n)

    def __exit__(self, *exc: object) -> None:
        self._bar.stop()


def _print(metrics: EvalMetrics, record: dict[str, Any], out: Path | None) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console()
    m, g, met = metrics.overall, metrics.goals, metrics.met
    table = Table(title=_title(m, record))
    for col in ("metric", "measured", "goal", "met"):
        table.add_column(col, justify="left" if col == "metric" else "right")
    yes = {True: "yes", False: "NO"}
    table.add_row(
        f"detection rate (pad ≥ {g.min_pad_px:g} px)",
        f"{_pct(m.detection_rate)} ({m.detected} of {m.scored_frames})",
        f"≥ {100 * g.detection_rate:g} %",
        yes[met["detection_rate"]],
    )
    table.add_row(
        "false positives (no pad)",
        f"{m.false_positives} of {m.no_pad_frames}",
        f"≤ {g.false_positives}",
        yes[met["false_positives"]],
    )
    table.add_row(
        "centre error, median",
        _px(m.centre_median_px),
        f"≤ {g.centre_median_px:g} px",
        yes[met["centre_median_px"]],
    )
    table.add_row(
        "centre error, 95th pct",
        _px(m.centre_p95_px),
        f"≤ {g.centre_p95_px:g} px",
        yes[met["centre_p95_px"]],
    )
    table.add_row(
        "pose error, median",
        f"{_pct(m.pose_median_fraction)} of dist.",
        f"≤ {100 * g.pose_median_fraction:g} %",
        yes[met["pose_median_fraction"]],
    )
    console.print(table)
    console.print(_scenario_table(metrics.by_scenario))
    if out is not None:
        console.print(f"metrics.json and frames.jsonl in {out}")


def _title(m: GroupMetrics, record: dict[str, Any]) -> str:
    return (
        f"{record['frames']} frames, seed {record['seed']}, {record['renderer']} renderer: "
        f"{m.pad_frames} with the pad "
        f"({m.scored_frames} showing it ≥ 20 px across), {m.no_pad_frames} without; "
        f"{record['wall_s']:.1f} s, {record['workers']} worker process(es)"
    )


def _scenario_table(groups: dict[str, GroupMetrics]) -> Table:
    from rich.table import Table

    table = Table(title="by scenario (centre error median, p95 in px; pose error median)")
    cols = ("scenario", "frames", "scored", "found", "rate %", "FP", "median", "p95", "pose %")
    for col in cols:
        table.add_column(col, justify="left" if col == "scenario" else "right", no_wrap=True)
    for name, m in groups.items():
        table.add_row(
            name,
            str(m.frames),
            str(m.scored_frames),
            str(m.detected),
            _num(100 * m.detection_rate, 2),
            str(m.false_positives),
            _num(m.centre_median_px, 3),
            _num(m.centre_p95_px, 3),
            _num(100 * m.pose_median_fraction, 2),
        )
    return table


def _pct(x: float) -> str:
    return "—" if x != x else f"{100 * x:.2f} %"


def _num(x: float, digits: int) -> str:
    return "—" if x != x else f"{x:.{digits}f}"


def _px(x: float) -> str:
    return "—" if x != x else f"{x:.3f} px"
