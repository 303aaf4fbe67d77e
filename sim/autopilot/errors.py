"""Errors of the autopilot personality.

::

    AutopilotError                          anything the autopilot refuses at construction
    └── AutopilotConfigError (ValueError)   a config value is out of range; says how to fix it

Nothing on the wire raises: bad bytes, bad messages and refused commands become counters,
COMMAND_ACK results and STATUSTEXT, never exceptions.
"""

from __future__ import annotations

__all__ = ["AutopilotConfigError", "AutopilotError"]


class AutopilotError(Exception):
    """Base class of everything the autopilot personality raises."""


class AutopilotConfigError(AutopilotError, ValueError):
    """An autopilot configuration value (or parameter override) is out of range."""
