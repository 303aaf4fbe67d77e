"""Garbage for the daemon's end-to-end tests: :func:`fuzz` pushes random and mutated
datagrams at the daemon's MAVLink input port. The relays that drop, delay and cut traffic
are the repository's own (``sim.faults``): the tests and the fault campaign share them.
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field

import numpy as np

from sim.faults import MavlinkRelay

__all__ = ["FuzzStats", "fuzz"]

Address = tuple[str, int]


@dataclass
class FuzzStats:
    datagrams: int = 0
    bytes_sent: int = 0
    kinds: dict[str, int] = field(default_factory=dict)


def _mutate(rng: np.random.Generator, packet: bytes) -> tuple[str, bytes]:
    """One of: random bytes, a flipped byte, a truncated packet, a bad length, a burst of
    MAVLink start markers, two packets glued with noise."""
    kind = str(rng.choice(["random", "flip", "truncate", "length", "markers", "splice"]))
    data = bytearray(packet or b"\xfd")
    if kind == "random":
        data = bytearray(rng.integers(0, 256, int(rng.integers(1, 300)), dtype=np.uint8))
    elif kind == "flip":
        for _ in range(int(rng.integers(1, 4))):
            i = int(rng.integers(0, len(data)))
            data[i] ^= 1 << int(rng.integers(0, 8))
    elif kind == "truncate":
        data = data[: int(rng.integers(1, max(2, len(data))))]
    elif kind == "length" and len(data) > 1:
        data[1] = int(rng.integers(0, 256))
    elif kind == "markers":
        data = bytearray(b"\xfd\xfe" * int(rng.integers(1, 64)))
    elif kind == "splice":
        noise = rng.integers(0, 256, int(rng.integers(1, 20)), dtype=np.uint8).tobytes()
        data = data[: len(data) // 2] + noise + data[len(data) // 3 :]
    return kind, bytes(data)


async def fuzz(
    target: Address,
    material: MavlinkRelay,
    rng: np.random.Generator,
    stats: FuzzStats,
    rate_hz: float = 100.0,
) -> None:
    """Until cancelled: ``rate_hz`` garbage datagrams a second at ``target``, from a socket
    of their own (the daemon must never answer a sender of garbage)."""
    loop = asyncio.get_running_loop()
    transport, _ = await loop.create_datagram_endpoint(
        asyncio.DatagramProtocol, local_addr=("127.0.0.1", 0)
    )
    try:
        while True:
            recent = material.recent
            packet = recent[int(rng.integers(0, len(recent)))] if recent else b""
            kind, data = _mutate(rng, packet)
            transport.sendto(data, target)
            stats.datagrams += 1
            stats.bytes_sent += len(data)
            stats.kinds[kind] = stats.kinds.get(kind, 0) + 1
            await asyncio.sleep(1.0 / rate_hz)
    finally:
        transport.close()
