"""Argument types the commands share, light enough for any command's parser."""

from __future__ import annotations

import argparse
import math

__all__ = ["add_wind_flags", "non_negative_int", "positive_int", "seed", "wind_speed"]

MAX_WIND_M_S = 20.0  # far above what a small drone flies in; a typo's guard


def _whole(text: str, least: int, what: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what}, got {text!r}") from None
    if value < least:
        raise argparse.ArgumentTypeError(f"{what}, got {value}")
    return value


def positive_int(text: str) -> int:
    return _whole(text, 1, "must be a positive whole number")


def non_negative_int(text: str) -> int:
    return _whole(text, 0, "must be a whole number >= 0")


def seed(text: str) -> int:
    """A random seed: a whole number >= 0 (what numpy's ``SeedSequence`` accepts)."""
    return _whole(text, 0, "a seed is a whole number >= 0")


def wind_speed(text: str) -> float:
    """A wind or gust speed in m/s: a number from 0 to ``MAX_WIND_M_S``."""
    what = f"must be a speed in m/s from 0 to {MAX_WIND_M_S:g}"
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what}, got {text!r}") from None
    if not (math.isfinite(value) and 0.0 <= value <= MAX_WIND_M_S):
        raise argparse.ArgumentTypeError(f"{what}, got {text}")
    return value


def add_wind_flags(p: argparse.ArgumentParser, where: str = "the scenario's") -> None:
    """``--wind M_S`` and ``--gusts M_S``: how every command that flies says wind (the
    direction is the scenario's, drawn per seed; ``helipad sitl`` adds ``--wind-from``)."""
    p.add_argument(
        "--wind",
        type=wind_speed,
        default=None,
        metavar="M_S",
        help=f"steady wind speed, m/s (default: {where} 1 m/s)",
    )
    p.add_argument(
        "--gusts",
        type=wind_speed,
        default=None,
        metavar="M_S",
        help=f"gust sigma, m/s (default: {where} 0.4 m/s)",
    )
