"""A simulated pilot for teleoperation: late, noisy and proportional.

The pilot watches the video of the camera the flight uses and tries to keep the pad on that
camera's goal point (the image centre for the downward camera, the lower middle for the
forward one). Three human limits, each a config field:

- **reaction delay**: what the pilot acts on is the picture of ``reaction_delay_s`` ago;
- **noisy perception**: the pad's position is judged with Gaussian error
  (``perception_noise`` in image-normalised units), and the pilot only sees a pad that is
  really in the picture;
- **proportional corrections**: sticks = ``gain`` × (goal - perceived), re-judged every
  ``update_period_s``, with a dead band, clipped to full deflection. When the pad has gone
  the pilot keeps pushing towards where it was last seen for ``memory_s``, then lets go.

Downward camera: pad to the right of the goal → stick right; pad above the goal → stick
forward. Forward camera: pad to the right → yaw right; pad above the goal → forward.
Pure: the time is an argument, the randomness a generator.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from control.signals import CameraName, PilotInput, Telemetry

__all__ = ["PilotConfig", "SimulatedPilot"]


@dataclass(frozen=True)
class PilotConfig:
    reaction_delay_s: float = 0.5
    perception_noise: float = 0.12
    gain: float = 1.5
    deadband: float = 0.08
    update_period_s: float = 0.25
    memory_s: float = 1.0
    down_goal_uv: tuple[float, float] = (0.0, 0.0)
    forward_goal_uv: tuple[float, float] = (0.0, 0.8)

    def __post_init__(self) -> None:
        for name in ("reaction_delay_s", "perception_noise", "deadband", "memory_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"PilotConfig.{name} must be a finite number >= 0, got {value}")
        for name in ("gain", "update_period_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"PilotConfig.{name} must be a finite number > 0, got {value}")


class SimulatedPilot:
    """One pilot for one flight (the :class:`~sim.closedloop.episode.Pilot` port)."""

    def __init__(self, config: PilotConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.rng = rng
        self._seen: deque[tuple[float, CameraName, tuple[float, float] | None]] = deque()
        self._last_seen: tuple[float, CameraName, tuple[float, float]] | None = None
        self._next_update_s = -math.inf
        self._sticks = (0.0, 0.0, 0.0, 0.0)  # forward, right, up, yaw

    def sticks(
        self,
        camera: CameraName,
        offset: tuple[float, float] | None,
        telemetry: Telemetry,
        now_s: float,
    ) -> PilotInput:
        """The sticks at ``now_s``, given where the pad is in ``camera``'s picture now
        (``offset``, image-normalised; None when it is not in the picture)."""
        self._perceive(camera, offset, now_s)
        if now_s >= self._next_update_s - 1e-9:
            self._next_update_s = now_s + self.config.update_period_s
            self._sticks = self._correct(now_s)
        f, r, u, y = self._sticks
        return PilotInput(forward=f, right=r, up=u, yaw=y, stamp_s=now_s, source="simulated")

    def _perceive(
        self, camera: CameraName, offset: tuple[float, float] | None, now_s: float
    ) -> None:
        judged = None
        if offset is not None:
            noise = self.rng.normal(0.0, self.config.perception_noise, 2)
            judged = (offset[0] + float(noise[0]), offset[1] + float(noise[1]))
        self._seen.append((now_s, camera, judged))

    def _delayed(self, now_s: float) -> tuple[float, CameraName, tuple[float, float] | None]:
        """The newest picture at least ``reaction_delay_s`` old (the oldest one early on)."""
        cutoff = now_s - self.config.reaction_delay_s + 1e-9
        while len(self._seen) > 1 and self._seen[1][0] <= cutoff:
            self._seen.popleft()
        return self._seen[0]

    def _correct(self, now_s: float) -> tuple[float, float, float, float]:
        seen_s, camera, judged = self._delayed(now_s)
        if judged is not None:
            self._last_seen = (seen_s, camera, judged)
        elif self._last_seen is not None and now_s - self._last_seen[0] <= self.config.memory_s:
            camera, judged = self._last_seen[1], self._last_seen[2]
        if judged is None:
            return 0.0, 0.0, 0.0, 0.0
        c = self.config
        gu, gv = c.down_goal_uv if camera is CameraName.DOWN else c.forward_goal_uv
        du, dv = judged[0] - gu, judged[1] - gv
        if math.hypot(du, dv) < c.deadband:
            return 0.0, 0.0, 0.0, 0.0
        side = _clip(c.gain * du)
        ahead = _clip(-c.gain * dv)
        if camera is CameraName.DOWN:
            return ahead, side, 0.0, 0.0
        return ahead, 0.0, 0.0, side


def _clip(x: float) -> float:
    return min(1.0, max(-1.0, x))
