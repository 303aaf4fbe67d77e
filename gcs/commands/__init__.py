"""Sub-commands of the ``helipad`` CLI.

:data:`COMMANDS` names each top-level command, the module whose ``register`` adds it (one
module may add several) and its one-line help. The CLI imports only the chosen command's
module, so a command (or ``helipad --help``) never waits for the libraries of the others.
This module imports nothing.
"""

from __future__ import annotations

__all__ = ["COMMANDS", "Command", "help_of"]


class Command:
    __slots__ = ("help", "module", "register")

    def __init__(self, module: str, help: str, register: str = "register") -> None:
        self.module, self.help, self.register = module, help, register


COMMANDS: dict[str, Command] = {
    "gridworld": Command(
        "gcs.commands.gridworld", "grid-world solver, learner comparison and benchmark"
    ),
    "sitl": Command(
        "gcs.commands.sitl", "run the bundled SITL quadcopter (MAVLink + camera streams)"
    ),
    "marker": Command(
        "gcs.commands.vision", "printable helipad marker art at true scale (PNG or PDF)"
    ),
    "detect": Command(
        "gcs.commands.vision", "find the helipad in images or videos (one JSON object per frame)"
    ),
    "calibrate": Command(
        "gcs.commands.vision", "camera calibration from chessboard or ChArUco images (real OpenCV)"
    ),
    "vision": Command(
        "gcs.commands.vision", "helipad vision: evaluation against rendered ground truth"
    ),
    "train": Command(
        "gcs.commands.autonomy_train", "train the GPFMORL helipad policy in closed-loop simulation"
    ),
    "evaluate": Command(
        "gcs.commands.autonomy_evaluate",
        "fly seeded landings (closed-loop simulation or real firmware) and measure them",
    ),
    "compare-modes": Command(
        "gcs.commands.autonomy_compare",
        "teleoperation vs assistive vs GPFMORL on the same simulated flights",
    ),
    "config": Command("gcs.commands.config", "write or show the daemon's TOML configuration"),
    "report": Command("gcs.commands.report", "plots and a summary of one flight log"),
    "run": Command("gcs.commands.run", "the ground-control daemon for a real drone"),
    "fly": Command("gcs.commands.fly", "fly the bundled SITL: take off, find the pad, land on it"),
    "console": Command(
        "gcs.commands.console", "the fleet page: every vehicle publishing on an MQTT broker"
    ),
    "teleop": Command(
        "gcs.commands.fly",
        "fly the bundled SITL with a joystick, assisted by the safety field",
        register="register_teleop",
    ),
}


def help_of(name: str) -> str:
    """The one-line help of a top-level command (each module's ``add_parser`` uses it)."""
    return COMMANDS[name].help
