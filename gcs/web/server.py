"""The console's HTTP server (aiohttp): the page, the ``/api/v1`` API, the mavlink2rest-shaped
``/mavlink`` API, camera streams, and commands through the daemon's command layer.

:class:`WebConsole` binds its socket on entry (so a port in use stops the run before it
flies) and then runs as one task of the daemon's TaskGroup (:meth:`WebConsole.run`): it
samples the :class:`~gcs.web.feed.ConsoleFeed` at its own rates, passes each camera's own
JPEG on with what to draw over it (``X-Overlay``: the page draws it) only while somebody
watches (a worker thread of its own encodes a frame whose source sent no JPEG, and draws a
snapshot), and hands each client the newest data through a bounded queue that drops the
oldest (telemetry, events, MAVLink) or a slot that holds only the newest frame (cameras).
A slow or stalled client only ever waits on its own socket.

Roles: anyone who can reach the port is an *observer* (every GET, the WebSockets); a
*commander* also sends ``Authorization: Bearer <token>`` and may POST commands. Commands
are refused unless they are POSTs, carry JSON, and come from this page's own origin (the
``Origin`` and ``Sec-Fetch-Site`` headers: no cross-site request reaches the desk).
"""

from __future__ import annotations

import asyncio
import contextlib
import hmac
import json
import logging
import os
import re
import secrets
import threading
from collections import deque
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from types import TracebackType
from typing import Any, Self
from urllib.parse import urlsplit

from aiohttp import WSMsgType, web

from control.signals import CameraName
from gcs.mqtt import CommandDesk, CommandPolicy, CommandReply, ReplyCode
from gcs.retry import RateCap
from gcs.urls import Listen

from .feed import ConsoleFeed, FrameLike
from .flights import FlightArchive
from .mavlink_json import Subscription, websocket_json
from .overlay import OverlayInfo, encode_jpeg, overlay_json, render_jpeg

__all__ = ["WEB_COMMANDS", "WebConsole", "WebOptions", "new_token", "openapi_document"]

log = logging.getLogger("gcs.web")

# what the console commands (each behind a confirmation in the page); the MQTT-only ones
# (set_mode, the pilot's stick stream) stay off this transport
WEB_COMMANDS: frozenset[str] = frozenset({"takeoff", "land", "hold", "resume", "abort"})
_POLICY = CommandPolicy(allowed_commands=WEB_COMMANDS)
_HTTP_STATUS = {
    ReplyCode.OK: 200,
    ReplyCode.REJECTED: 409,
    ReplyCode.MALFORMED: 400,
    ReplyCode.UNKNOWN: 404,
    ReplyCode.EXPIRED: 400,
    ReplyCode.UNAUTHORISED: 403,
    ReplyCode.FAILED: 500,
}
_QUEUE = 256  # messages a client may fall behind before the oldest are dropped
_STATUS_PERIOD_S = 0.5
# the flight so far, for a page opened mid-flight: 2 samples a second, up to an hour
_HISTORY_PERIOD_S = 0.5
_HISTORY_KEYS = ("t_s", "seq", "deviation", "altitude_m", "altitude_home_m", "velocity", "setpoint",
                 "north_m", "east_m")  # fmt: skip
_BOUNDARY = "helipadframe"


def new_token() -> str:
    """A random commander token (URL-safe, 32 characters)."""
    return secrets.token_urlsafe(24)


def static_dir() -> Path:
    return Path(str(resources.files("gcs.web") / "static"))


def openapi_document() -> dict[str, Any]:
    """The API's OpenAPI 3.1 document (shipped as package data)."""
    text = (resources.files("gcs.web") / "openapi.json").read_text(encoding="utf-8")
    doc: dict[str, Any] = json.loads(text)
    return doc


@dataclass(frozen=True)
class WebOptions:
    listen: Listen
    token: str
    camera_fps: float = 10.0
    standby_fps: float = 5.0  # the camera the autonomy does not take frames from
    telemetry_hz: float = 20.0
    shutdown_s: float = 1.0
    first_frame_s: float = 3.0  # how long a snapshot waits for a camera's first frame
    flights_root: Path | None = None  # the flight log root: the past-flights page


