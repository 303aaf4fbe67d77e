"""Where flight logs go, and that a failed command leaves nothing behind: the real CLI in
a subprocess, with its own HOME (the default ``[logging] root`` is under it) and its own
working folder (no command may write there unasked)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.gcs.flight_script import write_flight as _write_flight

REPO = Path(__file__).resolve().parents[2]


def _helipad(tmp: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("HELIPAD_")}
    env.update(HOME=str(tmp / "home"), PYTHONPATH=str(REPO), XDG_DATA_HOME="")
    work = tmp / "work"
    work.mkdir(exist_ok=True)
    return subprocess.run(
        [sys.executable, "-m", "gcs.cli", *args], capture_output=True, text=True, timeout=120,
        env=env, cwd=work,
    )  # fmt: skip


def _error(done: subprocess.CompletedProcess[str], prog: str) -> str:
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith(f"{prog}: error: "), lines[0]
    return lines[0].removeprefix(f"{prog}: error: ")


def _left(tmp: Path) -> list[str]:
    """Whatever the command created in its working folder or its HOME."""
    return sorted(
        str(p.relative_to(tmp)) for base in (tmp / "work", tmp / "home") for p in base.rglob("*")
    )


@pytest.mark.quick
def test_a_missing_policy_stops_fly_before_anything_starts_or_is_written(tmp_path: Path) -> None:
    gone = tmp_path / "gone.policy"
    line = _error(_helipad(tmp_path, "fly", "--policy", str(gone)), "helipad fly")
    assert line == f"policy {gone}: no such policy file; train one or fix the path"
    assert _left(tmp_path) == []


@pytest.mark.quick
def test_run_with_a_missing_policy_names_it_once_and_writes_nothing(tmp_path: Path) -> None:
    gone = tmp_path / "gone.policy"
    line = _error(_helipad(tmp_path, "run", "--policy", str(gone)), "helipad run")
    assert line.count(str(gone)) == 1, line
    assert _left(tmp_path) == []


def test_a_sitl_that_does_not_start_leaves_no_flight_folder(tmp_path: Path) -> None:
    done = _helipad(tmp_path, "fly", "--sitl-arg=--no-such-flag")
    line = _error(done, "helipad fly")
    assert "the SITL did not start" in line and "--no-such-flag" in line
    assert _left(tmp_path) == []


@pytest.mark.quick
def test_an_unusable_log_folder_is_named_with_its_flag(tmp_path: Path) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder\n")
    line = _error(_helipad(tmp_path, "fly", "--log-dir", str(blocker)), "helipad fly")
    assert line == (
        f"flight log folder {blocker} exists and is not a folder; pass another --log-dir"
    )
    assert _error(_helipad(tmp_path, "fly", "--log-dir", ""), "helipad fly") == (
        "--log-dir: empty: give a path"
    )


@pytest.mark.quick
def test_report_without_a_folder_reports_the_newest_flight_under_the_log_root(
    tmp_path: Path,
) -> None:
    root = tmp_path / "home/.local/share/helipad/flights"
    assert _error(_helipad(tmp_path, "report"), "helipad report") == (
        f"no flight logs under {root}; fly one (helipad fly) or give a FLIGHT_DIR"
    )
    older = _write_flight(root)
    newer = older.with_name("29991231T235959Z-zzzzzz")  # names sort by their start time
    older.rename(newer)
    _write_flight(root)
    done = _helipad(tmp_path, "report")
    assert done.returncode == 0, done.stderr
    assert f"report           {newer / 'report'}" in done.stdout
    assert (newer / "report/report.json").is_file()


@pytest.mark.quick
def test_unknown_flags_are_refused_by_the_command_they_were_given_to(tmp_path: Path) -> None:
    assert _error(_helipad(tmp_path, "run", "--bogus", "x"), "helipad run") == (
        "unrecognized arguments: --bogus x"
    )
    assert _error(_helipad(tmp_path, "gridworld", "solve", "--nope"), "helipad gridworld solve")


@pytest.mark.quick
def test_a_bad_marker_flag_is_named_as_typed(tmp_path: Path) -> None:
    line = _error(_helipad(tmp_path, "run", "--check", "--wall-height", "-1"), "helipad run")
    assert line.startswith("--wall-height: [marker] wall_height_m = -1.0 is out of range")
