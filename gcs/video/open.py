"""``open_frame_source``: one text spec (from a flag or the config) to a source.

3                                  a camera device index
http://HOST:PORT/forward.mjpg      MJPEG over HTTP, our reader (keeps X-Timestamp)
cv:http://HOST/stream              force OpenCV for any URL
rtsp://…, udp://…, stream.sdp      network streams through OpenCV/FFmpeg
flight.mp4                         a video file (paced at its frame rate)
"""

from __future__ import annotations

from control.signals import CameraName
from gcs.video.mjpeg import MjpegHttpSource
from gcs.video.opencv import OpenCvSource
from gcs.video.source import FrameSource
from gcs.video.threaded import Backoff

__all__ = ["open_frame_source"]


def open_frame_source(
    spec: str,
    camera: CameraName,
    *,
    backoff: Backoff | None = None,
    open_timeout_s: float = 5.0,
    read_timeout_s: float = 2.0,
    reconnect: bool = True,
) -> FrameSource:
    """A source for ``spec`` (see the module docstring); raises ``VideoError`` if unusable.

    Nothing is opened until ``async with``; a file that does not exist fails here."""
    spec = spec.strip()
    if spec.startswith("cv:"):
        return OpenCvSource(
            spec[3:],
            camera,
            reconnect=reconnect,
            backoff=backoff,
            open_timeout_s=open_timeout_s,
            read_timeout_s=read_timeout_s,
        )
    if spec.startswith("http://"):
        return MjpegHttpSource(
            spec,
            camera,
            reconnect=reconnect,
            backoff=backoff,
            open_timeout_s=open_timeout_s,
            read_timeout_s=read_timeout_s,
        )
    return OpenCvSource(
        spec,
        camera,
        reconnect=reconnect,
        backoff=backoff,
        open_timeout_s=open_timeout_s,
        read_timeout_s=read_timeout_s,
    )
