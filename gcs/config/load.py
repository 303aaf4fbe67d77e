"""Loading the effective configuration: defaults < TOML file < environment < flags.

    cfg = load_config(Path("helipad.toml"), os.environ, {"link.connect": "udpin:0.0.0.0:14550"})

- the file is TOML with one table per section (``[link]``, ``[video]``, …; see
  ``helipad config init``);
- environment variables ``HELIPAD_<SECTION>_<KEY>`` (upper case, e.g.
  ``HELIPAD_LINK_SETPOINT_RATE_HZ=50``) override the file; lists are comma-separated
  (``HELIPAD_PILOT_AXES=4,3,1,0``), booleans ``true/false/1/0/yes/no/on/off``, ``""``
  unsets an optional value. ``HELIPAD_CONFIG`` is reserved (the config file's path,
  read by the CLI); any other ``HELIPAD_*`` variable must name a known key;
- ``overrides`` (from command-line flags) map ``"section.key"`` to a value (a Python
  value of the field's type, or text parsed as for the environment); ``None`` means "flag
  not given" and is skipped.

Unknown sections or keys are errors with a "did you mean" hint; every error is a
:class:`ConfigError` whose message names the origin (file, variable or flag), the key,
the value and what to use instead.
"""

from __future__ import annotations

import dataclasses
import difflib
import tomllib
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any

from gcs.config.errors import ConfigError
from gcs.config.sections import SECTIONS, ServiceConfig

__all__ = ["ENV_PREFIX", "ResolvedConfig", "load_config", "resolve_config"]

ENV_PREFIX = "HELIPAD_"
RESERVED_ENV = frozenset({"HELIPAD_CONFIG"})
_TRUE = {"true", "1", "yes", "on"}
_FALSE = {"false", "0", "no", "off"}


@dataclass(frozen=True)
class ResolvedConfig:
    """The effective config and where each value came from.

    ``origins["link.connect"]`` is ``"default"``, ``"file PATH"``, ``"env NAME"`` or
    ``"flag"``."""

    config: ServiceConfig
    origins: Mapping[str, str]


def load_config(
    path: Path | None, env: Mapping[str, str], overrides: Mapping[str, object]
) -> ServiceConfig:
    """The effective :class:`ServiceConfig` (see the module docstring)."""
    return resolve_config(path, env, overrides).config


def resolve_config(
    path: Path | None,
    env: Mapping[str, str],
    overrides: Mapping[str, object],
    flags: Mapping[str, str] | None = None,
) -> ResolvedConfig:
    """Like :func:`load_config`, also telling where each value came from. ``flags`` names
    the command-line flag of an override (``{"marker.pad_size_m": "--pad-size"}``), so that
    an error about its value names the flag the user typed."""
    values: dict[str, dict[str, Any]] = {name: {} for name in SECTIONS}
    origins = {key: "default" for key in _all_keys()}
    if path is not None:
        _apply_file(path, values, origins)
    _apply_env(env, values, origins)
    _apply_overrides(overrides, values, origins, flags or {})
    return ResolvedConfig(_build(values, origins, flags or {}), origins)


def _all_keys() -> list[str]:
    return [f"{s}.{f.name}" for s, cls in SECTIONS.items() for f in dataclasses.fields(cls)]


