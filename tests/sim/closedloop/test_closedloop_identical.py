"""What flies stays what flies: the closed loop's frames, detections, ground truth and
decisions are bit for bit those recorded before the renderer and the perception were made
faster.

Each flight is the default scenario's, with the shipped policy: every frame the rig renders
(whole or only the tracked window), what the perception made of it, what the renderer's
ground truth said, and every decision, hashed. A change that makes the simulation cheaper
must leave all four digests as they are; one that changes what flies must say so here, with
the digests it changes to and the evaluation it was checked against. The digests are those of
this project's pinned libraries (OpenCV, numpy): an upgrade that moves them changes what flies
too, and is checked the same way.
"""

from __future__ import annotations

import hashlib
import struct
from dataclasses import replace

import numpy as np
import pytest

from control.autonomy import Autonomy, AutonomyConfig
from control.drone_policy import DronePolicy
from control.policies import default_policy_path
from control.signals import CameraName, Observation
from sim.closedloop import episode
from sim.closedloop.episode import EpisodeOptions, run_episode
from sim.closedloop.flights import StartedAutonomy, single_threaded_opencv
from sim.closedloop.perception import FrameTruth, RenderedCameras
from sim.closedloop.scenario import DEFAULT_SCENARIO
from sim.vehicle import VehicleState

pytestmark = pytest.mark.slow

# seed -> simulated seconds flown (None: to the end) and the digests of frames, detections,
# ground truth and decisions
_K = ("frames", "detections", "truth", "decisions")
GOLDEN: dict[int, tuple[float | None, dict[str, str]]] = {
    2: (25.0, dict(zip(_K, ("6f71638f7d8fc0ac", "c98115e9331b5b6a", "8635bdd1b1ae5cd6",
                            "52bae214056e55ae"), strict=True))),
    3: (None, dict(zip(_K, ("9978bd50757b00d0", "4625d4eaa4102042", "02c42ae896304e52",
                            "fbeff6ca7ce196ff"), strict=True))),
    6: (None, dict(zip(_K, ("032c4c6a9801b750", "ebf4d2a701afb167", "71a9ba73f2718e5e",
                            "092585b3360ca80a"), strict=True))),
}  # fmt: skip
# changed by the camera's velocity fix shrinking a correction within its own noise
# (control.history.OffsetRate.shrink, then its prior spread for a fresh start's first
# corrections) and the bundled PX4's own MPC_XY_P (0.95/s) in the
# autopilot shell's LAND: what flies changed; 100 seeds re-measured, docs/benchmarks.md.
# Before, the quicker velocity-fix filter and the search closing in on a far estimate
# changed them; the cheaper renderer and detector merged since left all twelve as they were


class _Digests:
    def __init__(self) -> None:
        self.h = {k: hashlib.sha256() for k in _K}
        self.counts = {"frames": 0, "windowed": 0, "deep_runs": 0, "retries": 0}


def _floats(*values: float | None) -> bytes:
    return b"".join(b"\xff" if v is None else struct.pack("<d", v) for v in values)


def _recording_rig(digests: _Digests) -> type[RenderedCameras]:
    class Recording(RenderedCameras):
        def see(
            self, camera: CameraName, state: VehicleState, rng: np.random.Generator
        ) -> tuple[Observation | None, FrameTruth]:
            obs, seen = super().see(camera, state, rng)
            frame = self.last_frame
            assert frame is not None
            h = digests.h
            h["frames"].update(str((camera, frame.image.shape, frame.window)).encode())
            h["frames"].update(np.ascontiguousarray(frame.image).tobytes())
            if obs is None:
                h["detections"].update(b"none")
            else:
                h["detections"].update(
                    _floats(obs.u, obs.v, obs.area, obs.confidence, obs.stamp_s, obs.distance_m)
                )
            h["truth"].update(repr(seen).encode())
            digests.counts["frames"] += 1
            digests.counts["windowed"] += frame.window is not None
            digests.counts["deep_runs"] = self.perception.deep_runs
            digests.counts["retries"] = self.whole_frame_retries
            return obs, seen

    return Recording


def fly_digests(seed: int, max_flight_s: float | None) -> tuple[dict[str, str], dict[str, int]]:
    """The four digests of one default-scenario landing (cut at ``max_flight_s``)."""
    single_threaded_opencv()
    policy, _ = DronePolicy.load(default_policy_path())
    scenario = DEFAULT_SCENARIO
    if max_flight_s is not None:
        scenario = replace(scenario, max_flight_s=max_flight_s)
    digests = _Digests()

    def factory(rng: np.random.Generator) -> StartedAutonomy:
        return StartedAutonomy(Autonomy(AutonomyConfig(), policy=policy, strict=True))

    names = vars(episode)  # the rig the flight builds, recording what it sees
    names["RenderedCameras"] = _recording_rig(digests)
    try:
        result = run_episode(seed, factory, EpisodeOptions(scenario, perception="rendered"))
    finally:
        names["RenderedCameras"] = RenderedCameras
    log = result.log
    d = digests.h["decisions"]
    for array in (log.time_s, log.frame_s, log.setpoint, log.north_m, log.east_m, log.cell):
        d.update(np.ascontiguousarray(array).tobytes())
    d.update(repr((log.phase, log.camera, log.authority, result.events, result.outcome)).encode())
    d.update(_floats(result.touchdown_north_m, result.touchdown_east_m, result.duration_s))
    return {k: v.hexdigest()[:16] for k, v in digests.h.items()}, digests.counts


@pytest.mark.parametrize("seed", sorted(GOLDEN))
def test_the_flight_is_bit_for_bit_what_it_was(seed: int) -> None:
    max_flight_s, expected = GOLDEN[seed]
    got, counts = fly_digests(seed, max_flight_s)
    assert counts["windowed"] > 0 and counts["deep_runs"] > 0  # both kinds of frame flown
    assert got == expected, f"seed {seed}: {got} (counts {counts})"


if __name__ == "__main__":  # print the digests of the seeds below
    import sys

    for arg in sys.argv[1:]:
        s, _, cut = arg.partition(":")
        print(s, cut or None, *fly_digests(int(s), float(cut) if cut else None), flush=True)
