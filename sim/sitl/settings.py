"""The SITL's settings: the keys of :mod:`sim.sitl.keys`, from the command line and TOML.

Every key is a config-file key and, with dashes, a flag: ``wind_north = 1.5`` in the file
is ``--wind-north 1.5`` on the command line. :func:`load_settings` reads and checks a file
(an unknown key or a value of the wrong type is an error naming the file, the key and the
fix); :func:`sitl_config` turns settings into a :class:`~sim.sitl.config.SitlConfig`.
Settings are plain ``dict[str, value]``; the command line's replace the file's key by key
(a repeatable flag such as ``--mavlink`` replaces the whole list).

Cross-wind lanes are a list: ``[[lane]]`` tables in the file, ``--lane KEY=VALUE,…`` on the
command line, with the keys of :data:`LANE_KEYS`.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from sim.sitl.config import SitlConfig, SitlConfigError
from sim.sitl.keys import KEYS, Key, Kind, describe_keys
from sim.vehicle import CrossWindLane, VehicleModelConfigError

__all__ = [
    "KEYS",
    "LANE_KEYS",
    "Key",
    "describe_keys",
    "load_settings",
    "parse_lane",
    "parse_range",
    "sitl_config",
]

_BY_NAME = {key.name: key for key in KEYS}

LANE_KEYS: dict[str, tuple[str, str]] = {  # key -> (CrossWindLane field, kind)
    "north_min": ("north_min_m", "float"),
    "north_max": ("north_max_m", "float"),
    "east_min": ("east_min_m", "float"),
    "east_max": ("east_max_m", "float"),
    "push_north": ("push_north_m_s", "float"),
    "push_east": ("push_east_m_s", "float"),
    "on": ("on_probability", "float"),
    "mean_on": ("mean_on_s", "float"),
    "random_sign": ("random_sign", "bool"),
}


# -- values -------------------------------------------------------------------------------


def _number(value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SitlConfigError(f"{where} must be a number, got {value!r}")
    return float(value)


def _lane_value(kind: str, text: object, where: str) -> float | bool:
    if kind == "bool":
        if isinstance(text, bool):
            return text
        if isinstance(text, str) and text.lower() in ("true", "false"):
            return text.lower() == "true"
        raise SitlConfigError(f"{where} must be true or false, got {text!r}")
    if isinstance(text, str):
        try:
            return float(text)
        except ValueError:
            raise SitlConfigError(f"{where} must be a number, got {text!r}") from None
    return _number(text, where)


def _lane(table: Mapping[str, object], where: str) -> CrossWindLane:
    fields: dict[str, Any] = {}
    for name, value in table.items():
        if name not in LANE_KEYS:
            raise SitlConfigError(
                f"{where}: unknown lane key {name!r} (known: {', '.join(LANE_KEYS)})"
            )
        target, kind = LANE_KEYS[name]
        fields[target] = _lane_value(kind, value, f"{where}: {name}")
    try:
        return CrossWindLane(**fields)
    except VehicleModelConfigError as exc:
        message = str(exc)
        for short, (target, _) in LANE_KEYS.items():
            message = message.replace(target, short)
        raise SitlConfigError(f"{where}: {message}") from None


def parse_lane(text: str) -> CrossWindLane:
    """A lane from ``KEY=VALUE,…`` (``--lane``), e.g. ``north_min=-1,north_max=1,push_east=2``."""
    table: dict[str, str] = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        name, sep, value = item.partition("=")
        if not sep:
            raise SitlConfigError(f"--lane: {item!r} is not KEY=VALUE (e.g. push_east=1.5)")
        table[name.strip()] = value.strip()
    return _lane(table, "--lane")


def parse_param(text: str) -> tuple[str, float]:
    """``NAME=VALUE`` (``--param``): a parameter the autopilot boots with."""
    name, sep, value = text.partition("=")
    try:
        if not sep or not name.strip():
            raise ValueError
        number = float(value)
    except ValueError:
        raise SitlConfigError(f"--param must be NAME=VALUE, got {text!r}") from None
    if not math.isfinite(number):
        raise SitlConfigError(f"--param {name}: the value must be finite, got {value!r}")
    return name.strip().upper(), number


def parse_range(text: str) -> tuple[float, float]:
    """``LOW,HIGH`` seconds (``--late-delay``)."""
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        lo, hi = float(parts[0]), float(parts[1])
    except ValueError:
        raise SitlConfigError(f"--late-delay must be LOW,HIGH in seconds, got {text!r}") from None
    return lo, hi


def _from_toml(key: Key, value: object, where: str, base: Path) -> object:
    """A file value checked against its key's kind (``where`` names file and key)."""
    checks: dict[Kind, Callable[[], object]] = {
        "str": lambda: _text(key, value, where),
        "int": lambda: _integer(value, where),
        "float": lambda: _number(value, where),
        "bool": lambda: _boolean(value, where),
        "urls": lambda: _urls(value, where),
        "lanes": lambda: _lanes(value, where),
        "range": lambda: _range(value, where),
        "path": lambda: base / _text(key, value, where),
        "params": lambda: _params(value, where),
    }
    return checks[key.kind]()


