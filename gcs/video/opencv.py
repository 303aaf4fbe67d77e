"""``OpenCvSource``: anything ``cv2.VideoCapture`` opens — a device index, a video file, a
network stream (MJPEG over HTTP, RTSP, H.264 over RTP/UDP through an SDP file, …).

``VideoCapture.read`` blocks, so it runs in the reader thread of
:class:`~gcs.video.threaded.ThreadedSource`, which keeps only the newest frame and reopens
the capture with exponential backoff when it fails or ends. Network captures are opened
through FFmpeg with open and read timeouts, so a dead stream is noticed and closing is
bounded. A file is paced at its own frame rate (``pace=True``, the default) as a camera
would deliver it, and its frames carry the file position as ``source_stamp_s``; at its end
it is reopened (``reconnect=True``) or the source ends.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from control.signals import CameraName
from gcs.video.source import Image, VideoError
from gcs.video.threaded import Backoff, ThreadedSource

__all__ = ["OpenCvSource"]

_NETWORK_PREFIXES = ("http://", "https://", "rtsp://", "rtp://", "udp://", "tcp://", "rtmp://")


@dataclass
class _Capture:
    cap: cv2.VideoCapture
    period_s: float  # pacing for files (0: none)
    next_s: float


class OpenCvSource(ThreadedSource[_Capture]):
    """Frames from ``cv2.VideoCapture(target)``; see the module docstring."""

    def __init__(
        self,
        target: int | str | Path,
        camera: CameraName = CameraName.FORWARD,
        *,
        reconnect: bool = True,
        backoff: Backoff | None = None,
        pace: bool = True,
        open_timeout_s: float = 5.0,
        read_timeout_s: float = 2.0,
    ) -> None:
        super().__init__(camera, reconnect=reconnect, backoff=backoff)
        self._target: int | str = _normalise(target)
        self._is_file = isinstance(self._target, str) and not self._target.startswith(
            _NETWORK_PREFIXES
        )
        self._pace = pace
        self._open_ms = round(open_timeout_s * 1000)
        self._read_ms = round(read_timeout_s * 1000)

    @property
    def target(self) -> int | str:
        return self._target

    def _describe(self) -> str:
        return f"{self.camera} camera ({self._target})"

    def _open(self) -> _Capture:
        cap = self._capture()
        if not cap.isOpened():
            cap.release()
            raise VideoError(f"cv2.VideoCapture could not open {self._target}")
        period = 0.0
        if self._is_file and self._pace:
            fps = float(cap.get(cv2.CAP_PROP_FPS))
            period = 1.0 / fps if 0.5 <= fps <= 1000.0 else 1.0 / 30.0
        return _Capture(cap, period, time.monotonic())

    def _capture(self) -> cv2.VideoCapture:
        if isinstance(self._target, int):
            return cv2.VideoCapture(self._target)
        if self._is_file:
            return cv2.VideoCapture(self._target)
        params = [cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, self._open_ms]
        params += [cv2.CAP_PROP_READ_TIMEOUT_MSEC, self._read_ms]
        if self._target.endswith(".sdp"):
            os.environ.setdefault(
                "OPENCV_FFMPEG_CAPTURE_OPTIONS", "protocol_whitelist;file,rtp,udp"
            )
        return cv2.VideoCapture(self._target, cv2.CAP_FFMPEG, params)

    def _read(self, handle: _Capture) -> tuple[Image, float | None] | None:
        if handle.period_s > 0.0:
            delay = handle.next_s - time.monotonic()
            if delay > 0 and self._stop.wait(delay):
                return None
            handle.next_s = max(handle.next_s + handle.period_s, time.monotonic() - 1.0)
        ok, image = handle.cap.read()
        if not ok or image is None:
            return None
        stamp = float(handle.cap.get(cv2.CAP_PROP_POS_MSEC)) / 1000.0 if self._is_file else None
        return _bgr(image), stamp

    def _release(self, handle: _Capture) -> None:
        handle.cap.release()


def _normalise(target: int | str | Path) -> int | str:
    if isinstance(target, Path):
        target = str(target)
    if isinstance(target, str) and target.isdigit():
        return int(target)
    if isinstance(target, str) and not target.startswith(_NETWORK_PREFIXES):
        path = Path(target).expanduser()
        if "%" not in target and not path.exists():
            raise VideoError(f"video file {path} does not exist")
        return str(path)
    return target


def _bgr(image: np.ndarray) -> Image:
    if image.ndim == 2:
        image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    elif image.shape[2] == 4:
        image = cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
    return np.ascontiguousarray(image, dtype=np.uint8)
