"""Purity: the same inputs in the same simulated time give the same bytes, bit for bit."""

from __future__ import annotations

import numpy as np
from autopilot_harness import NAN, velocity_body, velocity_ned

from sim.autopilot import Autopilot, AutopilotLink, Codec, mav
from sim.vehicle import VehicleModel, VehicleModelConfig, WindConfig

SEED = 7


def fly(seed: int, slices: tuple[float, ...]) -> tuple[list[bytes], object]:
    """A gusty PX4 flight; ``slices`` is how the shell chops time into steps."""
    wind = WindConfig(steady_east_m_s=0.5, gust_model="gauss_markov", gust_sigma_m_s=0.4)
    model = VehicleModel(VehicleModelConfig(wind=wind))
    link = AutopilotLink(Autopilot("px4", model=model, rng=np.random.default_rng(seed)))
    gcs = Codec(255, 190)
    script = {
        0.5: mav.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),
        1.0: mav.MAVLink_command_long_message(1, 1, 22, 0, *[NAN] * 7),
        6.0: mav.MAVLink_command_long_message(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0),
    }
    frames: list[bytes] = []
    t, i = 0.0, 0
    while t < 10.0:
        t = round(t + slices[i % len(slices)], 9)
        i += 1
        due = [k for k in script if k <= t]
        for k in due:
            link.feed_datagram(gcs.encode(script.pop(k)))
        on_tenth = abs(t * 10.0 - round(t * 10.0)) < 1e-6  # where both slicings meet
        if 4.5 <= t < 8.0 and on_tenth:
            link.feed_datagram(gcs.encode(velocity_ned(0.5) if t < 7 else velocity_body(0.3)))
        frames.extend(link.step(t))
    return frames, link.autopilot.state


def test_same_seed_same_bytes() -> None:
    print(f"seed {SEED}")
    a_frames, a_state = fly(SEED, (0.05,))
    b_frames, b_state = fly(SEED, (0.05,))
    assert a_frames == b_frames
    assert a_state == b_state
    _, c_state = fly(SEED + 1, (0.05,))
    assert c_state != a_state  # the gusts do come from the generator


def test_ticks_do_not_depend_on_how_the_shell_slices_time() -> None:
    print(f"seed {SEED}")
    coarse_frames, coarse = fly(SEED, (0.1,))
    ragged_frames, ragged = fly(SEED, (0.02, 0.03, 0.05))
    assert coarse == ragged
    assert coarse_frames == ragged_frames
