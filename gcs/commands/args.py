"""Argument types the commands share, light enough for any command's parser."""

from __future__ import annotations

import argparse

__all__ = ["non_negative_int", "positive_int", "seed"]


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
