"""Seeded flights for ``helipad evaluate`` and ``helipad compare-modes``, fanned out.

Each flight runs in a worker process (``concurrent.futures.ProcessPoolExecutor``) and comes
back as a small picklable :class:`FlightRecord` (metrics, the deviation series, a thinned
ground track), so 100 flights cost little memory.

- :func:`landing_flight`: the default scenario (or its wind overridden), the real renderer
  + the one perception path + ``control.autonomy.Autonomy`` (+ the policy), take-off to
  landing, with the scenario's latencies.
- :func:`hover_flight`: one mode of the thesis's Figure 4.41 (:mod:`sim.closedloop.modes`)
  over the pad in :data:`~sim.closedloop.training.HOVER_SCENARIO` with the rendered camera,
  for ``transitions`` image-grid transitions.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from typing import TypeVar

import cv2
import numpy as np

from control.autonomy import Autonomy, AutonomyConfig
from control.drone_policy import DronePolicy
from control.safety import HOVER_FIELD
from control.signals import CameraName, Decision, Mode, Observation, PilotInput, Telemetry
from sim.closedloop.episode import EpisodeOptions, EpisodeResult, run_episode
from sim.closedloop.metrics import Transitions
from sim.closedloop.modes import FIELD_MEMORY_S, LOST_GRACE_S, MODES, PilotHover
from sim.closedloop.pilot import PilotConfig, SimulatedPilot
from sim.closedloop.scenario import DEFAULT_SCENARIO, ScenarioConfig
from sim.closedloop.training import HOVER_SCENARIO, PolicyHover

__all__ = [
    "FlightRecord",
    "StartedAutonomy",
    "fly_many",
    "hover_flight",
    "landing_flight",
    "record_of",
    "scenario_with_wind",
    "single_threaded_opencv",
]

T = TypeVar("T")


@dataclass(frozen=True)
class FlightRecord:
    seed: int
    label: str
    outcome: str
    landed: bool
    on_pad: bool
    touchdown_north_m: float
    touchdown_east_m: float
    touchdown_error_m: float
    time_to_land_s: float
    geofence_breach: bool
    duration_s: float
    transitions: Transitions
    track_north_m: tuple[float, ...]  # every 10th tick, relative to the pad
    track_east_m: tuple[float, ...]
    ticks: int
    detector_runs: int
    false_detections: int
    perception: str  # "rendered" or "truth"
    frame_latency_s: tuple[float, float]
    link_latency_s: float
    wall_s: float
    step_ms_median: float  # the controller's step, median per tick
    setpoint_jerk_m_s: float  # mean |Δ horizontal setpoint| per tick on the downward camera
    final_phase: str = ""  # the last decision's phase (why a timeout timed out)
    phase_s: tuple[tuple[str, float], ...] = ()  # simulated seconds spent per phase


def record_of(result: EpisodeResult, label: str, wall_s: float) -> FlightRecord:
    log = result.log
    down = np.array([c == "down" for c in log.camera], dtype=bool)
    sp = log.setpoint[:, :2]
    jerk = np.linalg.norm(np.diff(sp, axis=0), axis=1) if len(sp) > 1 else np.zeros(0)
    jerk = jerk[down[1:]] if len(jerk) else jerk
    return FlightRecord(
        seed=result.seed,
        label=label,
        outcome=result.outcome,
        landed=result.landed,
        on_pad=result.on_pad,
        touchdown_north_m=result.touchdown_north_m,
        touchdown_east_m=result.touchdown_east_m,
        touchdown_error_m=result.touchdown_error_m,
        time_to_land_s=result.time_to_land_s,
        geofence_breach=result.geofence_breach,
        duration_s=result.duration_s,
        transitions=result.transitions,
        track_north_m=tuple(float(x) for x in log.north_m[::10]),
        track_east_m=tuple(float(x) for x in log.east_m[::10]),
        ticks=len(log.time_s),
        detector_runs=result.detector_runs,
        false_detections=result.false_detections,
        perception=result.perception,
        frame_latency_s=result.frame_latency_s,
        link_latency_s=result.link_latency_s,
        wall_s=wall_s,
        step_ms_median=float(np.median(log.compute_s)) * 1e3 if len(log.compute_s) else 0.0,
        setpoint_jerk_m_s=float(np.mean(jerk)) if len(jerk) else 0.0,
        final_phase=log.phase[-1] if log.phase else "",
        phase_s=_phase_seconds(log.phase, log.time_s),
    )


def _phase_seconds(phases: tuple[str, ...], times: np.ndarray) -> tuple[tuple[str, float], ...]:
    if len(times) < 2:
        return ()
    dt = np.diff(times, append=times[-1] + (times[-1] - times[-2]))
    out: dict[str, float] = {}
    for phase, d in zip(phases, dt, strict=True):
        out[phase] = out.get(phase, 0.0) + float(d)
    return tuple((k, round(v, 2)) for k, v in out.items())


class StartedAutonomy:
    """``Autonomy`` that starts its mission (take-off) at its first tick."""

    def __init__(self, autonomy: Autonomy) -> None:
        self.autonomy = autonomy
        self._started = False

    def step(
        self,
        observation: Observation | None,
        telemetry: Telemetry,
        pilot: PilotInput | None,
        now_s: float,
    ) -> Decision:
        if not self._started:
            self._started = True
            self.autonomy.start(now_s)
        return self.autonomy.step(observation, telemetry, pilot, now_s)


def scenario_with_wind(base: ScenarioConfig, wind: tuple[float, float] | None) -> ScenarioConfig:
    return base if wind is None else base.with_wind(*wind)


def _load(policy_path: str | None) -> DronePolicy | None:
    return None if policy_path is None else DronePolicy.load(policy_path)[0]


def landing_flight(
    seed: int,
    policy_path: str | None,
    wind: tuple[float, float] | None,
    grid: int = 5,
    camera_touchdown: bool = False,
    scenario: ScenarioConfig = DEFAULT_SCENARIO,
    mission: Mapping[str, float] | None = None,
) -> FlightRecord:
    """One flight of ``scenario`` (the default one), take-off to landing, with the real
    autonomy; ``camera_touchdown``: the autonomy flies the touchdown; ``mission``: other
    ``MissionConfig`` fields to change (benchmarks of a mission rule)."""
    policy = _load(policy_path)
    scenario = scenario_with_wind(scenario, wind)
    config = AutonomyConfig() if policy is None else AutonomyConfig(grid=policy.config.grid)
    changed = {"camera_touchdown": camera_touchdown, **(mission or {})}
    config = replace(config, mission=replace(config.mission, **changed))  # type: ignore[arg-type]

    def factory(rng: np.random.Generator) -> StartedAutonomy:
        return StartedAutonomy(Autonomy(config, policy=policy, strict=True))

    start = time.perf_counter()
    result = run_episode(seed, factory, EpisodeOptions(scenario), timer=time.perf_counter)
    return record_of(result, "autonomy", time.perf_counter() - start)


def hover_flight(
    mode: str,
    seed: int,
    policy_path: str | None,
    transitions: int,
    wind: tuple[float, float] | None,
    reaction_s: float = PilotConfig().reaction_delay_s,
) -> FlightRecord:
    """One hover-and-hold flight of ``mode`` (teleoperation, assistive, gpfmorl); the
    simulated pilot (the first two) reacts ``reaction_s`` late."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    scenario = scenario_with_wind(HOVER_SCENARIO, wind)
    options = EpisodeOptions(
        scenario, max_transitions=transitions, start_camera=CameraName.DOWN, start_armed=True
    )
    pilot_factory: Callable[[np.random.Generator], SimulatedPilot] | None = None
    factory: Callable[[np.random.Generator], object]
    if mode == "gpfmorl":
        policy = _load(policy_path)
        if policy is None:
            raise ValueError("the gpfmorl mode needs a policy file")

        def factory(rng: np.random.Generator) -> object:
            return PolicyHover(
                policy,
                rng,
                learn=False,
                explore=False,
                min_hold_s=0.5,
                safety=HOVER_FIELD,
                lost_grace_s=LOST_GRACE_S,
                field_motion=True,
                recover_s=FIELD_MEMORY_S,
            )
    else:
        chosen = Mode.MANUAL if mode == "teleoperation" else Mode.ASSISTIVE

        def factory(rng: np.random.Generator) -> object:
            return PilotHover(chosen, field=HOVER_FIELD, field_motion=True)

        def pilot_factory(rng: np.random.Generator) -> SimulatedPilot:
            return SimulatedPilot(PilotConfig(reaction_delay_s=reaction_s), rng)

    start = time.perf_counter()
    result = run_episode(seed, factory, options, pilot_factory)  # type: ignore[arg-type]
    return record_of(result, mode, time.perf_counter() - start)


