"""Library log records reach the terminal as the service's lines, never bare: a warning is
one ``helipad: warning: …`` line; under ``run`` and ``fly`` the vehicle link's warnings are
left to the daemon, which reports every vehicle event itself."""

from __future__ import annotations

import subprocess
import sys

SCRIPT = """
import logging, sys
from gcs import cli
from gcs.commands.run import vehicle_events_once
cli._log_to_stderr(); cli._log_to_stderr()  # once is enough: no line twice
logging.getLogger("gcs.vehicle.base").warning("vehicle setpoint_stale: no setpoint for 0.52 s")
logging.getLogger("gcs.video").info("not shown: below warning")
vehicle_events_once()
logging.getLogger("gcs.vehicle.base").warning("vehicle link_lost: said by the daemon instead")
logging.getLogger("gcs.video").error("camera: gone")
"""


def test_library_warnings_are_prefixed_and_the_vehicles_said_once() -> None:
    done = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                          timeout=60)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stderr.splitlines() == [
        "helipad: warning: vehicle setpoint_stale: no setpoint for 0.52 s",
        "helipad: error: camera: gone",
    ]
