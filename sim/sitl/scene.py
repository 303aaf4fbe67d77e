"""The scene of a real-firmware flight: the bundled world's cameras, drawn from the
firmware's own simulated state, served as ``helipad sitl`` serves them.

Neither ArduCopter's nor PX4 SIH's simulator renders a camera. This process reads the
simulator's true state over MAVLink and renders the bundled SITL's two cameras from it
(the same renderer, world, camera feeds and MJPEG server as :mod:`sim.sitl.process`):

- ArduCopter: ``SIM_STATE`` (id 108: the physics' attitude, lat/lon/alt, NED velocities),
  asked for at 50 Hz with ``MAV_CMD_SET_MESSAGE_INTERVAL`` on a TCP MAVLink port of its own
  (its SERIAL1), with ``ATTITUDE`` for the autopilot's boot clock (``SIM_STATE`` carries no
  time).
- PX4 SIH: ``HIL_STATE_QUATERNION`` (about 25 Hz) on its display link (UDP), its boot clock
  from the ``HIL_ACTUATOR_CONTROLS`` that come with it (``time_usec``; the state's own
  ``time_usec`` is 0 there).

ArduCopter also flies the scenario's wind (``--wind-north``/``--wind-east``/``--gusts``):
:mod:`sim.sitl.firmware_wind` steps the bundled wind model on the firmware's clock and
this process sets it as ``SIM_WIND_SPD``/``SIM_WIND_DIR`` on the same link (each update
logged to ``--truth`` as ``wind``; the firmware's echoes counted).

The firmware's position is taken as metres north, east and down of its first sample (its
home, on the ground), and that point is ``--start-north``/``--start-east`` in the world:
the landing box stands where the scenario puts it, 3–8 m from the vehicle. A frame is
rendered every ``1/camera_hz`` of the firmware's clock (from the newest state, moved on to
the frame's instant by its velocity), stamped with that time in ``X-Timestamp``: the
autopilot's ``time_boot_ms`` clock, as the bundled SITL stamps its frames with its own.
When rendering falls behind (a loaded machine), frames are skipped, never queued.

The ground truth goes to ``--truth`` as the bundled SITL's JSON lines (``world`` with the
pad's corners, ``pose`` at 10 Hz, ``touchdown`` when the vehicle comes down to what the
world has below it: the firmware's physics knows no box, so the vehicle descends on through
it to the floor, but its touchdown is its first contact with the box's top (surface
``pad`` or ``box``), where a real box would have stopped it, or with the floor).

Run: ``python -m sim.sitl.scene --firmware ardupilot --port 5772 --start-north 4 ...``;
it prints the camera URLs as ``helipad sitl`` does and stops on SIGTERM or SIGINT.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import signal
import socket
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, TextIO

import numpy as np

from gcs.mavlink.codec import Codec
from gcs.mavlink.dialect import mav
from sim.render import (
    DOWNWARD_MOUNT,
    FORWARD_MOUNT,
    Camera,
    CameraConfig,
    VehiclePose,
    World,
    build_world,
)
from sim.sitl.config import SitlConfig, SitlConfigError
from sim.sitl.feeds import CameraFeed
from sim.sitl.firmware_wind import WIND_UPDATE_S, WindParams, WindUpdate
from sim.sitl.mjpeg import MjpegServer, StreamError
from sim.vehicle.wind import WindConfig

__all__ = ["FirmwareState", "Scene", "SceneConfig", "main", "run_scene"]

SourceKind = Literal["ardupilot", "px4"]
CAMERAS = ("forward", "downward")
_EARTH_M = 6_378_137.0
_SYSID, _COMPID = 245, 191  # ours on the state link
_AIRBORNE_M = 0.5  # above the floor by this much: flying
_CONTACT_M = 0.08  # back within this of the floor: a touchdown
_MAX_FRAMES_PER_SAMPLE = 2
_REAL32 = mav.MAV_PARAM_TYPE_REAL32


@dataclass(frozen=True)
class SceneConfig:
    firmware: SourceKind
    port: int  # ArduCopter: its TCP MAVLink port for SIM_STATE; PX4: the UDP display port
    host: str = "127.0.0.1"
    start_north_m: float = -5.0
    start_east_m: float = 0.0
    seed: int = 0
    realism: bool = False
    camera_hz: float = 30.0
    video_host: str = "127.0.0.1"
    video_port: int = 0
    truth_path: Path | None = None
    # ArduCopter: the scenario's wind, set through SIM_WIND_SPD/DIR (None: its boot wind)
    wind: WindConfig | None = None


@dataclass(frozen=True)
class FirmwareState:
    """One sample of the simulator's state, on the autopilot's boot clock."""

    time_s: float
    lat_deg: float
    lon_deg: float
    alt_m: float
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    vel_ned: tuple[float, float, float]
    rates: tuple[float, float, float] = (0.0, 0.0, 0.0)


def euler_from_quaternion(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """Z-Y-X roll, pitch, yaw of a unit quaternion (either sign)."""
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


class StateDecoder:
    """MAVLink messages in, :class:`FirmwareState` samples out (once the clock is known)."""

    def __init__(self, firmware: SourceKind) -> None:
        self.firmware = firmware
        self.boot_s: float | None = None  # the newest autopilot boot-clock reading

    def feed(self, msg: Any) -> FirmwareState | None:
        kind = msg.get_type()
        if kind == "ATTITUDE" or kind == "SYSTEM_TIME":
            self.boot_s = msg.time_boot_ms / 1000.0
        elif kind == "HIL_ACTUATOR_CONTROLS" and msg.time_usec > 0:
            self.boot_s = msg.time_usec / 1e6
        elif kind == "SIM_STATE" and self.boot_s is not None:
            lat = msg.lat_int * 1e-7 if msg.lat_int else float(msg.lat)
            lon = msg.lon_int * 1e-7 if msg.lon_int else float(msg.lon)
            return FirmwareState(
                self.boot_s, lat, lon, float(msg.alt), float(msg.roll), float(msg.pitch),
                float(msg.yaw), (float(msg.vn), float(msg.ve), float(msg.vd)),
                (float(msg.xgyro), float(msg.ygyro), float(msg.zgyro)),
            )  # fmt: skip
        elif kind == "HIL_STATE_QUATERNION" and self.boot_s is not None:
            roll, pitch, yaw = euler_from_quaternion(*msg.attitude_quaternion)
            vel = (msg.vx / 100.0, msg.vy / 100.0, msg.vz / 100.0)
            rates = (float(msg.rollspeed), float(msg.pitchspeed), float(msg.yawspeed))
            return FirmwareState(self.boot_s, msg.lat * 1e-7, msg.lon * 1e-7, msg.alt / 1000.0,
                                 roll, pitch, yaw, vel, rates)  # fmt: skip
        return None


class Scene:
    """The world, both camera feeds, the placement and the ground-truth log (pure but for
    the log: the caller passes each state sample)."""

    def __init__(self, cfg: SceneConfig, video: MjpegServer | None, out: TextIO | None) -> None:
        self.cfg, self.video, self.out = cfg, video, out
        sitl = SitlConfig(realism=cfg.realism, camera_hz=cfg.camera_hz)
        self.world: World = build_world(sitl.world, np.random.default_rng(cfg.seed + 1))
        realism = sitl.realism_config()
        mounts = {"forward": FORWARD_MOUNT, "downward": DOWNWARD_MOUNT}
        self.feeds: dict[str, CameraFeed] = {}
        for i, (name, mount) in enumerate(mounts.items()):
            rng = np.random.default_rng(cfg.seed + 2 + i)
            self.feeds[name] = CameraFeed(name, Camera(CameraConfig(mount, realism), rng), rng)
        # the box top's NED down: the firmware's physics has no box, so the touchdown is
        # the first contact with what the cameras' world has below (where a box stops it)
        self.top_down_m = float(np.mean(np.asarray(self.world.pad_corners_ned)[:, 2]))
        # asked every sample (what is below decides a touchdown): the pad's frame and half
        # sides made once
        self._pad_from_ned = np.asarray(self.world.r_ned_from_pad).T
        corners = (
            self._pad_from_ned
            @ (np.asarray(self.world.pad_corners_ned) - self.world.pad_origin_ned).T
        )
        self._pad_half = (float(np.max(np.abs(corners[0]))), float(np.max(np.abs(corners[1]))))
        self.origin: tuple[float, float, float] | None = None
        self.next_frame_s: float | None = None
        self.next_log_s = -math.inf
        self.samples = self.frames = self.skipped = self.touchdowns = 0
        wind = cfg.wind if cfg.firmware == "ardupilot" else None  # PX4 SIH: its SIH_WIND_N/E
        self.wind = WindParams(wind, cfg.seed) if wind is not None else None
        self.wind_echoes = 0  # the firmware's PARAM_VALUE for SIM_WIND_SPD, counted
        self.airborne = False
        self.last_pose: VehiclePose | None = None
        self.write({"t": 0.0, "kind": "world", "personality": f"{cfg.firmware} (firmware)",
                    "seed": cfg.seed, "pad_corners_ned_m": self.pad_corners(),
                    "settings": {"firmware": cfg.firmware, "realism": cfg.realism,
                                 "start_north_m": cfg.start_north_m,
                                 "start_east_m": cfg.start_east_m,
                                 "camera_hz": cfg.camera_hz}})  # fmt: skip

    def pad_corners(self) -> list[list[float]]:
        corners: list[list[float]] = np.asarray(self.world.pad_corners_ned).round(4).tolist()
        return corners

    def write(self, record: dict[str, Any]) -> None:
        if self.out is not None:
            self.out.write(json.dumps(record) + "\n")
            self.out.flush()

    def pose(self, s: FirmwareState, at_s: float | None = None) -> VehiclePose:
        """The sample in the world (NED of the first sample, moved to the start point), and
        moved on by its velocity to ``at_s``."""
        if self.origin is None:
            self.origin = (s.lat_deg, s.lon_deg, s.alt_m)
        lat0, lon0, alt0 = self.origin
        dt = 0.0 if at_s is None else at_s - s.time_s
        vn, ve, vd = s.vel_ned
        north = math.radians(s.lat_deg - lat0) * _EARTH_M + self.cfg.start_north_m + vn * dt
        east = (math.radians(s.lon_deg - lon0) * _EARTH_M * math.cos(math.radians(lat0))
                + self.cfg.start_east_m + ve * dt)  # fmt: skip
        down = min(0.0, alt0 - s.alt_m + vd * dt)  # the floor is the home's level
        return VehiclePose(north, east, down, s.roll_rad, s.pitch_rad, s.yaw_rad, vn, ve, vd,
                           *s.rates)  # fmt: skip

    def wind_update(self, s: FirmwareState) -> WindUpdate | None:
        """The wind to set at this sample (ArduCopter flying the scenario's), logged."""
        if self.wind is None:
            return None
        pose = self.pose(s)
        update = self.wind.due(s.time_s, pose.north_m, pose.east_m)
        if update is not None:
            self.write({"t": round(s.time_s, 4), "kind": "wind",
                        "air_ned_m_s": [round(v, 4) for v in update.air_ned_m_s],
                        "SIM_WIND_SPD": round(update.speed_m_s, 4),
                        "SIM_WIND_DIR": round(update.from_deg, 2)})  # fmt: skip
        return update

    def surface(self, north: float, east: float) -> str:
        """What the vehicle stands on at (north, east): the pad, the box's footprint, floor."""
        offset = np.array([north, east, 0.0]) - self.world.pad_origin_ned
        x, y, _ = self._pad_from_ned @ offset
        lo, hi = self.world.box_min_pad, self.world.box_max_pad
        half_x, half_y = self._pad_half
        if half_x > 0 and abs(x) <= half_x and abs(y) <= half_y:
            return "pad"
        if lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1]:
            return "box"
        return "floor"

    def state(self, s: FirmwareState) -> list[str]:
        """Take one sample: log it, note a touchdown, and render the cameras whose frame
        time has come (returns their names)."""
        self.samples += 1
        pose = self.pose(s)
        self.last_pose = pose
        if s.time_s >= self.next_log_s:
            self.next_log_s = s.time_s + 0.1
            self.write({"t": round(s.time_s, 4), "kind": "pose",
                        "pos_ned_m": [round(pose.north_m, 4), round(pose.east_m, 4),
                                      round(pose.down_m, 4)],
                        "vel_ned_m_s": list(s.vel_ned),
                        "att_rad": [s.roll_rad, s.pitch_rad, s.yaw_rad]})  # fmt: skip
        surface = self.surface(pose.north_m, pose.east_m)
        ground = self.top_down_m if surface != "floor" else 0.0  # NED down of what is below
        if pose.down_m < ground - _AIRBORNE_M:
            self.airborne = True
        elif self.airborne and pose.down_m > ground - _CONTACT_M:
            self.airborne = False
            self.touchdowns += 1
            self.write({"t": round(s.time_s, 4), "kind": "touchdown",
                        "surface": surface,
                        "point_ned_m": [pose.north_m, pose.east_m, pose.down_m],
                        "speed_m_s": math.hypot(*s.vel_ned)})  # fmt: skip
        period = 1.0 / self.cfg.camera_hz
        if self.next_frame_s is None or s.time_s < self.next_frame_s - 1.0:
            self.next_frame_s = math.ceil(s.time_s / period) * period  # first, or a reboot
        if s.time_s < self.next_frame_s - 1e-9:
            return []
        due = math.floor((s.time_s - self.next_frame_s) / period + 1e-9) + 1
        # two frame times in one sample's interval (PX4 SIH sends 25 Hz): both, from the
        # sample moved on by its velocity; more (the renderer fell behind): the newest two
        skip = max(0, due - _MAX_FRAMES_PER_SAMPLE)
        self.skipped += skip
        times = [self.next_frame_s + k * period for k in range(skip, due)]
        self.next_frame_s = times[-1] + period
        rendered = []
        for frame_s in times:
            at = self.pose(s, frame_s)
            for name, feed in self.feeds.items():
                if self.video is None or self.video.watchers(name) > 0:
                    feed.capture(at, self.world, frame_s)
                    rendered.append(name)
            self.frames += 1
        return rendered

    async def deliver(self, now_s: float) -> None:
        if self.video is None:
            return
        for name, feed in self.feeds.items():
            for frame in feed.due(now_s):
                await self.video.publish(name, frame.image, frame.time_s)


