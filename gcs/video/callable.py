"""``CallableSource``: frames from a Python callable, for tests and fast simulation.

``produce()`` returns an image, or ``(image, source_stamp_s)``, or ``None`` when there are
no more frames. Two modes:

- **pull** (``rate_hz=None``): every ``next_frame``/``async for`` step calls ``produce``
  in the caller's task and returns that frame — deterministic, as fast as the consumer,
  what an in-process closed loop running on simulated time wants;
- **camera** (``rate_hz`` given): a reader thread calls ``produce`` at that rate and only
  the newest frame is kept, exactly like a real camera (drops counted).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from types import TracebackType
from typing import Self

import numpy as np

from control.signals import CameraName
from gcs.video.source import EndOfStream, Frame, FrameStats, Image
from gcs.video.threaded import ThreadedSource, _Slot

__all__ = ["CallableSource", "Produced"]

Produced = Image | tuple[Image, float | None] | None


def _split(item: Produced) -> tuple[Image, float | None] | None:
    if item is None:
        return None
    if isinstance(item, tuple):
        image, stamp = item
    else:
        image, stamp = item, None
    if not (isinstance(image, np.ndarray) and image.dtype == np.uint8 and image.ndim == 3):
        raise TypeError("produce() must return an H x W x 3 uint8 BGR image (or image, stamp)")
    return image, stamp


class _Paced:
    def __init__(self, period_s: float) -> None:
        self.period_s = period_s
        self.next_s = time.monotonic()


class _ThreadedCallable(ThreadedSource[_Paced]):
    def __init__(self, produce: Callable[[], Produced], camera: CameraName, rate_hz: float):
        super().__init__(camera, reconnect=False)
        self._produce = produce
        self._period_s = 1.0 / rate_hz

    def _open(self) -> _Paced:
        return _Paced(self._period_s)

    def _read(self, handle: _Paced) -> tuple[Image, float | None] | None:
        delay = handle.next_s - time.monotonic()
        if delay > 0 and self._stop.wait(delay):
            return None
        handle.next_s = max(handle.next_s + handle.period_s, time.monotonic())
        return _split(self._produce())

    def _release(self, handle: _Paced) -> None:
        pass


class CallableSource:
    """A :class:`~gcs.video.source.FrameSource` over ``produce``; see the module docstring."""

    def __init__(
        self,
        produce: Callable[[], Produced],
        camera: CameraName = CameraName.FORWARD,
        *,
        rate_hz: float | None = None,
    ) -> None:
        if rate_hz is not None and not 0.0 < rate_hz <= 10_000.0:
            raise ValueError(f"rate_hz must be in (0, 10000], got {rate_hz}")
        self._camera = CameraName(camera)
        self._produce = produce
        self._threaded = None if rate_hz is None else _ThreadedCallable(produce, camera, rate_hz)
        self._slot = _Slot(self._camera)
        self._open = False
        self._last_yielded = 0

    @property
    def camera(self) -> CameraName:
        return self._camera

    async def __aenter__(self) -> Self:
        if self._threaded is not None:
            await self._threaded.__aenter__()
        self._open = True
        with self._slot.lock:
            self._slot.connected = True
        return self

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._open = False
        with self._slot.lock:
            self._slot.ended, self._slot.connected = True, False
        if self._threaded is not None:
            await self._threaded.__aexit__(exc_type, exc, tb)

    def __aiter__(self) -> Self:
        return self

    async def __anext__(self) -> Frame:
        try:
            return await self.next_frame(self._last_yielded)
        except EndOfStream:
            raise StopAsyncIteration from None

    async def next_frame(self, after_seq: int = 0) -> Frame:
        if self._threaded is not None:
            frame = await self._threaded.next_frame(after_seq)
            self._last_yielded = max(self._last_yielded, frame.seq)
            return frame
        if not self._open or self._slot.ended:
            raise EndOfStream(f"{self._camera} camera (callable) has ended")
        item = _split(self._produce())
        if item is None:
            with self._slot.lock:
                self._slot.ended, self._slot.connected = True, False
            raise EndOfStream(f"{self._camera} camera (callable) has no more frames")
        frame = self._slot.put(*item)
        self._slot.take(0)
        self._last_yielded = frame.seq
        return frame

    def latest(self) -> Frame | None:
        if self._threaded is not None:
            return self._threaded.latest()
        with self._slot.lock:
            return self._slot.frame

    def stats(self) -> FrameStats:
        if self._threaded is not None:
            return self._threaded.stats()
        return self._slot.stats()
