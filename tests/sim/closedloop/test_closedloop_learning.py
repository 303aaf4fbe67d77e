"""Training, the control modes and the rig's search skipping of the closed loop."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from control.drone_policy import DronePolicy
from control.grid import GridConfig
from control.policies import default_policy_path
from control.signals import CameraName, Mode, Observation, PilotInput, Telemetry
from sim.closedloop.modes import MarkerMemory, PilotHover
from sim.closedloop.scenario import DEFAULT_SCENARIO, ScenarioError
from sim.closedloop.training import (
    PolicyHover,
    TrainingConfig,
    baseline_stats,
    hand_policy,
)

TEL = Telemetry(0.0, 1.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, True, True)


def _obs(u: float, v: float, t: float) -> Observation:
    return Observation(CameraName.DOWN, u, v, 0.05, 1.0, t)


class _Recording(DronePolicy):
    def __init__(self) -> None:
        super().__init__(TrainingConfig().policy_config())
        self.updates: list[tuple[object, int, tuple[float, float, float], object, bool]] = []

    def learn(self, state, action, rewards, next_state, terminal=False):  # type: ignore[no-untyped-def]
        self.updates.append((state, action, rewards, next_state, terminal))
        return 0.0


def test_a_decision_is_held_for_min_hold_and_n_step_updates_sum_discounted_rewards() -> None:
    policy = _Recording()
    flier = PolicyHover(
        policy,
        np.random.default_rng(0),
        learn=True,
        min_hold_s=0.5,
        max_hold_s=1.0,
        survival_reward=0.3,
        n_step=2,
    )
    # centre (goal, cell 13) -> right interior cell at 0.1 s -> centre again at 0.7 s
    path = [(0.0, 0.0, 0.0), (0.1, 0.3, 0.0), (0.7, 0.0, 0.0), (1.8, 0.0, 0.0)]
    for t, u, v in path:
        flier.step(_obs(u, v, t), TEL, None, t)
    assert flier.decisions == 3  # 0.0; not at 0.1 (held); 0.7 (changed, held long enough)...
    assert policy.updates == [] or len(policy.updates) == 1
    flier.step(None, TEL, None, 2.0)  # lost: a terminal flush of the whole window
    last = policy.updates[-1]
    assert last[4] is True and last[3] is None
    first = policy.updates[0]
    gamma = policy.config.learner.gamma
    # first decision: safe entry (0) then goal (+1) in its hold, + survival; then gamma * next
    assert first[2][0] == pytest.approx(1.0 + gamma * 0.0)
    assert first[2][2] == pytest.approx(0.3 + gamma * 0.3)


def test_the_shipped_policy_flies_the_hover_task_far_better_than_random() -> None:
    config = TrainingConfig()
    seeds = range(700_000, 700_006)
    trained, _ = DronePolicy.load(default_policy_path())
    good = baseline_stats(config, trained, seeds)
    rand = baseline_stats(config, DronePolicy(config.policy_config()), seeds, explore=True)
    hand = baseline_stats(config, hand_policy(config), seeds)
    assert rand["lost"] >= 0.8 and rand["reached"] < 1.5
    assert good["lost"] <= 0.5 and good["reached"] >= 3.0
    assert good["transitions"] > 3 * rand["transitions"]
    assert hand["reached"] >= 3.0  # the baseline works, so the comparison means something


def test_assistive_mode_damps_a_pilot_pushing_the_pad_out_manual_does_not() -> None:
    sticks = PilotInput(forward=0.0, right=-1.0, up=0.0, yaw=0.0, stamp_s=0.0)
    obs = _obs(0.95, 0.0, 0.0)  # pad at the right border; flying left pushes it out
    manual = PilotHover(Mode.MANUAL).step(obs, TEL, sticks, 0.0).setpoint
    assisted = PilotHover(Mode.ASSISTIVE).step(obs, TEL, sticks, 0.0).setpoint
    assert manual.right_m_s == pytest.approx(-1.2)
    assert assisted.right_m_s > -0.05  # damped to nothing (and the field pulls right)
    with pytest.raises(ValueError, match="manual or assistive"):
        PilotHover(Mode.AUTONOMOUS)


def test_the_gpfmorl_hover_recovers_towards_the_last_sighting_then_hovers() -> None:
    from control.safety import HOVER_FIELD

    trained, _ = DronePolicy.load(default_policy_path())
    flier = PolicyHover(
        trained, None, learn=False, safety=HOVER_FIELD, lost_grace_s=0.25,
        field_motion=True, recover_s=2.0,
    )  # fmt: skip
    flier.step(_obs(0.0, -0.9, 0.0), TEL, None, 0.0)  # near the top: the pad is ahead
    lost = flier.step(None, TEL, None, 0.5)
    assert lost.deviation == 3 and lost.setpoint.forward_m_s > 0.2  # flies towards it
    assert any("last position" in r for r in lost.reasons)
    later = flier.step(None, TEL, None, 2.5)
    assert later.setpoint.forward_m_s == 0.0 and later.setpoint.right_m_s == 0.0
    plain = PolicyHover(trained, None, learn=False, safety=HOVER_FIELD, lost_grace_s=0.25)
    plain.step(_obs(0.0, -0.9, 0.0), TEL, None, 0.0)
    assert plain.step(None, TEL, None, 0.5).setpoint.forward_m_s == 0.0  # recover_s 0: hover


def test_the_motion_aware_field_sees_past_the_tilt_and_ahead_of_the_motion() -> None:
    from control.safety import HOVER_FIELD

    # pitched 6 degrees nose up: the picture puts a pad that is 0.35 behind at 0.65
    tilted = replace(TEL, pitch_rad=math.radians(6.0))
    obs = _obs(0.0, 0.65, 0.0)
    still = PilotInput(forward=0.0, right=0.0, up=0.0, yaw=0.0, stamp_s=0.0)
    naive = PilotHover(Mode.ASSISTIVE, field=HOVER_FIELD).step(obs, tilted, still, 0.0)
    aware = PilotHover(Mode.ASSISTIVE, field=HOVER_FIELD, field_motion=True)
    calm = aware.step(obs, tilted, still, 0.0)
    assert naive.setpoint.forward_m_s < calm.setpoint.forward_m_s < 0.0  # gentler pull back
    # the vehicle flying forward fast carries the pad out of the bottom: the field brakes
    flying = replace(TEL, v_forward_m_s=0.8)
    braking = PilotHover(Mode.ASSISTIVE, field=HOVER_FIELD, field_motion=True)
    b = braking.step(_obs(0.0, 0.3, 0.0), flying, still, 0.0).setpoint
    unaware = PilotHover(Mode.ASSISTIVE, field=HOVER_FIELD).step(
        _obs(0.0, 0.3, 0.0), flying, still, 0.0
    )
    assert b.forward_m_s < unaware.setpoint.forward_m_s < 0.0


def test_a_detection_gap_shorter_than_the_grace_is_not_a_loss() -> None:
    memory = MarkerMemory(0.25)
    assert memory.marker(_obs(0.2, -0.1, 0.0), 0.0) == (0.2, -0.1)
    assert memory.marker(None, 0.2) == (0.2, -0.1)
    assert memory.marker(None, 0.3) is None
    assert memory.marker(_obs(math.nan, 0.0, 0.4), 0.4) is None


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("frame_latency_s", (0.12, 0.06)),
        ("frame_latency_s", (-0.01, 0.1)),
        ("frame_latency_s", (0.0, math.inf)),
        ("link_latency_s", -0.02),
        ("link_latency_s", math.nan),
    ],
)
def test_a_latency_that_cannot_be_is_a_scenario_error(field: str, value: object) -> None:
    with pytest.raises(ScenarioError, match=field):
        replace(DEFAULT_SCENARIO, **{field: value})


def test_bad_training_settings_say_what_to_fix() -> None:
    for kwargs, match in (
        ({"min_hold_s": 2.0}, "min_hold_s"),
        ({"n_step": 0}, "n_step"),
        ({"exploration": "greedy"}, "exploration"),
        ({"survival_reward": -1.0}, "survival_reward"),
    ):
        with pytest.raises(ValueError, match=match):
            TrainingConfig(**kwargs)  # type: ignore[arg-type]
    assert GridConfig(n=5).n_cells == 25
