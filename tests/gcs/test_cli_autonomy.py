"""``helipad train`` through a real subprocess (until gcs/cli.py registers it, through a
one-line entry that builds the same one-line-error parser)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from control.drone_policy import DronePolicy

ENTRY = (
    "import sys; from gcs.cli import _Parser; from gcs.commands import autonomy_train;"
    "from gcs.errors import UsageError;"
    "p = _Parser(prog='helipad'); s = p.add_subparsers(dest='command', parser_class=_Parser);"
    "autonomy_train.register(s); a = p.parse_args(sys.argv[1:]);"
    "\ntry: sys.exit(a.handler(a))"
    "\nexcept UsageError as e: print(f'helipad: error: {e}', file=sys.stderr); sys.exit(2)"
)


def _helipad(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", ENTRY, *args],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )


def test_train_writes_a_policy_that_records_its_training_and_a_curve(tmp_path: Path) -> None:
    out = tmp_path / "tiny.policy"
    run = _helipad(
        "train",
        "--episodes",
        "4",
        "--grid",
        "10",
        "--actions",
        "8",
        "--seed",
        "3",
        "--out",
        str(out),
        "--json",
    )
    assert run.returncode == 0, run.stderr
    record = json.loads(run.stdout)
    assert record["episodes"] == 4 and record["grid"] == 10 and record["actions"] == 8
    policy, meta = DronePolicy.load(out, grid=10, actions=8)
    assert meta["training"]["seed"] == 3 and meta["training"]["episodes"] == 4
    assert policy.w.shape == (101, 8)
    assert Path(record["plot"]).stat().st_size > 1000


def test_bad_input_is_one_line_and_exit_2(tmp_path: Path) -> None:
    for args in (
        ["train", "--out", str(tmp_path / "missing" / "p.policy")],
        ["train", "--episodes", "0"],
        ["train", "--grid", "7"],
    ):
        run = _helipad(*args)
        assert run.returncode == 2, (args, run.stderr)
        assert len(run.stderr.strip().splitlines()) == 1 and "error" in run.stderr
