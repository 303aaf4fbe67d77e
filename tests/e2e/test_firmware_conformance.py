"""``check_vehicle`` against real autopilot firmware: ArduCopter and PX4 SIH SITL binaries
(``gcs.firmware``), sped up, a fresh firmware process for each test, over loopback
(ArduCopter: TCP to its SERIAL0; PX4: its API link on UDP). Ground truth is the firmware's
own simulator state (ArduCopter ``SIM_STATE`` on SERIAL1, PX4 SIH ``HIL_STATE_QUATERNION``).

The link is cut as for the bundled SITL, by stopping the firmware process (SIGSTOP) and
continuing it (SIGCONT): both firmwares keep their simulated clock in the process (PX4
lockstep, ArduPilot's scheduler), so a stopped firmware's time stops too and it sees no
outage of its own; the vehicle sees silence and then the link back.

The firmware is found as ``gcs.firmware.find_firmware`` finds it (``$HELIPAD_FIRMWARE``,
else ``../shared/firmware`` beside the checkout). Without it the tests skip, except in CI
(``CI=true``), where that is a failure.
"""

from __future__ import annotations

import asyncio
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path

import pytest

from gcs.firmware import FirmwareNotFound, FirmwareSitl, find_firmware, truth_source
from gcs.firmware.launch import FirmwareKind
from gcs.firmware.truth import TruthReader
from gcs.vehicle import AutopilotKind, NotReadyToArm, VehicleConfig, open_vehicle
from gcs.vehicle.conformance import SitlHarness, check_vehicle

pytestmark = pytest.mark.slow

# PX4 SIH at 2x, not 4x: its offboard timeout and velocity loop run on its own clock, so at
# 4x a loaded machine's gaps in our 50 Hz stream were four times as long to it (a 1 m/s
# command for 3 s moved it only 1.33 m once in CI)
SPEED = {"ardupilot": 5.0, "px4": 2.0}
# PX4 SIH is looser than ArduCopter and the bundled SITL (measured on a loaded 2-core
# machine; docs/sitl.md, "Real firmware: known differences"):
# 1 m/s for 3 s: ArduCopter flies 3.1-3.2 m; PX4 SIH's velocity loop reaches only about
# 0.85 m/s and ends 1.5-3.1 m on (pymavlink), 2.5-4.3 m (MAVSDK)
MOVE_TOLERANCE_M = {"ardupilot": 0.6, "px4": 1.6}
# its estimate vs the truth after those 6 s: ArduCopter within 0.01 m, PX4 SIH 0.25 m
TRUTH_TOLERANCE_M = {"ardupilot": 0.3, "px4": 0.5}
# stopped by the watchdog (from 1 m/s; not stopped, PX4 SIH flies on at ~0.85 m/s): by
# the median of telemetry's speed read 15 times over 3 s, ArduCopter < 0.05 m/s, PX4 SIH
# 0.05-0.16 m/s in 16 runs (8 per backend, a busy 2-core machine), its single readings up
# to 0.30 m/s (one reading was the check once, and failed at 0.31). By the truth's mean
# speed over the 3 s after: ArduCopter 0.00-0.01 m/s; PX4 SIH holds its own estimate,
# which wanders off the truth by 0.14-0.33 m/s (median per flight; 90th percentile up to
# 0.65 m/s) and jumps (once its estimated position moved 2 m in those 3 s while its
# velocity read 0.11 m/s): 0.12-0.65 m/s measured in suite runs on 2 cores. So for PX4 SIH
# its telemetry tells a stop from flying on, and the truth only bounds the wander
STOP_TOLERANCE_M_S = {"ardupilot": 0.15, "px4": 0.3}
STOP_TRUTH_TOLERANCE_M_S = {"ardupilot": 0.15, "px4": 0.9}
# the 1.5 m take-off, 2 s after 1.4 m: PX4 SIH hovers at 1.28-1.7 m (truth and telemetry)
ALTITUDE_TOLERANCE_M = {"ardupilot": 0.2, "px4": 0.35}
LINK_TIMEOUT_S = 1.0


@dataclass
class Running:
    sitl: FirmwareSitl
    truth: TruthReader


def _firmware_or_skip(kind: FirmwareKind) -> FirmwareSitl:
    try:
        firmware = find_firmware(kind)
    except FirmwareNotFound as exc:
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI must have the firmware: {exc}")
        pytest.skip(str(exc))
    return FirmwareSitl(firmware, speed=SPEED[kind])


def _running(kind: FirmwareKind) -> Iterator[Running]:
    sitl = _firmware_or_skip(kind)
    with sitl, truth_source(sitl) as truth:
        yield Running(sitl, truth)
        code = sitl.stop()
        assert code == 0, (code, sitl.log_tail())


@pytest.fixture
def firmware(request: pytest.FixtureRequest) -> Iterator[Running]:
    """A fresh firmware process for each test: a flight that fails leaves nothing behind
    for the next one (a vehicle in the air, a failsafe latched)."""
    yield from _running(request.param)


