"""The closed loop in process: vehicle model + pure autopilot + one camera at 30 Hz.

Run: ``.venv/bin/python bench/bench_sitl_inprocess.py [--seconds S] [--repeats R]``

No sockets and no byte encoding: MAVLink messages go to :class:`sim.autopilot.Autopilot`
as objects, as the SITL process hands them over after decoding. A pre-roll (not timed)
arms the PX4 personality, takes off to 3 m beside the landing box and switches to
OFFBOARD. Then, for ``--seconds`` of simulated time, every 1/30 s:

1. the downward camera renders a frame at the vehicle's true pose (``sim.render.render``),
2. a controller turns the pad's position in that frame into a body-frame velocity setpoint
   (SET_POSITION_TARGET_LOCAL_NED, BODY_NED) that keeps the pad at a point circling the
   image centre, descending to 1.5 m, so the vehicle keeps moving,
3. the autopilot steps to the next frame time (its 50 Hz loop, the model at 200 Hz, wind
   with Gauss–Markov gusts and a lane) and returns its telemetry messages.

The pad's position comes from the frame's ground truth (the goal row: model + autopilot +
camera), or from ``vision.detect.PadDetector`` on the image (the loop closed through
vision). The baseline in the same run is the physics alone: the vehicle model flying the
same 30 Hz velocity commands with ``advance`` and no autopilot and no camera. Each case
reports the best of ``--repeats`` runs in CPU time. Goal: closed loop with one
camera at 30 Hz >= 20x real time in process.
"""

from __future__ import annotations

import argparse
import math
import platform
import shlex
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim.autopilot import Autopilot, AutopilotConfig, mav
from sim.render import (
    DOWNWARD_MOUNT,
    Camera,
    CameraConfig,
    RealismConfig,
    RenderedFrame,
    World,
    WorldConfig,
    build_world,
    random_distractors,
    render,
)
from sim.vehicle import CrossWindLane, VehicleModel, VehicleModelConfig, VelocityBody, WindConfig
from vision.detect import PadDetector

FRAME_HZ = 30.0
GOAL = 20.0
BODY_VELOCITY = 0xDC7  # SET_POSITION_TARGET type mask: velocity only
NAN = math.nan


def wind() -> WindConfig:
    lane = CrossWindLane(north_min_m=-3.0, north_max_m=3.0, push_east_m_s=0.4, on_probability=0.2)
    return WindConfig(steady_north_m_s=0.3, gust_model="gauss_markov", gust_sigma_m_s=0.2,
                      gust_sigma_down_m_s=0.05, lanes=(lane,))  # fmt: skip


def command(cmd: int, *params: float) -> Any:
    p = [*params, *[0.0] * (7 - len(params))]
    return mav.MAVLink_command_long_message(1, 1, cmd, 0, *p)


def body_velocity(forward: float, right: float, down: float) -> Any:
    return mav.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, mav.MAV_FRAME_BODY_NED, BODY_VELOCITY, 0, 0, 0, forward, right, down,
        0, 0, 0, 0, 0,
    )  # fmt: skip


def airborne(world: World, seed: int) -> Autopilot:
    """A PX4 autopilot in OFFBOARD at 3 m, 0.6 m south-west of the pad (not timed)."""
    rng = np.random.default_rng(seed)
    model = VehicleModel(VehicleModelConfig(wind=wind(), ground=world.config.ground_config()))
    start = model.initial_state(north_m=-0.6, east_m=-0.4, rng=rng)
    ap = Autopilot("px4", AutopilotConfig(), model=model, rng=rng, initial_state=start)
    alt = mav.MAVLink_param_set_message(1, 1, b"MIS_TAKEOFF_ALT", 3.0, 9)
    t = 0.0
    ap.step(t, [alt, command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)])
    ap.step(t, [command(mav.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, NAN)])
    while t < 12.0 or ap.flight.takeoff is not None:
        t += 0.05
        ap.step(t, [body_velocity(0.0, 0.0, 0.0)] if t > 10.0 else [])
    ap.step(t, [command(mav.MAV_CMD_DO_SET_MODE, 1, 6, 0)])
    if ap.mode != "OFFBOARD":
        raise RuntimeError(f"pre-roll did not reach OFFBOARD (mode {ap.mode})")
    return ap


def controller(t: float, pad_px: tuple[float, float] | None, height_m: float,
               size: tuple[int, int]) -> tuple[float, float, float]:  # fmt: skip
    """Body velocity (forward, right, down) keeping the pad on a circle round the centre."""
    w, h = size
    a = 2.0 * math.pi * t / 8.0
    target = (w / 2 + 0.2 * w * math.cos(a), h / 2 + 0.2 * h * math.sin(a))
    down = 0.3 * (height_m - 1.5)  # P on height towards 1.5 m (NED: + is down)
    if pad_px is None:
        return 0.0, 0.0, down
    gain = 1.2 * height_m / w  # px -> m/s, scaled by height (the ground moves slower higher)
    # the image's top edge points to the nose: +x is right, +y is aft
    return -gain * (pad_px[1] - target[1]), gain * (pad_px[0] - target[0]), down


