"""``helipad gridworld train`` and ``evaluate``: one agent, saved to and loaded from a file."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gcs.commands.args import seed
from gcs.commands.gridworld import (
    ALGORITHMS,
    parse_settings,
    positive_int,
    set_arg,
    setting_from_args,
    world_args,
)
from gcs.errors import UsageError

if TYPE_CHECKING:
    from sim.gridworld.agent_file import TrainedAgent

__all__ = ["register"]


def register(gsub: Any) -> None:
    train_p = gsub.add_parser("train", help="train one learner and save it to a policy file")
    world_args(train_p)
    train_p.add_argument(
        "--algorithm", choices=ALGORITHMS, default="gpfmorl", help="learner (default gpfmorl)"
    )
    train_p.add_argument(
        "--episodes", type=positive_int, default=300, help="training episodes (default 300)"
    )
    train_p.add_argument("--seed", type=seed, default=0, help="random seed (default 0)")
    set_arg(train_p)
    train_p.add_argument("--out", required=True, help="policy file to write (atomically)")
    train_p.add_argument("--json", action="store_true", help="print the evaluation as JSON")
    train_p.set_defaults(handler=_train)
    eval_p = gsub.add_parser("evaluate", help="exact value of a saved agent's greedy policy")
    eval_p.add_argument("agent", help="policy file written by `helipad gridworld train`")
    eval_p.add_argument("--json", action="store_true", help="print the evaluation as JSON")
    eval_p.set_defaults(handler=_evaluate)


def _report(agent: TrainedAgent, as_json: bool, path: Path) -> None:
    import numpy as np

    from sim.gridworld.solver import evaluate_policy, greedy_path, solve
    from sim.gridworld.world import build_table

    table = build_table(agent.world)
    w = np.asarray(agent.weights)
    policy = agent.greedy_policy()
    value = float(evaluate_policy(table, w, policy)[table.start])
    v_star = solve(table, w).value_at_start
    route = greedy_path(table, policy)
    record = {
        "file": str(path),
        "algorithm": agent.spec.algorithm,
        "world": agent.world.name,
        "wind": agent.world.wind_prob,
        "weights": list(agent.weights),
        "value": value,
        "optimal_value": v_star,
        "within_2_percent": value >= v_star - 0.02 * abs(v_star),
        "path": route,
        "training": agent.training,
    }
    if as_json:
        print(json.dumps(record))
        return
    print(
        f"{agent.spec.algorithm} on {agent.world.name} (wind {agent.world.wind_prob:g}), "
        f"weights {','.join(f'{x:g}' for x in agent.weights)}: greedy value {value:.4f} "
        f"vs V* {v_star:.4f}; path {'-'.join(map(str, route))}"
    )


def _train(args: argparse.Namespace) -> int:
    import numpy as np

    from control.policy_file import PolicyFileError
    from sim.gridworld.agent_file import TrainedAgent, save_agent
    from sim.gridworld.learn import LearnerSpec, run_single
    from sim.gridworld.world import build_table

    world, weights = setting_from_args(args)
    out = Path(args.out)
    if not out.parent.is_dir():
        raise UsageError(f"folder {out.parent} for --out does not exist; create it first")
    spec = parse_settings(args.set).get(args.algorithm, LearnerSpec(args.algorithm))
    table = build_table(world)
    result = run_single(
        table, np.asarray(weights), spec, args.episodes, np.random.default_rng(args.seed)
    )
    training = {
        "episodes": args.episodes,
        "seed": args.seed,
        "steps": int(result.steps.sum()),
        "engine": "loop",
    }
    agent = TrainedAgent(spec, world, weights, result.arrays, training)
    try:
        save_agent(out, agent)
    except PolicyFileError as exc:
        raise UsageError(str(exc)) from exc
    _report(agent, args.json, out)
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from control.policy_file import PolicyFileError
    from sim.gridworld.agent_file import load_agent

    path = Path(args.agent)
    try:
        agent = load_agent(path)
    except PolicyFileError as exc:
        raise UsageError(str(exc)) from exc
    _report(agent, args.json, path)
    return 0
