"""The console's server on a real loopback socket, without a daemon: every answer checked
against the shipped OpenAPI document (openapi-core), mavlink2rest's shapes, the command
layer's roles and origin checks, the bounded queues, and the camera streams."""

from __future__ import annotations

import asyncio
import itertools
import json
import os
import socket
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import aiohttp
import cv2
import numpy as np
import pytest

from control.signals import (
    CameraName,
)
from gcs.mqtt import CommandDesk
from gcs.urls import Listen
from gcs.web import ConsoleFeed, WebConsole, WebOptions
from gcs.web.flights import FlightArchive
from gcs.web.server import _Client

sys.path.insert(0, str(Path(__file__).resolve().parent))
from console_rig import TOKEN, Frame, Target, image, rig, tick
from openapi_check import check, check_schema

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mavlink


def _command(rid: str, ttl_s: float = 5.0) -> bytes:
    return json.dumps({"id": rid, "timestamp_s": time.time(), "ttl_s": ttl_s}).encode()


async def _post(
    s: aiohttp.ClientSession, url: str, body: bytes, **headers: str
) -> tuple[int, dict[str, Any], bytes]:
    hdrs = {"Content-Type": "application/json", **headers}
    async with s.post(url, data=body, headers=hdrs) as r:
        data = await r.read()
        return r.status, json.loads(data), data


def test_commands_need_the_token_the_same_origin_and_go_through_the_one_desk() -> None:
    asyncio.run(_commands())


async def _commands() -> None:
    async with rig() as r, aiohttp.ClientSession() as s:
        url, auth = f"{r.base}/api/v1/commands/hold", {"Authorization": f"Bearer {TOKEN}"}
        path = "/api/v1/commands/hold"
        # an observer (no token, or a wrong one): refused, audited, no effect
        for headers in ({}, {"Authorization": "Bearer not-the-token-at-all"}):
            body = _command(f"obs-{len(headers)}")
            status, reply, data = await _post(s, url, body, **headers)
            assert (status, reply["code"], reply["ok"]) == (403, "unauthorised", False), reply
            assert "observers may not command" in reply["message"]
            check(r.base, "post", path, status, "application/json", data, body=body)
        # a page on another site, even with the token: refused before the desk
        for bad in ({"Origin": "http://evil.example"}, {"Sec-Fetch-Site": "cross-site"}):
            status, reply, _ = await _post(s, url, _command("x-site"), **auth, **bad)
            assert status == 403 and "cross-site request refused" in reply["message"], reply
        # a form post (not JSON) is refused too
        async with s.post(url, data=b"id=1", headers={**auth, "Content-Type":
                          "application/x-www-form-urlencoded"}) as resp:  # fmt: skip
            assert resp.status == 403 and "is JSON" in (await resp.json())["message"]
        assert r.target.calls == []
        # the commander, from the page's own origin: executed once, a repeat is the same reply
        body = _command("c-1")
        status, reply, data = await _post(s, url, body, **auth, Origin=r.base)
        assert (status, reply["code"], reply["id"]) == (200, "ok", "c-1"), reply
        check(r.base, "post", path, status, "application/json", data, body=body)
        again = await _post(s, url, body, **auth, Origin=r.base)
        assert again[1]["message"] == reply["message"] and r.target.calls == ["hold"]
        # the autonomy's own refusal, an expired and a malformed command, an MQTT-only one
        status, reply, data = await _post(s, f"{r.base}/api/v1/commands/resume",
                                          _command("c-2"), **auth)  # fmt: skip
        assert (status, reply["code"]) == (409, "rejected"), reply
        old = json.dumps({"id": "c-3", "timestamp_s": time.time() - 60, "ttl_s": 1}).encode()
        status, reply, _ = await _post(s, url, old, **auth)
        assert (status, reply["code"]) == (400, "expired"), reply
        status, reply, data = await _post(s, url, b"{not json", **auth)
        assert (status, reply["code"]) == (400, "malformed"), reply
        status, reply, _ = await _post(s, f"{r.base}/api/v1/commands/set_mode",
                                       _command("c-4"), **auth)  # fmt: skip
        assert (status, reply["code"]) == (403, "unauthorised"), reply
        assert r.target.calls == ["hold", "resume"]
        # no command by GET
        async with s.get(url) as resp:
            assert resp.status == 405
        # every reply but the repeat was audited, once
        codes = [(a.command, a.code.value) for a in r.audit]
        assert codes == [("hold", "unauthorised")] * 5 + [
            ("hold", "ok"), ("resume", "rejected"), ("hold", "expired"),
            ("hold", "malformed"), ("set_mode", "unauthorised"),
        ], codes  # fmt: skip
        # the role the status reports
        async with s.get(f"{r.base}/api/v1/status", headers=auth) as resp:
            assert (await resp.json())["role"] == "commander"
        async with s.get(f"{r.base}/api/v1/status") as resp:
            assert (await resp.json())["role"] == "observer"


