"""``helipad gridworld``: solve the thesis's grid worlds exactly, compare the learners, bench.

helipad gridworld solve    --world windy-hill --wind 0.1 --weights 1,1,1 [--json]
helipad gridworld compare  --world windy-hill --wind 0.2 --runs 100 --episodes 300 --seed 0
helipad gridworld study    [--out DIR]   (the four settings of the thesis comparison)
helipad gridworld sweep    --algorithm A --grid FIELD=V1,V2 …   (tuning on other seeds)
helipad gridworld train    --algorithm A --out FILE ; helipad gridworld evaluate FILE
helipad gridworld bench    [--json]
helipad gridworld mo-gym   --env deep-sea-treasure-v0 --weights 0.5,0.5   (MO-Gymnasium)
helipad gridworld front    --wind 0.1 [--exact]   (exact front; the front a weight loop learns)
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gcs.commands import help_of
from gcs.commands.args import positive_int
from gcs.errors import UsageError
from gcs.output import check_output_dir

if TYPE_CHECKING:
    from sim.gridworld.learn import LearnerSpec
    from sim.gridworld.study import StudyConfig
    from sim.gridworld.world import GridWorldConfig

__all__ = [
    "ALGORITHMS",
    "STUDY_SETTINGS",
    "THESIS_LEARNERS",
    "make_world",
    "output_dir",
    "parse_settings",
    "parse_weights",
    "positive_int",
    "register",
    "set_arg",
    "setting_from_args",
    "study_config",
    "world_args",
]

WORLDS = ("random-walk", "windy-hill")
# The learners of sim.gridworld.learn.ALGORITHMS, in its order: here so that the parsers
# need not load them (numba); tests/gcs/test_cli_lazy.py checks that the two agree.
ALGORITHMS = ("gpfmorl", "gpfmorl-dyna", "moq", "mosarsa", "q", "q-dyna", "q-lambda", "sarsa",
              "sarsa-dyna", "sarsa-lambda")  # fmt: skip
THESIS_LEARNERS = ("gpfmorl", "moq", "mosarsa", "q", "sarsa")  # the thesis's comparison
STUDY_SETTINGS = (
    (0.1, (1.0, 1.0, 1.0)),
    (0.2, (1.0, 1.0, 1.0)),
    (0.1, (1.0, 1.0, 0.1)),
    (0.2, (1.0, 1.0, 0.1)),
)


def parse_weights(text: str | None, n_objectives: int, world: str) -> tuple[float, ...]:
    """``"1,1,0.1"`` → (1.0, 1.0, 0.1), checked against the world's objectives."""
    if text is None:
        return (1.0,) * n_objectives
    try:
        weights = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise UsageError(
            f"--weights must be comma-separated numbers like 1,1,0.1, got {text!r}"
        ) from None
    if any(not math.isfinite(w) or w < 0 for w in weights):
        raise UsageError(f"--weights must be finite and non-negative, got {text!r}")
    if len(weights) != n_objectives:
        raise UsageError(
            f"--weights needs {n_objectives} values for {world} (one per objective), "
            f"got {len(weights)}"
        )
    return weights


def parse_settings(items: list[str] | None) -> dict[str, LearnerSpec]:
    """``["gpfmorl.actor_rate=0.2", "q.epsilon=0.2"]`` → a LearnerSpec per named learner."""
    changes: dict[str, dict[str, str]] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        algo, dot, field = key.partition(".")
        if not sep or not dot or algo not in ALGORITHMS:
            raise UsageError(
                f"--set takes LEARNER.FIELD=VALUE with LEARNER one of {', '.join(ALGORITHMS)}, "
                f"got {item!r}"
            )
        changes.setdefault(algo, {})[field] = value
    return {algo: _spec_with(algo, fields) for algo, fields in changes.items()}


def _spec_with(algo: str, fields: dict[str, str]) -> LearnerSpec:
    from control.gpfmorl import GpfmorlConfig
    from sim.gridworld.learn import LearnerSpec, default_config

    base = default_config(algo)
    known = {f.name: type(getattr(base, f.name)) for f in dataclasses.fields(base)}
    values: dict[str, object] = {}
    for name, text in fields.items():
        if name not in known:
            raise UsageError(f"{algo} has no setting {name!r}; known: {', '.join(known)}")
        try:
            values[name] = _parse_value(known[name], text)
        except ValueError:
            raise UsageError(
                f"{algo}.{name} must be a {known[name].__name__}, got {text!r}"
            ) from None
    try:
        cfg = dataclasses.replace(base, **values)  # type: ignore[arg-type]
    except ValueError as exc:
        raise UsageError(f"{algo}: {exc}") from None
    if isinstance(cfg, GpfmorlConfig):
        return LearnerSpec(algo, gpfmorl=cfg)
    return LearnerSpec(algo, tabular=cfg)