# -- the state links ----------------------------------------------------------------------


def _ask(codec: Codec, target: tuple[int, int]) -> bytes:
    heartbeat = mav.MAVLink_heartbeat_message(
        mav.MAV_TYPE_ONBOARD_CONTROLLER, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3
    )
    out = codec.encode(heartbeat)
    for msg_id in (mav.MAVLINK_MSG_ID_SIM_STATE, mav.MAVLINK_MSG_ID_ATTITUDE):
        out += codec.encode(mav.MAVLink_command_long_message(
            *target, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, 20_000, 0, 0, 0, 0, 0,
        ))  # fmt: skip
    return out


def _set_wind(codec: Codec, target: tuple[int, int], update: WindUpdate) -> bytes:
    out = b""
    for name, value in (("SIM_WIND_SPD", update.speed_m_s), ("SIM_WIND_DIR", update.from_deg)):
        message = mav.MAVLink_param_set_message(*target, name.encode(), value, _REAL32)
        out += codec.encode(message)
    return out


async def _ardupilot_states(cfg: SceneConfig, on_state: Callable[[FirmwareState], None],
                            stop: asyncio.Event, scene: Scene | None = None) -> None:  # fmt: skip
    """SIM_STATE (and ATTITUDE for the clock) over TCP, connecting until it listens; with
    ``scene`` flying a wind, its updates go back on the same link."""
    while not stop.is_set():
        try:
            reader, writer = await asyncio.open_connection(cfg.host, cfg.port)
        except OSError:
            await asyncio.sleep(0.2)  # the firmware's SERIAL1 does not listen yet
            continue
        codec, decoder = Codec(_SYSID, _COMPID), StateDecoder("ardupilot")
        target, asked, last = (1, 1), -math.inf, -math.inf
        try:
            while not stop.is_set():
                now = time.monotonic()
                if now - asked > 1.0 and now - last > 1.0:  # ask again until it streams
                    asked = now
                    writer.write(_ask(codec, target))
                try:  # asyncio.timeout: 3.11's wait_for can drop a cancellation
                    async with asyncio.timeout(0.2):
                        data = await reader.read(65536)
                except TimeoutError:
                    continue
                if not data:
                    break
                for msg in codec.feed(data):
                    if msg.get_type() == "HEARTBEAT" and msg.autopilot != mav.MAV_AUTOPILOT_INVALID:
                        target = (msg.get_srcSystem(), msg.get_srcComponent())
                    sample = decoder.feed(msg)
                    if sample is not None:
                        last = time.monotonic()
                        on_state(sample)
                        wind = scene.wind_update(sample) if scene is not None else None
                        if wind is not None:
                            writer.write(_set_wind(codec, target, wind))
                    elif (scene is not None and msg.get_type() == "PARAM_VALUE"
                          and msg.param_id == "SIM_WIND_SPD"):  # fmt: skip
                        scene.wind_echoes += 1
        except OSError:
            pass
        finally:
            writer.close()


