"""The fault campaign: the bundled SITL flown by the daemon through every case of
``gcs.simflight.campaign.CASES`` (link loss, delay, duplication, reordering, blackouts of
0.5-10 s, camera stalls and cuts, a SITL at half speed, an autopilot restart), several seeds,
both personalities; one table per personality in ``docs/reliability.md``.

    .venv/bin/python bench/fault_campaign.py [--seeds 5] [--workers 2] [--speed 2]
        [--cases blackout-1.5,loss-20] [--personalities px4,ardupilot]
        [--out campaign.json] [--doc docs/reliability.md]

Each flight is its own SITL process and daemon (in a worker process); the outcome comes from
the SITL's ground truth (see ``gcs.simflight.campaign``). ``--out`` keeps every flight's
result as JSON lines, so an interrupted campaign can be written up from what it flew
(``--from campaign.json``).
"""

from __future__ import annotations

import argparse
import asyncio
import datetime as dt
import json
import multiprocessing as mp
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from gcs.process import die_with_parent  # noqa: E402
from gcs.simflight.campaign import CASES  # noqa: E402

_OUTCOMES = ("pad", "failsafe", "elsewhere", "none", "restart")


def _one(case: str, personality: str, seed: int, speed: float, keep: Path | None) -> dict[str, Any]:
    from gcs.simflight.campaign import fly_case

    with tempfile.TemporaryDirectory(prefix=f"campaign-{case}-") as work:
        result = asyncio.run(fly_case(case, personality, seed, Path(work), speed=speed))
        if keep is not None and result.outcome != "pad":  # its logs, to find out why
            shutil.copytree(work, keep / f"{case}-{personality}-{seed}", dirs_exist_ok=True)
    return result.as_dict()


def _table(rows: list[dict[str, Any]], personality: str) -> list[str]:
    by_case: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        if r["personality"] == personality:
            by_case[r["case"]].append(r)
    lines = [
        f"### {personality}",
        "",
        "| case | what | flights | on the pad | autopilot failsafe landing | elsewhere / none "
        "| restart reported | touchdown median (m) | fights | link_lost (median) "
        "| autopilot failsafes | crashes | logs readable |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for case in CASES:
        got = by_case.get(case.name)
        if not got:
            continue
        n = len(got)
        count = {o: sum(r["outcome"] == o for r in got) for o in _OUTCOMES}
        errors = [r["touchdown_error_m"] for r in got if r["touchdown_error_m"] is not None]
        median = f"{statistics.median(errors):.3f}" if errors else "-"
        failsafes = sorted({  # the autopilot's own failsafe events, from its ground truth
            f.removeprefix("failsafe: ") for r in got for f in r["autopilot_failsafes"]
            if f.startswith("failsafe:")
        })  # fmt: skip
        lines.append(
            f"| {case.name} | {case.what} | {n} | {count['pad']} | {count['failsafe']} "
            f"| {count['elsewhere'] + count['none']} | {count['restart']} | {median} "
            f"| {sum(r['fights'] + r['resumed'] for r in got)} "
            f"| {statistics.median(r['link_lost'] for r in got):g} "
            f"| {'; '.join(failsafes) or '-'} | {sum(1 for r in got if r['crashed'])} "
            f"| {sum(1 for r in got if r['readable'])}/{n} |"
        )
    return lines


def _commit() -> str:
    done = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO,
                          capture_output=True, text=True, check=False)  # fmt: skip
    return done.stdout.strip() or "unknown"


