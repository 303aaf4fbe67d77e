"""The machinery every thread-fed source shares: a newest-frame slot, async wake-ups,
statistics, and a reader thread that reconnects with exponential backoff.

A subclass implements three blocking methods, called only from the reader thread:
``_open()`` returns a handle (raise :class:`OSError`/:class:`VideoError` if it cannot),
``_read(handle)`` returns ``(image, source_stamp_s)`` or ``None`` when the stream ended or
dropped (raise for an error), and ``_release(handle)``.
"""

from __future__ import annotations

import asyncio
import collections
import logging
import threading
import time
from types import TracebackType
from typing import Generic, Self, TypeVar

from control.signals import CameraName
from gcs.retry import Backoff
from gcs.video.source import EndOfStream, Frame, FrameStats, Image

__all__ = ["Backoff", "ThreadedSource"]  # Backoff: re-exported from gcs.retry

_log = logging.getLogger(__name__)
H = TypeVar("H")
# what a read gives: the image, the source's own stamp and, when the source sent JPEG, its bytes
Read = tuple[Image, float | None] | tuple[Image, float | None, bytes]
_FPS_WINDOW_S = 2.0


class _Slot:
    """The newest frame and the counters, shared by the reader thread and the loop."""

    def __init__(self, camera: CameraName) -> None:
        self.lock = threading.Lock()
        self.camera = camera
        self.frame: Frame | None = None
        self.taken = True
        self.seq = self.frames = self.delivered = self.dropped = self.reconnects = 0
        self.connected = False
        self.ended = False
        self.last_error: str | None = None
        self.arrivals: collections.deque[float] = collections.deque(maxlen=256)

    def put(self, image: Image, source_stamp_s: float | None, jpeg: bytes | None = None) -> Frame:
        now = time.monotonic()
        with self.lock:
            self.seq += 1
            self.frames += 1
            if not self.taken:
                self.dropped += 1
            self.frame = Frame(image, self.seq, now, self.camera, source_stamp_s, jpeg)
            self.taken = False
            self.arrivals.append(now)
            return self.frame

    def take(self, after_seq: int) -> Frame | None:
        with self.lock:
            frame = self.frame
            if frame is None or frame.seq <= after_seq:
                return None
            if not self.taken:
                self.taken = True
                self.delivered += 1
            return frame

    def stats(self) -> FrameStats:
        now = time.monotonic()
        with self.lock:
            recent = [t for t in self.arrivals if now - t <= _FPS_WINDOW_S]
            span = recent[-1] - recent[0] if len(recent) >= 2 else 0.0
            return FrameStats(
                camera=self.camera,
                connected=self.connected,
                frames=self.frames,
                delivered=self.delivered,
                dropped=self.dropped,
                reconnects=self.reconnects,
                fps=(len(recent) - 1) / span if span > 0 else 0.0,
                staleness_s=float("inf") if self.frame is None else now - self.frame.arrival_s,
                last_error=self.last_error,
            )


