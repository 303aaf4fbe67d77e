"""vision is pure: it imports numpy and OpenCV (and itself), never control, sim or gcs."""

from __future__ import annotations

import ast
from pathlib import Path

VISION = Path(__file__).resolve().parents[2] / "vision"
FORBIDDEN = {"control", "sim", "gcs", "asyncio", "socket", "time", "random", "threading"}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def test_vision_imports_nothing_it_must_not() -> None:
    modules = sorted(VISION.glob("*.py"))
    assert len(modules) >= 8
    for module in modules:
        bad = _imports(module) & FORBIDDEN
        assert not bad, f"{module.name} imports {sorted(bad)}"


def test_every_vision_module_declares_its_public_names() -> None:
    for module in sorted(VISION.glob("*.py")):
        if module.name == "__init__.py":
            continue
        tree = ast.parse(module.read_text())
        assert any(
            isinstance(node, ast.Assign)
            and any(getattr(t, "id", "") == "__all__" for t in node.targets)
            for node in tree.body
        ), f"{module.name} has no __all__"
