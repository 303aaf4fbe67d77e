"""Start-up time of the CLI's help: every ``helipad [COMMAND [ACTION]] --help``, whole process.

Run: ``.venv/bin/python bench/bench_cli_help.py [--repeats R] [--json]``

Each command and action that has a parser of its own (``gcs.cli.command_paths()``, so a new
one is timed too) runs ``--help`` as a fresh process ``--repeats`` times, round-robin
with the others so that a burst of load on the machine touches all of them alike; one
untimed round first warms the file cache. The baseline, measured in the same run: the bare
interpreter (``python -c pass``) and ``helipad --help``. Reports the median and the maximum
wall time of each. Goal: every median <= 0.5 s.
"""

from __future__ import annotations

import argparse
import json
import platform
import shlex
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gcs.cli import command_paths

GOAL_S = 0.5


def helipad() -> list[str]:
    """The installed ``helipad`` script beside this interpreter, else ``python -m gcs.cli``."""
    script = Path(sys.executable).with_name("helipad")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "gcs.cli"]


def wall_s(argv: list[str]) -> float:
    t0 = time.perf_counter()
    done = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, check=False)
    elapsed = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"{shlex.join(argv)} failed: {done.stderr.decode()[-500:]}")
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=7, help="timed runs of each (default 7)")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args()
    base = helipad()
    runs: dict[str, list[str]] = {"python -c pass": [sys.executable, "-c", "pass"]}
    for words in command_paths():
        runs[shlex.join(["helipad", *words, "--help"])] = [*base, *words, "--help"]
    times: dict[str, list[float]] = {name: [] for name in runs}
    for round_ in range(args.repeats + 1):
        for name, argv in runs.items():
            elapsed = wall_s(argv)
            if round_:  # the first round only warms the caches
                times[name].append(elapsed)
    rows = {
        name: {"median_s": statistics.median(ts), "max_s": max(ts)} for name, ts in times.items()
    }
    if args.json:
        print(json.dumps({"repeats": args.repeats, "goal_s": GOAL_S, "runs": rows}, indent=1))
        return
    print(
        f"# {platform.python_version()} on {platform.machine()}, {args.repeats} runs each "
        f"(after one warm-up round), wall seconds; goal: median <= {GOAL_S} s"
    )
    width = max(len(name) for name in rows)
    print(f"{'command':<{width}}  {'median':>7}  {'max':>7}  goal")
    for name, row in rows.items():
        goal = "" if name == "python -c pass" else ("met" if row["median_s"] <= GOAL_S else "NO")
        print(f"{name:<{width}}  {row['median_s']:7.3f}  {row['max_s']:7.3f}  {goal}")
    helps = [row for name, row in rows.items() if name != "python -c pass"]
    print(
        f"slowest median {max(r['median_s'] for r in helps):.3f} s, slowest single run "
        f"{max(r['max_s'] for r in helps):.3f} s"
    )


if __name__ == "__main__":
    main()