async def _px4_states(cfg: SceneConfig, on_state: Callable[[FirmwareState], None],
                      stop: asyncio.Event) -> None:  # fmt: skip
    """HIL_STATE_QUATERNION (and HIL_ACTUATOR_CONTROLS for the clock) on UDP.

    Every datagram waiting is read at once (asyncio's datagram transport reads one per
    turn of the loop, and PX4 sends about 150 a second of its time: a loop busy rendering
    fell seconds behind, the socket's buffer full of old states)."""
    codec, decoder = Codec(_SYSID, _COMPID), StateDecoder("px4")
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind((cfg.host, cfg.port))  # bound before the URLs are announced
    sock.setblocking(False)

    def drain() -> None:
        newest = None
        while True:
            try:
                data = sock.recv(65536)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                return
            for msg in codec.feed_datagram(data):
                sample = decoder.feed(msg)
                if sample is not None:
                    newest = sample
        if newest is not None:
            on_state(newest)

    loop = asyncio.get_running_loop()
    loop.add_reader(sock.fileno(), drain)
    try:
        await stop.wait()
    finally:
        loop.remove_reader(sock.fileno())
        sock.close()


async def run_scene(
    cfg: SceneConfig,
    stop: asyncio.Event | None = None,
    on_ready: Callable[[dict[str, str]], None] | None = None,
) -> Scene:
    """Serve the cameras until ``stop``; the scene (its counters) when done."""
    stop = stop if stop is not None else asyncio.Event()
    out = open(cfg.truth_path, "w") if cfg.truth_path else None  # noqa: SIM115
    try:
        async with MjpegServer(CAMERAS, cfg.video_host, cfg.video_port) as video:
            scene = Scene(cfg, video, out)
            newest: list[FirmwareState] = []
            wake = asyncio.Event()

            def on_state(sample: FirmwareState) -> None:
                newest[:] = [sample]  # only the newest: a slow renderer skips, never lags
                wake.set()

            reading = (
                _ardupilot_states(cfg, on_state, stop, scene)
                if cfg.firmware == "ardupilot"
                else _px4_states(cfg, on_state, stop)
            )
            task = asyncio.create_task(reading, name="firmware state")
            if on_ready is not None:
                on_ready({c: video.url(c) for c in CAMERAS})
            stopping = asyncio.create_task(stop.wait())
            try:
                while not stop.is_set():
                    waking = asyncio.create_task(wake.wait())
                    await asyncio.wait({waking, stopping, task},
                                       return_when=asyncio.FIRST_COMPLETED)  # fmt: skip
                    waking.cancel()
                    if task.done():
                        task.result()  # a reader that failed says why
                        return scene
                    wake.clear()
                    if newest:
                        sample = newest.pop()
                        scene.state(sample)
                        await scene.deliver(sample.time_s)
            finally:
                stop.set()
                stopping.cancel()
                await asyncio.gather(task, return_exceptions=True)
            return scene
    finally:
        if out is not None:
            out.close()


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m sim.sitl.scene",
        description="Render the bundled world's cameras from a real firmware's simulated "
        "state and serve them as MJPEG (as `helipad sitl` does).",
    )
    p.add_argument("--firmware", choices=("ardupilot", "px4"), required=True)
    p.add_argument(
        "--port",
        type=int,
        required=True,
        help="ArduCopter: its TCP MAVLink port for SIM_STATE (SERIAL1); "
        "PX4 SIH: the UDP port its display link sends HIL_STATE_QUATERNION to",
    )
    p.add_argument("--start-north", type=float, default=-5.0, help="the firmware's home, m")
    p.add_argument("--start-east", type=float, default=0.0, help="the firmware's home, m")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--realism", action=argparse.BooleanOptionalAction, default=False)
    p.add_argument("--camera-hz", type=float, default=30.0)
    p.add_argument("--video-port", type=int, default=0)
    p.add_argument("--truth", type=Path, default=None, help="ground truth, JSON lines")
    wind = p.add_argument_group(
        "ArduCopter's wind",
        "the scenario's, set as SIM_WIND_SPD/SIM_WIND_DIR on the "
        "firmware's clock (boot it with SIM_WIND_T 1, SIM_WIND_TURB 0); none of these: its "
        "boot parameters' wind",
    )
    wind.add_argument("--wind-north", type=float, default=None, metavar="M_S",
                      help="steady air velocity north, m/s")  # fmt: skip
    wind.add_argument("--wind-east", type=float, default=None, metavar="M_S",
                      help="steady air velocity east, m/s")  # fmt: skip
    wind.add_argument("--gusts", type=float, default=0.0, metavar="M_S",
                      help="horizontal gust sigma, m/s")  # fmt: skip
    wind.add_argument("--gust-model", choices=("gauss_markov", "dryden"), default="gauss_markov")
    wind.add_argument("--gust-correlation", type=float, default=2.0, metavar="S")
    return p