def _parse_value(kind: type, text: str) -> object:
    if kind is bool:
        if text.lower() not in ("true", "false", "1", "0"):
            raise ValueError(text)
        return text.lower() in ("true", "1")
    return kind(text)


def make_world(name: str, wind: float | None) -> GridWorldConfig:
    from sim.gridworld.world import random_walk, windy_hill

    if wind is not None and not (0.0 <= wind <= 1.0):
        raise UsageError(f"--wind must be a probability in [0, 1], got {wind}")
    if name == "random-walk":
        if wind:
            return random_walk(wind_mode="cross", wind_prob=wind)
        return random_walk()
    return windy_hill(0.2 if wind is None else wind)


def set_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--set",
        action="append",
        metavar="LEARNER.FIELD=VALUE",
        help="change a hyperparameter, e.g. gpfmorl.actor_rate=0.2 or "
        "gpfmorl.structure=per-action (repeatable)",
    )


def world_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--world", choices=WORLDS, default="windy-hill", help="which grid world")
    p.add_argument(
        "--wind",
        type=float,
        default=None,
        help="cross-wind probability in [0, 1] (windy-hill default 0.2)",
    )
    p.add_argument(
        "--weights",
        default=None,
        help="objective weights W1,W2[,W3] (helipad, boundary[, hills]); default all 1",
    )


def setting_from_args(args: argparse.Namespace) -> tuple[GridWorldConfig, tuple[float, ...]]:
    """The world and weights named by ``--world``, ``--wind`` and ``--weights``."""
    world = make_world(args.world, args.wind)
    return world, parse_weights(args.weights, world.n_objectives, args.world)


def register(sub: Any) -> None:
    """Add ``helipad gridworld …`` to the CLI's sub-parsers."""
    from gcs.commands import (
        gridworld_agent,
        gridworld_bench,
        gridworld_front,
        gridworld_mo,
        gridworld_study,
        gridworld_sweep,
    )

    gw = sub.add_parser(
        "gridworld",
        help=help_of("gridworld"),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    gsub = gw.add_subparsers(dest="gridworld_command", metavar="ACTION")
    gsub.required = True
    solve_p = gsub.add_parser("solve", help="exact optimal value and path (value iteration)")
    world_args(solve_p)
    solve_p.add_argument("--json", action="store_true", help="print value, path, moves as JSON")
    solve_p.set_defaults(handler=_solve)
    cmp_p = gsub.add_parser("compare", help="train all five learners with the same seeds")
    world_args(cmp_p)
    gridworld_study.add_run_args(cmp_p)
    cmp_p.set_defaults(handler=gridworld_study.compare)
    study_p = gsub.add_parser("study", help="the thesis comparison: four Windy Hill settings")
    gridworld_study.add_run_args(study_p)
    study_p.set_defaults(handler=gridworld_study.study)
    bench_p = gsub.add_parser("bench", help="environment steps per second of each learner")
    gridworld_bench.add_args(bench_p)
    bench_p.set_defaults(handler=gridworld_bench.bench)
    gridworld_agent.register(gsub)
    gridworld_sweep.register(gsub)
    gridworld_mo.register(gsub)
    gridworld_front.register(gsub)


def _solve(args: argparse.Namespace) -> int:
    import numpy as np

    from sim.gridworld.solver import solve
    from sim.gridworld.world import build_table

    world, weights = setting_from_args(args)
    sol = solve(build_table(world), np.asarray(weights))
    if args.json:
        print(
            json.dumps(
                {
                    "value": round(sol.value_at_start, 6),
                    "path": sol.path,
                    "moves": sol.moves,
                    "world": world.name,
                    "wind": world.wind_prob,
                    "weights": list(weights),
                }
            )
        )
    else:
        print(
            f"{world.name}  wind {world.wind_prob:g}  weights {','.join(f'{w:g}' for w in weights)}"
        )
        print(f"V*(start {world.start}) = {sol.value_at_start:.4f}")
        print(f"optimal path ({sol.moves} moves): {'-'.join(str(s) for s in sol.path)}")
    return 0


def output_dir(args: argparse.Namespace, default: str) -> Path:
    return check_output_dir(Path(args.out) if args.out else Path("helipad-out") / default)


def study_config(
    world: GridWorldConfig, weights: tuple[float, ...], args: argparse.Namespace
) -> StudyConfig:
    from sim.gridworld.study import StudyConfig

    if getattr(args, "reproduce", False):
        if args.set or args.learners:
            raise UsageError(
                "--reproduce runs the thesis's learners as published: no --set or --learners"
            )
        args.learners = THESIS_LEARNERS
    try:
        return StudyConfig(
            world,
            weights,
            runs=args.runs,
            episodes=args.episodes,
            seed=args.seed,
            engine=args.engine,
            specs=parse_settings(args.set),
            **({"algorithms": args.learners} if getattr(args, "learners", None) else {}),
        )
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