def _heartbeat(seq: int) -> Any:
    msg = mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 157, 393216,
        mavlink.MAV_STATE_ACTIVE, 3,
    )  # fmt: skip
    return _framed(msg, seq)


def _framed(msg: Any, seq: int) -> Any:
    """A message as the link's parser hands it over (header filled in)."""
    link = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    link.seq = seq
    data = msg.pack(link)
    return mavlink.MAVLink(None).parse_char(data)


def test_mavlink2rest_shapes_and_the_filtered_websocket() -> None:
    asyncio.run(_mavlink())


async def _mavlink() -> None:
    async with rig() as r, aiohttp.ClientSession() as s:
        store = r.feed.mavlink
        async with s.ws_connect(f"{r.base}/ws/mavlink?filter=^HEART") as ws:
            for seq in range(3):
                store.update(_heartbeat(seq))
                text = mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_INFO, b"hi", 0, 0)
                store.update(_framed(text, seq))
            got = [json.loads((await ws.receive(timeout=5)).data) for _ in range(3)]
        assert [g["message"]["type"] for g in got] == ["HEARTBEAT"] * 3  # the filter held
        assert [g["header"] for g in got] == [
            {"system_id": 1, "component_id": 1, "sequence": i} for i in range(3)
        ]
        path = "/mavlink/vehicles/1/components/1/messages/HEARTBEAT"
        async with s.get(r.base + path) as resp:
            data = await resp.read()
            check(r.base, "get", path, resp.status, resp.content_type, data)
        body = json.loads(data)
        assert body["message"] == {
            "type": "HEARTBEAT",
            "mavtype": {"type": "MAV_TYPE_QUADROTOR"},
            "autopilot": {"type": "MAV_AUTOPILOT_PX4"},
            "base_mode": {"bits": 157},
            "custom_mode": 393216,
            "system_status": {"type": "MAV_STATE_ACTIVE"},
            "mavlink_version": 3,
        }
        assert body["status"]["time"]["counter"] == 3
        async with s.get(f"{r.base}/mavlink/vehicles/1/components/1/messages/STATUSTEXT") as resp:
            text_msg = (await resp.json())["message"]
            assert text_msg["text"] == "hi" and text_msg["severity"] == {
                "type": "MAV_SEVERITY_INFO"
            }
        path = "/mavlink/vehicles/1/components/1/messages/ATTITUDE"
        async with s.get(r.base + path) as resp:
            assert resp.status == 404
            check(r.base, "get", path, resp.status, resp.content_type, await resp.read())
        for path in ("/mavlink/vehicles", "/mavlink/vehicles/1/components/1/messages"):
            async with s.get(r.base + path) as resp:
                check(r.base, "get", path, resp.status, resp.content_type, await resp.read())
        async with s.get(f"{r.base}/ws/mavlink?filter=(") as resp:
            assert resp.status == 400


def test_live_socket_sends_telemetry_and_events_and_a_stalled_client_only_loses_its_own() -> None:
    asyncio.run(_live())


async def _live() -> None:
    async with rig() as r, aiohttp.ClientSession() as s:
        async with s.ws_connect(f"{r.base}/api/v1/ws") as ws:
            hello = json.loads((await ws.receive(timeout=5)).data)
            assert hello["type"] == "hello" and hello["role"] == "observer"
            tick(r.feed, 1.0)
            r.feed.event("autonomy", 1.0, "phase search->approach", {"phase": "approach"})
            kinds: dict[str, dict[str, Any]] = {}
            while not {"telemetry", "event", "status"} <= set(kinds):
                msg = json.loads((await ws.receive(timeout=5)).data)
                kinds[msg["type"]] = msg
        # a page opened later gets the flight so far (the deviation graph from the start)
        async with s.ws_connect(f"{r.base}/api/v1/ws") as late:
            history = json.loads((await late.receive(timeout=5)).data)["history"]
        assert history and history[0]["deviation"] == 0 and history[0]["t_s"] == 1.0, history
        check_schema("Telemetry", kinds["telemetry"])
        check_schema("Event", kinds["event"])
        t = kinds["telemetry"]
        assert t["phase"] == "approach" and t["setpoint"]["forward_m_s"] == 0.5
        assert t["altitude_home_m"] is None and t["pad"]["confidence"] == 0.9
        assert t["pad_estimate"] == {"north_m": 3.0, "east_m": -0.5, "age_s": 0.25,
                                     "camera": "forward"}  # fmt: skip
        assert (t["north_m"], t["east_m"], t["yaw_rad"]) == (1.0, -1.0, 0.1)
    # a client that never reads: its queue holds the newest _QUEUE messages, no more
    client = _Client()
    for i in range(1000):
        client.push(str(i))
    assert len(client.queue) == client.queue.maxlen and client.dropped == 1000 - len(client.queue)
    assert client.queue[-1] == "999"