Sensor = Callable[[RenderedFrame], tuple[float, float] | None]


def truth_sensor(frame: RenderedFrame) -> tuple[float, float] | None:
    corners = frame.pad_corners_px
    if corners is None:
        return None
    cx, cy = corners.mean(axis=0)
    w, h = frame.camera_model.width_px, frame.camera_model.height_px
    return (float(cx), float(cy)) if 0 <= cx < w and 0 <= cy < h else None


def detector_sensor(world: World, camera: Camera) -> Sensor:
    detector = PadDetector(world.layout, camera.model)

    def sense(frame: RenderedFrame) -> tuple[float, float] | None:
        det = detector.update(frame.image)
        return det.center_px if det is not None else None

    return sense


def closed_loop(ap: Autopilot, camera: Camera | None, world: World, sensor: Sensor | None,
                seconds: float, seed: int) -> tuple[float, float]:  # fmt: skip
    """(CPU s, fraction of frames with the pad sensed) flying ``seconds`` of simulated time."""
    rng = np.random.default_rng(seed + 100)
    t0, frames, seen = ap.time_s, round(seconds * FRAME_HZ), 0
    size = (camera.model.width_px, camera.model.height_px) if camera else (320, 240)
    c0 = time.process_time()
    for i in range(frames):
        t = t0 + i / FRAME_HZ
        pad = None
        if camera is not None and sensor is not None:
            pad = sensor(render(camera, ap.state, world, t, rng))
            seen += pad is not None
        setpoint = body_velocity(*controller(t, pad, -ap.state.down_m, size))
        ap.step(t + 1.0 / FRAME_HZ, [setpoint])
    return time.process_time() - c0, seen / frames


def physics_alone(world: World, seconds: float, seed: int) -> float:
    """CPU s of the vehicle model flying 30 Hz body-velocity commands (no autopilot)."""
    rng = np.random.default_rng(seed)
    model = VehicleModel(VehicleModelConfig(wind=wind(), ground=world.config.ground_config()))
    state = model.initial_state(north_m=-0.6, east_m=-0.4, height_above_surface_m=3.0, rng=rng)
    per_frame = model.steps_for(1.0 / FRAME_HZ)
    c0 = time.process_time()
    for i in range(round(seconds * FRAME_HZ)):
        a = 2.0 * math.pi * i / FRAME_HZ / 8.0
        state = model.advance(state, VelocityBody(0.3 * math.cos(a), 0.3 * math.sin(a), 0.0),
                              per_frame, rng)  # fmt: skip
    return time.process_time() - c0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0, help="simulated s per run")
    parser.add_argument("--repeats", type=int, default=3, help="runs per case; best is kept")
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()
    cv2.setNumThreads(1)
    print("command:", " ".join(shlex.quote(a) for a in [sys.executable, *sys.argv]))
    print(f"python {platform.python_version()} on {platform.machine()}, OpenCV "
          f"{cv2.__version__} on 1 thread, {args.seconds:g} simulated s per run, best of "
          f"{args.repeats} (CPU time)")  # fmt: skip
    config = WorldConfig(distractors=random_distractors(np.random.default_rng(args.seed), 8))
    world = build_world(config, np.random.default_rng(args.seed))
    base = min(physics_alone(world, args.seconds, args.seed) for _ in range(args.repeats))
    base_x = args.seconds / base
    print(f"{'case':<52} {'x real time':>11} {'vs physics':>10} {'pad seen':>8}")
    print(f"{'physics alone (model.advance per 30 Hz tick)':<52} {base_x:11.0f} {1.0:10.2f}")
    worst = math.inf
    for name, realism, use_camera, use_detector in (
        ("autopilot + physics, no camera", RealismConfig(), False, False),
        ("autopilot + physics + downward camera (plain)", RealismConfig(), True, False),
        ("... every realism effect on", RealismConfig.everything(), True, False),
        ("... plain, loop closed through PadDetector", RealismConfig(), True, True),
        ("... every effect, loop closed through PadDetector", RealismConfig.everything(), True,
         True),
    ):  # fmt: skip
        runs = []
        for _ in range(args.repeats):
            camera = Camera(CameraConfig(DOWNWARD_MOUNT, realism), np.random.default_rng(1))
            sensor = detector_sensor(world, camera) if use_detector else truth_sensor
            ap = airborne(world, args.seed)
            runs.append(closed_loop(ap, camera if use_camera else None, world, sensor,
                                    args.seconds, args.seed))  # fmt: skip
        cpu, seen = min(runs)
        x = args.seconds / cpu
        if use_camera and not use_detector:
            worst = min(worst, x)
        shown = f"{seen:8.0%}" if use_camera else ""
        print(f"{name:<52} {x:11.1f} {x / base_x:10.3f} {shown}")
    verdict = "meets" if worst >= GOAL else "MISSES"
    print(f"closed loop with one camera at 30 Hz (slowest realism, pad from ground truth): "
          f"{worst:.1f}x real time, {verdict} the {GOAL:.0f}x goal")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