def _text(key: Key, value: object, where: str) -> str:
    if not isinstance(value, str):
        raise SitlConfigError(f"{where} must be a string, got {value!r}")
    if key.choices and value not in key.choices:
        raise SitlConfigError(f"{where} must be one of {', '.join(key.choices)}, got {value!r}")
    return value


def _integer(value: object, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise SitlConfigError(f"{where} must be a whole number, got {value!r}")
    return value


def _boolean(value: object, where: str) -> bool:
    if not isinstance(value, bool):
        raise SitlConfigError(f"{where} must be true or false, got {value!r}")
    return value


def _urls(value: object, where: str) -> list[str]:
    items = [value] if isinstance(value, str) else value
    if not (isinstance(items, list) and items and all(isinstance(u, str) for u in items)):
        raise SitlConfigError(f'{where} must be a list of URLs, e.g. ["udpin:0.0.0.0:14540"]')
    return list(items)


def _lanes(value: object, where: str) -> list[CrossWindLane]:
    if not isinstance(value, list):
        raise SitlConfigError(f"{where} must be [[lane]] tables, got {value!r}")
    lanes = []
    for i, item in enumerate(value):
        if isinstance(item, str):
            lanes.append(parse_lane(item))
        elif isinstance(item, dict):
            lanes.append(_lane(item, f"{where}[{i}]"))
        else:
            raise SitlConfigError(f"{where}[{i}] must be a table of lane keys, got {item!r}")
    return lanes


def _params(value: object, where: str) -> list[tuple[str, float]]:
    if not (isinstance(value, list) and all(isinstance(v, str) for v in value)):
        raise SitlConfigError(f'{where} must be a list of "NAME=VALUE" strings, got {value!r}')
    return [parse_param(v) for v in value]


def _range(value: object, where: str) -> tuple[float, float]:
    if not (isinstance(value, list) and len(value) == 2):
        raise SitlConfigError(f"{where} must be [LOW, HIGH] seconds, got {value!r}")
    return _number(value[0], where), _number(value[1], where)


# -- files and configs --------------------------------------------------------------------


def load_settings(path: Path) -> dict[str, object]:
    """The checked settings of a TOML file; relative paths in it are relative to its folder."""
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SitlConfigError(f"config file {path} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SitlConfigError(f"config file {path} cannot be read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise SitlConfigError(f"config file {path} is not valid TOML: {exc}") from None
    settings: dict[str, object] = {}
    for name, value in raw.items():
        key = _BY_NAME.get(name)
        if key is None:
            raise SitlConfigError(
                f"{path}: unknown key {name!r}; known keys: {', '.join(_BY_NAME)} "
                "(see helipad sitl --help)"
            )
        settings[name] = _from_toml(key, value, f"{path}: {name}", path.parent)
    return settings


def _wind(speed: object, from_deg: object) -> dict[str, float]:
    """``wind`` (m/s) from ``wind_from`` (degrees, the way wind is reported) as the steady
    north and east components of the air's motion."""
    speed_m_s = _number(speed, "--wind")
    bearing = _number(from_deg, "--wind-from")
    if not (math.isfinite(speed_m_s) and speed_m_s >= 0):
        raise SitlConfigError(f"--wind must be a speed >= 0 m/s, got {speed_m_s}")
    if not math.isfinite(bearing):
        raise SitlConfigError(f"--wind-from must be a finite number of degrees, got {bearing}")
    towards = math.radians(bearing) + math.pi
    return {
        "wind_north_m_s": speed_m_s * math.cos(towards),
        "wind_east_m_s": speed_m_s * math.sin(towards),
    }


def sitl_config(settings: Mapping[str, object]) -> SitlConfig:
    """A :class:`SitlConfig` from checked settings (file first, then command line)."""
    fields: dict[str, Any] = {}
    for name, value in settings.items():
        key = _BY_NAME.get(name)
        if key is None:
            raise SitlConfigError(f"unknown SITL setting {name!r}")
        fields[key.field] = value
    if "start_yaw_rad" in fields:
        fields["start_yaw_rad"] = math.radians(_number(fields["start_yaw_rad"], "--start-yaw"))
    if "wind_m_s" in fields or "wind_from_deg" in fields:
        fields.update(_wind(fields.pop("wind_m_s", 0.0), fields.pop("wind_from_deg", 0.0)))
    for name in ("mavlink", "lanes", "params"):
        if name in fields:
            fields[name] = tuple(fields[name])
    if "truth_path" in fields:
        fields["truth_path"] = Path(fields["truth_path"])
    return SitlConfig(**fields)
