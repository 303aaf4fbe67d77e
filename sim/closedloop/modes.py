"""The three control modes of the thesis's Figure 4.41 as hover-and-hold controllers.

Over the pad on the downward camera (the :data:`~sim.closedloop.training.HOVER_SCENARIO`
flights), keeping it centred in the gusty wind:

- **teleoperation**: the :class:`~sim.closedloop.pilot.SimulatedPilot`'s sticks, scaled as
  the autonomy's arbiter scales them (:func:`control.arbiter.pilot_setpoint`), manual mode:
  the field is off;
- **assistive**: the same pilot plus the potential field (:func:`control.safety.shape` in
  assistive mode: attraction and border repulsion added, pushes towards a near border
  damped);
- **gpfmorl**: the trained policy flying the grid MDP
  (:class:`~sim.closedloop.training.PolicyHover`, greedy) with the safety layer shaping
  every move (autonomous mode: moves that would push the pad out are bent or vetoed).

``helipad compare-modes`` gives both shaped modes the same field,
:data:`control.safety.HOVER_FIELD`, fed with the pad's attitude-free position and image
velocity (``field_motion``: the strapdown camera's picture swings with the tilt the moves
themselves cause), and the same memory: for :data:`FIELD_MEMORY_S` after the pad was last
seen the field keeps acting on that position (docs/autonomy.md).

Every mode holds the altitude the same way and goes through the autonomy's safety envelope
(:func:`control.arbiter.clamp_setpoint`).
"""

from __future__ import annotations

import math

from control.arbiter import ArbiterConfig, clamp_setpoint, pilot_setpoint
from control.grid import GridConfig, cell_of, zone_of
from control.guidance import GuidanceConfig, level_image_offset, marker_rate, moved_on
from control.history import TelemetryHistory
from control.safety import FieldConfig, Move, shape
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
)

__all__ = [
    "FIELD_MEMORY_S",
    "LOST_GRACE_S",
    "MODES",
    "MarkerMemory",
    "PilotHover",
    "hold_altitude_down_m_s",
]

# As the autonomy: the pad counts as lost only after a detection gap this long.
LOST_GRACE_S = 0.25

MODES = ("teleoperation", "assistive", "gpfmorl")
# As the autonomy's assistive mode: the field acts on the pad's last position this long.
FIELD_MEMORY_S = GuidanceConfig().assist_memory_s


def hold_altitude_down_m_s(telemetry: Telemetry, altitude_m: float) -> float:
    """The down speed that holds ``altitude_m`` (proportional, ±0.5 m/s)."""
    if not math.isfinite(telemetry.altitude_m):
        return 0.0
    return max(-0.5, min(0.5, 0.8 * (telemetry.altitude_m - altitude_m)))


class MarkerMemory:
    """The pad's last downward image position, kept through detection gaps of up to
    ``grace_s`` (a frame the detector missed is not a loss, as in the autonomy)."""

    def __init__(self, grace_s: float = LOST_GRACE_S) -> None:
        self.grace_s = grace_s
        self._uv: tuple[float, float] | None = None
        self._seen_s = -math.inf

    def marker(self, observation: Observation | None, now_s: float) -> tuple[float, float] | None:
        down = observation is not None and observation.camera is CameraName.DOWN
        if down and observation is not None and math.isfinite(observation.u + observation.v):
            self._uv, self._seen_s = (observation.u, observation.v), now_s
            return self._uv
        return self._uv if now_s - self._seen_s <= self.grace_s + 1e-9 else None


class PilotHover:
    """The simulated pilot flying on the downward camera, manual or assisted by the field."""

    def __init__(
        self,
        mode: Mode,
        *,
        altitude_m: float = 1.2,
        grid: GridConfig | None = None,
        field: FieldConfig | None = None,
        arbiter: ArbiterConfig | None = None,
        field_motion: bool = False,
    ) -> None:
        if mode not in (Mode.MANUAL, Mode.ASSISTIVE):
            raise ValueError(f"PilotHover flies manual or assistive, not {mode}")
        self.mode, self.altitude_m = mode, altitude_m
        self.grid = grid if grid is not None else GridConfig()
        self.field = field if field is not None else FieldConfig()
        self.arbiter = arbiter if arbiter is not None else ArbiterConfig()
        self.memory = MarkerMemory()
        # the field keeps acting on the pad's last position through longer gaps, as the
        # autonomy's assistive mode does (GuidanceConfig.assist_memory_s)
        self.field_memory = MarkerMemory(FIELD_MEMORY_S)
        # the field sees the attitude-free position and the marker's motion (control.safety)
        self.field_motion = field_motion
        self._level: tuple[float, float] | None = None
        self._level_at_s = 0.0
        self._history = TelemetryHistory()

    def step(
        self,
        observation: Observation | None,
        telemetry: Telemetry,
        pilot: PilotInput | None,
        now_s: float,
    ) -> Decision:
        self._history.push(now_s, telemetry)
        marker = self.memory.marker(observation, now_s)
        cell = None if marker is None else cell_of(self.grid, *marker)
        zone = zone_of(self.grid, CameraName.DOWN, cell)
        sticks = pilot_setpoint(self.arbiter, pilot) if pilot is not None else Setpoint()
        move = Move(sticks.forward_m_s, sticks.right_m_s, 0.0)
        shaped_on = self.field_memory.marker(observation, now_s)
        goal = self.grid.goal_uv(CameraName.DOWN)
        level, rate = self._motion(observation, telemetry, shaped_on, now_s)
        verdict = shape(
            self.field, CameraName.DOWN, self.mode, move, shaped_on, goal, 1.0, level, rate
        )
        mv = verdict.move
        sp = Setpoint(
            mv.forward_m_s, mv.right_m_s, hold_altitude_down_m_s(telemetry, self.altitude_m)
        )
        sp, env = clamp_setpoint(self.arbiter.envelope, sp, telemetry)
        return Decision(
            sp,
            Phase.ALIGN,
            self.mode,
            Authority.PILOT,
            CameraName.DOWN,
            cell=cell,
            deviation=int(zone),
            reasons=(*verdict.reasons, *env),
        )

    def _motion(
        self,
        observation: Observation | None,
        telemetry: Telemetry,
        marker: tuple[float, float] | None,
        now_s: float,
    ) -> tuple[tuple[float, float] | None, tuple[float, float] | None]:
        """The marker's attitude-free position now (from its last frame, levelled with the
        attitude of that frame's capture, moved on by the image velocity since) and its
        image velocity."""
        if not self.field_motion or marker is None:
            self._level = None
            return None, None
        if observation is not None and observation.camera is CameraName.DOWN:
            then = self._history.at(observation.stamp_s, telemetry)
            self._level = level_image_offset(
                observation.u, observation.v, then.roll_rad, then.pitch_rad
            )
            self._level_at_s = observation.stamp_s
        rate = marker_rate(telemetry.v_forward_m_s, telemetry.v_right_m_s, telemetry.altitude_m)
        return moved_on(self._level, rate, now_s - self._level_at_s), rate