def _wind(args: argparse.Namespace) -> WindConfig | None:
    """The wind the flags ask for (SitlConfigError for a bad value; None when none)."""
    if args.wind_north is None and args.wind_east is None and not args.gusts:
        return None
    if args.firmware != "ardupilot":
        raise SitlConfigError("--wind-north/--wind-east/--gusts: ArduCopter only (PX4 SIH's "
                              "wind is its SIH_WIND_N/E)")  # fmt: skip
    return SitlConfig(
        wind_north_m_s=args.wind_north or 0.0, wind_east_m_s=args.wind_east or 0.0,
        gust_sigma_m_s=args.gusts, gust_model=args.gust_model,
        gust_correlation_s=args.gust_correlation,
    ).wind_config()  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if not (1 <= args.port <= 65535 and 0 <= args.video_port <= 65535):
        print("scene: ports must be 1-65535 (--video-port 0: any free one)", file=sys.stderr)
        return 2
    if not (math.isfinite(args.camera_hz) and 0 < args.camera_hz <= 120):
        print("scene: --camera-hz must be above 0 and at most 120", file=sys.stderr)
        return 2
    try:
        wind = _wind(args)
    except SitlConfigError as exc:
        print(f"scene: {exc}", file=sys.stderr)
        return 2
    cfg = SceneConfig(
        firmware=args.firmware, port=args.port, start_north_m=args.start_north,
        start_east_m=args.start_east, seed=args.seed, realism=args.realism,
        camera_hz=args.camera_hz, video_port=args.video_port, truth_path=args.truth,
        wind=wind,
    )  # fmt: skip

    def announce(urls: dict[str, str]) -> None:
        print(f"scene up: {cfg.firmware} state on port {cfg.port}", flush=True)
        if cfg.wind is not None:
            w = cfg.wind
            print(
                f"  wind: {w.steady_north_m_s:g} north, {w.steady_east_m_s:g} east m/s, "
                f"gusts {w.gust_sigma_m_s:g} m/s ({w.gust_model}, {w.gust_correlation_s:g} s),"
                f" set as SIM_WIND_SPD/SIM_WIND_DIR every {WIND_UPDATE_S:g} s",
                flush=True,
            )
        for name, url in urls.items():
            print(f"  {name} camera: {url}", flush=True)

    async def run() -> Scene:
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, stop.set)
        return await run_scene(cfg, stop, announce)

    try:
        scene = asyncio.run(run())
    except (StreamError, OSError) as exc:
        print(f"scene: {exc}", file=sys.stderr)
        return 2
    print(f"scene stopped: {scene.samples} states, {scene.frames} frames, "
          f"{scene.skipped} frame times skipped, {scene.touchdowns} touchdowns"
          + (f", {scene.wind.updates} wind updates ({scene.wind_echoes} echoed)"
             if scene.wind is not None else ""),
          file=sys.stderr)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
