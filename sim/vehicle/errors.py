"""Errors of the vehicle model.

::

    VehicleError                         anything the vehicle model refuses
    ├── VehicleConfigError (ValueError)  a config value is out of range; says how to fix it
    └── VehicleCommandError (ValueError) a command holds NaN or infinity; it is rejected whole
"""

from __future__ import annotations

__all__ = ["VehicleCommandError", "VehicleConfigError", "VehicleError"]


class VehicleError(Exception):
    """Base class of everything the vehicle model raises."""


class VehicleConfigError(VehicleError, ValueError):
    """A vehicle, wind, battery or ground configuration value is out of range."""


class VehicleCommandError(VehicleError, ValueError):
    """A vehicle command holds a non-finite number (NaN or infinity)."""
