"""The control path's side of the console: newest-value slots and bounded rings, no I/O.

The daemon calls :meth:`ConsoleFeed.offer_tick`, :meth:`offer_sight`, :meth:`event` and
the message store's ``update`` on its event loop; each stores a reference (or appends to a
ring of fixed size), sets the console's listening events and returns. Serialising, drawing
and sending happen in the console's own task at its own rates, on the newest values only;
whatever was overwritten before it was sent is simply gone, so a slow or stalled browser
can never hold up a tick.
"""

from __future__ import annotations

import asyncio
import math
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

from control.autonomy import PadEstimate
from control.grid import GridConfig
from control.signals import CameraName, Decision, Observation, Setpoint, Telemetry
from gcs.mqtt import to_jsonable

from .mavlink_json import MessageStore

__all__ = ["ConsoleFeed", "FrameLike", "Sight", "TickSample"]


class FrameLike(Protocol):
    """A decoded camera frame (``gcs.video.Frame`` is one). A ``jpeg`` attribute, when it
    has one that is ``bytes``, is the frame as its source sent it: the console sends those
    bytes on instead of encoding the image."""

    @property
    def seq(self) -> int: ...

    @property
    def image(self) -> Any: ...  # H x W x 3 BGR, never modified

    @property
    def arrival_s(self) -> float: ...  # time.monotonic() when it was decoded


@dataclass(frozen=True)
class TickSample:
    """One tick, as the daemon had it (references, not copies)."""

    seq: int
    t_s: float
    decision: Decision
    observation: Observation | None
    telemetry: Telemetry
    sent: Setpoint | None  # the setpoint streamed this tick (None: nothing streamed)
    altitude_home_m: float
    pad_estimate: PadEstimate | None = None  # the autonomy's pad, m from the take-off point

    def json(self) -> dict[str, object]:
        d, tel, obs, sp = self.decision, self.telemetry, self.observation, self.sent
        est = self.pad_estimate
        return {
            "type": "telemetry",
            "seq": self.seq,
            "t_s": _num(self.t_s),
            "phase": str(d.phase),
            "mode": str(d.mode),
            "authority": str(d.authority),
            "camera": str(d.camera),
            "cell": d.cell,
            "deviation": d.deviation,
            "altitude_m": _num(tel.altitude_m),
            "altitude_home_m": _num(self.altitude_home_m),
            "north_m": _num(tel.north_m),
            "east_m": _num(tel.east_m),
            "yaw_rad": _num(tel.yaw_rad),
            "velocity": {
                "forward_m_s": _num(tel.v_forward_m_s),
                "right_m_s": _num(tel.v_right_m_s),
                "down_m_s": _num(tel.v_down_m_s),
            },
            "setpoint": to_jsonable(sp),
            "armed": tel.armed,
            "in_air": tel.in_air,
            "battery_fraction": _num(tel.battery_fraction),
            "link_ok": tel.link_ok,
            "pad": to_jsonable(obs),
            "pad_estimate": None
            if est is None
            else {
                "north_m": _num(est.north_m),
                "east_m": _num(est.east_m),
                "age_s": _num(self.t_s - est.at_s),
                "camera": str(est.camera),
            },
            "reasons": list(d.reasons),
        }


@dataclass(frozen=True)
class Sight:
    """The newest frame the vision looked at on one camera, and what it found there."""

    frame: FrameLike
    detection: Any  # vision.detect.Detection | None


def _num(value: float) -> float | None:
    return round(float(value), 4) if math.isfinite(value) else None


class ConsoleFeed:
    """What the console shows, offered by the daemon each tick (O(1) each)."""

    def __init__(
        self,
        status: Callable[[], dict[str, object]],
        latest_frame: Callable[[CameraName], FrameLike | None],
        cameras: tuple[CameraName, ...],
        *,
        grid: GridConfig | None = None,
        event_capacity: int = 500,
        mavlink: MessageStore | None = None,
    ) -> None:
        """``status()``: the daemon's state as JSON values (called by the console's task);
        ``latest_frame(camera)``: that source's newest frame, or None; ``grid``: the
        autonomy's image grid (its zones are drawn on the frames)."""
        self.status = status
        self.latest_frame = latest_frame
        self.cameras = cameras
        self.grid = grid if grid is not None else GridConfig()
        self.tick: TickSample | None = None
        self.sights: dict[CameraName, Sight] = {}
        self.events: deque[dict[str, object]] = deque(maxlen=event_capacity)
        self.statustext: deque[dict[str, object]] = deque(maxlen=50)
        self.event_seq = 0
        self.mavlink = mavlink if mavlink is not None else MessageStore()
        self._ticks = 0
        self._listeners: list[asyncio.Event] = []

    def listen(self) -> asyncio.Event:
        """An event set whenever a tick, a sight or an event is offered (the listener
        clears it): the console's loops wait on it instead of polling."""
        news = asyncio.Event()
        self._listeners.append(news)
        return news

    def _news(self) -> None:
        for news in self._listeners:
            news.set()

    def offer_tick(
        self,
        t_s: float,
        decision: Decision,
        observation: Observation | None,
        telemetry: Telemetry,
        sent: Setpoint | None,
        altitude_home_m: float,
        pad_estimate: PadEstimate | None = None,
    ) -> None:
        self._ticks += 1
        self.tick = TickSample(
            self._ticks, t_s, decision, observation, telemetry, sent, altitude_home_m,
            pad_estimate,
        )  # fmt: skip
        self._news()

    def offer_sight(self, camera: CameraName, frame: FrameLike, detection: Any) -> None:
        self.sights[camera] = Sight(frame, detection)
        self._news()

    def event(self, kind: str, t_s: float, message: str, fields: Mapping[str, object]) -> None:
        self.event_seq += 1
        record: dict[str, object] = {
            "type": "event",
            "seq": self.event_seq,
            "kind": kind,
            "t_s": round(t_s, 3) if math.isfinite(t_s) else None,
            "message": message,
        }
        for key, value in fields.items():
            if isinstance(value, str | int | float | bool) or value is None:
                record.setdefault(key, value)
        self.events.append(record)
        self._news()
        if fields.get("what") == "statustext":
            self.statustext.append(record)
