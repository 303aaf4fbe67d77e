"""One closed-loop flight in simulated time: vehicle, wind, camera, detector, autonomy.

Each tick (the camera's rate, 30 Hz by default):

1. render the camera the last decision asked for at the vehicle's true pose, run the real
   detector, translate the detection into an :class:`~control.signals.Observation`;
2. build the :class:`~control.signals.Telemetry` and, with a simulated pilot, its
   :class:`~control.signals.PilotInput`;
3. ``controller.step(observation, telemetry, pilot, now_s)`` (the real ``Autonomy`` or any
   object with that method);
4. the :class:`~sim.closedloop.shell.AutopilotShell` turns the decision into a vehicle
   command, and the vehicle model advances to the next tick under it.

The flight ends when the vehicle has landed and disarmed, leaves the geofence, reaches
``max_transitions`` image-grid transitions (if set), or runs out of time. Randomness comes
from four generators spawned from the seed (wind, camera, pilot, controller), so the same
seed gives the same flight, bit for bit, whatever else ran before.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np

from control.signals import CameraName, Decision, Observation, Phase, PilotInput, Telemetry
from sim.closedloop.metrics import Transitions, transitions_of
from sim.closedloop.perception import CameraRig, Sight, TruthRig
from sim.closedloop.scenario import (
    DEFAULT_SCENARIO,
    FlightSetup,
    ScenarioConfig,
    ScenarioError,
    draw_flight,
)
from sim.closedloop.shell import AutopilotShell, ShellConfig, telemetry_of
from sim.vehicle import VehicleModel, VehicleState

__all__ = [
    "Controller",
    "EpisodeOptions",
    "EpisodeResult",
    "EpisodeRngs",
    "Pilot",
    "TickLog",
    "episode_rngs",
    "run_episode",
]


class Controller(Protocol):
    """The autonomy port: ``control.autonomy.Autonomy`` and test fakes alike."""

    def step(
        self,
        observation: Observation | None,
        telemetry: Telemetry,
        pilot: PilotInput | None,
        now_s: float,
    ) -> Decision: ...


class Pilot(Protocol):
    """A simulated pilot: sees the frame's truth and the telemetry, moves the sticks."""

    def sticks(self, sight: Sight, telemetry: Telemetry, now_s: float) -> PilotInput | None: ...


class EpisodeRngs(NamedTuple):
    wind: np.random.Generator
    camera: np.random.Generator
    pilot: np.random.Generator
    control: np.random.Generator


def episode_rngs(seed: int) -> EpisodeRngs:
    """Independent generators of one flight (spawned from ``seed``)."""
    children = np.random.SeedSequence([seed, 0xC105ED]).spawn(4)
    return EpisodeRngs(*(np.random.default_rng(c) for c in children))


@dataclass(frozen=True)
class EpisodeOptions:
    """How one flight is run beyond its scenario."""

    scenario: ScenarioConfig = DEFAULT_SCENARIO
    shell: ShellConfig = field(default_factory=ShellConfig)
    max_transitions: int | None = None  # stop after this many image-grid transitions
    start_camera: CameraName = CameraName.FORWARD
    start_armed: bool = False  # airborne starts (start_height_m > 0) fly armed
    perception: str = "rendered"  # "rendered" (renderer + real detector) or "truth" (fast)
    stop_phases: frozenset[Phase] = frozenset()  # a decision in one of these ends the flight

    def __post_init__(self) -> None:
        if self.perception not in ("rendered", "truth"):
            raise ScenarioError(
                f"perception must be 'rendered' or 'truth', got {self.perception!r}"
            )
        if self.max_transitions is not None and self.max_transitions < 1:
            raise ScenarioError(f"max_transitions must be >= 1, got {self.max_transitions}")


@dataclass(frozen=True)
class TickLog:
    """Per tick: time, true pose, the decision, what the camera showed (numpy arrays)."""

    time_s: np.ndarray
    north_m: np.ndarray  # true position relative to the pad centre
    east_m: np.ndarray
    altitude_m: np.ndarray  # above the surface below
    cell: np.ndarray  # -1 = not seen
    deviation: np.ndarray
    setpoint: np.ndarray  # (n, 4): forward, right, down, yaw rate
    detected: np.ndarray
    pad_visible: np.ndarray
    phase: tuple[str, ...]
    camera: tuple[str, ...]
    authority: tuple[str, ...]
    compute_s: np.ndarray  # controller time per tick (zeros without a timer)


@dataclass(frozen=True)
class EpisodeResult:
    """What one flight did."""

    setup: FlightSetup
    outcome: str  # landed_on_pad, landed_off_pad, geofence, transitions, timeout
    landed: bool
    on_pad: bool
    touchdown_north_m: float  # relative to the pad centre (NaN without a landing)
    touchdown_east_m: float
    touchdown_error_m: float
    time_to_land_s: float
    geofence_breach: bool
    duration_s: float
    transitions: Transitions
    log: TickLog
    events: tuple[tuple[float, str], ...]
    rejected_setpoints: int
    detector_runs: int

    @property
    def seed(self) -> int:
        return self.setup.seed


