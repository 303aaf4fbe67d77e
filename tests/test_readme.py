"""The README's examples run as they are."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_python_blocks_run() -> None:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "the README should show how to use the package"
    for block in blocks:
        proc = subprocess.run([sys.executable, "-W", "error::UserWarning", "-c", block],
                              capture_output=True, text=True, timeout=120)  # fmt: skip
        assert proc.returncode == 0, proc.stderr


def _tables(text: str) -> list[list[str]]:
    """Runs of consecutive lines that start with a pipe, outside code blocks."""
    tables: list[list[str]] = []
    run: list[str] = []
    fenced = False
    for line in [*text.splitlines(), ""]:
        if line.startswith("```"):
            fenced = not fenced
        if line.startswith("|") and not fenced:
            run.append(line)
        elif run:
            tables.append(run)
            run = []
    return tables


def test_every_table_has_its_header() -> None:
    """A pipe row without a header and separator above renders as raw text (a blank line
    inside a table breaks it in two)."""
    for table in _tables(README.read_text()):
        assert len(table) >= 2 and re.fullmatch(r"\|(\s*:?-+:?\s*\|)+", table[1]), table[:2]
        columns = table[0].count("|")
        assert all(row.replace("\\|", "").count("|") == columns for row in table), table[0]
