"""Benchmark the helipad detector against OpenCV's full-frame ArucoDetector, same frames.

Renders a descent (the pad drifting, turning and growing in view) with ``vision.synth``,
then times, on one thread unless told otherwise:

* the baseline: ``cv2.aruco.ArucoDetector`` (DICT_4X4_1000, default parameters) on each
  whole frame, counting a frame as detected when it decodes any of the pad's fiducials;
* ``PadDetector.detect`` on each frame alone (cold start, no track);
* ``PadDetector.update`` along the sequence (tracking);
* tracking again at 1280x720.

Run: ``.venv/bin/python bench/bench_vision.py [--frames N] [--repeats R] [--threads T]``
"""

from __future__ import annotations

import argparse
import math
import shlex
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from vision.camera import CameraModel
from vision.detect import PadDetector
from vision.marker import PadLayout, helipad_layout
from vision.synth import Appearance, downward_pose, render_pad

Frame = NDArray[np.uint8]


def descent(camera: CameraModel, frames: int, seed: int) -> list[Frame]:
    """A descent from 6 m to 0.8 m over textured ground: drifting, yawing, slightly tilted,
    with blur and sensor noise."""
    layout = helipad_layout()
    rng = np.random.default_rng(seed)
    out = []
    for i in range(frames):
        s = i / max(frames - 1, 1)
        height = 6.0 * (0.8 / 6.0) ** s
        offset = (
            0.25 * math.sin(2.1 * s * math.pi) * height / 4,
            0.15 * math.cos(1.3 * s * math.pi) * height / 4,
        )
        pose = downward_pose(
            height, offset, yaw_deg=40.0 * s, tilt_deg=6.0, tilt_towards_deg=90 * s
        )
        look = Appearance(texture=60.0, noise_std=2.0, blur_sigma_px=0.6, supersample=2)
        image, _ = render_pad(layout, camera, pose, look, rng)
        out.append(image)
    return out


def timed(
    modes: Mapping[str, Callable[[Sequence[Frame]], int]], frames: Sequence[Frame], repeats: int
) -> dict[str, tuple[float, int]]:
    """Per mode: best-of-``repeats`` frames per second, and how many frames were detected.

    The modes take turns within each repeat, so a busy machine slows them alike.
    """
    best = dict.fromkeys(modes, math.inf)
    hits = dict.fromkeys(modes, 0)
    for _ in range(repeats):
        for mode, run in modes.items():
            start = time.perf_counter()
            hits[mode] = run(frames)
            best[mode] = min(best[mode], time.perf_counter() - start)
    return {mode: (len(frames) / best[mode], hits[mode]) for mode in modes}


def detectors(layout: PadLayout) -> dict[str, Callable[[Sequence[Frame]], int]]:
    """The contestants; each returns how many frames it found the pad in."""
    ids = set(layout.by_id)
    baseline = cv2.aruco.ArucoDetector(
        cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_1000), cv2.aruco.DetectorParameters()
    )

    def run_baseline(frames: Sequence[Frame]) -> int:
        hits = 0
        for f in frames:
            _, found, _ = baseline.detectMarkers(f)
            hits += found is not None and bool(ids & set(np.ravel(found).tolist()))
        return hits

    def run_cold(frames: Sequence[Frame]) -> int:
        detector = PadDetector(layout)
        return sum(detector.detect(f) is not None for f in frames)

    def run_track(frames: Sequence[Frame]) -> int:
        detector = PadDetector(layout)
        return sum(detector.update(f) is not None for f in frames)

    return {"baseline": run_baseline, "track": run_track, "cold": run_cold}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--frames", type=int, default=120)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, default=1, help="OpenCV threads (1 = one core)")
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args(argv)
    cv2.setNumThreads(args.threads)
    command = " ".join(
        shlex.quote(a) for a in [".venv/bin/python", "bench/bench_vision.py", *sys.argv[1:]]
    )
    print(f"command: {command}")
    print(f"opencv {cv2.__version__}, numpy {np.__version__}, ", end="")
    print(f"threads {cv2.getNumThreads()}, seed {args.seed}")
    layout = helipad_layout()
    contestants = detectors(layout)
    for label, (w, h) in (("640x480", (640, 480)), ("1280x720", (1280, 720))):
        frames = descent(CameraModel.from_diagonal_fov(w, h, 64.0), args.frames, args.seed)
        names = ("baseline", "track", "cold") if w == 640 else ("baseline", "track")
        results = timed({n: contestants[n] for n in names}, frames, args.repeats)
        print(f"\n{label}, {len(frames)} frames of a 6 m -> 0.8 m descent over textured ground")
        base_fps = results["baseline"][0]
        for name, (fps, hits) in results.items():
            print(
                f"  {name:9s} {fps:8.1f} fps  {1000 / fps:6.2f} ms/frame  "
                f"detected {hits}/{len(frames)}  x{fps / base_fps:5.2f} vs baseline"
            )


if __name__ == "__main__":
    main()