def test_camera_frames_follow_the_source_and_a_snapshot_is_drawn_on() -> None:
    asyncio.run(_cameras())


async def _cameras() -> None:
    async with rig() as r, aiohttp.ClientSession() as s:
        async with s.get(f"{r.base}/api/v1/cameras/down.jpg") as resp:
            assert resp.status == 200 and resp.content_type == "image/jpeg"
            first = cv2.imdecode(np.frombuffer(await resp.read(), np.uint8), cv2.IMREAD_COLOR)
        assert first.shape == (120, 160, 3)
        async with s.get(f"{r.base}/api/v1/cameras/down.mjpg") as resp:
            assert resp.content_type == "multipart/x-mixed-replace"
            reader = aiohttp.MultipartReader.from_response(resp)
            seen = []
            r.frames[CameraName.DOWN] = Frame(2, "not an image")  # one it cannot draw
            await asyncio.sleep(0.3)
            assert r.console.bad_frames >= 1 and not r.console.failed
            for i in range(3, 6):  # the stream goes on with the next good frames
                r.frames[CameraName.DOWN] = Frame(i, image(i))
                part = await asyncio.wait_for(reader.next(), 5)
                assert isinstance(part, aiohttp.BodyPartReader)
                seen.append(await part.read())
                arrival = float(part.headers["X-Frame-Arrival"])  # the frame's decode time
                assert 0.0 <= time.monotonic() - arrival < 5.0, arrival
        images = [cv2.imdecode(np.frombuffer(b, np.uint8), cv2.IMREAD_GRAYSCALE) for b in seen]
        assert any(np.abs(a.astype(int) - b).mean() > 1 for a, b in itertools.pairwise(images))
        # the forward camera has given nothing yet; an unknown one does not exist
        async with s.get(f"{r.base}/api/v1/cameras/forward.jpg") as resp:
            assert resp.status == 503
        async with s.get(f"{r.base}/api/v1/cameras/left.jpg") as resp:
            assert resp.status == 404


@dataclass(frozen=True)
class _JpegFrame:
    """A frame as the MJPEG source hands it over: decoded, and the camera's own bytes."""

    seq: int
    image: Any
    jpeg: bytes
    arrival_s: float = field(default_factory=time.monotonic)


def _detection(x: float, y: float) -> Any:
    """What the overlay reads of a ``vision.detect.Detection``: the pad around (x, y)."""
    square = [(x - 10, y - 10), (x + 10, y - 10), (x + 10, y + 10), (x - 10, y + 10)]
    fiducial = SimpleNamespace(corners=np.array(square) * 0.5 + np.array([x, y]) * 0.5)
    return SimpleNamespace(corners_px=tuple(square), corners=np.array(square), center_px=(x, y),
                           fiducials=(fiducial,), ids=(3, 7), confidence=0.875,
                           pose=SimpleNamespace(distance_m=2.5))  # fmt: skip


def test_the_stream_passes_the_cameras_own_jpeg_with_the_overlay_of_that_frame() -> None:
    """Nothing drawn or encoded for the stream: each part is the source's JPEG byte for byte,
    its X-Overlay what the vision found on that very frame (the OpenAPI document's Overlay)."""
    asyncio.run(_passed_through())


