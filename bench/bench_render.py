"""Camera rendering speed of the SITL: ms per frame and the real-time factor at 30 Hz.

Run: ``.venv/bin/python bench/bench_render.py [--frames N] [--repeats R] [--threads T]``

Flies the vehicle model (200 Hz, steady wind) past the landing box with the pad in view: a
circling descent for the downward camera, an approach for the forward one; renders each
camera along its flight, 30 frames per simulated second, with each realism effect on its
own and all together. Reports, per case, the best of ``--repeats`` runs (the
least disturbed by other load): wall and CPU milliseconds per frame, frames per second,
and the real-time factor at 30 Hz, for rendering alone and for the closed loop's sensing
side in process: physics at 200 Hz plus one camera at 30 Hz (plus the tracking detector,
``vision.detect.PadDetector.update``, in the last column). Goal: the closed loop
with one camera at 30 Hz >= 20x real time, so a frame must cost well under 1.6 ms.
Anchor: PyBullet-based drone simulators render a 320x240 frame in about 16 ms.
"""

from __future__ import annotations

import argparse
import math
import platform
import shlex
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim.render import (
    DOWNWARD_MOUNT,
    FORWARD_MOUNT,
    Camera,
    CameraConfig,
    CameraMount,
    DistortionConfig,
    ExposureConfig,
    MotionBlurConfig,
    NoiseConfig,
    RealismConfig,
    ReflectionConfig,
    VehiclePose,
    World,
    WorldConfig,
    build_world,
    random_distractors,
    render,
)
from sim.vehicle import VehicleModel, VehicleModelConfig, VelocityNed, WindConfig
from vision.detect import PadDetector

FRAME_HZ = 30.0
GOAL = 20.0
REALISM = {
    "plain": RealismConfig(),
    "noise": RealismConfig(noise=NoiseConfig()),
    "motion blur": RealismConfig(motion_blur=MotionBlurConfig()),
    "exposure": RealismConfig(exposure=ExposureConfig()),
    "reflections": RealismConfig(reflections=ReflectionConfig()),
    "distortion": RealismConfig(distortion=DistortionConfig()),
    "everything": RealismConfig.everything(),
}


def flight(
    world: World, mount: CameraMount, frames: int, seed: int
) -> tuple[list[VehiclePose], float]:
    """Poses at 30 Hz with the pad in view, and physics CPU seconds per frame.

    Downward camera: a descent from 3 m to 0.8 m above the box, circling its centre once
    every 4 s at 0.15 times the height. Forward camera: an approach from 5 m south at 1 m, flying
    north at up to 1 m/s, stopping 2.2 m short. Both in a 0.5 m/s steady wind.
    """
    ground = world.config.ground_config()
    wind = WindConfig(steady_north_m_s=0.5)
    model = VehicleModel(VehicleModelConfig(wind=wind, ground=ground))
    rng = np.random.default_rng(seed)
    down = mount.tilt_down_deg > 45.0
    start = (0.45, 0.0, 3.3) if down else (-5.0, 0.0, 1.0)
    state = model.initial_state(
        north_m=start[0], east_m=start[1], height_above_surface_m=start[2], rng=rng
    )
    per_frame = model.steps_for(1.0 / FRAME_HZ)
    poses = []
    t0 = time.process_time()
    for i in range(frames):
        t = i / FRAME_HZ
        if down:
            a = 2.0 * math.pi * t / 4.0
            above_box = 3.0 - 2.2 * i / frames
            r = 0.15 * above_box
            target = (r * math.cos(a), r * math.sin(a), -(0.3 + above_box))
        else:
            target = (-5.0 + min(2.8, 1.0 * t), 0.0, -1.0)
        north, east, down_m = state.position_ned
        gain = 1.2  # per second: a P loop on position
        command = VelocityNed(
            gain * (target[0] - north), gain * (target[1] - east), gain * (target[2] - down_m)
        )
        state = model.advance(state, command, per_frame, rng)
        poses.append(VehiclePose.of(state))
    return poses, (time.process_time() - t0) / frames


