"""Fuzz: random and mutated MAVLink bytes never raise and never change what the autopilot does.

Mutations start from valid frames of the messages that *would* change state (arm, disarm,
mode, take-off, land, setpoints, parameter sets, sticks): 1–3 flipped bits (the X.25 CRC
catches every such error), truncation, splices of two frames, and random bytes. Two
identical autopilots fly the same valid stream; one also gets the garbage. They must stay
identical bit for bit: same vehicle state, mode, arming, command, parameters and events.
"""

from __future__ import annotations

import math
import random

import pytest
from autopilot_harness import Gcs, command_long, manual_control, position_ned, velocity_ned
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sim.autopilot import Codec, Message, mav
from sim.autopilot.firmware import Personality

SEED = 4242


def dangerous_messages(personality: Personality) -> list[Message]:
    base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    land_mode = (base, 4, 6) if personality == "px4" else (base, 9, 0)
    return [
        command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196),
        command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1),
        command_long(mav.MAV_CMD_DO_SET_MODE, *land_mode),
        command_long(mav.MAV_CMD_NAV_LAND),
        command_long(mav.MAV_CMD_NAV_RETURN_TO_LAUNCH),
        command_long(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 30.0),
        command_long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 30, -1),
        velocity_ned(5.0, -3.0, -1.0),
        position_ned(50.0, 50.0, -20.0),
        manual_control(x=1000, z=1000),
        mav.MAVLink_param_set_message(1, 1, b"COM_OF_LOSS_T", 0.1, 9),
        mav.MAVLink_param_set_message(1, 1, b"GUID_TIMEOUT", 0.1, 9),
        mav.MAVLink_set_mode_message(1, base, 9),
    ]


def mutate(frame: bytes, other: bytes, rng: random.Random) -> bytes:
    kind = rng.randrange(4)
    if kind == 0:  # flip 1-3 distinct bits after the start marker
        data = bytearray(frame)
        for bit in rng.sample(range(8, 8 * len(data)), rng.randint(1, 3)):
            data[bit // 8] ^= 1 << (bit % 8)
        return bytes(data)
    if kind == 1:  # truncate
        return frame[: rng.randrange(1, len(frame))]
    if kind == 2:  # the head of one frame, the tail of another
        cut = rng.randrange(1, len(frame))
        return frame[:cut] + other[rng.randrange(1, len(other)) :]
    return bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 80)))


def flying_pair(personality: Personality) -> tuple[Gcs, Gcs]:
    """Two identical vehicles hovering under an external setpoint stream."""
    twins = []
    for _ in range(2):
        gcs = Gcs(personality)
        gcs.take_off(1.5)
        gcs.start_external()
        gcs.stream = velocity_ned(0.3, 0.1)
        twins.append(gcs)
    return twins[0], twins[1]


def fingerprint(gcs: Gcs) -> tuple[object, ...]:
    ap = gcs.ap
    return (
        ap.state, ap.mode, ap.armed, ap.command, ap.flight.setpoint, ap.flight.hold,
        ap.flight.takeoff, ap.params.items(), ap.events, ap.flight.failsafe,
        [ap.streams.interval_s(name) for name in ("ATTITUDE", "HEARTBEAT")],
    )  # fmt: skip


def test_mutated_frames_change_nothing_in_flight(personality: Personality) -> None:
    print(f"seed {SEED}")
    rng = random.Random(SEED)
    clean, fuzzed = flying_pair(personality)
    frames = [Codec(255, 190).encode(m) for m in dangerous_messages(personality)]
    decoded_before = fuzzed.link.codec.stats.messages_in
    sent = 0
    for _ in range(150):  # 3 s of flight, bursts of garbage between the valid datagrams
        for _ in range(rng.randint(0, 6)):
            frame, other = rng.choice(frames), rng.choice(frames)
            fuzzed.link.feed_datagram(mutate(frame, other, rng))
            sent += 1
        clean.run(0.02)
        fuzzed.run(0.02)
        assert fingerprint(clean) == fingerprint(fuzzed)
    stats = fuzzed.link.codec.stats
    valid_setpoints = stats.messages_in - decoded_before
    assert valid_setpoints == clean.link.codec.stats.messages_in - decoded_before
    assert stats.bad_bytes > 0 and sent > 300
    assert fuzzed.ap.stats.handler_errors == 0
    assert fuzzed.ap.mode == clean.ap.mode and fuzzed.ap.armed


def test_garbage_on_a_byte_stream_changes_nothing(personality: Personality) -> None:
    """TCP-like: bytes are not datagrams, and a bad frame's tail may swallow what follows."""
    print(f"seed {SEED + 1}")
    rng = random.Random(SEED + 1)
    gcs = Gcs(personality)
    gcs.take_off(1.5)
    before = fingerprint(gcs)
    frames = [Codec(255, 190).encode(m) for m in dangerous_messages(personality)]
    for _ in range(400):
        frame, other = rng.choice(frames), rng.choice(frames)
        gcs.link.feed(mutate(frame, other, rng))
        assert gcs.link.step(gcs.t) == []  # no replies to garbage
        assert fingerprint(gcs) == before
    assert gcs.link.codec.stats.bad_bytes > 0
    assert gcs.ap.stats.handler_errors == 0


@settings(
    max_examples=300,
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(data=st.binary(max_size=300), datagram=st.booleans())
def test_arbitrary_bytes_never_raise_or_change_state(data: bytes, datagram: bool) -> None:
    gcs = _hovering_px4()
    before = fingerprint(gcs)
    if datagram:
        gcs.link.feed_datagram(data)
    else:
        gcs.link.feed(data)
    gcs.link.step(gcs.t)
    assert fingerprint(gcs) == before
    assert gcs.ap.stats.handler_errors == 0


_HOVERING: list[Gcs] = []


def _hovering_px4() -> Gcs:
    """One hovering vehicle shared by the examples (garbage leaves it as it was)."""
    if not _HOVERING:
        gcs = Gcs("px4")
        gcs.take_off(1.5)
        _HOVERING.append(gcs)
    return _HOVERING[0]


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, 1e30, -1e30])
def test_valid_frames_with_absurd_numbers_never_raise(
    personality: Personality, value: float
) -> None:
    gcs = Gcs(personality)
    gcs.take_off(1.5)
    messages = [
        command_long(command, *[value] * 7)
        for command in (400, 176, 22, 21, 20, 511, 510, 512, 520, 31000)
    ]
    messages += [
        mav.MAVLink_set_position_target_local_ned_message(0, 1, 1, 1, mask, *[value] * 11)
        for mask in (0, 0x5C7, 0x9C7, 0xDC7, 0xDF8, 0xFFF, 0xFFFF)
    ]
    messages += [
        mav.MAVLink_command_int_message(1, 1, 6, 22, 0, 0, value, value, value, value, 0, 0, value),
        mav.MAVLink_param_set_message(1, 1, b"MIS_TAKEOFF_ALT", value, 9),
        mav.MAVLink_param_set_message(1, 1, b"RTL_ALT", value, 6),
        mav.MAVLink_landing_target_message(
            0, 0, 1, value, value, value, value, value, value, value, value, [value] * 4, 0, 1
        ),
        mav.MAVLink_manual_control_message(
            1, 32767, -32768, 32767, -32768, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0
        ),
    ]
    gcs.send(*messages)
    gcs.run(2.0)
    assert gcs.ap.stats.handler_errors == 0, [e for e in gcs.ap.events if e.kind == "error"]
    assert all(math.isfinite(v) for v in gcs.ap.state.position_ned)
    assert gcs.ap.armed  # a forced disarm with param2 = NaN is not a forced disarm
