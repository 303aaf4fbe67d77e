"""ArduCopter's boot, sped up: its EKF needs about 42 s of its own time before it uses GPS,
and nothing can fly before that; those seconds need not pass at the flight's speed.

:func:`boost_boot` does what MAVProxy's ``sitl_autospeedup`` module does for ArduPilot's
SITL: on the firmware's SERIAL5 (a TCP MAVLink port the launcher opens for it alone; the
vehicle's link and the scene's ground-truth link are SERIAL0 and SERIAL1, and SERIAL2 is
left to anyone else, one client at a time) it sets ``SIM_SPEEDUP`` to the
boot speed, waits for the EKF's "is using GPS" STATUSTEXT, and sets it back to the flight's
speed, each set confirmed by the firmware's PARAM_VALUE. The flight itself runs at the
flight's speed: if the vehicle shows armed while the boot is still sped up (a readiness
seen some other way), the speed is set back at once and the summary says so.
PX4 reads its speed (``PX4_SIM_SPEED_FACTOR``) at start only: its boot is not sped up.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import AsyncIterator
from dataclasses import dataclass

from gcs.firmware.launch import FirmwareSitl
from gcs.mavlink.codec import Codec
from gcs.mavlink.dialect import mav

__all__ = ["BOOT_SPEED", "BootBoost", "boost_boot", "boosted_boot"]

BOOT_SPEED = 10.0  # simulated seconds per wall second until the EKF uses GPS
_READY_TEXT = "is using GPS"
_SYSID, _COMPID = 247, 189  # ours on SERIAL5
_RESEND_S = 1.0
_NAME = "SIM_SPEEDUP"


@dataclass
class BootBoost:
    """What :func:`boost_boot` did, for the flight's summary."""

    boot_speed: float
    flight_speed: float
    boosted: bool = False  # the firmware confirmed the boot speed
    restored: bool = False  # … and then the flight speed
    ready_text: str = ""
    wall_s: float = 0.0  # from the boot speed confirmed to the flight speed confirmed
    armed_early: bool = False

    def said(self) -> str:
        if not self.boosted:
            return ""
        how = f"{_NAME} {self.boot_speed:g} from its start until "
        how += f"{self.ready_text!r}" if self.ready_text else "it armed"
        if not self.restored:
            return how + f", not set back to {self.flight_speed:g}"
        how += f" ({self.wall_s:.1f} s wall), then {self.flight_speed:g}"
        return how + (" (set back when it armed)" if self.armed_early else "")


async def boost_boot(sitl: FirmwareSitl, boost: BootBoost) -> None:
    """Run ArduCopter's boot at ``boost.boot_speed`` (see the module docstring); returns
    once the flight speed is confirmed (cancel it to give up)."""
    if sitl.kind != "ardupilot":
        return
    while True:
        try:
            reader, writer = await asyncio.open_connection("127.0.0.1", sitl.spare_port)
            break
        except OSError:
            await asyncio.sleep(0.2)  # SERIAL5 listens once the vehicle's link is taken
    codec = Codec(_SYSID, _COMPID)
    want, sent, started = boost.boot_speed, -float("inf"), 0.0
    try:
        while True:
            now = time.monotonic()
            if now - sent > _RESEND_S:
                sent = now
                writer.write(codec.encode(mav.MAVLink_param_set_message(
                    sitl.system_id, 1, _NAME.encode(), want, mav.MAV_PARAM_TYPE_REAL32
                )))  # fmt: skip
            try:  # asyncio.timeout: 3.11's wait_for can drop a cancellation as data comes
                async with asyncio.timeout(0.2):
                    data = await reader.read(65536)
            except TimeoutError:
                continue
            except OSError:
                return  # the firmware went away
            if not data:
                return  # the firmware went away
            for msg in codec.feed(data):
                if msg.get_srcSystem() != sitl.system_id:
                    continue  # routed here from the other links (the daemon's, say)
                kind = msg.get_type()
                if kind == "PARAM_VALUE" and msg.param_id == _NAME:
                    if abs(msg.param_value - want) > 1e-3:
                        continue
                    if want == boost.boot_speed and not boost.boosted:
                        boost.boosted, started = True, time.monotonic()
                    elif want == boost.flight_speed:
                        boost.restored = True
                        boost.wall_s = time.monotonic() - started if boost.boosted else 0.0
                        return
                elif kind == "STATUSTEXT" and _READY_TEXT in msg.text and not boost.ready_text:
                    boost.ready_text = msg.text
                    want, sent = boost.flight_speed, -float("inf")
                elif (kind == "HEARTBEAT" and msg.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
                      and want != boost.flight_speed):  # fmt: skip
                    boost.armed_early = True
                    want, sent = boost.flight_speed, -float("inf")
    finally:
        writer.close()
        with contextlib.suppress(OSError):
            await writer.wait_closed()


@contextlib.asynccontextmanager
async def boosted_boot(sitl: FirmwareSitl, boost: BootBoost) -> AsyncIterator[BootBoost]:
    """:func:`boost_boot` beside the block, given up (cancelled) at its end."""
    task = asyncio.create_task(boost_boot(sitl, boost), name="boot boost")
    try:
        yield boost
    finally:
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task
