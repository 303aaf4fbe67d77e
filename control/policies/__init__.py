"""Policies shipped with the package: the trained default GPFMORL helipad policy.

``default.policy`` was trained by ``helipad train`` (its metadata's ``training`` records the
episodes, seed, trainer config and the exact command line); load it with
``control.drone_policy.DronePolicy.load(default_policy_path())``.
"""

from __future__ import annotations

from importlib.resources import as_file, files
from pathlib import Path

__all__ = ["DEFAULT_POLICY", "default_policy_path"]

DEFAULT_POLICY = "default.policy"


def default_policy_path() -> Path:
    """The file system path of the shipped default policy (5x5 grid, 4 actions)."""
    resource = files(__name__).joinpath(DEFAULT_POLICY)
    with as_file(resource) as path:  # a real file for a normal (unzipped) install
        return Path(path)