@dataclass(eq=False)
class _Client:
    """One WebSocket client's bounded queue (oldest dropped) and its wake-up."""

    queue: deque[str] = field(default_factory=lambda: deque(maxlen=_QUEUE))
    ready: asyncio.Event = field(default_factory=asyncio.Event)
    sent: int = 0
    dropped: int = 0

    def push(self, text: str) -> None:
        if len(self.queue) == self.queue.maxlen:
            self.dropped += 1
        self.queue.append(text)
        self.ready.set()


@dataclass(frozen=True)
class _Part:
    """One camera frame as the console sends it: the camera's own JPEG (or, from a source
    that gave no JPEG, the frame encoded as it is), what to draw over it, and what it was
    made from (a snapshot draws all of it on)."""

    jpeg: bytes
    arrival_s: float  # when the frame was decoded (time.monotonic())
    overlay: str  # overlay_json, as one line of ASCII JSON (a header's value)
    frame: FrameLike
    detection: Any
    info: OverlayInfo


class _Camera:
    """The newest frame of one camera; made ready only while somebody watches."""

    def __init__(self) -> None:
        self.part: _Part | None = None
        self.seq = 0
        self.viewers = 0
        self.wanted = asyncio.Event()
        self._changed = asyncio.Condition()

    def watch(self) -> None:
        self.viewers += 1
        self.wanted.set()

    def unwatch(self) -> None:
        self.viewers -= 1
        if self.viewers <= 0:
            self.viewers = 0
            self.wanted.clear()

    async def publish(self, part: _Part) -> None:
        async with self._changed:
            self.part, self.seq = part, self.seq + 1
            self._changed.notify_all()

    async def newer(self, seq: int, timeout_s: float) -> tuple[int, _Part] | None:
        """The newest (seq, part) after ``seq``, waiting up to ``timeout_s`` (None: none
        came)."""
        async with self._changed:
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(timeout_s):
                    await self._changed.wait_for(lambda: self.seq > seq)
            if self.seq > seq and self.part is not None:
                return self.seq, self.part
            return None


# a frame to send: (what makes it differ from the last one sent, frame, detection, labels,
# whether it goes at camera_fps (else standby_fps))
_Job = tuple[tuple[object, ...], FrameLike, Any, OverlayInfo, bool]


