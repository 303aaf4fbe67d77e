"""The SITL's settings: one table of keys shared by the command line and the TOML file.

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
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from sim.sitl.config import SitlConfig, SitlConfigError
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

Kind = Literal["str", "int", "float", "bool", "urls", "lanes", "range", "path", "params"]


@dataclass(frozen=True)
class Key:
    """One setting: its file key (``--key-with-dashes`` on the command line)."""

    name: str
    kind: Kind
    help: str
    field: str  # the SitlConfig field it sets
    choices: tuple[str, ...] = ()

    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-")


KEYS: tuple[Key, ...] = (
    Key("personality", "str", "autopilot: px4 or ardupilot (default px4)", "personality",
        ("px4", "ardupilot")),
    Key("mavlink", "urls", "MAVLink links, pymavlink URL forms: udpout:HOST:PORT pushes, "
        "udpin:HOST:PORT and tcpin:HOST:PORT listen (default udpout to 14540 and 14550)",
        "mavlink"),
    Key("sysid", "int", "MAVLink system id, 1..255 (default 1)", "sysid"),
    Key("speed", "float", "simulated seconds per wall second (default 1)", "speed"),
    Key("seed", "int", "seed of every random draw: same seed, same flight (default 0)", "seed"),
    Key("wind_north", "float", "steady wind towards north, m/s", "wind_north_m_s"),
    Key("wind_east", "float", "steady wind towards east, m/s", "wind_east_m_s"),
    Key("gusts", "float", "horizontal gust sigma, m/s (0: no gusts)", "gust_sigma_m_s"),
    Key("gusts_down", "float", "vertical gust sigma, m/s", "gust_sigma_down_m_s"),
    Key("gust_model", "str", "gust process: gauss_markov (default) or dryden", "gust_model",
        ("gauss_markov", "dryden")),
    Key("gust_correlation", "float", "gust correlation time, s (Dryden: L/V; default 2)",
        "gust_correlation_s"),
    Key("lane", "lanes", "a cross-wind lane, KEY=VALUE,… with keys north_min, north_max, "
        "east_min, east_max (m), push_north, push_east (m/s), on (fraction of time), "
        "mean_on (s), random_sign (true/false); repeatable", "lanes"),
    Key("start_north", "float", "start position, m north of the box (default -5)",
        "start_north_m"),
    Key("start_east", "float", "start position, m east of the box", "start_east_m"),
    Key("start_yaw", "float", "start heading, degrees from north", "start_yaw_rad"),
    Key("video", "bool", "serve the camera streams (default on)", "video"),
    Key("video_host", "str", "address of the MJPEG server (default 127.0.0.1)", "video_host"),
    Key("video_port", "int", "MJPEG server port, 0 for any free one (default 8554)",
        "video_port"),
    Key("camera_hz", "float", "frames per simulated second of each camera (default 30)",
        "camera_hz"),
    Key("realism", "bool", "motion blur, noise, exposure, reflections, distortion, and 2 %% "
        "dropped / 5 %% late frames unless set below", "realism"),
    Key("drop_frames", "float", "fraction of frames dropped (never served)", "drop_probability"),
    Key("late_frames", "float", "fraction of frames served late, with their true timestamp",
        "late_probability"),
    Key("late_delay", "range", "extra delay of a late frame, LOW,HIGH seconds, drawn uniformly "
        "(default 0.03,0.12)", "late_delay_s"),
    Key("frame_latency", "float", "fixed delay of every frame, s", "frame_latency_s"),
    Key("truth", "path", "ground-truth JSON-lines file", "truth_path"),
    Key("duration", "float", "stop after this many simulated seconds", "duration_s"),
    Key("param", "params", "an autopilot parameter at boot, NAME=VALUE (e.g. FS_GCS_ENABLE=5); "
        "repeatable", "params"),
)  # fmt: skip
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


def describe_keys() -> str:
    """The keys, one per line, for ``--help``."""
    width = max(len(key.name) for key in KEYS)
    return "\n".join(f"  {key.name:<{width}}  {key.help.replace('%%', '%')}" for key in KEYS)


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
    for name in ("mavlink", "lanes", "params"):
        if name in fields:
            fields[name] = tuple(fields[name])
    if "truth_path" in fields:
        fields["truth_path"] = Path(fields["truth_path"])
    return SitlConfig(**fields)
