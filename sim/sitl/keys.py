"""The SITL's settings keys: one table for the command line, the TOML file and ``--help``.

Only the standard library: ``helipad sitl --help`` lists the keys without loading the
simulator. :mod:`sim.sitl.settings` reads and checks values against them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = ["KEYS", "Key", "Kind", "describe_keys"]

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
    Key("wind", "float", "steady wind speed, m/s (default 0)", "wind_m_s"),
    Key("wind_from", "float", "where the steady wind blows from, degrees clockwise from "
        "north (0: a north wind, blowing south; default 0)", "wind_from_deg"),
    Key("gusts", "float", "gust sigma, m/s (0: no gusts)", "gust_sigma_m_s"),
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


def describe_keys() -> str:
    """The keys, one per line, for ``--help``."""
    width = max(len(key.name) for key in KEYS)
    return "\n".join(f"  {key.name:<{width}}  {key.help.replace('%%', '%')}" for key in KEYS)