async def _passed_through() -> None:
    async with rig() as r, aiohttp.ClientSession() as s:
        tick(r.feed, 0.0)  # the forward camera in use, the pad in cell 13
        async with s.get(f"{r.base}/api/v1/cameras/forward.mjpg") as resp:
            reader = aiohttp.MultipartReader.from_response(resp)
            for i in range(2, 5):
                own = bytes(cv2.imencode(".jpg", image(i), [cv2.IMWRITE_JPEG_QUALITY, 90])[1])
                frame = _JpegFrame(i, image(i), own)
                r.frames[CameraName.FORWARD] = frame  # type: ignore[assignment]
                r.feed.offer_sight(CameraName.FORWARD, frame, _detection(40.0 + i, 60.0))
                part = await asyncio.wait_for(reader.next(), 5)
                assert isinstance(part, aiohttp.BodyPartReader)
                assert await part.read() == own
                overlay = json.loads(part.headers["X-Overlay"])
                check_schema("Overlay", overlay)
                assert overlay["pad"]["centre"] == [40.0 + i, 60.0], overlay
                assert overlay["pad"]["ids"] == [3, 7] and overlay["pad"]["distance_m"] == 2.5
                assert (overlay["width"], overlay["height"], overlay["cell"]) == (160, 120, 13)
                assert overlay["in_use"] and overlay["looked"] and overlay["grid"] == 5
                assert len(overlay["zones"]) == 25 and set(overlay["zones"]) <= set("gsd")
                assert overlay["label"] == "forward IN USE | tracking the pad | approach"
        # the camera on standby that the vision did not look at: only its label
        async with s.get(f"{r.base}/api/v1/cameras/down.mjpg") as resp:
            reader = aiohttp.MultipartReader.from_response(resp)
            r.frames[CameraName.DOWN] = Frame(9, image(9))  # no JPEG of its own: encoded
            part = await asyncio.wait_for(reader.next(), 5)
            assert isinstance(part, aiohttp.BodyPartReader)
            encoded = cv2.imdecode(np.frombuffer(await part.read(), np.uint8), cv2.IMREAD_COLOR)
            assert encoded is not None and encoded.shape == (120, 160, 3)
            overlay = json.loads(part.headers["X-Overlay"])
            check_schema("Overlay", overlay)
            assert not overlay["looked"] and overlay["pad"] is None and overlay["zones"] is None
            assert overlay["label"] == "down standby | not searched | approach"
        # the snapshot has it all drawn on: it differs from the camera's own frame
        async with s.get(f"{r.base}/api/v1/cameras/forward.jpg") as resp:
            assert resp.status == 200 and resp.content_type == "image/jpeg"
            drawn = cv2.imdecode(np.frombuffer(await resp.read(), np.uint8), cv2.IMREAD_COLOR)
        assert drawn is not None and drawn.shape == (120, 160, 3)
        assert np.abs(drawn.astype(int) - image(4)).mean() > 5


def test_the_camera_on_standby_is_sent_at_the_standby_rate() -> None:
    """The autonomy takes its frames from the forward camera; the downward one, on standby,
    is drawn and sent at most ``standby_fps`` (5) a second, its 2-frame burst included,
    however fast its frames come (the one in use may go to ``camera_fps``, 30)."""
    asyncio.run(_standby())


async def _standby() -> None:
    async with rig() as r, aiohttp.ClientSession() as s:
        tick(r.feed, 0.0)  # the decision's camera is the forward one
        async with s.get(f"{r.base}/api/v1/cameras/down.mjpg") as resp:
            reader = aiohttp.MultipartReader.from_response(resp)
            parts = 0

            async def read() -> None:
                nonlocal parts
                while True:
                    part = await reader.next()
                    assert isinstance(part, aiohttp.BodyPartReader)
                    await part.read()
                    parts += 1

            reading = asyncio.create_task(read())
            t0 = time.monotonic()
            for i in range(2, 200):  # a new frame every 10 ms for about 2 s
                r.frames[CameraName.DOWN] = Frame(i, image(i))
                await asyncio.sleep(0.01)
            elapsed = time.monotonic() - t0
            reading.cancel()
        assert 1 <= parts <= 2 + 5 * elapsed + 1, (parts, elapsed)


def test_a_fault_in_the_console_stops_the_console_not_its_caller() -> None:
    async def go() -> None:
        async with rig() as r, aiohttp.ClientSession() as s:
            async with s.ws_connect(f"{r.base}/api/v1/ws") as ws:
                await ws.receive(timeout=5)  # the hello: a client to broadcast to
                r.feed.status = lambda: 1 / 0  # type: ignore[assignment,return-value]
                for _ in range(50):  # the broadcaster's next status fails
                    if r.console.failed:
                        break
                    await asyncio.sleep(0.05)
            assert r.console.failed and not r.task.done()  # logged; its task still waits

    asyncio.run(go())


def test_page_assets_and_the_openapi_document_are_served_from_the_package() -> None:
    asyncio.run(_assets())