def write_doc(rows: list[dict[str, Any]], doc: Path, command: str, wall_s: float) -> None:
    personalities = sorted({r["personality"] for r in rows})
    seeds = sorted({r["seed"] for r in rows})
    head = [
        "# Reliability: the fault campaign",
        "",
        "The bundled SITL flown by the daemon with faults on the wire between them "
        "(`sim.faults`: a MAVLink relay and an MJPEG proxy; neither side is changed). Each "
        "fault is played once per flight, at a seeded moment 3-15 simulated seconds after "
        "the daemon first has the vehicle under velocity control; link loss, delay, "
        "duplication and reordering last the whole flight. The outcome is the SITL's ground "
        "truth: **on the pad** (touched down on the box), **autopilot failsafe landing** (the "
        "autopilot's own failsafe landed it off the box), elsewhere or not at all, or an "
        "autopilot restart reported as such (never as a landing).",
        "",
        "**fights**: mode commands the daemon sent while the autopilot was in a LAND or RTL "
        "it had not been asked for, or in the hold after its own failsafe message (read from "
        "the `.tlog`), plus the supervisor leaving a failsafe or a foreign mode without a "
        "person's resume. **link_lost**: the daemon's link-loss events per flight. Crashes: "
        "a traceback from the daemon. Logs readable: every line of `decisions.jsonl` and "
        "`events.jsonl` parses.",
        "",
        f"Measured {dt.date.today().isoformat()} at commit `{_commit()}`, seeds "
        f"{seeds[0]}-{seeds[-1]} ({len(rows)} flights, {wall_s / 60:.0f} min wall):",
        "",
        "```",
        command,
        "```",
        "",
    ]
    body: list[str] = []
    for personality in personalities:
        body += [*_table(rows, personality), ""]
    kept = ""  # the hand-written reading of the table (its "## " sections) stays
    if doc.exists():
        text = doc.read_text()
        at = text.find("\n## ")
        kept = text[at + 1 :] if at >= 0 else ""
    doc.write_text("\n".join(head + body) + kept)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--first-seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--speed", type=float, default=2.0, help="the daemon's clock scale")
    p.add_argument("--cases", default="", help="comma-separated case names (default: all)")
    p.add_argument("--personalities", default="px4,ardupilot")
    p.add_argument("--out", type=Path, default=Path("campaign.jsonl"))
    p.add_argument("--from", dest="from_", type=Path, default=None,
                   help="write the doc from a results file instead of flying")  # fmt: skip
    p.add_argument("--doc", type=Path, default=REPO / "docs" / "reliability.md")
    p.add_argument("--command", default="", help="with --from: the command that flew it")
    p.add_argument("--wall-s", type=float, default=0.0, help="with --from: its wall time")
    p.add_argument("--keep", type=Path, default=None,
                   help="copy the logs of each flight not on the pad here")  # fmt: skip
    args = p.parse_args()
    names = [c.name for c in CASES]
    chosen = [c for c in args.cases.split(",") if c] or names
    unknown = sorted(set(chosen) - set(names))
    if unknown:
        print(f"unknown case(s) {', '.join(unknown)}; known: {', '.join(names)}", file=sys.stderr)
        return 2
    command = "python bench/fault_campaign.py " + " ".join(sys.argv[1:])
    started = time.monotonic()
    if args.from_ is not None:
        flown = [json.loads(line) for line in args.from_.read_text().splitlines() if line]
        write_doc(flown, args.doc, args.command or command, args.wall_s)
        return 0
    jobs = [(case, personality, seed)
            for seed in range(args.first_seed, args.first_seed + args.seeds)
            for personality in args.personalities.split(",")
            for case in chosen]  # fmt: skip
    rows: list[dict[str, Any]] = []
    ctx = mp.get_context("spawn")
    if args.keep is not None:
        args.keep.mkdir(parents=True, exist_ok=True)
    pool = ProcessPoolExecutor(args.workers, mp_context=ctx, initializer=die_with_parent)
    with pool, args.out.open("a") as out:
        futures = {pool.submit(_one, c, p_, s, args.speed, args.keep): (c, p_, s)
                   for c, p_, s in jobs}  # fmt: skip
        for i, future in enumerate(as_completed(futures), 1):
            c, p_, s = futures[future]
            try:
                row = future.result()
            except Exception as err:  # a worker died: the flight counts as a crash
                row = {"case": c, "personality": p_, "seed": s, "outcome": "none",
                       "touchdown_error_m": None, "fights": 0, "resumed": 0,
                       "readable": False, "crashed": f"{type(err).__name__}: {err}",
                       "link_lost": 0, "autopilot_failsafes": []}  # fmt: skip
            rows.append(row)
            out.write(json.dumps(row) + "\n")
            out.flush()
            took = row.get("wall_s", 0)
            print(f"[{i}/{len(jobs)}] {c} {p_} seed {s}: {row['outcome']} "
                  f"{row['touchdown_error_m']} m, fights {row['fights']}, "
                  f"link_lost {row['link_lost']}, {took} s", flush=True)  # fmt: skip
    write_doc(rows, args.doc, command, time.monotonic() - started)
    print(f"wrote {args.doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
