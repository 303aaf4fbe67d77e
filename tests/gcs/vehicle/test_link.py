"""The pymavlink backend over real loopback UDP against a scripted peer (a few lines of
autopilot that misbehave on purpose): command retries and deadlines, refusals with their
MAV_RESULT, garbage that is counted and never hijacks the reply address, link loss."""

from __future__ import annotations

import asyncio
import dataclasses
import socket
from collections.abc import Callable
from typing import cast

import numpy as np
import pytest

from control.signals import Setpoint
from gcs.mavlink.codec import Codec
from gcs.mavlink.dialect import mav
from gcs.vehicle import (
    AutopilotKind,
    CommandRejected,
    CommandTimeout,
    EventKind,
    MavlinkVehicle,
    VehicleConfig,
    open_vehicle,
)
from sim.autopilot.px4 import px4_custom_mode


class Peer(asyncio.DatagramProtocol):
    """A scripted PX4: heartbeats and positions on demand; answers commands via ``answer``."""

    def __init__(self, answer: Callable[[int, int], int | None]) -> None:
        self.codec, self.parser = Codec(1, 1), Codec(1, 1)
        self.answer = answer  # (command, attempt) -> MAV_RESULT or None (stay silent)
        self.attempts: dict[int, int] = {}
        self.transport: asyncio.DatagramTransport | None = None
        self.vehicle_addr: tuple[str, int] | None = None
        self.received: list[str] = []
        self.setpoints: list[tuple[int, float]] = []  # (its mode then, forward m/s) each
        self.boot_ms = 1000
        self.timesync_delay_s: float | None = None  # answer TIMESYNC this late (None: never)
        self.armed = True  # what its HEARTBEAT says
        self.custom_mode = px4_custom_mode(4, 3)  # AUTO.LOITER

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = cast(asyncio.DatagramTransport, transport)

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        for msg in self.parser.feed_datagram(data):
            self.received.append(msg.get_type())
            if msg.get_type() == "SET_POSITION_TARGET_LOCAL_NED":
                self.setpoints.append((self.custom_mode, float(msg.vx)))
            if msg.get_type() == "TIMESYNC" and msg.tc1 == 0 and self.timesync_delay_s:
                answer = mav.MAVLink_timesync_message(self.boot_ms * 1_000_000, msg.ts1)
                loop = asyncio.get_running_loop()
                loop.call_later(self.timesync_delay_s, self.send, answer)
            if msg.get_type() == "COMMAND_LONG":
                n = self.attempts[msg.command] = self.attempts.get(msg.command, 0) + 1
                result = self.answer(int(msg.command), n)
                if result is not None:
                    self.send(mav.MAVLink_command_ack_message(msg.command, result, 0, 0, 245, 191))

    def send(self, msg: object) -> None:
        assert self.transport is not None and self.vehicle_addr is not None
        self.transport.sendto(self.codec.encode(msg), self.vehicle_addr)

    def beat(self) -> None:
        """A HEARTBEAT and a position, stamped later each time (the autopilot's clock: the
        link counts only news as the autopilot heard)."""
        self.boot_ms += 100
        base = 1 | (128 if self.armed else 0)
        self.send(mav.MAVLink_heartbeat_message(2, 12, base, self.custom_mode, 4, 3))
        self.send(
            mav.MAVLink_local_position_ned_message(self.boot_ms, 1.0, 2.0, -3.0, 0.0, 0.0, 0.0)
        )


async def _setup(
    answer: Callable[[int, int], int | None],
) -> tuple[Peer, asyncio.DatagramTransport]:
    loop = asyncio.get_running_loop()
    transport, peer = await loop.create_datagram_endpoint(
        lambda: Peer(answer), local_addr=("127.0.0.1", 0)
    )
    return peer, transport


def _config(port: int) -> VehicleConfig:
    return VehicleConfig(
        url=f"udpin:127.0.0.1:{port}",
        command_retry_s=0.1,
        command_timeout_s=0.6,
        link_timeout_s=0.3,
    )


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def _connected(peer: Peer, vehicle: MavlinkVehicle, port: int) -> None:
    peer.vehicle_addr = ("127.0.0.1", port)
    for _ in range(50):
        peer.beat()
        if vehicle.info is not None and vehicle.state.position_updates:
            return
        await asyncio.sleep(0.01)
    raise AssertionError("no connection")


def _beat_every(peer: Peer, period_s: float = 0.05) -> asyncio.Task[None]:
    """The peer's HEARTBEAT and position, every ``period_s``, until cancelled."""

    async def beating() -> None:
        while True:
            peer.beat()
            await asyncio.sleep(period_s)

    return asyncio.create_task(beating())


_OFFBOARD, _AUTO_LAND = px4_custom_mode(6, 0), px4_custom_mode(4, 6)


def _lands_on_try(holder: list[Peer], n: int) -> Callable[[int, int], int | None]:
    """A peer's answers: NAV_LAND's tries before the ``n``th are lost; the ``n``th lands."""

    def answer(cmd: int, attempt: int) -> int | None:
        if cmd == mav.MAV_CMD_NAV_LAND and attempt >= n:
            holder[0].custom_mode = _AUTO_LAND
            return mav.MAV_RESULT_ACCEPTED
        return None

    return answer


