"""The SITL's camera stream as a user meets it: ``cv2.VideoCapture`` on the MJPEG URL, the
real detector on the decoded frame, and the pad's corners within 2 px of where the pose in
the ground-truth log projects them."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from sim.render import (
    FORWARD_MOUNT,
    Camera,
    CameraConfig,
    RealismConfig,
    VehiclePose,
    WorldConfig,
    build_world,
    render,
)
from vision.detect import PadDetector


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _read_url(proc: subprocess.Popen[str], camera: str) -> str:
    deadline = time.monotonic() + 20.0
    assert proc.stdout is not None
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if f"{camera} camera:" in line:
            return line.split(": ", 1)[1].strip()
    raise AssertionError("the SITL did not announce its camera URL")


def _frame(url: str) -> np.ndarray:
    cap = cv2.VideoCapture(url)
    try:
        assert cap.isOpened(), url
        frame = None
        for _ in range(5):  # a few frames in: the first may predate the settled stream
            ok, frame = cap.read()
            assert ok
        assert frame is not None
        return frame
    finally:
        cap.release()


def test_stream_corners_match_the_ground_truth_projection(tmp_path: Path) -> None:
    truth = tmp_path / "truth.jsonl"
    proc = subprocess.Popen(
        [sys.executable, "-m", "gcs.cli", "sitl",
         "--mavlink", f"udpin:127.0.0.1:{_free_udp_port()}",
         "--video-port", "0", "--start-north", "-2.0", "--truth", str(truth), "--seed", "0"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        image = _frame(_read_url(proc, "forward"))
    finally:
        proc.terminate()
        proc.communicate(timeout=20)
    poses = [r for r in map(json.loads, truth.read_text().splitlines()) if r["kind"] == "pose"]
    north, east, down = poses[-1]["pos_ned_m"]
    roll, pitch, yaw = poses[-1]["att_rad"]
    pose = VehiclePose(north, east, down, roll, pitch, yaw)  # landed: the pose stands still
    world = build_world(WorldConfig(), np.random.default_rng(1))  # the SITL's seed + 1
    camera = Camera(CameraConfig(FORWARD_MOUNT, RealismConfig()))
    expected = render(camera, pose, world, 0.0, np.random.default_rng(0)).truth.pad_corners_px
    assert expected is not None
    detection = PadDetector(world.layout, camera.model).detect(image)
    assert detection is not None, "the detector found no pad in the streamed frame"
    error = np.linalg.norm(np.asarray(detection.corners_px) - np.asarray(expected), axis=1)
    print(f"corner errors {error.round(3)} px; ids seen {detection.ids}")
    assert error.max() < 2.0, f"corner errors {error} px"