class _Recorder:
    def __init__(self) -> None:
        self.rows: list[tuple[float, ...]] = []
        self.setpoints: list[tuple[float, float, float, float]] = []
        self.labels: list[tuple[str, str, str]] = []
        self.events: list[tuple[float, str]] = []

    def add(self, state: VehicleState, pad: tuple[float, float], tel: Telemetry,
            decision: Decision, sight: Sight, compute_s: float) -> None:  # fmt: skip
        cell = -1 if decision.cell is None else int(decision.cell)
        self.rows.append((state.time_s, state.north_m - pad[0], state.east_m - pad[1],
                          tel.altitude_m, cell, decision.deviation, sight.detected,
                          sight.pad_visible, compute_s))  # fmt: skip
        sp = decision.setpoint
        self.setpoints.append((sp.forward_m_s, sp.right_m_s, sp.down_m_s, sp.yaw_rate_rad_s))
        self.labels.append((str(decision.phase), str(decision.camera), str(decision.authority)))
        self.events += [(state.time_s, e) for e in decision.events]

    def log(self) -> TickLog:
        a = np.array(self.rows, dtype=np.float64).reshape(-1, 9)
        labels = list(zip(*self.labels, strict=True)) if self.labels else [(), (), ()]
        return TickLog(
            time_s=a[:, 0], north_m=a[:, 1], east_m=a[:, 2], altitude_m=a[:, 3],
            cell=a[:, 4].astype(np.int64), deviation=a[:, 5].astype(np.int64),
            setpoint=np.array(self.setpoints, dtype=np.float64).reshape(-1, 4),
            detected=a[:, 6] > 0.5, pad_visible=a[:, 7] > 0.5,
            phase=tuple(labels[0]), camera=tuple(labels[1]), authority=tuple(labels[2]),
            compute_s=a[:, 8],
        )  # fmt: skip


def run_episode(
    seed: int,
    controller_factory: Callable[[np.random.Generator], Controller],
    options: EpisodeOptions | None = None,
    pilot_factory: Callable[[np.random.Generator], Pilot] | None = None,
    timer: Callable[[], float] | None = None,
) -> EpisodeResult:
    """Fly flight ``seed`` of the options' scenario with a fresh controller (and pilot).

    ``timer`` (e.g. ``time.perf_counter``), when given, times each controller step.
    """
    opts = options if options is not None else EpisodeOptions()
    scenario = opts.scenario
    setup = draw_flight(scenario, seed)
    rngs = episode_rngs(seed)
    model = VehicleModel(setup.vehicle)
    state = model.initial_state(north_m=setup.start_north_m, east_m=setup.start_east_m,
                                yaw_rad=setup.start_yaw_rad,
                                height_above_surface_m=setup.start_height_m,
                                rng=rngs.wind)  # fmt: skip
    shell = AutopilotShell(model, opts.shell)
    if opts.start_armed and not state.on_ground:
        shell.armed, shell.behaviour = True, "hold"
    controller = controller_factory(rngs.control)
    pilot = pilot_factory(rngs.pilot) if pilot_factory is not None else None
    rig: CameraRig | TruthRig = (
        CameraRig(scenario, rngs.camera)
        if opts.perception == "rendered"
        else TruthRig(scenario, rngs.camera)
    )
    origin = (setup.start_north_m, setup.start_east_m)
    pad = scenario.pad_center_ne_m
    rec = _Recorder()
    camera, tick, outcome = opts.start_camera, 0, "timeout"
    ticks = max(1, math.floor(scenario.max_flight_s * scenario.camera_rate_hz))
    steps_per_tick = scenario.physics_rate_hz / scenario.camera_rate_hz
    cells: list[int] = []
    changes = 0
    while tick < ticks:
        obs, sight, _ = rig.look(camera, state, rngs.camera)
        tel = telemetry_of(model, state, origin, shell.armed)
        sticks = pilot.sticks(sight, tel, state.time_s) if pilot is not None else None
        start = timer() if timer is not None else 0.0
        decision = controller.step(obs, tel, sticks, state.time_s)
        compute = timer() - start if timer is not None else 0.0
        rec.add(state, pad, tel, decision, sight, compute)
        command = shell.command(decision, state)
        tick += 1
        n = round(tick * steps_per_tick) - state.step_index
        state = model.advance(state, command, n, rngs.wind)
        shell.after_step(state)
        camera = decision.camera
        cell = -1 if decision.cell is None else int(decision.cell)
        changes += int(bool(cells) and cells[-1] != cell)
        cells.append(cell)
        if shell.landed:
            outcome = "landed"
            break
        if math.hypot(state.north_m - pad[0], state.east_m - pad[1]) > scenario.geofence_radius_m:
            outcome = "geofence"
            break
        if opts.max_transitions is not None and changes >= opts.max_transitions:
            outcome = "transitions"
            break
        if decision.phase in opts.stop_phases:
            outcome = str(decision.phase)
            break
    return _result(setup, outcome, state, pad, rec, shell, rig)


def _result(setup: FlightSetup, outcome: str, state: VehicleState, pad: tuple[float, float],
            rec: _Recorder, shell: AutopilotShell,
            rig: CameraRig | TruthRig) -> EpisodeResult:  # fmt: skip
    td = state.last_touchdown
    landed = outcome == "landed" and td is not None
    nan = math.nan
    tn, te = (td.north_m - pad[0], td.east_m - pad[1]) if landed and td else (nan, nan)
    on_pad = bool(landed and td is not None and td.surface == "box")
    if landed:
        outcome = "landed_on_pad" if on_pad else "landed_off_pad"
    log = rec.log()
    return EpisodeResult(
        setup=setup, outcome=outcome, landed=landed, on_pad=on_pad,
        touchdown_north_m=tn, touchdown_east_m=te, touchdown_error_m=math.hypot(tn, te),
        time_to_land_s=td.time_s if landed and td else nan,
        geofence_breach=outcome == "geofence", duration_s=state.time_s,
        transitions=transitions_of(log.cell, log.deviation), log=log,
        events=tuple(rec.events), rejected_setpoints=shell.rejected_setpoints,
        detector_runs=rig.detector_runs,
    )  # fmt: skip