def _hint(word: str, choices: list[str]) -> str:
    close = difflib.get_close_matches(word, choices, n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else f" (known: {', '.join(choices)})"


def _field_hint(section: str, key: str) -> Any:
    hints = typing.get_type_hints(SECTIONS[section])
    return hints[key]


def _check_key(section: str, key: str, where: str) -> None:
    if section not in SECTIONS:
        raise ConfigError(f"{where}: unknown section [{section}]{_hint(section, list(SECTIONS))}")
    names = [f.name for f in dataclasses.fields(SECTIONS[section])]
    if key not in names:
        raise ConfigError(f"{where}: unknown key {key!r} in [{section}]{_hint(key, names)}")


def _apply_file(path: Path, values: dict[str, dict[str, Any]], origins: dict[str, str]) -> None:
    path = path.expanduser()
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(
            f"config file {path} does not exist (write one: helipad config init)"
        ) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"config file {path} cannot be read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    for section, table in data.items():
        if section not in SECTIONS:
            raise ConfigError(
                f"{path}: unknown section [{section}]{_hint(section, list(SECTIONS))}"
            )
        if not isinstance(table, dict):
            raise ConfigError(
                f"{path}: {section} must be a table: write [{section}] above its keys"
            )
        for key, raw in table.items():
            _check_key(section, key, str(path))
            where = f"{path}: [{section}] {key}"
            value = _convert(raw, _field_hint(section, key), where, text=False)
            if isinstance(value, Path) and not value.expanduser().is_absolute():
                value = path.parent / value  # a file's paths are relative to its folder
            values[section][key] = value
            origins[f"{section}.{key}"] = f"file {path}"


def _apply_env(
    env: Mapping[str, str], values: dict[str, dict[str, Any]], origins: dict[str, str]
) -> None:
    for name in sorted(env):
        if not name.startswith(ENV_PREFIX) or name in RESERVED_ENV:
            continue
        section, _, key = name[len(ENV_PREFIX) :].lower().partition("_")
        where = f"environment variable {name}"
        _check_key(section, key, where)
        values[section][key] = _convert(env[name], _field_hint(section, key), where, text=True)
        origins[f"{section}.{key}"] = f"env {name}"


def _apply_overrides(
    overrides: Mapping[str, object],
    values: dict[str, dict[str, Any]],
    origins: dict[str, str],
    flags: Mapping[str, str],
) -> None:
    for dotted, raw in overrides.items():
        if raw is None:
            continue
        section, _, key = dotted.partition(".")
        where = flags.get(dotted) or f"flag for {dotted}"
        _check_key(section, key, where)
        hint = _field_hint(section, key)
        values[section][key] = _convert(raw, hint, where, text=isinstance(raw, str))
        origins[dotted] = "flag"


def _build(
    values: dict[str, dict[str, Any]], origins: Mapping[str, str], flags: Mapping[str, str]
) -> ServiceConfig:
    sections: dict[str, Any] = {}
    try:
        for name, cls in SECTIONS.items():
            sections[name] = cls(**values[name])
        return ServiceConfig(**sections)
    except ConfigError as exc:
        origin = origins.get(exc.key or "", "default")
        if origin == "default":
            raise
        where = flags.get(exc.key or "") if origin == "flag" else None
        raise ConfigError(f"{where or _origin_text(origin)}: {exc}", exc.key) from None


def _origin_text(origin: str) -> str:
    kind, _, detail = origin.partition(" ")
    return {"file": f"{detail}", "env": f"environment variable {detail}", "flag": "flag"}.get(
        kind, origin
    )


def _convert(raw: object, hint: Any, where: str, *, text: bool) -> Any:
    """``raw`` (TOML value, or text from the environment/a flag) as a value of ``hint``."""
    optional = False
    args = typing.get_args(hint)
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        inner = [a for a in args if a is not type(None)]
        optional, hint = True, inner[0]
    if optional and raw == "":
        return None
    if hint is bool:
        return _to_bool(raw, where, text)
    if hint is int or hint is float:
        return _to_number(raw, hint, where, text)
    if typing.get_origin(hint) is tuple:
        return _to_tuple(raw, typing.get_args(hint)[0], where, text)
    if hint is Path:
        if not isinstance(raw, str | Path):
            raise ConfigError(f"{where}: must be a path (text), got {raw!r}")
        if not str(raw).strip():  # Path("") would be the current folder
            raise ConfigError(f"{where}: empty: give a path")
        return Path(raw)
    if isinstance(hint, type) and issubclass(hint, Enum):
        allowed = [m.value for m in hint]
        if raw not in allowed:
            raise ConfigError(f"{where} = {raw!r}: use one of {', '.join(allowed)}")
        return hint(raw)
    if not isinstance(raw, str):
        raise ConfigError(f"{where}: must be text, got {raw!r}")
    return raw


def _to_bool(raw: object, where: str, text: bool) -> bool:
    if isinstance(raw, bool):
        return raw
    if text and isinstance(raw, str) and raw.strip().lower() in _TRUE | _FALSE:
        return raw.strip().lower() in _TRUE
    raise ConfigError(f"{where} = {raw!r}: must be true or false")


def _to_number(raw: object, kind: type, where: str, text: bool) -> int | float:
    if text and isinstance(raw, str):
        try:
            raw = int(raw) if kind is int else float(raw)
        except ValueError:
            raise ConfigError(
                f"{where} = {raw!r}: must be {'an integer' if kind is int else 'a number'}"
            ) from None
    if isinstance(raw, bool) or not isinstance(raw, int | float):
        raise ConfigError(
            f"{where} = {raw!r}: must be {'an integer' if kind is int else 'a number'}"
        )
    if kind is int:
        if isinstance(raw, float) and not raw.is_integer():
            raise ConfigError(f"{where} = {raw!r}: must be an integer")
        return int(raw)
    return float(raw)


def _to_tuple(raw: object, item: Any, where: str, text: bool) -> tuple[Any, ...]:
    if text and isinstance(raw, str):
        parts: list[object] = [p.strip() for p in raw.split(",") if p.strip()]
    elif isinstance(raw, list | tuple):
        parts, text = list(raw), False
    else:
        raise ConfigError(f"{where} = {raw!r}: must be a list, e.g. [1, 2, 3]")
    if item is bool:
        return tuple(_to_bool(p, where, text) for p in parts)
    return tuple(_to_number(p, item, where, text) for p in parts)