def _call(job: tuple[Callable[..., T], tuple[object, ...]]) -> T:
    fn, args = job
    return fn(*args)


def single_threaded_opencv() -> None:
    """One OpenCV thread: a flight is one sequential loop and the parallelism is one
    process per flight; OpenCV's own threads on small frames cost ~25 % more CPU."""
    cv2.setNumThreads(1)


def fly_many(
    fn: Callable[..., T],
    jobs: Sequence[tuple[object, ...]],
    workers: int,
    progress: Callable[[T], None] | None = None,
) -> list[T]:
    """``fn(*args)`` for every job, over ``workers`` processes (1 = in this process), in
    the jobs' order, OpenCV single-threaded; ``progress`` is called as each finishes."""
    out: list[T] = []
    if workers <= 1:
        threads = cv2.getNumThreads()
        single_threaded_opencv()
        try:
            for args in jobs:
                out.append(fn(*args))
                if progress is not None:
                    progress(out[-1])
        finally:
            cv2.setNumThreads(threads)
        return out
    with ProcessPoolExecutor(max_workers=workers, initializer=single_threaded_opencv) as pool:
        for item in pool.map(_call, [(fn, args) for args in jobs]):
            out.append(item)
            if progress is not None:
                progress(item)
    return out


def finite(values: Sequence[float]) -> list[float]:
    return [v for v in values if math.isfinite(v)]