class WebConsole:
    """The console server; ``async with`` binds it, :meth:`run` serves it (see module)."""

    def __init__(
        self,
        options: WebOptions,
        feed: ConsoleFeed,
        desk: CommandDesk,
    ) -> None:
        """``desk``: the daemon's command layer, the one MQTT commands go through too."""
        self.options = options
        self.feed = feed
        self.desk = desk
        self.cameras = {camera: _Camera() for camera in feed.cameras}
        self.clients: set[_Client] = set()
        self.history: deque[dict[str, object]] = deque(maxlen=7200)
        self.archive = FlightArchive(options.flights_root)
        self.failed = False  # the console's own task failed (logged); the flight went on
        self.bad_frames = 0  # frames that could not be drawn or encoded
        self.closing = asyncio.Event()
        self._sockets: set[web.WebSocketResponse] = set()
        self._pool = ThreadPoolExecutor(
            max_workers=1, thread_name_prefix="web-jpeg", initializer=_yield_to_control
        )
        self._runner: web.AppRunner | None = None
        self.port = options.listen.port
        self.app = self._app()

    # ---- lifecycle ----

    @property
    def url(self) -> str:
        return Listen(self.options.listen.host, self.port).url()

    async def __aenter__(self) -> Self:
        self._runner = await serve(self.app, self.options.listen, self.options.shutdown_s)
        return self

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.closing.set()
        for ws in list(self._sockets):
            with contextlib.suppress(Exception):
                await ws.close(code=1001, message=b"the flight is over")
        if self._runner is not None:
            await self._runner.cleanup()
            self._runner = None
        self._pool.shutdown(wait=False, cancel_futures=True)

    async def run(self) -> None:
        """The console's task: samples the feed, encodes frames; until cancelled. A fault
        of its own is logged and stops the console, never the flight."""
        try:
            async with asyncio.TaskGroup() as tg:
                tg.create_task(self._broadcast(), name="web-broadcast")
                for camera in self.cameras:
                    tg.create_task(self._encode(camera), name=f"web-camera-{camera}")
        except Exception:
            log.exception("the operator console failed; the flight goes on without it")
            self.failed = True
            await asyncio.Event().wait()

    # ---- the console's own loops ----

    async def _broadcast(self) -> None:
        """Each new tick to every client, at most ``telemetry_hz`` a second, new events at
        once, the status every ``_STATUS_PERIOD_S``; woken by the feed's news, not a timer."""
        tick_seq, event_seq = 0, self.feed.event_seq
        status_due = history_due = 0.0
        loop = asyncio.get_running_loop()
        news = self.feed.listen()
        cap = RateCap(self.options.telemetry_hz, loop.time())
        while True:
            news.clear()  # what comes while this round runs wakes the next one
            now = loop.time()
            tick = self.feed.tick
            fresh = tick is not None and tick.seq != tick_seq
            send = fresh and bool(self.clients) and cap.allow(now)
            keep = fresh and now >= history_due  # for a page opened later
            sample = tick.json() if tick is not None and (send or keep) else None
            if keep and sample is not None:
                history_due = now + _HISTORY_PERIOD_S
                self.history.append({k: sample[k] for k in _HISTORY_KEYS})
            held = False  # a new tick the cap holds back for a moment
            if self.clients:
                if send and tick is not None and sample is not None:
                    tick_seq = tick.seq
                    self._push(json.dumps(sample, allow_nan=False))
                held = fresh and not send
                if event_seq != self.feed.event_seq:
                    for record in self._events_after(event_seq):
                        event_seq = max(event_seq, int(record["seq"]))  # type: ignore[call-overload]
                        self._push(json.dumps(record, allow_nan=False))
                if now >= status_due:
                    status_due = now + _STATUS_PERIOD_S
                    self._push(json.dumps({"type": "status", **self._status()}, allow_nan=False))
            else:
                event_seq = self.feed.event_seq
                tick_seq = tick.seq if tick is not None else 0
            now = loop.time()
            if held:
                await asyncio.sleep(cap.wait_s(now))
            else:
                await _news_or(news, max(0.0, status_due - now) if self.clients else 1.0)

    def _events_after(self, seq: int) -> list[dict[str, object]]:
        return [e for e in self.feed.events if int(e["seq"]) > seq]  # type: ignore[call-overload]

    def _push(self, text: str) -> None:
        for client in self.clients:
            client.push(text)

    async def _encode(self, camera: CameraName) -> None:
        """Each new frame of ``camera`` with its overlay, at most ``camera_fps`` a second
        while the autonomy takes its frames from it and ``standby_fps`` while it is on
        standby, while someone watches; woken by the feed's news (a tick comes with every
        frame of the camera in use), and looked at once a period without (a camera on
        standby whose frames come while the other one gives none). The camera's own JPEG
        goes out as it came: nothing is drawn or encoded here unless the source gave no
        JPEG (then the frame is encoded as it is, on the console's worker thread)."""
        stream = self.cameras[camera]
        loop = asyncio.get_running_loop()
        news = self.feed.listen()
        caps = {
            True: RateCap(self.options.camera_fps, loop.time()),
            False: RateCap(self.options.standby_fps, loop.time()),
        }
        cap = caps[True]
        last_key: tuple[object, ...] | None = None
        while True:
            if not stream.wanted.is_set():
                await stream.wanted.wait()
            news.clear()
            job = self._frame_job(camera)
            held = job is not None and job[0] != last_key
            if job is not None:
                cap = caps[job[4]]
            if job is not None and held and cap.allow(loop.time()):
                held = False
                key, frame, detection, info, _ = job
                last_key = key
                try:
                    part = await self._part(frame, detection, info)
                except Exception as err:  # a frame it cannot send: the next one may do
                    self.bad_frames += 1
                    log.warning("camera %s: frame %d not shown: %s", camera, frame.seq, err)
                else:
                    await stream.publish(part)
            if held:
                await asyncio.sleep(cap.wait_s(loop.time()))
            else:
                await _news_or(news, 1.0 / self.options.camera_fps)

    async def _part(self, frame: FrameLike, detection: Any, info: OverlayInfo) -> _Part:
        own = getattr(frame, "jpeg", None)  # the source's own bytes (gcs.video.Frame.jpeg)
        if isinstance(own, bytes):
            jpeg = own
        else:
            loop = asyncio.get_running_loop()
            jpeg = await loop.run_in_executor(self._pool, encode_jpeg, frame.image)
        h, w = frame.image.shape[:2]
        overlay = json.dumps(overlay_json(detection, info, int(w), int(h)),
                             separators=(",", ":"), allow_nan=False)  # fmt: skip
        return _Part(jpeg, frame.arrival_s, overlay, frame, detection, info)

    def _frame_job(self, camera: CameraName) -> _Job | None:
        tick = self.feed.tick
        in_use = tick is not None and tick.decision.camera == camera
        phase = str(tick.decision.phase) if tick is not None else "connecting"
        cell = tick.decision.cell if tick is not None else None
        sight = self.feed.sights.get(camera)
        latest = self.feed.latest_frame(camera)
        # the frames the vision looked at: every one of the camera in use, and of both while
        # the daemon waits for the autopilot (the vision looks at both then); on standby,
        # the newest frame, looked at or not
        full_rate = in_use or tick is None
        newest = latest is None or (sight is not None and sight.frame.seq >= latest.seq)
        looked = sight is not None and (full_rate or newest)
        if sight is not None and looked:
            frame, detection = sight.frame, sight.detection
        elif latest is not None:
            frame, detection = latest, None
        else:
            return None
        info = OverlayInfo(str(camera), in_use, looked, self.feed.grid,
                           cell if looked else None, phase)  # fmt: skip
        return (frame.seq, info), frame, detection, info, full_rate

    # ---- roles and the checks a command passes ----

    def _role(self, request: web.Request) -> str:
        auth = request.headers.get("Authorization", "")
        scheme, _, token = auth.partition(" ")
        if scheme.lower() == "bearer" and hmac.compare_digest(
            token.strip().encode(), self.options.token.encode()
        ):
            return "commander"
        return "observer"

    @staticmethod
    def _cross_site(request: web.Request) -> str | None:
        """Why this request is not from the console's own origin (None: it is)."""
        if request.headers.get("Sec-Fetch-Site", "same-origin") not in ("same-origin", "none"):
            return (
                f"cross-site request refused (Sec-Fetch-Site {request.headers['Sec-Fetch-Site']})"
            )
        origin = request.headers.get("Origin")
        if origin is None:
            return None  # not a browser (curl, a script): the token is what counts
        parts = urlsplit(origin)
        if parts.netloc.lower() != request.host.lower() or parts.scheme != request.scheme:
            return f"cross-site request refused (Origin {origin})"
        return None

    # ---- handlers ----

    def _app(self) -> web.Application:
        app = web.Application(client_max_size=64 * 1024)
        r = app.router
        r.add_get("/", self._index)
        r.add_get("/flights", self._flights_page)
        r.add_get("/api/v1/flights", self._flights)
        r.add_get(r"/api/v1/flights/{name}/{file:.+}", self._flight_file)
        r.add_static("/static/", static_dir(), append_version=False)
        r.add_get("/api/v1/openapi.json", self._openapi)
        r.add_get("/api/v1/status", self._status_handler)
        r.add_get("/api/v1/events", self._events_handler)
        r.add_get("/api/v1/ws", self._ws_handler)
        r.add_get(r"/api/v1/cameras/{camera}.mjpg", self._mjpeg_handler)
        r.add_get(r"/api/v1/cameras/{camera}.jpg", self._jpeg_handler)
        r.add_post("/api/v1/commands/{name}", self._command_handler)
        r.add_get("/mavlink/vehicles", self._mav_vehicles)
        r.add_get(r"/mavlink/vehicles/{sysid:\d+}/components/{compid:\d+}/messages",
                  self._mav_messages)  # fmt: skip
        r.add_get(
            r"/mavlink/vehicles/{sysid:\d+}/components/{compid:\d+}/messages/{name}",
            self._mav_message,
        )
        r.add_get("/ws/mavlink", self._mav_ws)
        return app

    async def _index(self, request: web.Request) -> web.StreamResponse:
        return web.FileResponse(static_dir() / "index.html", headers={"Cache-Control": "no-store"})

    async def _flights_page(self, request: web.Request) -> web.StreamResponse:
        return web.FileResponse(
            static_dir() / "flights.html", headers={"Cache-Control": "no-store"}
        )

    async def _flights(self, request: web.Request) -> web.Response:
        flights = await asyncio.to_thread(self.archive.flights)  # a disk walk: off the loop
        return web.json_response({"flights": flights})

    async def _flight_file(self, request: web.Request) -> web.StreamResponse:
        name, rel = request.match_info["name"], request.match_info["file"]
        path = self.archive.file(name, rel)
        if path is None:
            return _error(404, f"no {rel} in a flight called {name}")
        headers = {"Cache-Control": "no-store"}
        if not rel.endswith(".png"):
            headers["Content-Disposition"] = f'attachment; filename="{name}-{path.name}"'
        return web.FileResponse(path, headers=headers)

    async def _openapi(self, request: web.Request) -> web.Response:
        return web.json_response(openapi_document())

    def _status(self) -> dict[str, object]:
        status = dict(self.feed.status())
        status["statustext"] = list(self.feed.statustext)
        status["web"] = {
            "clients": len(self.clients),
            "dropped": sum(c.dropped for c in self.clients),
            "viewers": {str(c): s.viewers for c, s in self.cameras.items()},
            "commands": sorted(WEB_COMMANDS),
        }
        return status

    async def _status_handler(self, request: web.Request) -> web.Response:
        return web.json_response({**self._status(), "role": self._role(request)})

    async def _events_handler(self, request: web.Request) -> web.Response:
        try:
            after = int(request.query.get("after", "0"))
        except ValueError:
            return _error(400, "after must be a whole number")
        return web.json_response({"events": self._events_after(after)})

    async def _ws_handler(self, request: web.Request) -> web.StreamResponse:
        ws = web.WebSocketResponse(heartbeat=10.0)
        await ws.prepare(request)
        client = _Client()
        hello = {
            "type": "hello",
            "role": self._role(request),
            "status": self._status(),
            "events": list(self.feed.events)[-100:],
            "history": list(self.history),
        }
        client.push(json.dumps(hello, allow_nan=False))
        self.clients.add(client)
        await self._serve_socket(ws, client.queue, client.ready, lambda text: text)
        self.clients.discard(client)
        return ws

    async def _serve_socket(
        self,
        ws: web.WebSocketResponse,
        queue: deque[Any],
        ready: asyncio.Event,
        encode: Callable[[Any], str],
    ) -> None:
        """Send the queue's items as they come, until the client or the server closes."""
        self._sockets.add(ws)

        async def send() -> None:
            while not ws.closed:
                await ready.wait()
                ready.clear()
                while queue and not ws.closed:
                    await ws.send_str(encode(queue.popleft()))

        sender = asyncio.create_task(send(), name="web-ws-send")
        try:
            async for msg in ws:  # the client says nothing we act on
                if msg.type is WSMsgType.ERROR:
                    break
        finally:
            sender.cancel()
            with contextlib.suppress(asyncio.CancelledError, ConnectionError):
                await sender
            self._sockets.discard(ws)

    def _camera(self, request: web.Request) -> _Camera:
        try:
            return self.cameras[CameraName(request.match_info["camera"])]
        except (ValueError, KeyError):
            names = ", ".join(str(c) for c in self.cameras) or "none"
            raise web.HTTPNotFound(
                text=json.dumps({"error": f"no such camera; cameras: {names}"}),
                content_type="application/json",
            ) from None

    async def _mjpeg_handler(self, request: web.Request) -> web.StreamResponse:
        camera = self._camera(request)
        resp = web.StreamResponse(headers={
            "Content-Type": f"multipart/x-mixed-replace; boundary={_BOUNDARY}",
            "Cache-Control": "no-store",
        })  # fmt: skip
        await resp.prepare(request)
        camera.watch()
        seq = 0
        try:
            while not self.closing.is_set():
                got = await camera.newer(seq, 1.0)
                if got is None:
                    continue
                seq, part = got
                head = (f"--{_BOUNDARY}\r\nContent-Type: image/jpeg\r\n"
                        f"Content-Length: {len(part.jpeg)}\r\n"
                        f"X-Frame-Arrival: {part.arrival_s:.6f}\r\n"
                        f"X-Overlay: {part.overlay}\r\n\r\n")  # fmt: skip
                await resp.write(head.encode() + part.jpeg + b"\r\n")
        except (ConnectionError, asyncio.CancelledError):
            pass
        finally:
            camera.unwatch()
        return resp

    async def _jpeg_handler(self, request: web.Request) -> web.StreamResponse:
        camera = self._camera(request)
        camera.watch()
        try:
            got = await camera.newer(0, self.options.first_frame_s)
        finally:
            camera.unwatch()
        if got is None:
            return _error(503, "no frame from this camera yet")
        part = got[1]  # a snapshot: drawn on, on the console's worker thread
        loop = asyncio.get_running_loop()
        try:
            jpeg = await loop.run_in_executor(
                self._pool, render_jpeg, part.frame.image, part.detection, part.info
            )
        except Exception as err:
            return _error(503, f"the newest frame of this camera could not be drawn: {err}")
        return web.Response(
            body=jpeg, content_type="image/jpeg", headers={"Cache-Control": "no-store"}
        )

    async def _command_handler(self, request: web.Request) -> web.Response:
        name = request.match_info["name"]
        body = await request.read()
        why = self._cross_site(request)
        if why is None and request.content_type != "application/json":
            why = f"a command is JSON (Content-Type application/json), not {request.content_type}"
        if why is None and self._role(request) != "commander":
            why = "observers may not command: send the commander token (Authorization: Bearer …)"
        if why is not None:
            return self._reply(self.desk.refuse(name, body, why, transport="web"))
        return self._reply(self.desk.handle(name, body, _POLICY, transport="web"))

    def _reply(self, reply: CommandReply) -> web.Response:
        return web.Response(
            body=reply.to_json(self.desk.wall()),
            status=_HTTP_STATUS[reply.code],
            content_type="application/json",
        )

    # ---- mavlink2rest ----

    async def _mav_vehicles(self, request: web.Request) -> web.Response:
        found = self.feed.mavlink.vehicles()
        return web.json_response([{"id": s, "components": comps} for s, comps in found.items()])

    def _ids(self, request: web.Request) -> tuple[int, int]:
        return int(request.match_info["sysid"]), int(request.match_info["compid"])

    async def _mav_messages(self, request: web.Request) -> web.Response:
        return web.json_response(self.feed.mavlink.messages(*self._ids(request)))

    async def _mav_message(self, request: web.Request) -> web.Response:
        name = request.match_info["name"].upper()
        found = self.feed.mavlink.get(*self._ids(request), name)
        if found is None:
            return _error(404, f"no {name} heard from that vehicle and component")
        return web.json_response(found)

    async def _mav_ws(self, request: web.Request) -> web.StreamResponse:
        try:
            pattern = re.compile(request.query.get("filter", ".*"))
        except re.error as err:
            return _error(400, f"filter is not a regular expression: {err}")
        ws = web.WebSocketResponse(heartbeat=10.0)
        await ws.prepare(request)
        ready = asyncio.Event()
        sub = Subscription(pattern, wake=ready.set)
        store = self.feed.mavlink
        store.subscriptions.add(sub)
        try:
            await self._serve_socket(ws, sub.queue, ready, _mavlink_text)
        finally:
            store.subscriptions.discard(sub)
        return ws


