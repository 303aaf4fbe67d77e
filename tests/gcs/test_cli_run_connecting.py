"""``helipad run --web`` before the autopilot answers, as a user meets it: the real CLI in a
subprocess with no autopilot on its link, then with the bundled SITL started after it.

The console answers at once: its status says "connecting" (the link's URL, the seconds
waited, the connect timeout) as the OpenAPI document says, every command is refused through
the command layer and the mavlink2rest view has heard nothing; the cameras are open already
(the bundled SITL's MJPEG server, its autopilot on another port than the daemon's): their
streams deliver the cameras' frames with what the vision found on each. With no autopilot the run
ends as it always did (one line, exit status 1, no flight folder) and the console with it;
with an autopilot that comes late, the same console and the same WebSocket carry on with
the flight.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import aiohttp
import cv2
import numpy as np
import pytest

from gcs.process import die_with_parent

sys.path.insert(0, str(Path(__file__).resolve().parent / "web"))
from openapi_check import check, check_schema

REPO = Path(__file__).resolve().parents[2]
TOKEN = "connecting-test-commander-token"


def _free_port(kind: socket.SocketKind) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _spawn(
    args: list[str], out: Path, env: dict[str, str] | None = None
) -> subprocess.Popen[bytes]:
    with out.open("wb") as sink:
        return subprocess.Popen(
            [sys.executable, "-m", "gcs.cli", *args], cwd=REPO, env=env,
            stdout=sink, stderr=subprocess.STDOUT, preexec_fn=die_with_parent,
        )  # fmt: skip


@contextlib.contextmanager
def _running(proc: subprocess.Popen[bytes]) -> Iterator[subprocess.Popen[bytes]]:
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def _get(base: str, path: str, *, timeout_s: float = 5.0) -> Any:
    """GET ``path``, checked against the OpenAPI document; its JSON."""
    with urllib.request.urlopen(base + path, timeout=timeout_s) as resp:
        data = resp.read()
        check(base, "get", path, resp.status, resp.headers["Content-Type"], data)
    return json.loads(data)


def _first_status(base: str, proc: subprocess.Popen[bytes], log: Path) -> dict[str, Any]:
    """The status as soon as the console answers (the daemon is still starting up)."""
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline and proc.poll() is None:
        with contextlib.suppress(OSError):
            status: dict[str, Any] = _get(base, "/api/v1/status")
            return status
        time.sleep(0.1)
    raise AssertionError(f"the console never answered; daemon:\n{log.read_text()[-3000:]}")


def _command(base: str, name: str) -> tuple[int, dict[str, Any]]:
    body = json.dumps({"id": f"{name}-1", "timestamp_s": time.time(), "ttl_s": 5}).encode()
    req = urllib.request.Request(
        f"{base}/api/v1/commands/{name}", data=body, method="POST",
        headers={"Content-Type": "application/json", "Authorization": f"Bearer {TOKEN}"},
    )  # fmt: skip
    try:
        with urllib.request.urlopen(req, timeout=5) as resp:
            status, ctype, data = resp.status, resp.headers["Content-Type"], resp.read()
    except urllib.error.HTTPError as err:
        status, ctype, data = err.code, err.headers["Content-Type"], err.read()
    check(base, "post", f"/api/v1/commands/{name}", status, ctype, data, body=body)
    reply: dict[str, Any] = json.loads(data)
    return status, reply


def _daemon_env(logs: Path, connect_timeout_s: float) -> dict[str, str]:
    return {**os.environ, "HELIPAD_WEB_TOKEN": TOKEN, "HELIPAD_LOGGING_ROOT": str(logs),
            "HELIPAD_LINK_CONNECT_TIMEOUT_S": str(connect_timeout_s)}  # fmt: skip


def test_without_an_autopilot_the_console_says_connecting_refuses_commands_and_goes_down(
    tmp_path: Path,
) -> None:
    web, link = _free_port(socket.SOCK_STREAM), _free_port(socket.SOCK_DGRAM)
    base, url = f"http://127.0.0.1:{web}", f"udpin:127.0.0.1:{link}"
    logs, out = tmp_path / "flights", tmp_path / "daemon.out"
    proc = _spawn(["run", "--once", "--start", "--web", f"127.0.0.1:{web}", "--connect", url],
                  out, env=_daemon_env(logs, 6))  # fmt: skip
    with _running(proc):
        status = _first_status(base, proc, out)
        assert status["state"] == "connecting" and status["phase"] == "connecting", status
        waiting = status["connecting"]
        assert waiting["url"] == url and waiting["timeout_s"] == 6, waiting
        assert 0 <= waiting["waited_s"] < 6, waiting
        assert status["role"] == "observer"
        assert set(status["video"]) == {"forward", "down"}, status  # opened, nothing to see
        assert not any(v["connected"] for v in status["video"].values()), status

        code, reply = _command(base, "takeoff")  # the commander's: refused, nothing to fly
        assert code == 409 and reply["code"] == "rejected", reply
        assert reply["message"].startswith(f"no vehicle yet: waiting for the autopilot on {url}")

        assert _get(base, "/mavlink/vehicles") == []  # nothing heard yet
        with pytest.raises(urllib.error.HTTPError) as missing:
            _get(base, "/mavlink/vehicles/1/components/1/messages/HEARTBEAT")
        assert missing.value.code == 404

        later = _get(base, "/api/v1/status")["connecting"]["waited_s"]
        assert later >= waiting["waited_s"]
        rc = proc.wait(timeout=30)
    said = out.read_text()
    assert rc == 1, said
    assert f"helipad: vehicle link: no autopilot heartbeat and telemetry on {url}" in said
    assert "Traceback" not in said
    assert "takeoff over web: rejected: no vehicle yet" in said
    assert not logs.exists(), list(logs.rglob("*"))  # no flight folder left behind
    with pytest.raises(OSError):  # the console went down with the run
        _get(base, "/api/v1/status", timeout_s=2)


def _sitl_cameras(tmp_path: Path) -> tuple[subprocess.Popen[bytes], str]:
    """The bundled SITL's camera server, its autopilot on a link nobody listens to (the
    vehicle 2 m south of the pad: the forward camera sees it); (process, base URL)."""
    video = _free_port(socket.SOCK_STREAM)
    sitl = _spawn(["sitl", "--mavlink", f"udpin:127.0.0.1:{_free_port(socket.SOCK_DGRAM)}",
                   "--video-port", str(video), "--start-north", "-2.0", "--seed", "0"],
                  tmp_path / "sitl.out")  # fmt: skip
    return sitl, f"http://127.0.0.1:{video}"


_Part = tuple[bytes, dict[str, Any], float]


def _parts(url: str, count: int, timeout_s: float) -> list[_Part]:
    """The first ``count`` parts of an MJPEG stream: (JPEG, X-Overlay, X-Frame-Arrival)."""

    async def read() -> list[_Part]:
        got: list[_Part] = []
        async with aiohttp.ClientSession() as s, s.get(url) as resp:
            assert resp.status == 200 and resp.content_type == "multipart/x-mixed-replace"
            reader = aiohttp.MultipartReader.from_response(resp)
            while len(got) < count:
                part = await reader.next()
                assert isinstance(part, aiohttp.BodyPartReader)
                jpeg, overlay = bytes(await part.read()), json.loads(part.headers["X-Overlay"])
                got.append((jpeg, overlay, float(part.headers["X-Frame-Arrival"])))
        return got

    async def bounded() -> list[_Part]:
        return await asyncio.wait_for(read(), timeout_s)

    return asyncio.run(bounded())


def test_while_connecting_the_cameras_stream_with_what_the_vision_finds(tmp_path: Path) -> None:
    """No autopilot answers; the cameras do: both streams deliver new frames, each
    with its overlay (the OpenAPI document's), the forward camera's with the pad found by
    the detector, while the status still says "connecting"; a SIGTERM then ends the wait at
    once (exit status 0, one line, no flight folder)."""
    web, link = _free_port(socket.SOCK_STREAM), _free_port(socket.SOCK_DGRAM)
    base, logs, out = f"http://127.0.0.1:{web}", tmp_path / "flights", tmp_path / "daemon.out"
    with contextlib.ExitStack() as children:
        sitl, cameras = _sitl_cameras(tmp_path)
        children.enter_context(_running(sitl))
        proc = _spawn(["run", "--once", "--start", "--web", f"127.0.0.1:{web}",
                       "--connect", f"udpin:127.0.0.1:{link}",
                       "--video", f"{cameras}/forward.mjpg",
                       "--video-down", f"{cameras}/downward.mjpg"],
                      out, env=_daemon_env(logs, 60))  # fmt: skip
        children.enter_context(_running(proc))
        assert _first_status(base, proc, out)["state"] == "connecting"
        found, shapes = {}, {}
        for camera in ("forward", "down"):
            parts = _parts(f"{base}/api/v1/cameras/{camera}.mjpg", 6, 30)
            # a frame may go out before the vision's first look and again once it looked
            # (on a loaded machine): from the first looked-at frame on, each part is newer
            while parts and not parts[0][1]["looked"]:
                parts.pop(0)
            assert len(parts) >= 3, (camera, len(parts))
            arrivals = [a for _, _, a in parts]  # each part a newer frame of the camera's
            assert arrivals == sorted(set(arrivals)), (camera, arrivals)
            for jpeg, overlay, _ in parts:
                check_schema("Overlay", overlay)
                image = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
                assert image is not None, f"a {camera} part is not a JPEG"
                assert image.shape[:2] == (overlay["height"], overlay["width"]), overlay
                assert overlay["camera"] == camera and overlay["phase"] == "connecting"
                assert overlay["in_use"] is False and overlay["looked"] is True, overlay
                assert "no vehicle yet" in overlay["label"], overlay
            found[camera] = [o["pad"] for _, o, _ in parts if o["pad"] is not None]
            shapes[camera] = image.shape
        assert found["forward"], "the detector found no pad on the forward camera"
        cx, cy = found["forward"][-1]["centre"]
        h, w = shapes["forward"][:2]
        assert 0 < cx < w and 0 < cy < h, found["forward"][-1]
        with urllib.request.urlopen(f"{base}/api/v1/cameras/forward.jpg", timeout=10) as resp:
            assert resp.headers["Content-Type"] == "image/jpeg"
            drawn = cv2.imdecode(np.frombuffer(resp.read(), np.uint8), cv2.IMREAD_COLOR)
        assert drawn is not None and drawn.shape == shapes["forward"]
        status = _get(base, "/api/v1/status")
        assert status["state"] == "connecting", status
        assert all(status["video"][c]["connected"] and status["video"][c]["fps"] > 0
                   for c in ("forward", "down")), status["video"]  # fmt: skip
        proc.send_signal(signal.SIGTERM)  # stopped as systemd stops it, in the wait
        rc = proc.wait(timeout=30)
    said = out.read_text()
    assert rc == 0 and "Traceback" not in said, said
    assert (f"helipad: stopped by SIGTERM while waiting for the autopilot on udpin:127.0.0.1:"
            f"{link}: nothing flew") in said, said  # fmt: skip
    assert not logs.exists(), list(logs.rglob("*"))


def test_an_autopilot_that_comes_late_turns_the_same_console_to_the_flight(
    tmp_path: Path,
) -> None:
    web, link = _free_port(socket.SOCK_STREAM), _free_port(socket.SOCK_DGRAM)
    video = _free_port(socket.SOCK_STREAM)
    base, logs = f"http://127.0.0.1:{web}", tmp_path / "flights"
    cameras = f"http://127.0.0.1:{video}"
    proc = _spawn(["run", "--once", "--web", f"127.0.0.1:{web}",
                   "--connect", f"udpin:127.0.0.1:{link}", "--video", f"{cameras}/forward.mjpg",
                   "--video-down", f"{cameras}/downward.mjpg"],
                  tmp_path / "daemon.out", env=_daemon_env(logs, 90))  # fmt: skip
    sitl_args = ["sitl", "--mavlink", f"udpout:127.0.0.1:{link}", "--video-port", str(video),
                 "--speed", "1"]  # fmt: skip
    with contextlib.ExitStack() as children:
        children.enter_context(_running(proc))
        assert _first_status(base, proc, tmp_path / "daemon.out")["state"] == "connecting"

        def start_sitl() -> None:
            children.enter_context(_running(_spawn(sitl_args, tmp_path / "sitl.out")))

        asyncio.run(_turns_to_the_flight(base, start_sitl))
        status = _get(base, "/api/v1/status")
        assert status["state"] == "connected" and "connecting" not in status, status
        assert status["link"]["ok"] is True and status["link"]["autopilot"] == "px4", status
        assert set(status["video"]) == {"forward", "down"}
        code, reply = _command(base, "resume")  # now the flight's own answer, not the wait's
        assert "no vehicle yet" not in reply["message"], (code, reply)
        proc.terminate()
        assert proc.wait(timeout=30) == 0, (tmp_path / "daemon.out").read_text()[-3000:]
    flights = [p for p in logs.iterdir() if p.is_dir()]
    assert len(flights) == 1
    events = (flights[0] / "events.jsonl").read_text()
    assert "operator console at" in events and "connected to px4" in events


async def _turns_to_the_flight(base: str, start_sitl: Callable[[], None]) -> None:
    """A WebSocket opened while connecting sees the status turn to the flight and the
    flight's telemetry, on the same socket (no reload); the SITL starts a few seconds in."""
    async with aiohttp.ClientSession() as session, session.ws_connect(f"{base}/api/v1/ws") as ws:
        hello = await ws.receive_json(timeout=10)
        assert hello["type"] == "hello" and hello["status"]["state"] == "connecting"
        check_schema("Status", hello["status"])
        await asyncio.sleep(3.0)  # the daemon has waited a while: then the autopilot comes
        start_sitl()
        states: list[str] = []
        telemetry = 0
        async with asyncio.timeout(60):
            while telemetry < 3:
                m = await ws.receive_json()
                if m["type"] == "status":
                    check_schema("Status", {k: v for k, v in m.items() if k != "type"})
                    states.append(m["state"])
                elif m["type"] == "telemetry" and "connected" in states:
                    telemetry += 1
        assert states[0] == "connecting" and states[-1] == "connected", states
        assert not ws.closed


def test_a_console_port_in_use_stops_the_run_before_the_link_opens(tmp_path: Path) -> None:
    """One line and exit status 2, at once (not after the connect timeout), no flight folder."""
    logs, out = tmp_path / "flights", tmp_path / "daemon.out"
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        link = f"udpin:127.0.0.1:{_free_port(socket.SOCK_DGRAM)}"
        started = time.monotonic()
        proc = _spawn(["run", "--once", "--start", "--web", f"127.0.0.1:{port}", "--connect", link],
                      out, env=_daemon_env(logs, 60))  # fmt: skip
        with _running(proc):
            rc = proc.wait(timeout=30)
    lines = out.read_text().strip().splitlines()
    assert rc == 2, lines
    assert len(lines) == 1, lines
    assert f"--web 127.0.0.1:{port}: cannot listen there" in lines[0], lines
    assert "address already in use" in lines[0], lines
    assert time.monotonic() - started < 30
    assert not logs.exists(), list(logs.rglob("*"))
