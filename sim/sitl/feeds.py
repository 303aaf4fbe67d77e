"""One SITL camera between the renderer and its stream: capture, delay, drop, deliver.

Pure: the caller passes simulated time. :meth:`CameraFeed.capture` renders a frame and
plans its delivery (:func:`sim.render.plan_delivery`: a fixed latency, dropped frames and
late ones); :meth:`CameraFeed.due` hands out the frames whose delivery time has come, in
delivery order. A dropped frame is never handed out; a late one comes out late and keeps
its capture timestamp (``frame.time_s``), as a real camera's late frame does. Each feed has
its own generator, so watching a camera never changes the flight (the wind's draws).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.render import Camera, FrameQueue, PoseLike, RenderedFrame, World, render

__all__ = ["CameraFeed", "FeedStats"]


@dataclass
class FeedStats:
    captured: int = 0
    dropped: int = 0
    late: int = 0
    delivered: int = 0


class CameraFeed:
    """A camera, its generator and the frames on their way to the reader."""

    def __init__(self, name: str, camera: Camera, rng: np.random.Generator) -> None:
        self.name, self.camera, self.rng = name, camera, rng
        self.queue: FrameQueue[RenderedFrame] = FrameQueue()
        self.stats = FeedStats()

    def capture(self, pose: PoseLike, world: World, time_s: float) -> RenderedFrame:
        """Render the frame taken at ``time_s`` and queue it (unless it is dropped)."""
        frame = render(self.camera, pose, world, time_s, self.rng)
        self.stats.captured += 1
        self.stats.dropped += frame.dropped
        self.stats.late += frame.late and not frame.dropped
        self.queue.push(frame)
        return frame

    def due(self, now_s: float) -> list[RenderedFrame]:
        """The frames to serve by ``now_s``, in delivery order."""
        frames = self.queue.pop_due(now_s + 1e-9)
        self.stats.delivered += len(frames)
        return frames
