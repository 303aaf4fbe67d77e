"""Video sources for the daemon: the ``FrameSource`` port and its implementations.

See :mod:`gcs.video.source` for the contract (newest frame only, stamps, reconnects).
"""

from gcs.video.callable import CallableSource, Produced
from gcs.video.check import FrameSourceConformanceError, check_frame_source
from gcs.video.mjpeg import MjpegHttpSource
from gcs.video.open import open_frame_source
from gcs.video.opencv import OpenCvSource
from gcs.video.source import EndOfStream, Frame, FrameSource, FrameStats, VideoError
from gcs.video.threaded import Backoff, ThreadedSource

__all__ = [
    "Backoff",
    "CallableSource",
    "EndOfStream",
    "Frame",
    "FrameSource",
    "FrameSourceConformanceError",
    "FrameStats",
    "MjpegHttpSource",
    "OpenCvSource",
    "Produced",
    "ThreadedSource",
    "VideoError",
    "check_frame_source",
    "open_frame_source",
]
