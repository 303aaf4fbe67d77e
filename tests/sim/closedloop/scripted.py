"""A tiny scripted controller implementing the autonomy port (a test fake of ``Autonomy``).

Take off, yaw until the forward camera sees the pad, fly at it keeping it centred, switch
to the downward camera when it sinks to the bottom of the image, centre over it, descend,
land. Proportional rules only; deliberately simple, it exercises every part of the harness.
"""

from __future__ import annotations

import numpy as np

from control.signals import (
    Authority,
    CameraName,
    Decision,
    Mode,
    Observation,
    Phase,
    PilotInput,
    Setpoint,
    Telemetry,
    VehicleRequest,
)


def _cell(obs: Observation | None, n: int = 5) -> int | None:
    if obs is None:
        return None
    col = min(n - 1, int((obs.u + 1.0) / 2.0 * n))
    row = min(n - 1, int((obs.v + 1.0) / 2.0 * n))
    return row * n + col


def _deviation(cell: int | None, goal: int, n: int = 5) -> int:
    if cell is None:
        return 3
    if cell == goal:
        return 0
    row, col = divmod(cell, n)
    return 2 if row in (0, n - 1) or col in (0, n - 1) else 1


class ScriptedLander:
    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.phase = Phase.IDLE
        self.camera = CameraName.FORWARD
        self.lost_since: float | None = None
        self.steps = 0

    def _decide(
        self, sp: Setpoint, obs: Observation | None, request: VehicleRequest | None = None
    ) -> Decision:
        cell = _cell(obs)
        goal = 12 if self.camera is CameraName.DOWN else 22
        return Decision(
            sp,
            self.phase,
            Mode.AUTONOMOUS,
            Authority.AUTONOMY,
            self.camera,
            request=request,
            cell=cell,
            deviation=_deviation(cell, goal),
        )

    def step(
        self,
        observation: Observation | None,
        telemetry: Telemetry,
        pilot: PilotInput | None,
        now_s: float,
    ) -> Decision:
        self.steps += 1
        obs = observation if observation is not None and observation.camera is self.camera else None
        if self.phase in (Phase.IDLE, Phase.TAKEOFF):
            if telemetry.in_air and telemetry.altitude_m > 1.35:
                self.phase = Phase.SEARCH
            else:
                self.phase = Phase.TAKEOFF
                return self._decide(Setpoint(), obs, VehicleRequest.TAKEOFF)
        if self.phase is Phase.LAND:
            return self._decide(Setpoint(), obs, VehicleRequest.LAND)
        if self.phase is Phase.SEARCH:
            if obs is not None:
                self.phase = Phase.APPROACH
            else:
                return self._decide(Setpoint(yaw_rate_rad_s=0.6), obs)
        if self.phase is Phase.APPROACH:
            if obs is None:
                if self.lost_since is None:
                    self.lost_since = now_s
                if now_s - self.lost_since > 0.3:  # sank out of the bottom: switch
                    self.phase, self.camera, self.lost_since = Phase.ALIGN, CameraName.DOWN, None
                return self._decide(Setpoint(forward_m_s=0.3), obs)
            self.lost_since = None
            if obs.v > 0.75:
                self.phase, self.camera = Phase.ALIGN, CameraName.DOWN
                return self._decide(Setpoint(forward_m_s=0.3), obs)
            return self._decide(
                Setpoint(
                    forward_m_s=0.8,
                    yaw_rate_rad_s=1.5 * obs.u,
                    down_m_s=0.5 * (telemetry.altitude_m - 1.5),
                ),
                obs,
            )
        # ALIGN / DESCEND on the downward camera
        if obs is None:
            return self._decide(Setpoint(down_m_s=-0.2), obs)
        fwd, right = -0.8 * obs.v, 0.8 * obs.u
        err = (obs.u**2 + obs.v**2) ** 0.5
        target = 0.6 if err < 0.25 else 1.3
        down = 0.8 * (telemetry.altitude_m - target)
        if telemetry.altitude_m < 0.7 and err < 0.12:
            self.phase = Phase.LAND
            return self._decide(Setpoint(), obs, VehicleRequest.LAND)
        self.phase = Phase.DESCEND if target < 1.0 else Phase.ALIGN
        return self._decide(Setpoint(forward_m_s=fwd, right_m_s=right, down_m_s=down), obs)
