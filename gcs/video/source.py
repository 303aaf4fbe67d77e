"""The ``FrameSource`` port: timestamped camera frames, always the newest one.

A source is an async context manager. Inside ``async with source:`` a reader (usually a
thread, because ``cv2.VideoCapture`` blocks) keeps exactly one slot: the newest frame.
A consumer that is slower than the camera never sees a backlog; the frames it skips are
counted as ``dropped``. Two ways to read:

    async with source:
        async for frame in source:            # each newer than the last one handed out
            ...
        frame = await source.next_frame(after_seq=frame.seq)   # wait for a newer one

Sequence numbers start at 1 and strictly increase for the source's whole lifetime (also
across reconnects). ``arrival_s`` is ``time.monotonic()`` when the frame was decoded;
``source_stamp_s`` is the source's own clock when it has one (the SITL's simulated time
from the ``X-Timestamp`` header of its MJPEG parts, a file's position), else ``None``.

A source that ends (a file with ``reconnect=False``, or after ``close``) ends iteration;
``next_frame`` then raises :class:`EndOfStream`. Connection problems never raise from a
reader: they are counted (``reconnects``, ``last_error``) and retried with backoff.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import TracebackType
from typing import Protocol, Self, runtime_checkable

import numpy as np
import numpy.typing as npt

from control.signals import CameraName

__all__ = ["EndOfStream", "Frame", "FrameSource", "FrameStats", "VideoError"]

Image = npt.NDArray[np.uint8]


class VideoError(Exception):
    """A video source cannot be used at all (bad URL or path, not a video)."""


class EndOfStream(VideoError):
    """The source has ended (closed, or a finite file read to its end without reconnect)."""


@dataclass(frozen=True, eq=False)
class Frame:
    """One decoded frame."""

    image: Image  # H x W x 3, uint8, BGR (as OpenCV decodes)
    seq: int  # 1, 2, 3, … per source; a gap means frames were dropped
    arrival_s: float  # time.monotonic() when the frame was decoded
    camera: CameraName
    source_stamp_s: float | None = None  # the source's own timestamp (SITL: simulated time)
    jpeg: bytes | None = field(default=None, repr=False)  # as the source sent it (MJPEG), if so

    @property
    def stamp_s(self) -> float:
        """The best timestamp: the source's own if it has one, else the arrival time."""
        return self.arrival_s if self.source_stamp_s is None else self.source_stamp_s

    def age_s(self, now_s: float) -> float:
        """How old the frame is at monotonic time ``now_s``."""
        return now_s - self.arrival_s


@dataclass(frozen=True)
class FrameStats:
    """Health of a source at one moment (see :meth:`FrameSource.stats`)."""

    camera: CameraName
    connected: bool
    frames: int  # frames decoded from the source
    delivered: int  # frames handed to a consumer
    dropped: int  # frames replaced by a newer one before anybody took them
    reconnects: int  # (re)connection attempts after the first
    fps: float  # decoded frames per second over the last few seconds (0 if none)
    staleness_s: float  # age of the newest frame (inf before the first)
    last_error: str | None = None

    @property
    def ok(self) -> bool:
        return self.connected and math.isfinite(self.staleness_s)


@runtime_checkable
class FrameSource(Protocol):
    """Timestamped frames from one camera; see the module docstring for the contract."""

    @property
    def camera(self) -> CameraName: ...

    async def __aenter__(self) -> Self: ...

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None: ...

    def __aiter__(self) -> Self: ...

    async def __anext__(self) -> Frame: ...

    async def next_frame(self, after_seq: int = 0) -> Frame:
        """The newest frame with ``seq > after_seq``, waiting for one if needed.

        Cancel it (``asyncio.timeout``) to stop waiting; raises :class:`EndOfStream` when
        the source has ended."""
        ...

    def latest(self) -> Frame | None:
        """The newest frame so far, without waiting (``None`` before the first)."""
        ...

    def stats(self) -> FrameStats:
        """Frame rate, staleness, drops and reconnects now."""
        ...
