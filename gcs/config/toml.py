"""Writing a :class:`ServiceConfig` as TOML (``tomllib`` only reads).

``to_toml(cfg)`` writes every section and key with its help text as a comment; it loads
back to an equal config. With ``origins`` each value also says where it came from.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from enum import Enum
from pathlib import Path

from gcs.config.sections import SECTIONS, ServiceConfig

__all__ = ["default_toml", "format_value", "to_toml"]

_HEADER = """\
# helipad-gcs daemon configuration (helipad run --config FILE).
# Every key is optional; a missing key keeps its default. Environment variables
# HELIPAD_<SECTION>_<KEY> override this file, command-line flags override both.
# Optional values (a path, a URL) are unset with "".
"""


def format_value(value: object) -> str:
    """One value as a TOML literal."""
    if value is None:
        return '""'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, Enum):
        return json.dumps(str(value.value), ensure_ascii=False)
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, Path):
        return json.dumps(_tildify(value), ensure_ascii=False)
    if isinstance(value, tuple | list):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    return json.dumps(str(value), ensure_ascii=False)


def _tildify(path: Path) -> str:
    home = Path.home()
    try:
        return "~/" + str(path.relative_to(home)) if path != home else "~"
    except ValueError:
        return str(path)


def to_toml(
    cfg: ServiceConfig, origins: Mapping[str, str] | None = None, *, comments: bool = True
) -> str:
    """``cfg`` as TOML text; see the module docstring."""
    lines = [_HEADER] if comments else []
    for name, cls in SECTIONS.items():
        section = getattr(cfg, name)
        lines.append(f"[{name}]")
        if comments and cls.__doc__:
            lines.insert(len(lines) - 1, f"# {cls.__doc__.strip().splitlines()[0]}")
        for f in dataclasses.fields(section):
            if comments and f.metadata.get("help"):
                lines.append(f"# {f.metadata['help']}")
            line = f"{f.name} = {format_value(getattr(section, f.name))}"
            if origins is not None:
                line += f"  # from {origins.get(f'{name}.{f.name}', 'default')}"
            lines.append(line)
        lines.append("")
    return "\n".join(lines)


def default_toml() -> str:
    """The commented default configuration (what ``helipad config init`` writes)."""
    return to_toml(ServiceConfig())
