"""``check_frame_source``: the conformance test every ``FrameSource`` must pass.

Like Trio's ``check_two_way_stream``: give it a factory for a fresh, *producing* source
(a live stream, a file with frames, a callable) and it checks the contract of
:mod:`gcs.video.source` against it, raising :class:`FrameSourceConformanceError` (an
``AssertionError``) that says which rule broke.
"""

from __future__ import annotations

import asyncio
import itertools
import math
import time
from collections.abc import Callable

import numpy as np

from gcs.video.source import EndOfStream, Frame, FrameSource, FrameStats

__all__ = ["FrameSourceConformanceError", "check_frame_source"]


class FrameSourceConformanceError(AssertionError):
    """A source broke the ``FrameSource`` contract."""


def _require(ok: bool, message: str) -> None:
    if not ok:
        raise FrameSourceConformanceError(message)


def _check_frame(frame: Frame, source: FrameSource) -> None:
    image = frame.image
    _require(isinstance(image, np.ndarray), "frame.image must be a numpy array")
    _require(image.dtype == np.uint8, f"frame.image must be uint8, got {image.dtype}")
    _require(
        image.ndim == 3 and image.shape[2] == 3, f"frame.image must be HxWx3, got {image.shape}"
    )
    _require(image.shape[0] > 0 and image.shape[1] > 0, "frame.image is empty")
    _require(frame.seq >= 1, f"sequence numbers start at 1, got {frame.seq}")
    _require(frame.camera == source.camera, f"frame camera {frame.camera} != {source.camera}")
    now = time.monotonic()
    _require(frame.arrival_s <= now, "frame.arrival_s lies in the future (not time.monotonic?)")
    _require(now - frame.arrival_s < 3600.0, "frame.arrival_s is not time.monotonic()")
    stamp = frame.source_stamp_s
    _require(stamp is None or math.isfinite(stamp), f"source_stamp_s not finite: {stamp}")


def _check_stats(stats: FrameStats, source: FrameSource, seen: int) -> None:
    _require(stats.camera == source.camera, "stats.camera differs from source.camera")
    _require(stats.frames >= seen, f"stats.frames {stats.frames} < frames delivered {seen}")
    _require(stats.delivered >= seen, f"stats.delivered {stats.delivered} < {seen} taken")
    _require(stats.dropped >= 0 and stats.reconnects >= 0, "negative counters in stats")
    _require(
        stats.frames >= stats.delivered + stats.dropped,
        f"frames {stats.frames} < delivered {stats.delivered} + dropped {stats.dropped}",
    )
    _require(math.isfinite(stats.staleness_s) and stats.staleness_s >= 0, "staleness_s bad")
    _require(math.isfinite(stats.fps) and stats.fps >= 0, f"fps {stats.fps} bad")


async def _check_open(source: FrameSource, frames: int, timeout_s: float) -> None:
    async with asyncio.timeout(timeout_s):
        first = await source.next_frame()
    _check_frame(first, source)
    last = first.seq
    stamps = [first.source_stamp_s]
    async with asyncio.timeout(timeout_s * frames):
        async for frame in source:
            _check_frame(frame, source)
            _require(frame.seq > last, f"async for gave seq {frame.seq} after {last}")
            last = frame.seq
            stamps.append(frame.source_stamp_s)
            if len(stamps) > frames:
                break
    newest = source.latest()
    _require(newest is not None and newest.seq >= last, "latest() is older than a yielded frame")
    async with asyncio.timeout(timeout_s):
        newer = await source.next_frame(after_seq=last)
    _require(newer.seq > last, f"next_frame(after_seq={last}) returned seq {newer.seq}")
    known = [s for s in stamps if s is not None]
    _require(len(known) in (0, len(stamps)), "source_stamp_s must be given for all or none")
    _require(all(b >= a for a, b in itertools.pairwise(known)), "stamps go back")
    _check_stats(source.stats(), source, len(stamps) + 1)


async def check_frame_source(
    make: Callable[[], FrameSource], *, frames: int = 5, timeout_s: float = 10.0
) -> None:
    """Check the ``FrameSource`` contract on a fresh source from ``make()``."""
    source = make()
    _require(isinstance(source, FrameSource), "not a FrameSource (missing methods)")
    entered = await source.__aenter__()
    _require(entered is source, "__aenter__ must return the source itself")
    try:
        await _check_open(source, frames, timeout_s)
    finally:
        await source.__aexit__(None, None, None)
    try:
        async with asyncio.timeout(timeout_s):
            await source.next_frame(after_seq=10**12)
    except EndOfStream:
        pass
    else:
        raise FrameSourceConformanceError("next_frame after close must raise EndOfStream")
    async with asyncio.timeout(timeout_s):
        rest = [f async for f in source]
    _require(not rest, "async for after close must end at once")