def test_retries_deadline_and_refusals() -> None:
    def answer(command: int, attempt: int) -> int | None:
        if command == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            return None if attempt < 3 else int(mav.MAV_RESULT_ACCEPTED)  # two lost
        if command == mav.MAV_CMD_NAV_LAND:
            return int(mav.MAV_RESULT_DENIED)
        if command == mav.MAV_CMD_DO_SET_MODE:
            return int(mav.MAV_RESULT_TEMPORARILY_REJECTED)
        return None  # NAV_TAKEOFF: never answered

    async def main() -> None:
        peer, transport = await _setup(answer)
        port = _free_port()
        async with open_vehicle(_config(port)) as vehicle:
            assert isinstance(vehicle, MavlinkVehicle)
            await _connected(peer, vehicle, port)
            assert vehicle.info is not None and vehicle.info.autopilot is AutopilotKind.PX4
            assert vehicle.latest.north_m == 0.0 and vehicle.latest.altitude_m == 3.0
            await vehicle.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
            assert peer.attempts[mav.MAV_CMD_COMPONENT_ARM_DISARM] == 3
            with pytest.raises(CommandRejected) as denied:
                await vehicle.command(mav.MAV_CMD_NAV_LAND)
            assert denied.value.result == mav.MAV_RESULT_DENIED
            assert "DENIED" in str(denied.value)
            with pytest.raises(CommandRejected) as busy:  # retried until the deadline
                await vehicle.command(mav.MAV_CMD_DO_SET_MODE, 1, 6)
            assert busy.value.result == mav.MAV_RESULT_TEMPORARILY_REJECTED
            assert peer.attempts[mav.MAV_CMD_DO_SET_MODE] >= 3
            with pytest.raises(CommandTimeout, match="no COMMAND_ACK"):
                await vehicle.command(mav.MAV_CMD_NAV_TAKEOFF)
            assert 4 <= peer.attempts[mav.MAV_CMD_NAV_TAKEOFF] <= 7
        transport.close()

    asyncio.run(main())


@pytest.mark.parametrize("what", ["arm", "mode"])
def test_a_command_whose_effect_shows_counts_as_accepted_without_its_ack(what: str) -> None:
    """On a lossy link the COMMAND_ACK is lost as often as the command: an arming (or a
    mode change) the HEARTBEAT shows is done, and not sent again, though no ACK came (in a
    campaign flight at 40 % loss four lost ACKs of an arming that had happened failed the
    take-off, and the autopilot disarmed itself before the retry)."""
    command = mav.MAV_CMD_COMPONENT_ARM_DISARM if what == "arm" else mav.MAV_CMD_DO_SET_MODE
    holder: list[Peer] = []

    def answer(cmd: int, attempt: int) -> int | None:
        if cmd == command:  # it happens, and every ACK is lost
            holder[0].armed, holder[0].custom_mode = True, px4_custom_mode(6, 0)  # OFFBOARD
        return None

    async def main() -> None:
        peer, transport = await _setup(answer)
        holder.append(peer)
        peer.armed = False
        port = _free_port()
        async with open_vehicle(_config(port)) as vehicle:
            assert isinstance(vehicle, MavlinkVehicle)
            await _connected(peer, vehicle, port)

            async def beating() -> None:
                while True:
                    peer.beat()
                    await asyncio.sleep(0.05)

            beats = asyncio.create_task(beating())
            try:
                if what == "arm":
                    assert not vehicle.state.armed
                    await vehicle.command(command, 1, effect=lambda: vehicle.state.armed)
                    assert vehicle.state.armed
                else:
                    await vehicle.set_mode("OFFBOARD")
                    assert vehicle.state.mode == "OFFBOARD"
                # answered by the HEARTBEAT within a retry or two, well before the deadline
                assert peer.attempts[command] <= 3, peer.attempts
                with pytest.raises(CommandTimeout):  # no effect given: a lost ACK is a failure
                    await vehicle.command(command, 1)
            finally:
                beats.cancel()
        transport.close()

    asyncio.run(main())


def test_the_links_delay_is_half_the_timesync_round_trip_on_the_autopilots_clock() -> None:
    """Our TIMESYNC requests, answered 0.2 s late: the telemetry carries a one-way delay
    of 0.1 s, times the autopilot's pace (nominal 2: 0.2 s of its time); before the
    first answer, 0 (not measured)."""

    async def main() -> None:
        peer, transport = await _setup(lambda command, attempt: None)
        port = _free_port()
        config = VehicleConfig(url=f"udpin:127.0.0.1:{port}", heartbeat_hz=10.0,
                               clock_speed=2.0, link_timeout_s=0.3)  # fmt: skip
        async with open_vehicle(config) as vehicle:
            assert isinstance(vehicle, MavlinkVehicle)
            await _connected(peer, vehicle, port)
            assert vehicle.latest.link_delay_s == 0.0
            peer.timesync_delay_s = 0.2
            for _ in range(100):
                peer.beat()
                await asyncio.sleep(0.01)
            assert "TIMESYNC" in peer.received
            assert vehicle.latest.link_delay_s == pytest.approx(0.2, abs=0.04)
        transport.close()

    asyncio.run(main())


