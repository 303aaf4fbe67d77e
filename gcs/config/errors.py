"""``ConfigError``: a configuration value the user must fix, with where it came from."""

from __future__ import annotations

__all__ = ["ConfigError"]


class ConfigError(ValueError):
    """A bad configuration value. ``key`` is ``section.name`` when known; the loader adds
    the origin (file, environment variable or flag) to the message."""

    def __init__(self, message: str, key: str | None = None) -> None:
        super().__init__(message)
        self.key = key
