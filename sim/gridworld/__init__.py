"""Grid worlds of the thesis (Gymnasium API, vector rewards), their exact solver and learners.

Importing this package registers ``helipad/RandomWalk-v0`` and ``helipad/WindyHill-v0``.
"""

from sim.gridworld.env import GridWorldEnv, register_envs
from sim.gridworld.world import GridWorldConfig, build_table, random_walk, windy_hill

__all__ = ["GridWorldConfig", "GridWorldEnv", "build_table", "random_walk", "windy_hill"]

register_envs()
