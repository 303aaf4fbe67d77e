"""Fast closed-loop flights in simulated time: vehicle + wind + cameras + perception + autonomy.

Start with :mod:`sim.closedloop.scenario` (the default scenario) and
:func:`run_episode`; :mod:`sim.closedloop.metrics` measures flights.
"""

from sim.closedloop.episode import (
    Controller,
    EpisodeOptions,
    EpisodeResult,
    EpisodeRngs,
    Pilot,
    TickLog,
    episode_rngs,
    run_episode,
)
from sim.closedloop.metrics import Transitions, evaluate_summary, transitions_of
from sim.closedloop.perception import (
    FrameTruth,
    GroundTruthCameras,
    RenderedCameras,
    pad_offset_of,
)
from sim.closedloop.scenario import (
    DEFAULT_SCENARIO,
    FlightSetup,
    ScenarioConfig,
    ScenarioError,
    default_realism,
    draw_flight,
)
from sim.closedloop.shell import AutopilotShell, ShellConfig, telemetry_of

__all__ = [
    "DEFAULT_SCENARIO",
    "AutopilotShell",
    "Controller",
    "EpisodeOptions",
    "EpisodeResult",
    "EpisodeRngs",
    "FlightSetup",
    "FrameTruth",
    "GroundTruthCameras",
    "Pilot",
    "RenderedCameras",
    "ScenarioConfig",
    "ScenarioError",
    "ShellConfig",
    "TickLog",
    "Transitions",
    "default_realism",
    "draw_flight",
    "episode_rngs",
    "evaluate_summary",
    "pad_offset_of",
    "run_episode",
    "telemetry_of",
    "transitions_of",
]