async def _assets() -> None:
    from openapi_spec_validator import validate

    async with rig() as r, aiohttp.ClientSession() as s:
        async with s.get(f"{r.base}/api/v1/openapi.json") as resp:
            validate(await resp.json())
        async with s.get(f"{r.base}/") as resp:
            page = await resp.text()
        async with s.get(f"{r.base}/static/console.js") as resp:
            assert '"/static/camera-worker.js"' in await resp.text()  # the cameras' worker
        async with s.get(f"{r.base}/static/camera-worker.js") as resp:
            assert resp.status == 200 and "http" not in await resp.text()
        for asset in ("/static/console.js", "/static/console.css",
                      "/static/vendor/uplot/uPlot.iife.min.js",
                      "/static/vendor/uplot/uPlot.min.css"):  # fmt: skip
            assert asset in page
            async with s.get(r.base + asset) as resp:
                assert resp.status == 200, asset
        assert "http" not in page.replace("http-equiv", "")  # no CDN: every asset is ours
        async with s.get(f"{r.base}/static/vendor/uplot/uPlot.iife.min.js") as resp:
            assert (await resp.text()).startswith("/*! https://github.com/leeoniya/uPlot (v1.6.32)")
        async with s.get(f"{r.base}/static/vendor/uplot/LICENSE") as resp:
            assert "The MIT License" in await resp.text()  # shipped with its licence


def test_a_port_in_use_fails_on_entry() -> None:
    async def go() -> None:
        with socket.socket() as taken:
            taken.bind(("127.0.0.1", 0))
            taken.listen()
            port = taken.getsockname()[1]
            feed = ConsoleFeed(dict, lambda c: None, ())
            options = WebOptions(Listen("127.0.0.1", port), TOKEN)
            with pytest.raises(OSError):
                async with WebConsole(options, feed, CommandDesk(Target())):
                    pass

    asyncio.run(go())


def test_past_flights_list_their_summaries_plots_and_logs_and_serve_nothing_else(
    tmp_path: Path,
) -> None:
    flight = tmp_path / "20261224T070000Z-abc123"
    (flight / "report").mkdir(parents=True)
    (flight / "summary.json").write_text(json.dumps({"landed": True, "landed_on_pad": True,
                                                     "flight_s": 31.5, "secret": 1}))  # fmt: skip
    (flight / "mavlink.tlog").write_bytes(b"\x00" * 10)
    _, png = cv2.imencode(".png", image(3))
    (flight / "report" / "deviation.png").write_bytes(png.tobytes())
    (tmp_path / "not-a-flight").mkdir()  # no summary.json
    (tmp_path / "outside.txt").write_text("no")
    asyncio.run(_flights(tmp_path, flight.name))
    archive = FlightArchive(tmp_path)  # the paths a client's URL normalisation would hide
    for name, rel in (
        (flight.name, "../outside.txt"),
        (flight.name, "report/../../outside.txt"),
        ("..", "summary.json"),
        (flight.name, "report/x/../../summary.json"),
        ("not-a-flight", "summary.json"),
        (flight.name, "/etc/passwd"),
    ):
        assert archive.file(name, rel) is None, (name, rel)  # fmt: skip
    assert archive.file(flight.name, "summary.json") == (flight / "summary.json").resolve()


async def _flights(root: Path, name: str) -> None:
    async with rig(flights_root=root) as r, aiohttp.ClientSession() as s:
        path = "/api/v1/flights"
        async with s.get(r.base + path) as resp:
            data = await resp.read()
            check(r.base, "get", path, resp.status, resp.content_type, data)
        (only,) = json.loads(data)["flights"]
        assert only["name"] == name and only["summary"]["landed_on_pad"] is True
        assert "secret" not in only["summary"]
        assert [f["name"] for f in only["files"]] == ["mavlink.tlog", "summary.json"]
        assert only["files"][0]["bytes"] == 10
        assert only["plots"] == ["report/deviation.png"]
        async with s.get(f"{r.base}/api/v1/flights/{name}/mavlink.tlog") as resp:
            assert resp.status == 200 and await resp.read() == b"\x00" * 10
            assert "attachment" in resp.headers["Content-Disposition"]
        async with s.get(f"{r.base}/api/v1/flights/{name}/report/deviation.png") as resp:
            assert resp.status == 200 and resp.content_type == "image/png"
        for bad in (
            f"{name}/config.toml",
            f"{name}/../outside.txt",
            f"{name}/%2e%2e/outside.txt",
            "not-a-flight/summary.json",
            "../x/y",
        ):
            async with s.get(f"{r.base}/api/v1/flights/{bad}") as resp:
                assert resp.status == 404, bad  # fmt: skip
        async with s.get(f"{r.base}/flights") as resp:
            assert resp.status == 200 and "/static/flights.js" in await resp.text()
