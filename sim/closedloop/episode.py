"""One closed-loop flight in simulated time: vehicle, wind, cameras, perception, autonomy.

The flight runs on the physics clock (200 Hz by default) with three kinds of events:

1. **exposure** (the camera's rate, 30 Hz): the vehicle's state is kept for the frame, and
   the frame's latency to the autonomy is drawn (``ScenarioConfig.frame_latency_s``,
   uniform, 60-120 ms by default; frames keep their order);
2. **decision** (when a frame arrives): the camera the autonomy last asked for renders the
   frame from the kept state and the one perception path searches it
   (:mod:`sim.closedloop.perception`); with the :class:`~control.signals.Telemetry` of now
   and, with a simulated pilot, its :class:`~control.signals.PilotInput`,
   ``controller.step(observation, telemetry, pilot, now_s)`` decides (the real
   ``Autonomy`` or any object with that method);
3. **command** (``link_latency_s`` after a decision): the
   :class:`~sim.closedloop.shell.AutopilotShell` turns the decision into a vehicle command,
   which the vehicle model flies until the next one.

The flight ends when the vehicle has landed and disarmed, leaves the geofence, reaches
``max_transitions`` image-grid transitions (if set), or runs out of time. Randomness comes
from generators spawned from the seed (wind, camera, pilot, controller, latency), so the
same seed gives the same flight, bit for bit, whatever else ran before.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np

from control.signals import CameraName, Decision, Observation, Phase, PilotInput, Telemetry
from sim.closedloop.metrics import Transitions, transitions_of
from sim.closedloop.perception import FrameTruth, GroundTruthCameras, RenderedCameras
from sim.closedloop.scenario import (
    DEFAULT_SCENARIO,
    FlightSetup,
    ScenarioConfig,
    ScenarioError,
    draw_flight,
)
from sim.closedloop.shell import AutopilotShell, ShellConfig, telemetry_of
from sim.vehicle import VehicleCommand, VehicleModel, VehicleState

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
    """A simulated pilot: sees the pad where it truly is in the picture (``offset``,
    image-normalised; None when no fiducial is in view) and the telemetry, moves the
    sticks."""

    def sticks(
        self,
        camera: CameraName,
        offset: tuple[float, float] | None,
        telemetry: Telemetry,
        now_s: float,
    ) -> PilotInput | None: ...


class EpisodeRngs(NamedTuple):
    wind: np.random.Generator
    camera: np.random.Generator
    pilot: np.random.Generator
    control: np.random.Generator
    latency: np.random.Generator


def episode_rngs(seed: int) -> EpisodeRngs:
    """Independent generators of one flight (spawned from ``seed``)."""
    children = np.random.SeedSequence([seed, 0xC105ED]).spawn(5)
    return EpisodeRngs(*(np.random.default_rng(c) for c in children))


@dataclass(frozen=True)
class EpisodeOptions:
    """How one flight is run beyond its scenario."""

    scenario: ScenarioConfig = DEFAULT_SCENARIO
    shell: ShellConfig = field(default_factory=ShellConfig)
    max_transitions: int | None = None  # stop after this many image-grid transitions
    start_camera: CameraName = CameraName.FORWARD
    start_armed: bool = False  # airborne starts (start_height_m > 0) fly armed
    # "rendered": the renderer and the one perception path (what flies); "truth": the
    # pad's true image position plus noise, for training only
    perception: str = "rendered"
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
    """Per decision: time, true pose, the decision, what the camera showed (numpy arrays)."""

    time_s: np.ndarray  # decision time
    frame_s: np.ndarray  # capture time of the frame decided on
    north_m: np.ndarray  # true position relative to the pad centre
    east_m: np.ndarray
    altitude_m: np.ndarray  # above the surface below
    cell: np.ndarray  # -1 = not seen
    deviation: np.ndarray
    setpoint: np.ndarray  # (n, 4): forward, right, down, yaw rate
    detected: np.ndarray
    pad_visible: np.ndarray
    false_detection: np.ndarray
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
    detector_runs: int  # frames the perception searched
    perception: str  # "rendered" or "truth"
    frame_latency_s: tuple[float, float]  # the scenario's, as flown
    link_latency_s: float

    @property
    def false_detections(self) -> int:
        return int(np.count_nonzero(self.log.false_detection))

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
            decision: Decision, seen: FrameTruth, compute_s: float) -> None:  # fmt: skip
        cell = -1 if decision.cell is None else int(decision.cell)
        self.rows.append((state.time_s, state.north_m - pad[0], state.east_m - pad[1],
                          tel.altitude_m, cell, decision.deviation, seen.detected,
                          seen.pad_visible, compute_s, seen.time_s,
                          seen.false_detection))  # fmt: skip
        sp = decision.setpoint
        self.setpoints.append((sp.forward_m_s, sp.right_m_s, sp.down_m_s, sp.yaw_rate_rad_s))
        self.labels.append((str(decision.phase), str(decision.camera), str(decision.authority)))
        self.events += [(state.time_s, e) for e in decision.events]

    def log(self) -> TickLog:
        a = np.array(self.rows, dtype=np.float64).reshape(-1, 11)
        labels = list(zip(*self.labels, strict=True)) if self.labels else [(), (), ()]
        return TickLog(
            time_s=a[:, 0], frame_s=a[:, 9], north_m=a[:, 1], east_m=a[:, 2], altitude_m=a[:, 3],
            cell=a[:, 4].astype(np.int64), deviation=a[:, 5].astype(np.int64),
            setpoint=np.array(self.setpoints, dtype=np.float64).reshape(-1, 4),
            detected=a[:, 6] > 0.5, pad_visible=a[:, 7] > 0.5, false_detection=a[:, 10] > 0.5,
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
    flight = _Flight(seed, opts, controller_factory, pilot_factory, timer)
    flight.run()
    return flight.result()


class _Flight:
    """The state of one flight; :meth:`run` is the event loop on the physics clock."""

    def __init__(
        self,
        seed: int,
        opts: EpisodeOptions,
        controller_factory: Callable[[np.random.Generator], Controller],
        pilot_factory: Callable[[np.random.Generator], Pilot] | None,
        timer: Callable[[], float] | None,
    ) -> None:
        scenario = opts.scenario
        self.opts, self.scenario, self.timer = opts, scenario, timer
        self.setup = draw_flight(scenario, seed)
        self.rngs = episode_rngs(seed)
        setup = self.setup
        self.model = VehicleModel(setup.vehicle)
        self.state = self.model.initial_state(
            north_m=setup.start_north_m, east_m=setup.start_east_m, yaw_rad=setup.start_yaw_rad,
            height_above_surface_m=setup.start_height_m, rng=self.rngs.wind,
        )  # fmt: skip
        self.shell = AutopilotShell(self.model, opts.shell)
        if opts.start_armed and not self.state.on_ground:
            self.shell.armed, self.shell.behaviour = True, "hold"
        self.controller = controller_factory(self.rngs.control)
        self.pilot = pilot_factory(self.rngs.pilot) if pilot_factory is not None else None
        self.rig: RenderedCameras | GroundTruthCameras = (
            RenderedCameras(scenario, self.rngs.camera)
            if opts.perception == "rendered"
            else GroundTruthCameras(scenario, self.rngs.camera)
        )
        self.origin = (setup.start_north_m, setup.start_east_m)
        self.pad = scenario.pad_center_ne_m
        self.rec = _Recorder()
        self.camera = opts.start_camera
        self.command: VehicleCommand = self.shell.standing_command(self.state)
        self.outcome = "timeout"
        self.cells: list[int] = []
        self.changes = 0
        rate = scenario.physics_rate_hz
        self.steps_per_frame = rate / scenario.camera_rate_hz
        self.link_steps = round(scenario.link_latency_s * rate)
        self.end_step = max(1, math.floor(scenario.max_flight_s * rate))
        self.frames_taken = 0
        self.last_arrival = 0
        self.frames: deque[tuple[int, VehicleState]] = deque()  # (arrival step, exposure)
        self.commands: deque[tuple[int, Decision]] = deque()  # (arrival step, decision)

    def _next_exposure(self) -> int:
        return round(self.frames_taken * self.steps_per_frame)

    def run(self) -> None:
        lo, hi = self.scenario.frame_latency_s
        rate = self.scenario.physics_rate_hz
        while True:
            step = self.state.step_index
            if step >= self.end_step:
                return
            while self._next_exposure() <= step:
                delay = round(float(self.rngs.latency.uniform(lo, hi)) * rate)
                self.last_arrival = max(self.last_arrival, step + delay)
                self.frames.append((self.last_arrival, self.state))
                self.frames_taken += 1
            while self.frames and self.frames[0][0] <= step:
                if self._decide(self.frames.popleft()[1]):
                    return
            while self.commands and self.commands[0][0] <= step:
                self.command = self.shell.command(self.commands.popleft()[1], self.state)
            due = [self._next_exposure(), self.end_step]
            due += [q[0][0] for q in (self.frames, self.commands) if q]
            n = max(1, min(due) - step)
            self.state = self.model.advance(self.state, self.command, n, self.rngs.wind)
            self.shell.after_step(self.state)
            if self._ended():
                return

    def _decide(self, exposed: VehicleState) -> bool:
        """A frame arrives: render and search it, decide; True when the flight stops."""
        state = self.state
        obs, seen = self.rig.see(self.camera, exposed, self.rngs.camera)
        tel = telemetry_of(self.model, state, self.origin, self.shell.armed)
        sticks = None
        if self.pilot is not None:
            offset = seen.true_offset if seen.pad_visible else None
            sticks = self.pilot.sticks(seen.camera, offset, tel, state.time_s)
        start = self.timer() if self.timer is not None else 0.0
        decision = self.controller.step(obs, tel, sticks, state.time_s)
        compute = self.timer() - start if self.timer is not None else 0.0
        self.rec.add(state, self.pad, tel, decision, seen, compute)
        self.commands.append((state.step_index + self.link_steps, decision))
        self.camera = decision.camera
        cell = -1 if decision.cell is None else int(decision.cell)
        self.changes += int(bool(self.cells) and self.cells[-1] != cell)
        self.cells.append(cell)
        limit = self.opts.max_transitions
        if limit is not None and self.changes >= limit:
            self.outcome = "transitions"
            return True
        if decision.phase in self.opts.stop_phases:
            self.outcome = str(decision.phase)
            return True
        return False

    def _ended(self) -> bool:
        state, pad = self.state, self.pad
        if self.shell.landed:
            self.outcome = "landed"
            return True
        if math.hypot(state.north_m - pad[0], state.east_m - pad[1]) > (
            self.scenario.geofence_radius_m
        ):
            self.outcome = "geofence"
            return True
        return False

    def result(self) -> EpisodeResult:
        state, pad, outcome = self.state, self.pad, self.outcome
        td = state.last_touchdown
        landed = outcome == "landed" and td is not None
        nan = math.nan
        tn, te = (td.north_m - pad[0], td.east_m - pad[1]) if landed and td else (nan, nan)
        on_pad = bool(landed and td is not None and td.surface == "box")
        if landed:
            outcome = "landed_on_pad" if on_pad else "landed_off_pad"
        log = self.rec.log()
        return EpisodeResult(
            setup=self.setup, outcome=outcome, landed=landed, on_pad=on_pad,
            touchdown_north_m=tn, touchdown_east_m=te, touchdown_error_m=math.hypot(tn, te),
            time_to_land_s=td.time_s if landed and td else nan,
            geofence_breach=outcome == "geofence", duration_s=state.time_s,
            transitions=transitions_of(log.cell, log.deviation), log=log,
            events=tuple(self.rec.events), rejected_setpoints=self.shell.rejected_setpoints,
            detector_runs=self.rig.detector_runs, perception=self.opts.perception,
            frame_latency_s=self.scenario.frame_latency_s,
            link_latency_s=self.scenario.link_latency_s,
        )  # fmt: skip
