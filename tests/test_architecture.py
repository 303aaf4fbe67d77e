"""The package rule of ARCHITECTURE.md, checked on the source: who may import what."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
STDLIB = set(sys.stdlib_module_names) | {"__future__"}
ALLOWED = {
    "control": {"control", "numpy"},
    "vision": {"vision", "numpy", "cv2"},
}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
    return found - STDLIB


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_pure_packages_import_only_what_they_may(package: str) -> None:
    files = sorted((ROOT / package).rglob("*.py"))
    assert files
    for path in files:
        extra = _imports(path) - ALLOWED[package]
        assert not extra, f"{path.relative_to(ROOT)} imports {sorted(extra)}"


def test_sim_never_imports_the_shells() -> None:
    for path in sorted((ROOT / "sim").rglob("*.py")):
        assert "gcs" not in _imports(path), f"{path.relative_to(ROOT)} imports gcs"
