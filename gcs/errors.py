"""The CLI's error type: a problem the user can fix, reported in one line with exit status 2."""

from __future__ import annotations

__all__ = ["UsageError"]


class UsageError(Exception):
    """Bad input from the command line: a value out of range, an unusable path, a bad file."""
