"""The closed loop's simulated pilot as a pilot input source for the daemon.

``helipad fly --pilot simulated`` flies the SITL with it: the pilot watches the same camera
the daemon watches (through the detector's observation, with its own perception noise and
reaction delay, see ``sim.closedloop.pilot``) and moves the sticks proportionally.
"""

from __future__ import annotations

import numpy as np

from control.signals import CameraName, Observation, PilotInput, Telemetry
from sim.closedloop.pilot import PilotConfig, SimulatedPilot

__all__ = ["SimulatedPilotSource"]


class SimulatedPilotSource:
    """A :class:`gcs.pilot.PilotSource`; ``observe`` is called by the daemon every tick."""

    def __init__(self, config: PilotConfig | None = None, seed: int = 0) -> None:
        self.pilot = SimulatedPilot(config or PilotConfig(), np.random.default_rng([seed, 0x9170]))
        self._last: PilotInput | None = None

    @property
    def name(self) -> str:
        return "simulated"

    def observe(
        self, camera: CameraName, obs: Observation | None, tel: Telemetry, now_s: float
    ) -> None:
        seen = obs is not None and obs.camera == camera
        offset = (obs.u, obs.v) if obs is not None and seen else None
        self._last = self.pilot.sticks(camera, offset, tel, now_s)

    def latest(self, now_s: float) -> PilotInput | None:
        last = self._last
        if last is None or now_s - last.stamp_s > 0.5:
            return None
        return last