def test_garbage_is_counted_never_hijacks_and_link_loss_is_seen() -> None:
    seed = 7
    print(f"seed {seed}")
    rng = np.random.default_rng(seed)

    async def main() -> None:
        peer, transport = await _setup(lambda c, a: int(mav.MAV_RESULT_ACCEPTED))
        port = _free_port()
        async with open_vehicle(_config(port)) as vehicle:
            assert isinstance(vehicle, MavlinkVehicle)
            events = []

            async def collect() -> None:
                async for e in vehicle.events():
                    events.append(e.kind)

            collector = asyncio.create_task(collect())
            await _connected(peer, vehicle, port)
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as attacker:
                for i in range(300):
                    attacker.sendto(rng.bytes(int(rng.integers(1, 200))), ("127.0.0.1", port))
                    if i % 10 == 0:
                        peer.beat()
                    await asyncio.sleep(0.001)
            await asyncio.sleep(0.05)
            c = vehicle.counters
            assert c.bad_bytes > 1000 and c.messages_in >= 60, c
            assert vehicle.latest.link_ok and EventKind.GARBAGE in events
            received = len(peer.received)
            await vehicle.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)  # still answers the peer
            assert len(peer.received) > received
            await asyncio.sleep(0.5)  # the peer goes silent
            assert not vehicle.latest.link_ok and EventKind.LINK_LOST in events
            peer.beat()
            await asyncio.sleep(0.05)
            assert vehicle.latest.link_ok and EventKind.LINK_BACK in events
            collector.cancel()
        transport.close()

    asyncio.run(main())


@pytest.mark.parametrize("centring", [True, False])
def test_a_landing_on_its_way_streams_the_callers_setpoints_when_centring(centring: bool) -> None:
    """NAV_LAND's first two tries are lost; until the third brings AUTO.LAND, the stream
    goes on: with ``centring`` it carries the caller's setpoints (the vehicle keeps over
    the pad), without it zero velocity (a stop signal's landing, whose caller has stopped
    sending)."""
    holder: list[Peer] = []

    async def main() -> None:
        peer, transport = await _setup(_lands_on_try(holder, 3))
        holder.append(peer)
        peer.custom_mode = _OFFBOARD
        port = _free_port()
        async with open_vehicle(_config(port)) as vehicle:
            await _connected(peer, vehicle, port)

            async def ticking() -> None:
                while True:
                    vehicle.set_velocity(Setpoint(forward_m_s=0.3))
                    await asyncio.sleep(0.03)

            beats = _beat_every(peer)
            try:
                await vehicle.start_velocity_control()
                ticks = asyncio.create_task(ticking())
                await asyncio.sleep(0.2)
                if not centring:  # a stop signal's landing: the caller sends nothing more
                    ticks.cancel()
                peer.setpoints.clear()
                await vehicle.land(centring=centring)
                ticks.cancel()
                assert vehicle.state.mode == "AUTO.LAND" and not vehicle.streaming
            finally:
                beats.cancel()
        transport.close()
        before = [vx for mode, vx in peer.setpoints if mode == _OFFBOARD]
        assert len(before) >= 5  # the stream went on while the tries were lost
        speeds = {round(vx, 3) for vx in before}
        assert speeds == ({0.3} if centring else {0.0}), sorted(speeds)

    asyncio.run(main())


def test_a_stale_stream_during_our_landing_turns_to_zero_and_commands_no_hold() -> None:
    """The daemon's ticks stop while NAV_LAND is still on its way: the watchdog zeroes the
    stream as always, but its hold (a mode of its own, before the LAND) is not commanded:
    zero velocity streams on until AUTO.LAND shows."""
    holder: list[Peer] = []

    async def main() -> None:
        peer, transport = await _setup(_lands_on_try(holder, 8))
        holder.append(peer)
        peer.custom_mode = _OFFBOARD
        port = _free_port()
        config = dataclasses.replace(
            _config(port), command_timeout_s=2.0, setpoint_timeout_s=0.1, stale_hold_after_s=0.2
        )
        async with open_vehicle(config) as vehicle:
            await _connected(peer, vehicle, port)
            events: list[EventKind] = []

            async def watching() -> None:
                async for e in vehicle.events():
                    events.append(e.kind)

            beats, watch = _beat_every(peer), asyncio.create_task(watching())
            try:
                await vehicle.start_velocity_control()
                vehicle.set_velocity(Setpoint(forward_m_s=0.3))  # the last tick before a stall
                await vehicle.land(centring=True)
                assert vehicle.state.mode == "AUTO.LAND"
            finally:
                beats.cancel()
                watch.cancel()
        transport.close()
        assert mav.MAV_CMD_DO_SET_MODE not in peer.attempts  # no hold, no mode of ours
        assert EventKind.SETPOINT_HOLD in events  # the watchdog did see the stall
        assert [vx for _, vx in peer.setpoints[-5:]] == [0.0] * 5  # zero streamed on

    asyncio.run(main())