class ThreadedSource(Generic[H]):
    """A :class:`~gcs.video.source.FrameSource` fed by a reader thread."""

    def __init__(
        self, camera: CameraName, *, reconnect: bool = True, backoff: Backoff | None = None
    ) -> None:
        self._camera = CameraName(camera)
        self._reconnect = reconnect
        self._backoff = backoff or Backoff()
        self._slot = _Slot(self._camera)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._changed: asyncio.Event | None = None
        self._wake_pending = False
        self._last_yielded = 0
        self._closed = False

    # -- to implement -------------------------------------------------------------------
    def _open(self) -> H:
        raise NotImplementedError

    def _read(self, handle: H) -> Read | None:
        raise NotImplementedError

    def _release(self, handle: H) -> None:
        raise NotImplementedError

    def _describe(self) -> str:
        return f"{self._camera} camera"

    # -- the port ------------------------------------------------------------------------
    @property
    def camera(self) -> CameraName:
        return self._camera

    async def __aenter__(self) -> Self:
        if self._thread is not None:
            raise RuntimeError(f"{self._describe()}: a source can be entered only once")
        self._loop = asyncio.get_running_loop()
        self._changed = asyncio.Event()
        self._thread = threading.Thread(target=self._run, name=f"video-{self._camera}", daemon=True)
        self._thread.start()
        return self

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        await self.aclose()

    async def aclose(self, timeout_s: float = 5.0) -> None:
        """Stop the reader and wait (bounded) for it to release the stream."""
        self._closed = True
        self._stop.set()
        thread = self._thread
        if thread is not None and thread.is_alive():
            await asyncio.to_thread(thread.join, timeout_s)
            if thread.is_alive():
                _log.warning("%s: reader did not stop within %.1f s", self._describe(), timeout_s)
        self._mark_ended()
        self._notify()

    def __aiter__(self) -> Self:
        return self

    async def __anext__(self) -> Frame:
        try:
            return await self.next_frame(self._last_yielded)
        except EndOfStream:
            raise StopAsyncIteration from None

    async def next_frame(self, after_seq: int = 0) -> Frame:
        if self._changed is None:
            raise RuntimeError(f"{self._describe()}: use the source inside 'async with'")
        while True:
            if self._closed:
                raise EndOfStream(f"{self._describe()} is closed")
            frame = self._slot.take(after_seq)
            if frame is not None:
                self._last_yielded = max(self._last_yielded, frame.seq)
                return frame
            if self._slot.ended:
                raise self._ended()
            self._changed.clear()
            frame = self._slot.take(after_seq)
            if frame is not None:
                self._last_yielded = max(self._last_yielded, frame.seq)
                return frame
            if self._slot.ended:
                raise self._ended()
            await self._changed.wait()

    def _ended(self) -> EndOfStream:
        """Why the stream ended, in its words: a refused port, an HTTP 404, a stream cut."""
        with self._slot.lock:
            why = self._slot.last_error
        return EndOfStream(f"{self._describe()} has ended" + (f": {why}" if why else ""))

    def latest(self) -> Frame | None:
        with self._slot.lock:
            return self._slot.frame

    def stats(self) -> FrameStats:
        return self._slot.stats()

    # -- the reader thread -----------------------------------------------------------------
    def _notify(self) -> None:
        """Wake the loop's waiters (from any thread; at most one wake-up queued)."""
        loop = self._loop
        if loop is None or self._wake_pending:
            return
        self._wake_pending = True
        try:
            loop.call_soon_threadsafe(self._wake)
        except RuntimeError:  # the loop is closed
            self._wake_pending = False

    def _wake(self) -> None:
        self._wake_pending = False
        if self._changed is not None:
            self._changed.set()

    def _mark_ended(self) -> None:
        with self._slot.lock:
            self._slot.ended = True
            self._slot.connected = False

    def _set_error(self, message: str) -> None:
        with self._slot.lock:
            self._slot.last_error = message
        _log.info("%s: %s", self._describe(), message)

    def _run(self) -> None:
        delay = self._backoff.initial_s
        first = True
        while not self._stop.is_set():
            if not first:
                with self._slot.lock:
                    self._slot.reconnects += 1
            first = False
            if self._session():
                delay = self._backoff.initial_s
            if not self._reconnect or self._stop.wait(delay):
                break
            delay = self._backoff.next(delay)
        self._mark_ended()
        self._notify()

    def _session(self) -> bool:
        """One connection: open, read until it ends or fails; True if a frame arrived."""
        try:
            handle = self._open()
        except Exception as exc:  # any failure to open is retried, never raised
            self._set_error(f"cannot open: {exc}")
            return False
        got = False
        with self._slot.lock:
            self._slot.connected = True
        try:
            while not self._stop.is_set():
                item = self._read(handle)
                if item is None:
                    self._set_error("stream ended")
                    break
                self._slot.put(*item)
                got = True
                self._notify()
        except Exception as exc:  # a broken stream is retried, never raised
            self._set_error(f"stream failed: {exc}")
        finally:
            with self._slot.lock:
                self._slot.connected = False
            try:
                self._release(handle)
            except Exception as exc:
                _log.debug("%s: release failed: %s", self._describe(), exc)
        return got
