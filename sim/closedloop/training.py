"""GPFMORL on the helipad task, trained in fast closed-loop episodes.

The task is the image-grid MDP of the downward camera: the vehicle hovers at
``altitude_m`` in the scenario's gusty wind, the pad somewhere in view; the state is the
pad's image position (:class:`control.drone_policy.DronePolicy`'s fuzzy grid), an action is
one of 4 or 8 body translations flown at ``speed_m_s``, and a decision is taken at every
grid transition (or after ``max_hold_s`` without one). Each decision learns from the last
one with :func:`control.drone_policy.transition_rewards` (goal +1, entering the danger
ring -1, losing the pad -1 with weight 2). An episode ends when the pad is lost (a terminal
transition) or after ``transitions`` transitions.

:class:`PolicyHover` is the controller (the autonomy port) that flies a policy this way,
learning or not; :func:`train` runs the episodes and returns the learning curve. Episodes
use the fast ``truth`` perception by default (the pad's projected position with noise:
the policy sees only its grid state, which the renderer and detector reproduce to within
a small fraction of a cell); ``perception="rendered"`` trains through the real renderer
and detector.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from control.drone_policy import DronePolicy, DronePolicyConfig, transition_rewards
from control.gpfmorl import GpfmorlConfig
from control.grid import GridConfig, Zone, cell_of, zone_of
from control.guidance import level_image_offset, marker_rate, moved_on
from control.history import TelemetryHistory
from control.safety import FieldConfig, Move, field_velocity, shape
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
from sim.closedloop.episode import EpisodeOptions, EpisodeResult, run_episode
from sim.closedloop.modes import MarkerMemory
from sim.closedloop.scenario import DEFAULT_SCENARIO, ScenarioConfig

__all__ = [
    "HOVER_SCENARIO",
    "EpisodeStats",
    "PolicyHover",
    "TrainingConfig",
    "TrainingResult",
    "baseline_stats",
    "hand_policy",
    "hover_options",
    "train",
    "training_hover",
]

# The hover task's flights: airborne over the pad's neighbourhood, the default wind.
HOVER_SCENARIO = replace(
    DEFAULT_SCENARIO, start_distance_m=(0.0, 0.45), start_height_m=1.2, max_flight_s=60.0
)


@dataclass(frozen=True)
class TrainingConfig:
    """How a policy is trained (defaults: the shipped default policy's settings).

    The learner settings that make GPFMORL learn this task (measured, docs/autonomy.md):
    ``exploration="sample"`` (GPFRL's action modifier draws σ = 1/(1 + e^{2V}) ≥ 0.5 for
    the non-positive values of this task, which keeps it random), a decision held for at
    least ``min_hold_s`` (the velocity loop needs ~0.7 s before an action shows in the
    image; the rewards of every grid transition during the hold are summed), and
    ``critic_init`` 0.
    """

    episodes: int = 800
    grid: int = 5
    actions: int = 4
    seed: int = 0
    transitions: int = 50  # per episode, at most
    speed_m_s: float = 0.3
    altitude_m: float = 1.2
    max_hold_s: float = 1.0
    min_hold_s: float = 0.5
    perception: str = "truth"
    exploration: str = "sample"
    actor_rate: float = 0.2
    critic_rate: float = 0.2
    critic_init: float = 0.0
    gamma: float = 0.95
    # Reward offset of the "never get lost" objective: + this per decision that ends with
    # the pad still in view (shaping: the value then grows with the time the pad is kept).
    survival_reward: float = 0.3
    n_step: int = 3  # decisions per update (n-step TD: an action's delayed effect counts)
    scenario: ScenarioConfig = field(default_factory=lambda: HOVER_SCENARIO)

    def __post_init__(self) -> None:
        if not (isinstance(self.episodes, int) and self.episodes >= 1):
            raise ValueError(f"episodes must be a positive integer, got {self.episodes!r}")
        if self.grid not in (5, 10):
            raise ValueError(f"grid must be 5 or 10, got {self.grid!r}")
        if self.actions not in (4, 8):
            raise ValueError(f"actions must be 4 or 8, got {self.actions!r}")
        if self.transitions < 1:
            raise ValueError(f"transitions must be >= 1, got {self.transitions}")
        for name in ("speed_m_s", "altitude_m", "max_hold_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be a positive number, got {value}")
        if not (math.isfinite(self.min_hold_s) and 0.0 <= self.min_hold_s <= self.max_hold_s):
            raise ValueError(
                f"min_hold_s must be in [0, max_hold_s={self.max_hold_s}], got {self.min_hold_s}"
            )
        if not (math.isfinite(self.survival_reward) and self.survival_reward >= 0.0):
            raise ValueError(f"survival_reward must be >= 0, got {self.survival_reward}")
        if not (isinstance(self.n_step, int) and 1 <= self.n_step <= 20):
            raise ValueError(f"n_step must be a whole number in 1..20, got {self.n_step!r}")
        self.learner()  # validates exploration, rates, gamma, critic_init

    def learner(self) -> GpfmorlConfig:
        return GpfmorlConfig(
            gamma=self.gamma,
            actor_rate=self.actor_rate,
            critic_rate=self.critic_rate,
            exploration=self.exploration,  # type: ignore[arg-type]
            critic_init=self.critic_init,
        )

    def policy_config(self) -> DronePolicyConfig:
        return DronePolicyConfig(
            grid=GridConfig(n=self.grid), n_actions=self.actions, learner=self.learner()
        )


class PolicyHover:
    """Flies a :class:`DronePolicy` on the downward camera; learns when ``learn``.

    A decision (an action) is held until the pad's cell changes after at least
    ``min_hold_s``, or for ``max_hold_s``, or until the pad is lost (terminal); the rewards
    of all grid transitions during the hold are summed into the decision's reward.
    ``safety`` (a :class:`control.safety.FieldConfig`) shapes every move with the
    potential field (autonomous mode), as the autonomy does in flight; with
    ``field_motion`` the field is given the pad's attitude-free position and image velocity
    (from the telemetry), and for ``recover_s`` after the pad was last seen a lost pad's
    last position keeps the field acting (the policy has no action while lost).
    """

    def __init__(
        self,
        policy: DronePolicy,
        rng: np.random.Generator | None,
        *,
        learn: bool,
        speed_m_s: float = 0.3,
        altitude_m: float = 1.2,
        max_hold_s: float = 1.0,
        min_hold_s: float = 0.0,
        explore: bool | None = None,
        safety: FieldConfig | None = None,
        survival_reward: float = 0.0,
        n_step: int = 1,
        lost_grace_s: float = 0.0,
        field_motion: bool = False,
        recover_s: float = 0.0,
    ) -> None:
        self.policy, self.rng, self.learning = policy, rng, learn
        self.explore = learn if explore is None else explore
        self.speed_m_s, self.altitude_m = speed_m_s, altitude_m
        self.max_hold_s, self.min_hold_s = max_hold_s, min_hold_s
        self.safety, self.survival_reward = safety, survival_reward
        self.grid = policy.config.grid
        self._state: tuple[float, float] | None = None
        self._cell: int | None = None
        self._zone: Zone | None = None
        self._action: int | None = None
        self._since_s = -math.inf
        self._pending = np.zeros(3)
        self.n_step = n_step
        self.memory = MarkerMemory(lost_grace_s)
        self.field_motion, self.recover_s = field_motion, recover_s
        self._level_uv: tuple[float, float] | None = None
        self._level_at_s = 0.0
        self._history = TelemetryHistory()
        # the pad's last sighting: (seen, level, time)
        self._last: tuple[tuple[float, float], tuple[float, float] | None, float] | None = None
        self._window: deque[tuple[tuple[float, float] | None, int, np.ndarray]] = deque()
        self._changed = False
        self.returns = 0.0
        self.decisions = 0
        self.td_errors: list[float] = []

    def bind(self, rng: np.random.Generator) -> PolicyHover:
        """Take the episode's controller generator (a controller factory for run_episode)."""
        self.rng = rng
        return self

    def step(
        self,
        observation: Observation | None,
        telemetry: Telemetry,
        pilot: PilotInput | None,
        now_s: float,
    ) -> Decision:
        self._history.push(now_s, telemetry)
        seen = self.memory.marker(observation, now_s)
        cell = None if seen is None else cell_of(self.grid, *seen)
        zone = zone_of(self.grid, CameraName.DOWN, cell)
        self._track(observation, telemetry, seen)
        if self._action is not None and cell != self._cell:
            self._pending += transition_rewards(self._zone, zone)
            self._changed = True
        held = now_s - self._since_s
        due = (self._changed and held >= self.min_hold_s - 1e-9) or held >= self.max_hold_s - 1e-9
        if self._action is None or zone == Zone.LOST or due:
            self._decide(seen, zone, now_s)
        self._cell, self._zone = cell, zone
        return self._decision(telemetry, seen, cell, zone, now_s)

    def _track(
        self,
        observation: Observation | None,
        telemetry: Telemetry,
        seen: tuple[float, float] | None,
    ) -> None:
        """The pad's position with the vehicle's roll and pitch removed (those of the frame's
        capture; taken when a frame arrives, held through short gaps) and its last
        sighting."""
        if seen is None:
            self._level_uv = None
            return
        if observation is not None and observation.camera is CameraName.DOWN:
            then = self._history.at(observation.stamp_s, telemetry)
            uv = level_image_offset(observation.u, observation.v, then.roll_rad, then.pitch_rad)
            self._level_at_s = observation.stamp_s
            if uv is not None:
                self._level_uv = (min(max(uv[0], -1.0), 1.0), min(max(uv[1], -1.0), 1.0))
            self._last = (seen, self._level_uv, observation.stamp_s)

    def _decide(self, state: tuple[float, float] | None, zone: Zone, now_s: float) -> None:
        lost = zone == Zone.LOST
        if self._action is not None:
            self.returns += float(np.dot(self.policy.weights, self._pending))
            alive = 0.0 if lost else self.survival_reward
            r = self._pending + np.array([0.0, 0.0, alive])
            self._window.append((self._state, self._action, r))
            if self.learning:
                self._learn(state, lost)
        self._pending[:] = 0.0
        self._changed = False
        self._state, self._since_s = state, now_s
        rng = self.rng if self.explore else None
        self._action = None if lost else self.policy.act(state, rng)
        self.decisions += 1

    def _learn(self, state: tuple[float, float] | None, lost: bool) -> None:
        """n-step updates: the oldest decision of the window learns from the rewards of all
        decisions since (discounted) and the state now; a loss flushes the whole window."""
        gamma = self.policy.config.learner.gamma
        while self._window and (lost or len(self._window) >= self.n_step):
            s0, a0, _ = self._window[0]
            total = np.zeros(3)
            for k, (_, _, rk) in enumerate(self._window):
                total += gamma**k * rk
            rewards = (float(total[0]), float(total[1]), float(total[2]))
            self.td_errors.append(self.policy.learn(s0, a0, rewards, state, terminal=lost))
            self._window.popleft()

    def _decision(
        self,
        telemetry: Telemetry,
        seen: tuple[float, float] | None,
        cell: int | None,
        zone: Zone,
        now_s: float,
    ) -> Decision:
        climb = (
            telemetry.altitude_m - self.altitude_m if math.isfinite(telemetry.altitude_m) else 0.0
        )
        down = max(-0.5, min(0.5, 0.8 * climb))
        reasons: tuple[str, ...] = ()
        if self._action is None:
            move, reasons = self._recovery(now_s)
            sp = Setpoint(move.forward_m_s, move.right_m_s, down)
            phase = Phase.LOST
        else:
            fwd, right = self.policy.direction(self._action)
            move = Move(fwd * self.speed_m_s, right * self.speed_m_s, 0.0)
            if self.safety is not None:
                verdict = shape(
                    self.safety,
                    CameraName.DOWN,
                    Mode.AUTONOMOUS,
                    move,
                    seen,
                    self.grid.goal_uv(CameraName.DOWN),
                    level_marker=self._level_now(telemetry, now_s) if self.field_motion else None,
                    marker_rate=self._rate(telemetry) if self.field_motion else None,
                )
                move, reasons = verdict.move, verdict.reasons
            sp = Setpoint(move.forward_m_s, move.right_m_s, down)
            phase = Phase.ALIGN
        return Decision(
            sp,
            phase,
            Mode.AUTONOMOUS,
            Authority.AUTONOMY,
            CameraName.DOWN,
            cell=cell,
            deviation=int(zone),
            reasons=reasons,
        )

    def _level_now(self, telemetry: Telemetry, now_s: float) -> tuple[float, float] | None:
        """The levelled pad position moved on by the image velocity since its frame."""
        return moved_on(self._level_uv, self._rate(telemetry), now_s - self._level_at_s)

    @staticmethod
    def _rate(telemetry: Telemetry) -> tuple[float, float] | None:
        return marker_rate(telemetry.v_forward_m_s, telemetry.v_right_m_s, telemetry.altitude_m)

    def _recovery(self, now_s: float) -> tuple[Move, tuple[str, ...]]:
        """Lost: for ``recover_s`` after the last sighting the safety layer's field (attraction
        and repulsion) keeps acting on the pad's last position (it is most likely just
        beyond the border it was last seen near; as the assistive field does); then hover."""
        last = self._last
        if self.safety is None or last is None or now_s - last[2] > self.recover_s + 1e-9:
            return Move(), ()
        uv = last[1] if self.field_motion and last[1] is not None else last[0]
        f, r = field_velocity(self.safety, CameraName.DOWN, *uv, self.grid.goal_uv(CameraName.DOWN))
        return Move(f, r, 0.0), ("lost: the field acts on the pad's last position",)


def training_hover(
    policy: DronePolicy, config: TrainingConfig, *, learn: bool, explore: bool | None = None
) -> PolicyHover:
    """The flier of a training episode (``learn``) or of a held-out check of one, with the
    training's hover settings (the survival reward and n-step window only shape learning)."""
    return PolicyHover(
        policy,
        None,
        learn=learn,
        explore=explore,
        speed_m_s=config.speed_m_s,
        altitude_m=config.altitude_m,
        max_hold_s=config.max_hold_s,
        min_hold_s=config.min_hold_s,
        survival_reward=config.survival_reward,
        n_step=config.n_step,
    )


def hover_options(config: TrainingConfig, perception: str | None = None) -> EpisodeOptions:
    return EpisodeOptions(
        config.scenario,
        max_transitions=config.transitions,
        start_camera=CameraName.DOWN,
        start_armed=True,
        perception=perception or config.perception,
        stop_phases=frozenset({Phase.LOST}),
    )


@dataclass(frozen=True)
class EpisodeStats:
    episode: int
    scalar_return: float
    transitions: int
    reached: int
    lost: int
    first_reach: int | None
    duration_s: float


@dataclass(frozen=True)
class TrainingResult:
    policy: DronePolicy
    curve: tuple[EpisodeStats, ...]
    simulated_s: float

    def record(self, config: TrainingConfig) -> dict[str, object]:
        """How the policy was trained (goes into the policy file's metadata)."""
        last = self.curve[-min(len(self.curve), 50) :]
        return {
            "trainer": "sim.closedloop.training.train",
            "episodes": config.episodes,
            "seed": config.seed,
            "grid": config.grid,
            "actions": config.actions,
            "transitions_per_episode": config.transitions,
            "speed_m_s": config.speed_m_s,
            "altitude_m": config.altitude_m,
            "max_hold_s": config.max_hold_s,
            "min_hold_s": config.min_hold_s,
            "n_step": config.n_step,
            "survival_reward": config.survival_reward,
            "learner": dataclasses.asdict(config.learner()),
            "perception": config.perception,
            "scenario": "HOVER_SCENARIO (default wind 1 m/s + gusts 0.4 m/s, 2 s; start "
            "0-0.45 m from the pad at 1.2 m)",
            "simulated_s": round(self.simulated_s, 1),
            "last_50_mean_return": float(np.mean([e.scalar_return for e in last])),
            "last_50_mean_lost": float(np.mean([e.lost for e in last])),
        }


def train(
    config: TrainingConfig,
    progress: Callable[[EpisodeStats], None] | None = None,
    policy: DronePolicy | None = None,
) -> TrainingResult:
    """Train a policy over ``config.episodes`` seeded episodes (episode i flies seed
    ``config.seed * 100_000 + i``); ``progress`` is called after every episode."""
    pol = policy if policy is not None else DronePolicy(config.policy_config())
    options = hover_options(config)
    curve: list[EpisodeStats] = []
    simulated = 0.0
    for i in range(config.episodes):
        flier = training_hover(pol, config, learn=True)
        result = run_episode(config.seed * 100_000 + i, flier.bind, options)
        stats = _stats(i, result, flier)
        simulated += result.duration_s
        curve.append(stats)
        if progress is not None:
            progress(stats)
    return TrainingResult(pol, tuple(curve), simulated)


def hand_policy(config: TrainingConfig) -> DronePolicy:
    """The hand-written baseline: in every cell, the action that points most at the pad."""
    pol = DronePolicy(config.policy_config())
    n = config.grid
    for row in range(n):
        for col in range(n):
            u, v = -1.0 + (col + 0.5) * 2.0 / n, -1.0 + (row + 0.5) * 2.0 / n
            # the pad right of centre: fly right; above it (v < 0): fly forward
            scores = [f * -v + r * u for f, r in pol.directions]
            pol.w[row * n + col, int(np.argmax(scores))] = 5.0
    return pol


def baseline_stats(
    config: TrainingConfig, policy: DronePolicy, seeds: range, explore: bool = False
) -> dict[str, float]:
    """Mean task return (without the survival offset), goal entries and losses per episode
    of ``policy`` (greedy, or with its exploration: a fresh policy explores uniformly)."""
    options = hover_options(config)
    rows = []
    for seed in seeds:
        flier = training_hover(policy, config, learn=False, explore=explore)
        result = run_episode(seed, flier.bind, options)
        rows.append(
            (
                flier.returns,
                result.transitions.reached,
                result.transitions.lost,
                result.transitions.count,
            )
        )
    mean = np.mean(np.array(rows, dtype=np.float64), axis=0)
    return {
        "return": float(mean[0]),
        "reached": float(mean[1]),
        "lost": float(mean[2]),
        "transitions": float(mean[3]),
    }


def _stats(i: int, result: EpisodeResult, flier: PolicyHover) -> EpisodeStats:
    t = result.transitions
    return EpisodeStats(
        i, flier.returns, t.count, t.reached, t.lost, t.first_reach, result.duration_s
    )
