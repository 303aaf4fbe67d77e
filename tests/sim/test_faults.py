"""The link-fault relays on loopback: what passes, what a blackout drops, which connections
stay up (``sim.faults``)."""

from __future__ import annotations

import asyncio
import socket

from sim.faults import Direction, MavlinkRelay, MavlinkTcpRelay


async def _read_some(reader: asyncio.StreamReader, timeout_s: float = 2.0) -> bytes:
    async with asyncio.timeout(timeout_s):
        return await reader.read(65536)


async def _nothing_within(reader: asyncio.StreamReader, seconds: float) -> bool:
    try:
        async with asyncio.timeout(seconds):
            await reader.read(65536)
    except TimeoutError:
        return True
    return False


async def _tcp_relay_run() -> None:
    accepted: asyncio.Queue[tuple[asyncio.StreamReader, asyncio.StreamWriter]] = asyncio.Queue()

    async def autopilot(r: asyncio.StreamReader, w: asyncio.StreamWriter) -> None:
        await accepted.put((r, w))

    server = await asyncio.start_server(autopilot, "127.0.0.1", 0)
    relay = await MavlinkTcpRelay(server.sockets[0].getsockname()[1]).start()
    seen: list[tuple[Direction, bytes]] = []
    relay.on_forward = lambda d, b: seen.append((d, b))
    try:
        d_reader, d_writer = await asyncio.open_connection("127.0.0.1", relay.port)
        async with asyncio.timeout(2.0):
            a_reader, a_writer = await accepted.get()
        d_writer.write(b"up-1")
        assert await _read_some(a_reader) == b"up-1"
        a_writer.write(b"down-1")
        assert await _read_some(d_reader) == b"down-1"

        relay.blackout(0.4)  # both ways dropped, both connections up
        d_writer.write(b"up-lost")
        a_writer.write(b"down-lost")
        assert await _nothing_within(a_reader, 0.2)
        assert await _nothing_within(d_reader, 0.05)
        await asyncio.sleep(0.3)
        assert not relay.blacked_out
        d_writer.write(b"up-2")
        a_writer.write(b"down-2")
        assert await _read_some(a_reader) == b"up-2"
        assert await _read_some(d_reader) == b"down-2"
        assert relay.dropped == len(b"up-lost") + len(b"down-lost")
        assert seen == [("up", b"up-1"), ("down", b"down-1"), ("up", b"up-2"), ("down", b"down-2")]

        relay.cut = True  # until cleared
        a_writer.write(b"cut")
        assert await _nothing_within(d_reader, 0.2)
        relay.cut = False

        a_writer.close()  # the autopilot closes: so does the daemon's side
        assert await _read_some(d_reader) == b""
        assert relay.connections == 1
        d_writer.close()
    finally:
        await relay.aclose()
        server.close()


def test_tcp_relay_blackout_drops_both_ways_and_keeps_the_connection() -> None:
    asyncio.run(_tcp_relay_run())


async def _udp_relay_run() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        fixed = int(probe.getsockname()[1])
    daemon = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    autopilot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    daemon.bind(("127.0.0.1", 0))
    autopilot.bind(("127.0.0.1", 0))
    daemon.settimeout(2.0)
    autopilot.settimeout(2.0)
    relay = await MavlinkRelay.start(daemon.getsockname()[1], port=fixed)
    seen: list[tuple[Direction, bytes]] = []
    relay.on_forward = lambda d, b: seen.append((d, b))
    try:
        assert relay.port == fixed
        autopilot.sendto(b"hello", ("127.0.0.1", fixed))  # the relay learns the autopilot
        assert await asyncio.to_thread(daemon.recv, 100) == b"hello"
        daemon.sendto(b"answer", ("127.0.0.1", fixed))
        assert await asyncio.to_thread(autopilot.recv, 100) == b"answer"
        assert seen == [("down", b"hello"), ("up", b"answer")]
    finally:
        relay.close()
        daemon.close()
        autopilot.close()


def test_udp_relay_on_a_fixed_port() -> None:
    asyncio.run(_udp_relay_run())


async def _paced_relay_run() -> tuple[float, float]:
    """A 2 s delay against a simulation at 10x real time: 0.2 s on the wall."""
    import time

    from sim.faults import LinkFaults

    daemon = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    autopilot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    daemon.bind(("127.0.0.1", 0))
    autopilot.bind(("127.0.0.1", 0))
    daemon.settimeout(5.0)
    relay = await MavlinkRelay.start(daemon.getsockname()[1], LinkFaults(delay_s=2.0))
    relay.rate = lambda: 10.0
    try:
        sent = time.monotonic()
        autopilot.sendto(b"late", ("127.0.0.1", relay.port))
        assert await asyncio.to_thread(daemon.recv, 100) == b"late"
        took = time.monotonic() - sent
        relay.blackout(3.0)  # the simulation's seconds too
        left = relay._blackout_until - time.monotonic()
        return took, left
    finally:
        relay.close()
        daemon.close()
        autopilot.close()


def test_udp_relay_delays_count_the_simulations_seconds() -> None:
    took, left = asyncio.run(_paced_relay_run())
    assert 0.19 <= took < 1.5  # 2.0 s of the wall, had the pace been ignored
    assert 0.2 < left <= 0.3
