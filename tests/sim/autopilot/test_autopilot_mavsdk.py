"""MAVSDK (the native ``mavsdk`` 4.x binding, an independent client) flies the autopilot.

No sockets: MAVSDK's ``raw://`` connection hands us the bytes it sends and takes the bytes
the autopilot sends. MAVSDK keeps wall-clock timeouts, so a pump thread runs the autopilot
at ``SPEED`` simulated seconds per wall second. (The network SITL's own MAVSDK tests run
the same flight over UDP.)
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable, Iterator

import pytest
from mavsdk import Autopilot as MavsdkAutopilot
from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.action import Action
from mavsdk.plugins.info import Info
from mavsdk.plugins.offboard import Offboard, VelocityNedYaw
from mavsdk.plugins.param import Param
from mavsdk.plugins.telemetry import FlightMode, LandedState, Telemetry

from sim.autopilot import Autopilot, AutopilotLink
from sim.autopilot.firmware import Personality

SPEED = 4.0  # simulated seconds per wall second


class Bench:
    """One autopilot pumped against one MAVSDK instance."""

    def __init__(self, personality: Personality) -> None:
        self.link = AutopilotLink(Autopilot(personality))
        self.drone = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        self._inbox: queue.SimpleQueue[bytes] = queue.SimpleQueue()
        self._stop = threading.Event()
        self._pump = threading.Thread(target=self._run, name="autopilot-pump", daemon=True)

    def __enter__(self) -> Bench:
        assert self.drone.add_any_connection("raw://") == 0  # ConnectionResult.SUCCESS
        self.drone.subscribe_raw_bytes_to_be_sent(lambda data: self._inbox.put(bytes(data)))
        self._pump.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._pump.join(timeout=5.0)
        self.drone.destroy()

    def _run(self) -> None:
        start = time.monotonic()
        while not self._stop.is_set():
            while not self._inbox.empty():
                self.link.feed_datagram(self._inbox.get())
            for frame in self.link.step((time.monotonic() - start) * SPEED):
                self.drone.pass_received_raw_bytes(frame)
            time.sleep(0.004)

    @property
    def ap(self) -> Autopilot:
        return self.link.autopilot

    @staticmethod
    def sim_sleep(seconds: float) -> None:
        time.sleep(seconds / SPEED)

    @staticmethod
    def wait_for(predicate: Callable[[], bool], sim_timeout_s: float) -> None:
        deadline = time.monotonic() + sim_timeout_s / SPEED
        while not predicate():
            assert time.monotonic() < deadline, "timed out"
            time.sleep(0.01)


@pytest.fixture
def bench(personality: Personality) -> Iterator[Bench]:
    with Bench(personality) as b:
        yield b


def test_mavsdk_discovers_reads_and_flies(bench: Bench, personality: Personality) -> None:
    started = time.monotonic()
    system = bench.drone.first_autopilot(5.0)
    assert system is not None, "MAVSDK found no autopilot"
    assert time.monotonic() - started < 5.0
    expected = MavsdkAutopilot.PX4 if personality == "px4" else MavsdkAutopilot.ARDUPILOT
    assert system.autopilot_type() == expected
    assert system.component_ids() == [1] and system.has_autopilot()

    telemetry, info, param = Telemetry(system), Info(system), Param(system)
    action, offboard = Action(system), Offboard(system)
    bench.wait_for(lambda: all(vars(telemetry.health()).values()), 10.0)
    version = info.get_version()
    major_minor = (1, 14) if personality == "px4" else (4, 5)
    assert (version.flight_sw_major, version.flight_sw_minor) == major_minor
    boot_mode = FlightMode.HOLD if personality == "px4" else FlightMode.STABILIZED
    assert telemetry.flight_mode() == boot_mode

    # parameters, with each firmware's integer encoding
    if personality == "px4":
        assert param.get_param_float("COM_OF_LOSS_T") == pytest.approx(1.0)
        assert param.get_param_int("COM_OBL_RC_ACT") == 4
        param.set_param_int("NAV_DLL_ACT", 2)
        assert bench.ap.params.get("NAV_DLL_ACT") == 2
    else:
        assert param.get_param_float("GUID_TIMEOUT") == pytest.approx(3.0)
        assert param.get_param_int("RTL_ALT") == 1500
    action.set_takeoff_altitude(1.5)  # PX4: sets MIS_TAKEOFF_ALT

    action.arm()
    action.takeoff()
    bench.wait_for(lambda: telemetry.position().relative_altitude_m > 1.4, 15.0)
    bench.sim_sleep(3.0)
    assert telemetry.in_air()
    assert telemetry.position().relative_altitude_m == pytest.approx(1.5, abs=0.15)

    # offboard (PX4) / GUIDED (ArduPilot) velocity: 1 m/s north for 3 s moves about 3 m
    offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
    bench.sim_sleep(1.5)  # the stream first: PX4 wants it before OFFBOARD
    offboard.start()
    bench.wait_for(lambda: telemetry.flight_mode() == FlightMode.OFFBOARD, 3.0)
    north0 = bench.ap.state.north_m
    offboard.set_velocity_ned(VelocityNedYaw(1.0, 0.0, 0.0, 0.0))
    bench.sim_sleep(3.0)
    offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
    bench.sim_sleep(4.0)
    assert bench.ap.state.north_m - north0 == pytest.approx(3.0, rel=0.2)

    action.land()
    bench.wait_for(lambda: telemetry.landed_state() == LandedState.ON_GROUND, 20.0)
    assert not telemetry.in_air()
    action.disarm()  # accepted even when the autopilot disarmed by itself
    bench.wait_for(lambda: not telemetry.armed(), 5.0)
    assert bench.link.codec.stats.bad_bytes == 0
    assert bench.ap.stats.handler_errors == 0
