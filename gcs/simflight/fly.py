"""``helipad fly``: the bundled SITL as a separate process, and the daemon flying it.

The SITL runs the closed loop's default scenario (``sim.closedloop.scenario``: start 3–8 m
from the box at a random bearing and heading, ~1 m/s wind from a random direction, gusts
σ 0.4 m/s, camera realism on) drawn from ``--seed``. The daemon talks to it exactly as it
would to a drone: MAVLink over loopback UDP and the MJPEG camera streams. When the flight
ends the SITL's ground-truth log gives the touchdown point, so the summary can say whether
the drone landed on the pad and how far from its centre.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import shutil
import socket
import sys
from collections.abc import AsyncIterator, Awaitable, Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from gcs.config import ServiceConfig
from gcs.daemon.service import ServiceOptions, ServiceResult, run_service
from gcs.errors import UsageError
from gcs.process import die_with_parent
from sim.closedloop.scenario import ScenarioConfig, draw_flight

__all__ = [
    "FlyOptions",
    "FlySummary",
    "SitlProcess",
    "flight_scenario",
    "fly",
    "read_truth",
    "scenario_fields",
    "sitl_command",
    "touchdown_error",
    "truth_in_flight_frame",
]


@dataclass(frozen=True)
class FlyOptions:
    personality: str = "px4"
    seed: int = 0
    speed: float = 1.0
    wind_m_s: float | None = None  # None: the scenario's (about 1 m/s)
    gusts_m_s: float | None = None  # None: the scenario's (0.4 m/s)
    realism: bool = True
    max_flight_s: float = 180.0  # simulated seconds before the daemon lands anyway
    sitl_args: tuple[str, ...] = ()  # extra ``helipad sitl`` flags (tests: faults)


@dataclass
class FlySummary:
    landed: bool
    landed_on_pad: bool
    touchdown_error_m: float | None
    touchdown_surface: str | None
    flight_s: float
    lost: int
    reached: int
    flat_ridges: int
    first_reach: int | None
    failsafes: list[str]
    report_dir: str
    flight_dir: str
    personality: str
    seed: int
    final_phase: str
    autonomy_errors: int = 0
    detector_errors: int = 0
    error: str | None = None  # the flight never took off: why
    autopilot: str = "bundled"  # bundled, arducopter or px4-sih (real firmware)
    wind: str = ""  # what wind the flight had
    firmware: str | None = None  # the firmware binary that flew, if real firmware
    scene: str = ""  # the firmware flight's scene process: its closing line (frames, states)
    stopped_by: str | None = None  # a stop request ended the flight: who asked (SIGTERM…)
    precision_landing: bool = False  # the autopilot's precision landing flew the last of it
    # the autopilot's failsafe or someone else had the vehicle: the daemon's words for it
    taken_over: str | None = None
    boot: str = ""  # how the firmware's boot was sped up, if it was (ArduCopter)

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def touchdown_finish(
    truth_path: Path,
    settle_s: float,
    touchdown: dict[str, Any],
    origin_ne_m: tuple[float, float] | None = None,
    **extra: object,
) -> Callable[[], Awaitable[dict[str, object]]]:
    """The service's ``finish``: after ``settle_s`` (the touchdown record reaches the truth
    file), the touchdown the SITL saw goes into ``touchdown`` (``error``, ``surface``,
    ``on_pad``) and, with ``extra``, into the flight's summary. With ``origin_ne_m`` (the
    take-off point in the SITL's world) the summary also gets the pad's corners and the
    touchdown point in the flight's frame (``truth_in_flight_frame``), which the report's
    top view draws to scale."""

    async def finish() -> dict[str, object]:
        await asyncio.sleep(settle_s)
        truth = read_truth(truth_path)
        error, surface, on_pad = touchdown_error(truth)
        touchdown.update(error=error, surface=surface, on_pad=on_pad)
        frame = {} if origin_ne_m is None else truth_in_flight_frame(truth, origin_ne_m)
        return {
            "touchdown_error_m": None if error is None else round(error, 4),
            "touchdown_surface": surface,
            "landed_on_pad": on_pad,
            **frame,
            **extra,
        }

    return finish


def truth_in_flight_frame(
    truth: dict[str, Any], origin_ne_m: tuple[float, float]
) -> dict[str, Any]:
    """The SITL truth's pad corners (``pad_corners_m``: [north, east] each), the box top's
    height (``pad_height_m``) and the last touchdown (``touchdown``: north_m, east_m), in
    metres from the take-off point ``origin_ne_m`` (the flight log's north/east)."""
    on, oe = origin_ne_m
    out: dict[str, Any] = {}
    corners = truth.get("world", {}).get("pad_corners_ned_m")
    if corners:
        out["pad_corners_m"] = [[round(c[0] - on, 4), round(c[1] - oe, 4)] for c in corners]
        out["pad_height_m"] = round(-sum(c[2] for c in corners) / len(corners), 4)
    td = truth.get("touchdown")
    if td is not None:
        north, east = td["point_ned_m"][0], td["point_ned_m"][1]
        out["touchdown"] = {"north_m": round(north - on, 4), "east_m": round(east - oe, 4)}
    return out


def scenario_fields(seed: int, wind: Any | None) -> dict[str, object]:
    """What the flight's summary says of its scenario: the seed and, given the SITL's
    ``WindConfig``, the steady wind (the air's velocity: where it blows to) and gusts."""
    fields: dict[str, object] = {"seed": seed}
    if wind is not None:
        fields["wind_m_s"] = {
            "north": round(wind.steady_north_m_s, 4),
            "east": round(wind.steady_east_m_s, 4),
            "gusts": round(wind.gust_sigma_m_s, 4),
        }
    return fields


def keep_truth(truth_path: Path, result: ServiceResult) -> None:
    """The simulator's truth file beside the flight's own logs (when both exist)."""
    with contextlib.suppress(OSError):
        shutil.copy(truth_path, Path(result.flight_dir) / truth_path.name)


def fly_summary(result: ServiceResult, touchdown: dict[str, Any], **what: Any) -> FlySummary:
    """The summary of a flown SITL flight: the daemon's result, the touchdown the SITL's
    truth saw (``error``, ``surface``, ``on_pad``) and what flew (``personality``, ``seed``,
    ``wind``, …: the FlySummary fields the flight knows)."""
    error = touchdown.get("error")
    return FlySummary(
        landed=result.landed,
        landed_on_pad=bool(result.landed and touchdown.get("on_pad")),
        touchdown_error_m=None if error is None else round(error, 4),
        touchdown_surface=touchdown.get("surface"),
        flight_s=result.flight_s,
        lost=result.lost,
        reached=result.reached,
        flat_ridges=result.flat_ridges,
        first_reach=result.first_reach,
        failsafes=result.failsafes,
        report_dir="",
        flight_dir=str(result.flight_dir),
        final_phase=str(result.final_phase),
        autonomy_errors=result.autonomy_errors,
        detector_errors=result.detector_errors,
        error=result.error,
        stopped_by=result.stopped_by,
        taken_over=result.taken_over,
        **what,
    )


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def flight_scenario(opts: FlyOptions) -> ScenarioConfig:
    scenario = ScenarioConfig()
    if opts.wind_m_s is None and opts.gusts_m_s is None:
        return scenario
    return scenario.with_wind(
        scenario.wind_speed_m_s if opts.wind_m_s is None else opts.wind_m_s,
        scenario.gust_sigma_m_s if opts.gusts_m_s is None else opts.gusts_m_s,
    )


def sitl_command(
    opts: FlyOptions,
    mavlink_port: int,
    truth: Path,
    gcs_sysid: int | None = None,
    precision_landing: bool = False,
) -> list[str]:
    """The ``helipad sitl`` command line of one flight of the default scenario.

    ArduPilot boots with its GCS failsafe on (land after ``FS_GCS_TIMEOUT`` without the
    daemon's heartbeat, ``SYSID_MYGCS`` = ``gcs_sysid``), as a vehicle flown by this
    service should be set up: a dead daemon must not leave it hovering in GUIDED; with
    ``precision_landing`` also its precision landing on the daemon's LANDING_TARGET
    (``PLND_ENABLED`` 1, ``PLND_TYPE`` 1 companion), as the real firmware wants it."""
    setup = draw_flight(flight_scenario(opts), opts.seed)
    wind = setup.vehicle.wind
    args = [
        sys.executable, "-m", "gcs.cli", "sitl",
        "--personality", opts.personality,
        "--mavlink", f"udpout:127.0.0.1:{mavlink_port}",
        "--video-port", "0",
        "--truth", str(truth),
        "--seed", str(opts.seed),
        "--speed", f"{opts.speed:g}",
        "--start-north", f"{setup.start_north_m:.4f}",
        "--start-east", f"{setup.start_east_m:.4f}",
        "--start-yaw", f"{math.degrees(setup.start_yaw_rad):.3f}",
        "--wind", f"{math.hypot(wind.steady_north_m_s, wind.steady_east_m_s):.4f}",
        "--wind-from", f"{math.degrees(setup.wind_from_rad) % 360:.3f}",
        "--gusts", f"{wind.gust_sigma_m_s:g}",
        "--gust-correlation", f"{wind.gust_correlation_s:g}",
        "--realism" if opts.realism else "--no-realism",
        *opts.sitl_args,
    ]  # fmt: skip
    if opts.personality == "ardupilot" and gcs_sysid is not None:
        args += ["--param", "FS_GCS_ENABLE=5", "--param", f"SYSID_MYGCS={gcs_sysid}"]
    if opts.personality == "ardupilot" and precision_landing:
        args += ["--param", "PLND_ENABLED=1", "--param", "PLND_TYPE=1"]
    return args


class SitlProcess:
    """``async with SitlProcess(cmd) as sitl``: started, camera URLs read, stopped by PID."""

    def __init__(self, command: Sequence[str]) -> None:
        self.command = list(command)
        self.proc: asyncio.subprocess.Process | None = None
        self.urls: dict[str, str] = {}
        self.stderr_tail = ""

    async def __aenter__(self) -> SitlProcess:
        self.proc = await asyncio.create_subprocess_exec(
            *self.command,
            stdout=asyncio.subprocess.PIPE,
            stderr=asyncio.subprocess.PIPE,
            preexec_fn=die_with_parent,
        )
        try:
            async with asyncio.timeout(30.0):
                await self._read_urls()
        except BaseException:
            await self._stop()
            raise
        return self

    async def _read_urls(self) -> None:
        assert self.proc is not None and self.proc.stdout is not None
        while len(self.urls) < 2:
            line = (await self.proc.stdout.readline()).decode(errors="replace")
            if not line:
                err = b""
                if self.proc.stderr is not None:
                    err = await self.proc.stderr.read()
                # reaped by asyncio, not by _stop's terminate (Popen.send_signal polls, and
                # asyncio's child watcher then warns of an unknown child)
                await self.proc.wait()
                raise UsageError(f"the SITL did not start: {err.decode(errors='replace').strip()}")
            for camera in ("forward", "downward"):
                if line.strip().startswith(f"{camera} camera:"):
                    self.urls[camera] = line.split(": ", 1)[1].strip()

    async def __aexit__(self, *exc: object) -> None:
        await self._stop()

    async def stop(self) -> None:
        """Terminate the SITL now (SIGTERM, then SIGKILL after 10 s)."""
        await self._stop()

    async def _stop(self) -> None:
        proc = self.proc
        if proc is None or proc.returncode is not None:
            return
        proc.terminate()
        try:
            async with asyncio.timeout(10.0):
                _, err = await proc.communicate()
            self.stderr_tail = err.decode(errors="replace")[-2000:]
        except TimeoutError:
            proc.kill()
            await proc.wait()


def read_truth(path: Path) -> dict[str, Any]:
    """The world record and the last touchdown from the SITL's ground-truth log."""
    world: dict[str, Any] = {}
    touchdowns: list[dict[str, Any]] = []
    failsafes: list[str] = []
    if not path.exists():
        return {"world": world, "touchdown": None, "failsafe_events": failsafes}
    for line in path.read_text().splitlines():
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            continue  # a torn last line
        kind = record.get("kind")
        if kind == "world":
            world = record
        elif kind == "touchdown":
            touchdowns.append(record)
        elif kind == "event":
            failsafes.append(f"{record.get('event')}: {record.get('text')}")
    return {
        "world": world,
        "touchdown": touchdowns[-1] if touchdowns else None,
        "failsafe_events": failsafes,
    }


def touchdown_error(truth: dict[str, Any]) -> tuple[float | None, str | None, bool]:
    """(horizontal distance from the pad centre, surface, on the pad) of the last touchdown."""
    td = truth.get("touchdown")
    corners = truth.get("world", {}).get("pad_corners_ned_m")
    if td is None or not corners:
        return None, None, False
    cn = sum(c[0] for c in corners) / len(corners)
    ce = sum(c[1] for c in corners) / len(corners)
    north, east = td["point_ned_m"][0], td["point_ned_m"][1]
    error = math.hypot(north - cn, east - ce)
    surface = str(td.get("surface"))
    return error, surface, "box" in surface or "pad" in surface


@contextlib.asynccontextmanager
async def started_sitl(
    opts: FlyOptions, truth: Path, gcs_sysid: int | None = None, precision_landing: bool = False
) -> AsyncIterator[tuple[SitlProcess, int]]:
    port = _free_udp_port()
    async with SitlProcess(sitl_command(opts, port, truth, gcs_sysid, precision_landing)) as sitl:
        yield sitl, port


def service_config_for(cfg: ServiceConfig, port: int, urls: dict[str, str]) -> ServiceConfig:
    link = replace(cfg.link, connect=f"udpin:127.0.0.1:{port}")
    video = replace(cfg.video, forward=urls["forward"], down=urls["downward"])
    return replace(cfg, link=link, video=video)


async def fly(
    cfg: ServiceConfig, opts: FlyOptions, service: ServiceOptions, work_dir: Path
) -> tuple[FlySummary, ServiceResult]:
    """One SITL flight of the default scenario; the daemon flies it."""
    truth_path = work_dir / "sitl-truth.jsonl"
    setup = draw_flight(flight_scenario(opts), opts.seed)
    pad_n, pad_e = ScenarioConfig().pad_center_ne_m
    touchdown: dict[str, Any] = {}
    finish = touchdown_finish(
        truth_path,
        0.5 / opts.speed,
        touchdown,
        (setup.start_north_m, setup.start_east_m),
        **scenario_fields(opts.seed, setup.vehicle.wind),
    )

    precise = cfg.link.precision_landing
    async with started_sitl(opts, truth_path, cfg.link.sysid, precise) as (sitl, port):
        flying = service_config_for(cfg, port, sitl.urls)
        service = replace(
            service,
            speed=opts.speed,
            max_flight_s=opts.max_flight_s,
            pad_ne_m=(pad_n - setup.start_north_m, pad_e - setup.start_east_m),
            finish=finish,
        )
        result = await run_service(flying, service)
    keep_truth(truth_path, result)
    wind = setup.vehicle.wind
    steady = math.hypot(wind.steady_north_m_s, wind.steady_east_m_s)
    summary = fly_summary(
        result,
        touchdown,
        personality=opts.personality,
        seed=opts.seed,
        wind=f"{steady:.2f} m/s, gusts {wind.gust_sigma_m_s:g} m/s (bundled SITL)",
        precision_landing=precise,
    )
    return summary, result