async def serve(app: web.Application, listen: Listen, shutdown_s: float = 1.0) -> web.AppRunner:
    """``app`` listening on ``listen`` (OSError when it cannot); ``cleanup()`` the runner to
    stop. No access log, no signal handlers: the caller's loop and TaskGroup own those."""
    runner = web.AppRunner(app, access_log=None, shutdown_timeout=shutdown_s)
    await runner.setup()
    try:
        await web.TCPSite(runner, listen.host, listen.port).start()
    except BaseException:
        await runner.cleanup()
        raise
    return runner


async def _news_or(news: asyncio.Event, timeout_s: float) -> None:
    """Until ``news`` is set or ``timeout_s`` has passed."""
    with contextlib.suppress(TimeoutError):
        async with asyncio.timeout(timeout_s):
            await news.wait()


def _yield_to_control() -> None:
    """Lower this thread's CPU priority (Linux: per thread): when the cores are busy, the
    drawing and JPEG encoding wait, not the detector's thread or the event loop's tick."""
    with contextlib.suppress(OSError, AttributeError):
        tid = threading.get_native_id()
        os.setpriority(os.PRIO_PROCESS, tid, min(19, os.getpriority(os.PRIO_PROCESS, tid) + 10))


def _mavlink_text(msg: Any) -> str:
    return json.dumps(websocket_json(msg))


def _error(status: int, message: str) -> web.Response:
    return web.json_response({"error": message}, status=status)