def time_camera(
    camera: Camera, world: World, poses: list[VehiclePose], seed: int
) -> tuple[float, float]:
    """(wall, CPU) seconds per frame, rendering along ``poses``."""
    rng = np.random.default_rng(seed)
    t0, c0 = time.perf_counter(), time.process_time()
    for i, pose in enumerate(poses):
        render(camera, pose, world, i / FRAME_HZ, rng)
    return (time.perf_counter() - t0) / len(poses), (time.process_time() - c0) / len(poses)


def time_detector(camera: Camera, world: World, poses: list[VehiclePose]) -> tuple[float, float]:
    """CPU seconds per frame of the tracking detector on this camera's plain frames, and
    the fraction of frames in which it found the pad."""
    rng = np.random.default_rng(0)
    frames = [render(camera, p, world, i / FRAME_HZ, rng).image for i, p in enumerate(poses)]
    detector = PadDetector(world.layout, camera.model)
    c0 = time.process_time()
    found = sum(detector.update(frame) is not None for frame in frames)
    return (time.process_time() - c0) / len(frames), found / len(frames)


def factor(seconds_per_frame: float) -> float:
    return 1.0 / (FRAME_HZ * seconds_per_frame)


def bench_mount(world: World, mount: CameraMount, args: argparse.Namespace) -> float:
    """Print one camera's rows; return the slowest render + physics real-time factor."""
    poses, physics_s = flight(world, mount, args.frames, args.seed)
    plain = Camera(CameraConfig(mount), np.random.default_rng(1))
    detect_s, seen = time_detector(plain, world, poses)
    print(f"{mount.name}: physics {physics_s * 1e3:.3f} ms CPU per 30 Hz frame (7 steps "
          f"at 200 Hz); detector {detect_s * 1e3:.2f} ms CPU per frame, "
          f"pad found in {seen:.0%}")  # fmt: skip
    worst = math.inf
    for name, realism in REALISM.items():
        camera = Camera(CameraConfig(mount, realism), np.random.default_rng(1))
        runs = [time_camera(camera, world, poses, args.seed) for _ in range(args.repeats)]
        wall, cpu = min(r[0] for r in runs), min(r[1] for r in runs)
        loop = factor(cpu + physics_s)
        worst = min(worst, loop)
        with_detector = factor(cpu + physics_s + detect_s)
        print(f"{mount.name:<9} {name:<12} {wall * 1e3:8.3f} {cpu * 1e3:7.3f} {1 / wall:6.0f} "
              f"{factor(wall):6.1f} {loop:6.1f} {with_detector:8.1f}")  # fmt: skip
    return worst


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=450, help="frames per run (30 per sim s)")
    parser.add_argument("--repeats", type=int, default=5, help="runs per case; best is kept")
    parser.add_argument("--threads", type=int, default=1, help="cv2.setNumThreads")
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()
    cv2.setNumThreads(args.threads)
    command = " ".join(shlex.quote(a) for a in [sys.executable, *sys.argv])
    print(f"command: {command}")
    print(f"python {platform.python_version()} on {platform.machine()}, "
          f"OpenCV {cv2.__version__} on {args.threads} thread(s), "
          f"{args.frames} frames per run, best of {args.repeats}")  # fmt: skip
    config = WorldConfig(distractors=random_distractors(np.random.default_rng(args.seed), 8))
    t0 = time.perf_counter()
    world = build_world(config, np.random.default_rng(args.seed))
    print(f"world built in {time.perf_counter() - t0:.2f} s (textures: floor, box faces, 8 decals)")
    print("x RT = simulated s per wall s at 30 frames per simulated s; 'loop' adds physics,")
    print("'loop+det' also the tracking detector (CPU times, which other load does not inflate)")
    header = ("camera", "realism", "ms/frame", "cpu ms", "fps", "x RT", "loop", "loop+det")
    print("{:<9} {:<12} {:>8} {:>7} {:>6} {:>6} {:>6} {:>8}".format(*header))
    worst = bench_mount(world, DOWNWARD_MOUNT, args)
    bench_mount(world, FORWARD_MOUNT, args)
    verdict = "meets" if worst >= GOAL else "MISSES"
    print(
        f"downward camera, slowest realism: render + physics at {worst:.1f}x real time "
        f"({verdict} the {GOAL:.0f}x goal; detector and controller not included)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
