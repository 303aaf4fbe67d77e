"""Ground truth from a real firmware's simulator, for the conformance checker's harness.

Neither firmware writes a truth file; each tells its simulator's state over MAVLink:

- ArduCopter sends ``SIM_STATE`` (id 108: the physics' attitude, lat/lon/alt, NED
  velocities) when asked with ``MAV_CMD_SET_MESSAGE_INTERVAL``. It is asked on the SITL's
  SERIAL1 (a second TCP link), so the vehicle's own link carries nothing extra.
- PX4 SIH sends ``HIL_STATE_QUATERNION`` (about 25 Hz) to UDP 127.0.0.1:19410+N, its
  display link; listening there is all it takes.

Each reader runs on a thread of its own (the checker's event loop may be busy or blocked
when a sample arrives) and keeps the newest sample as a
:class:`~gcs.vehicle.conformance.TruthPose`: metres north, east and down of the first
sample (flat earth; the flights are tens of metres), and the NED velocity. Call the reader
for the newest pose; before the first it raises ConformanceError.
"""

from __future__ import annotations

import math
import select
import socket
import threading
import time
from types import TracebackType
from typing import Any, Self

from gcs.firmware.launch import FirmwareSitl
from gcs.mavlink.codec import Codec
from gcs.mavlink.dialect import mav
from gcs.vehicle.conformance import ConformanceError, TruthPose

__all__ = ["ArduPilotSimState", "Px4SihState", "TruthReader", "truth_source"]

_EARTH_M = 6_378_137.0
_SYSID, _COMPID = 246, 190  # ours on the truth link (not the vehicle link's)


class TruthReader:
    """Base: a daemon thread fills ``latest``; ``reader()`` returns it."""

    name = "truth"

    def __init__(self) -> None:
        self.samples = 0
        self._latest: TruthPose | None = None
        self._origin: tuple[float, float, float] | None = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=self.name, daemon=True)

    def start(self) -> Self:
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(2.0)

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(
        self, et: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def __call__(self) -> TruthPose:
        with self._lock:
            pose = self._latest
        if pose is None:
            raise ConformanceError(f"{self.name}: no simulator state received yet")
        return pose

    def wait(self, timeout_s: float) -> TruthPose:
        """The first pose, waited for (ConformanceError after ``timeout_s``)."""
        deadline = time.monotonic() + timeout_s
        while self._latest is None:
            if time.monotonic() > deadline:
                raise ConformanceError(f"{self.name}: no simulator state in {timeout_s:g} s")
            time.sleep(0.02)
        return self()

    def _sample(self, lat_deg: float, lon_deg: float, alt_m: float,
                vel_ned: tuple[float, float, float]) -> None:  # fmt: skip
        if self._origin is None:
            self._origin = (lat_deg, lon_deg, alt_m)
        lat0, lon0, alt0 = self._origin
        north = math.radians(lat_deg - lat0) * _EARTH_M
        east = math.radians(lon_deg - lon0) * _EARTH_M * math.cos(math.radians(lat0))
        pose = TruthPose((north, east, alt0 - alt_m), vel_ned)
        with self._lock:
            self._latest = pose
            self.samples += 1

    def _run(self) -> None:
        raise NotImplementedError


class ArduPilotSimState(TruthReader):
    """``SIM_STATE`` from an ArduCopter SITL, asked for on its TCP ``port`` (SERIAL1)."""

    name = "ArduPilot SIM_STATE"

    def __init__(self, port: int, host: str = "127.0.0.1", rate_hz: float = 50.0) -> None:
        super().__init__()
        self.address = (host, port)
        self.rate_hz = rate_hz

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                with socket.create_connection(self.address, timeout=1.0) as sock:
                    self._read(sock)
            except OSError:
                self._stop.wait(0.2)  # not listening yet, or the SITL went away

    def _read(self, sock: socket.socket) -> None:
        codec = Codec(_SYSID, _COMPID)
        target = (1, 1)
        asked_s = -math.inf
        last_sample_s = -math.inf
        while not self._stop.is_set():
            now = time.monotonic()
            # Ask (again) until it streams: a request may be lost to a SITL still booting.
            if now - asked_s > 1.0 and now - last_sample_s > 1.0:
                asked_s = now
                heartbeat = mav.MAVLink_heartbeat_message(
                    mav.MAV_TYPE_ONBOARD_CONTROLLER, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3
                )
                interval = mav.MAVLink_command_long_message(
                    *target, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                    mav.MAVLINK_MSG_ID_SIM_STATE, 1e6 / self.rate_hz, 0, 0, 0, 0, 0,
                )  # fmt: skip
                sock.sendall(codec.encode(heartbeat) + codec.encode(interval))
            ready, _, _ = select.select([sock], [], [], 0.2)
            if not ready:
                continue
            data = sock.recv(65536)
            if not data:
                return
            for msg in codec.feed(data):
                if msg.get_type() == "HEARTBEAT" and msg.autopilot != mav.MAV_AUTOPILOT_INVALID:
                    target = (msg.get_srcSystem(), msg.get_srcComponent())
                elif msg.get_type() == "SIM_STATE":
                    self._sim_state(msg)
                    last_sample_s = time.monotonic()

    def _sim_state(self, msg: Any) -> None:
        # lat/lon as float degrees lose metres at float32; the int extension keeps 1 cm
        lat = msg.lat_int * 1e-7 if msg.lat_int else float(msg.lat)
        lon = msg.lon_int * 1e-7 if msg.lon_int else float(msg.lon)
        self._sample(lat, lon, float(msg.alt), (float(msg.vn), float(msg.ve), float(msg.vd)))


class Px4SihState(TruthReader):
    """``HIL_STATE_QUATERNION`` from PX4 SIH's display link, received on UDP ``port``."""

    name = "PX4 SIH HIL_STATE_QUATERNION"

    def __init__(self, port: int, host: str = "127.0.0.1") -> None:
        super().__init__()
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind((host, port))  # bound now: a taken port fails in the caller

    def close(self) -> None:
        super().close()
        self._sock.close()

    def _run(self) -> None:
        codec = Codec(_SYSID, _COMPID)
        while not self._stop.is_set():
            ready, _, _ = select.select([self._sock], [], [], 0.2)
            if not ready:
                continue
            data = self._sock.recv(65536)
            for msg in codec.feed_datagram(data):
                if msg.get_type() == "HIL_STATE_QUATERNION":
                    vel = (msg.vx / 100.0, msg.vy / 100.0, msg.vz / 100.0)
                    self._sample(msg.lat * 1e-7, msg.lon * 1e-7, msg.alt / 1000.0, vel)


def truth_source(sitl: FirmwareSitl) -> TruthReader:
    """The ground-truth reader for a running firmware SITL (not started yet)."""
    if sitl.kind == "ardupilot":
        return ArduPilotSimState(sitl.truth_port)
    return Px4SihState(sitl.truth_port)