def _config(backend: str, sitl: FirmwareSitl) -> VehicleConfig:
    """The service's own watchdog timeouts (0.5 s of the autopilot's time, counted at its
    measured clock rate); no hold, so the checker sees the zero setpoint's effect."""
    speed = sitl.speed
    return VehicleConfig(
        url=sitl.url, backend=backend, link_timeout_s=LINK_TIMEOUT_S,  # type: ignore[arg-type]
        stale_hold_after_s=None, clock_speed=speed, mode_confirm_s=3.0, command_timeout_s=5.0,
    )  # fmt: skip


def _harness(run: Running) -> SitlHarness:
    kind = AutopilotKind(run.sitl.kind)
    return SitlHarness(
        kind, run.truth, run.sitl.speed, pause=run.sitl.pause, resume=run.sitl.resume,
        link_timeout_s=LINK_TIMEOUT_S, system_id=run.sitl.system_id,
        move_tolerance_m=MOVE_TOLERANCE_M[run.sitl.kind],
        stop_tolerance_m_s=STOP_TOLERANCE_M_S[run.sitl.kind],
        stop_truth_tolerance_m_s=STOP_TRUTH_TOLERANCE_M_S[run.sitl.kind],
        altitude_tolerance_m=ALTITUDE_TOLERANCE_M[run.sitl.kind],
        truth_tolerance_m=TRUTH_TOLERANCE_M[run.sitl.kind],
    )  # fmt: skip


async def _fly(backend: str, run: Running) -> None:
    harness = _harness(run)
    start = time.monotonic()
    try:
        async with open_vehicle(_config(backend, run.sitl)) as vehicle:
            await check_vehicle(vehicle, harness)
    finally:
        print(f"{backend} vs {run.sitl.kind}: {time.monotonic() - start:.1f} s;",
              "; ".join(harness.log), f"truth samples {run.truth.samples}")  # fmt: skip
        print("firmware:", run.sitl.log_tail(1500))


CASES = [
    ("pymavlink", "ardupilot"),
    ("pymavlink", "px4"),
    ("mavsdk", "px4"),
    ("mavsdk", "ardupilot"),
]


@pytest.mark.parametrize(
    ("backend", "firmware"), CASES, ids=["-".join(c) for c in CASES], indirect=["firmware"]
)
def test_firmware_conformance(backend: str, firmware: Running) -> None:
    asyncio.run(_fly(backend, firmware))


_PARENT = """
import sys, time
from gcs.firmware import FirmwareSitl, find_firmware
sitl = FirmwareSitl(find_firmware("px4"), speed=1.0).start()
print(sitl.pid, sitl.scratch, flush=True)
time.sleep(60)
"""


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


def test_the_firmware_dies_with_its_parent() -> None:
    """A test run killed from outside (SIGKILL: no cleanup runs) leaves no firmware behind."""
    _firmware_or_skip("px4")
    parent = subprocess.Popen([sys.executable, "-c", _PARENT], stdout=subprocess.PIPE, text=True)
    pid, scratch = None, ""
    try:
        assert parent.stdout is not None
        pid_text, scratch = parent.stdout.readline().split()
        pid = int(pid_text)
        assert _alive(pid)
        parent.kill()
        parent.wait(10)
        deadline = time.monotonic() + 10.0
        while _alive(pid):
            assert time.monotonic() < deadline, f"firmware {pid} outlived its parent"
            time.sleep(0.05)
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait(10)
        if pid is not None and _alive(pid):  # the failure above: stop the orphan ourselves
            os.kill(pid, signal.SIGKILL)
        if scratch:  # nobody was left to remove it
            shutil.rmtree(scratch, ignore_errors=True)


def test_ardupilot_is_not_armed_before_its_ekf_is_ready() -> None:
    """Asked to arm as soon as its HEARTBEAT is heard (ArduCopter accepts GUIDED then, and
    refuses to arm for ~42 s of its time), the backend waits for the EKF's position; a
    shorter deadline than that is NotReadyToArm naming it, with nothing armed."""
    sitl = _firmware_or_skip("ardupilot")

    async def main() -> None:
        base = replace(_config("pymavlink", sitl), ready_timeout_s=5.0)
        async with open_vehicle(base) as vehicle:
            while vehicle.info is None:
                await asyncio.sleep(0.02)
            with pytest.raises(NotReadyToArm, match=r"not ready to arm .* no position yet"):
                await vehicle.arm()
            assert not vehicle.latest.armed
        async with open_vehicle(replace(base, ready_timeout_s=90.0)) as vehicle:
            await vehicle.wait_connected(30.0)
            await vehicle.arm()  # now ready: arms at the first try
            assert vehicle.latest.armed
            await vehicle.disarm()

    with sitl:
        asyncio.run(main())
