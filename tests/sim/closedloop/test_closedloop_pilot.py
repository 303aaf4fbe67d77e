"""The simulated pilot: late by its reaction delay, noisy, proportional, seeded."""

from __future__ import annotations

import math

import numpy as np
import pytest

from control.signals import CameraName, Telemetry
from sim.closedloop.pilot import PilotConfig, SimulatedPilot

TEL = Telemetry(0.0, 1.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, True, True)


def _fly(
    pilot: SimulatedPilot,
    offsets: list[tuple[float, tuple[float, float] | None]],
    camera: CameraName = CameraName.DOWN,
) -> list[tuple[float, float, float, float, float]]:
    out = []
    for t, off in offsets:
        s = pilot.sticks(camera, off, TEL, t)
        out.append((t, s.forward, s.right, s.up, s.yaw))
    return out


def _ticks(duration_s: float, offset_of):  # type: ignore[no-untyped-def]
    return [(k / 30.0, offset_of(k / 30.0)) for k in range(round(duration_s * 30))]


def test_the_pilot_reacts_only_after_the_delay_and_in_proportion() -> None:
    cfg = PilotConfig(reaction_delay_s=0.5, perception_noise=0.0, gain=1.5, update_period_s=0.1)
    pilot = SimulatedPilot(cfg, np.random.default_rng(0))
    out = _fly(pilot, _ticks(3.0, lambda t: (0.0, 0.0) if t < 1.0 else (0.4, -0.2)))
    moving = [t for t, f, r, _, _ in out if abs(f) + abs(r) > 0]
    assert moving and 1.5 - 1e-9 <= moving[0] <= 1.5 + 0.1 + 1e-9  # delay + one update period
    _, f, r, up, yaw = out[-1]
    assert r == pytest.approx(1.5 * 0.4) and f == pytest.approx(1.5 * 0.2)  # pad above: forward
    assert up == 0.0 and yaw == 0.0


def test_on_the_forward_camera_the_pilot_yaws_towards_the_pad() -> None:
    cfg = PilotConfig(reaction_delay_s=0.0, perception_noise=0.0, gain=1.0)
    out = _fly(
        SimulatedPilot(cfg, np.random.default_rng(0)),
        _ticks(1.0, lambda t: (0.5, 0.3)),
        CameraName.FORWARD,
    )
    _, f, r, _, yaw = out[-1]
    assert yaw == pytest.approx(0.5) and r == 0.0 and f == pytest.approx(0.5)  # goal v 0.8


def test_the_pilot_remembers_a_lost_pad_then_lets_go() -> None:
    cfg = PilotConfig(reaction_delay_s=0.2, perception_noise=0.0, memory_s=1.0, update_period_s=0.1)
    out = _fly(
        SimulatedPilot(cfg, np.random.default_rng(0)),
        _ticks(4.0, lambda t: (0.6, 0.0) if t < 1.0 else None),
    )
    right = {round(t, 3): r for t, _, r, _, _ in out}
    assert right[1.5] > 0.5  # gone from the picture, still pushing towards it
    assert all(r == 0.0 for t, r in right.items() if t > 2.5)


def test_perception_noise_is_seeded_and_sized_as_configured() -> None:
    cfg = PilotConfig(
        reaction_delay_s=0.0, perception_noise=0.1, gain=1.0, deadband=0.0, update_period_s=1 / 30
    )

    def run(seed: int) -> np.ndarray:
        out = _fly(
            SimulatedPilot(cfg, np.random.default_rng(seed)), _ticks(40.0, lambda t: (0.3, 0.0))
        )
        return np.array([r for _, _, r, _, _ in out])

    a, b, c = run(5), run(5), run(6)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.mean(a) == pytest.approx(0.3, abs=0.02) and np.std(a) == pytest.approx(0.1, rel=0.15)


@pytest.mark.parametrize(
    "name", ["reaction_delay_s", "perception_noise", "gain", "update_period_s"]
)
def test_bad_pilot_settings_are_refused(name: str) -> None:
    with pytest.raises(ValueError, match=name):
        PilotConfig(**{name: -1.0 if name != "gain" else math.nan})
