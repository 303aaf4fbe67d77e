"""The sans-IO codec: framing, sequence numbers, and robustness to bad bytes."""

from __future__ import annotations

import os
import random

from sim.autopilot import Autopilot, AutopilotLink, Codec, mav


def heartbeat() -> object:
    return mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)


def command() -> object:
    return mav.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)


def test_round_trip_keeps_fields_and_stamps_the_sender() -> None:
    gcs, vehicle = Codec(255, 190), Codec(1, 1)
    (msg,) = vehicle.feed(gcs.encode(command()))
    assert msg.get_type() == "COMMAND_LONG"
    assert (msg.command, msg.param1, msg.target_system) == (400, 1.0, 1)
    assert (msg.get_srcSystem(), msg.get_srcComponent()) == (255, 190)
    assert vehicle.stats.messages_in == 1 and vehicle.stats.bad_bytes == 0


def test_frames_are_mavlink2_and_sequence_numbers_advance_and_wrap() -> None:
    codec, reader = Codec(1, 1), Codec(255, 190)
    frames = [codec.encode(heartbeat()) for _ in range(260)]
    assert all(f[0] == 0xFD for f in frames)
    seqs = [m.get_seq() for f in frames for m in reader.feed(f)]
    assert seqs == [i % 256 for i in range(260)]
    assert codec.stats.frames_out == 260


def test_a_frame_split_across_stream_chunks_is_decoded() -> None:
    frame = Codec(255, 190).encode(command())
    reader = Codec(1, 1)
    assert reader.feed(frame[:7]) == []
    assert reader.pending_bytes == 7
    (msg,) = reader.feed(frame[7:])
    assert msg.command == 400


def test_garbage_before_a_frame_is_skipped_and_counted() -> None:
    frame = Codec(255, 190).encode(command())
    reader = Codec(1, 1)
    (msg,) = reader.feed(b"\x00\x11garbage!" + frame)
    assert msg.command == 400
    assert reader.stats.bad_bytes == 10 and reader.stats.bad_frames >= 1


def test_bad_crc_is_dropped_and_counted() -> None:
    frame = bytearray(Codec(255, 190).encode(command()))
    frame[-1] ^= 0x40
    reader = Codec(1, 1)
    assert reader.feed(bytes(frame)) == []
    assert reader.stats.bad_frames == 1 and reader.stats.bad_bytes == len(frame)
    assert reader.stats.messages_in == 0


def test_truncated_datagram_is_dropped_and_the_next_one_is_fine() -> None:
    frame = Codec(255, 190).encode(command())
    reader = Codec(1, 1)
    assert reader.feed_datagram(frame[:-3]) == []
    assert reader.stats.bad_bytes == len(frame) - 3 and reader.pending_bytes == 0
    assert len(reader.feed_datagram(frame)) == 1


def test_unknown_message_ids_are_counted_not_returned() -> None:
    raw = bytearray(Codec(255, 190).encode(heartbeat()))
    raw[7:10] = (0xEE, 0xEE, 0x00)  # message id 61166: not in the dialect
    reader = Codec(1, 1)
    assert reader.feed(bytes(raw)) == []
    assert reader.stats.unknown_messages == 1


def test_mavlink1_frames_are_accepted() -> None:
    sender = mav.MAVLink(None, 255, 190)
    frame = command().pack(sender, force_mavlink1=True)
    assert frame[0] == 0xFE
    (msg,) = Codec(1, 1).feed(frame)
    assert msg.command == 400


def test_random_bytes_never_raise_and_never_decode() -> None:
    seed = 20240601
    print(f"seed {seed}")
    rng = random.Random(seed)
    reader = Codec(1, 1)
    total = 0
    for _ in range(3000):
        chunk = bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 200)))
        total += len(chunk)
        assert reader.feed(chunk) == []
    assert reader.stats.bytes_in == total
    assert reader.stats.bad_bytes > 0.9 * total - reader.pending_bytes


def test_link_answers_bytes_with_frames_from_component_1() -> None:
    link = AutopilotLink(Autopilot("px4"))
    gcs = Codec(255, 190)
    link.feed_datagram(gcs.encode(mav.MAVLink_ping_message(99, 7, 0, 0)))
    frames = link.step(0.1)
    messages = [m for f in frames for m in gcs.feed_datagram(f)]
    assert {(m.get_srcSystem(), m.get_srcComponent()) for m in messages} == {(1, 1)}
    (pong,) = [m for m in messages if m.get_type() == "PING"]
    assert (pong.seq, pong.target_system, pong.target_component) == (7, 255, 190)
    assert gcs.stats.bad_bytes == 0
    assert os.environ.get("MAVLINK20") == "1"
