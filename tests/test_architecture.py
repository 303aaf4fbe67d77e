"""The package rules of docs/architecture.md, checked on the source and in a fresh interpreter:
who may import what, and that the deployed daemon loads no simulator."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
STDLIB = set(sys.stdlib_module_names) | {"__future__"}

# unit -> what it may import besides itself and the standard library. A unit is a top-level
# package, or a sub-package (or top-level module) of gcs. Third-party names are the import
# names. The table is the one in docs/architecture.md.
_DAEMON_SIDE = {"control", "vision", "numpy", "gcs.config", "gcs.errors"}
ALLOWED: dict[str, set[str]] = {
    "control": {"numpy"},
    "vision": {"numpy", "cv2"},
    "gcs.mavlink": {"pymavlink"},
    "gcs.perception": {"control", "vision", "numpy"},
    "gcs.errors": set(),
    "gcs.retry": set(),
    "gcs.supervisor": set(),
    "gcs.urls": set(),
    "gcs.process": set(),
    "gcs.output": {"gcs.errors"},
    "gcs.config": {"control", "gcs.urls"},
    "gcs.flightlog": {"control"},
    "gcs.video": {"control", "gcs.retry", "gcs.urls", "numpy", "cv2"},
    "gcs.pilot": {"control", "pygame"},
    "gcs.mqtt": {"control", "gcs.retry", "gcs.urls", "aiomqtt"},
    "gcs.vehicle": {"control", "gcs.mavlink", "gcs.retry", "gcs.urls", "mavsdk", "pymavlink"},
    "gcs.plots": {"gcs.flightlog", "numpy", "matplotlib"},
    "gcs.web": {
        "control",
        "vision",
        "numpy",
        "cv2",
        "gcs.mqtt",
        "gcs.retry",
        "gcs.urls",
        "aiohttp",
        "pymavlink",
    },
    "gcs.daemon": _DAEMON_SIDE
    | {
        "gcs.flightlog",
        "gcs.mqtt",
        "gcs.perception",
        "gcs.pilot",
        "gcs.supervisor",
        "gcs.urls",
        "gcs.vehicle",
        "gcs.video",
        "gcs.web",
        "pymavlink",
    },
    "gcs.simflight": {
        "control",
        "numpy",
        "sim",
        "gcs.config",
        "gcs.daemon",
        "gcs.errors",
        "gcs.firmware",
        "gcs.process",
        "gcs.supervisor",
        "gcs.vehicle",
        "pymavlink",
    },
    "gcs.firmware": {"gcs.mavlink", "gcs.process", "gcs.vehicle"},
    "sim": {
        "control",
        "vision",
        "gcs.mavlink",
        "gcs.perception",
        "numpy",
        "cv2",
        "numba",
        "gymnasium",
        "scipy",
        "threadpoolctl",
    },
    # the shells: the commands compose everything
    "gcs.commands": {"*"},
    "gcs.cli": {"gcs.commands", "gcs.errors"},
}


def _unit(path: Path) -> str:
    parts = path.relative_to(ROOT).parts
    if parts[0] != "gcs":
        return parts[0]
    return "gcs." + (parts[1] if len(parts) > 2 else Path(parts[1]).stem)


def _imported(module: str) -> str:
    """The unit (or third-party import name) an import of ``module`` reaches."""
    parts = module.split(".")
    return ".".join(parts[:2]) if parts[0] == "gcs" and len(parts) > 1 else parts[0]


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {_imported(alias.name) for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(_imported(node.module))
    return {m for m in found if m.split(".")[0] not in STDLIB}


def _sources() -> list[Path]:
    return sorted(
        p for pkg in ("control", "vision", "sim", "gcs") for p in (ROOT / pkg).rglob("*.py")
    )


def test_every_unit_is_in_the_table() -> None:
    units = {_unit(p) for p in _sources()} - {"gcs.__init__"}
    assert units <= set(ALLOWED), f"add {sorted(units - set(ALLOWED))} to the rules"


@pytest.mark.parametrize("path", _sources(), ids=lambda p: str(p.relative_to(ROOT)))
def test_each_file_imports_only_what_its_package_may(path: Path) -> None:
    unit = _unit(path)
    allowed = ALLOWED.get(unit, set())
    if "*" in allowed:
        return
    extra = _imports(path) - allowed - {unit}
    assert not extra, f"{path.relative_to(ROOT)} ({unit}) imports {sorted(extra)}"


def test_the_table_is_the_one_the_docs_show() -> None:
    doc = (ROOT / "docs" / "architecture.md").read_text()
    for unit, allowed in ALLOWED.items():
        row = re.search(rf"^\| `{re.escape(unit)}` \|.*$", doc, re.MULTILINE)
        assert row, f"docs/architecture.md has no row for {unit}"
        for name in allowed - {"*"}:
            assert f"`{name}`" in row.group(0), f"the {unit} row omits {name}"


@pytest.mark.parametrize("module", ["gcs.daemon.service", "gcs.commands.run"])
def test_the_deployed_daemon_loads_no_simulator(module: str) -> None:
    code = (
        f"import sys, {module}\n"
        "bad = sorted(m for m in sys.modules if m == 'sim' or m.startswith('sim.'))\n"
        "print(' '.join(bad))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True
    ).stdout.strip()
    assert out == "", f"importing {module} loads {out}"


def test_no_source_or_doc_cites_a_file_the_repository_does_not_hold() -> None:
    pattern = re.compile(r"(ALGORITHMS|ARCHITECTURE|MAVLINK|STYLE)\.md|\bissue \d+\b")
    texts = [*_sources(), *(ROOT / "docs").rglob("*.md"), ROOT / "README.md"]
    texts += sorted((ROOT / "tests").rglob("*.py")) + sorted((ROOT / "bench").rglob("*.py"))
    found = [
        f"{p.relative_to(ROOT)}:{i}"
        for p in texts
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if pattern.search(line)
    ]
    assert not found, f"cite what the reader can open instead: {found[:10]}"
