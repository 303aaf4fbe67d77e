"""The mission protocol as QGroundControl and MAVProxy speak it: the lists read on connect
(mission, fence, rally: MISSION_COUNT 0 at first), an upload item by item and its read-back,
repeats and gaps, another ground station's items, clear-all, unsupported types."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import pytest
from autopilot_harness import GCS_COMPONENT, GCS_SYSTEM, Gcs

from sim.autopilot import mav
from sim.autopilot.firmware import Personality

MISSION, FENCE, RALLY = (mav.MAV_MISSION_TYPE_MISSION, mav.MAV_MISSION_TYPE_FENCE,
                         mav.MAV_MISSION_TYPE_RALLY)  # fmt: skip
ME = (1, 1)  # the autopilot
GLOBAL = mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


def _item(seq: int, mission_type: int = MISSION, lat: int = 473977420) -> object:
    return mav.MAVLink_mission_item_int_message(
        *ME, seq, GLOBAL, mav.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0, lat + seq, 85455940,
        10.0 + seq, mission_type,
    )  # fmt: skip


def _one(gcs: Gcs, name: str, *messages: object) -> object:
    replies = gcs.of_type(name, gcs.exchange(*messages))
    assert len(replies) == 1, (name, replies)
    return replies[0]


def _upload(gcs: Gcs, count: int, mission_type: int = MISSION) -> None:
    asked = _one(gcs, "MISSION_REQUEST_INT",
                 mav.MAVLink_mission_count_message(*ME, count, mission_type))  # fmt: skip
    for seq in range(count):
        assert (asked.seq, asked.mission_type) == (seq, mission_type)
        assert (asked.target_system, asked.target_component) == (GCS_SYSTEM, GCS_COMPONENT)
        name = "MISSION_ACK" if seq == count - 1 else "MISSION_REQUEST_INT"
        asked = _one(gcs, name, _item(seq, mission_type))
    assert asked.type == mav.MAV_MISSION_ACCEPTED


@pytest.mark.quick
def test_every_list_is_empty_at_boot(personality: Personality) -> None:
    gcs = Gcs(personality)
    for mission_type in (MISSION, FENCE, RALLY):
        count = _one(gcs, "MISSION_COUNT",
                     mav.MAVLink_mission_request_list_message(*ME, mission_type))  # fmt: skip
        assert (count.count, count.mission_type) == (0, mission_type)
        assert (count.target_system, count.target_component) == (GCS_SYSTEM, GCS_COMPONENT)


@pytest.mark.quick
def test_an_uploaded_mission_reads_back_item_by_item(personality: Personality) -> None:
    gcs = Gcs(personality)
    _upload(gcs, 3)
    count = _one(gcs, "MISSION_COUNT", mav.MAVLink_mission_request_list_message(*ME, MISSION))
    assert count.count == 3
    for seq in range(3):
        item = _one(gcs, "MISSION_ITEM_INT",
                    mav.MAVLink_mission_request_int_message(*ME, seq, MISSION))  # fmt: skip
        assert (item.seq, item.x, item.z, item.current) == (seq, 473977420 + seq, 10.0 + seq,
                                                            int(seq == 0))  # fmt: skip
    bad = _one(gcs, "MISSION_ACK", mav.MAVLink_mission_request_int_message(*ME, 3, MISSION))
    assert bad.type == mav.MAV_MISSION_INVALID_SEQUENCE
    fence = _one(gcs, "MISSION_COUNT", mav.MAVLink_mission_request_list_message(*ME, FENCE))
    assert fence.count == 0  # the lists are separate


@pytest.mark.quick
def test_a_repeated_or_skipped_item_is_asked_for_again() -> None:
    gcs = Gcs("px4")
    _one(gcs, "MISSION_REQUEST_INT", mav.MAVLink_mission_count_message(*ME, 3, MISSION))
    assert _one(gcs, "MISSION_REQUEST_INT", _item(0)).seq == 1
    assert _one(gcs, "MISSION_REQUEST_INT", _item(0)).seq == 1  # a repeat
    assert _one(gcs, "MISSION_REQUEST_INT", _item(2)).seq == 1  # a gap
    assert _one(gcs, "MISSION_REQUEST_INT", _item(1)).seq == 2
    assert _one(gcs, "MISSION_ACK", _item(2)).type == mav.MAV_MISSION_ACCEPTED


@pytest.mark.quick
def test_items_without_an_upload_clear_all_and_unsupported_types() -> None:
    gcs = Gcs("ardupilot")
    assert _one(gcs, "MISSION_ACK", _item(0)).type == mav.MAV_MISSION_DENIED
    _upload(gcs, 2)
    _upload(gcs, 1, RALLY)
    clear = _one(gcs, "MISSION_ACK",
                 mav.MAVLink_mission_clear_all_message(*ME, mav.MAV_MISSION_TYPE_ALL))  # fmt: skip
    assert clear.type == mav.MAV_MISSION_ACCEPTED
    for mission_type in (MISSION, RALLY):
        request = mav.MAVLink_mission_request_list_message(*ME, mission_type)
        assert _one(gcs, "MISSION_COUNT", request).count == 0
    odd = _one(gcs, "MISSION_ACK", mav.MAVLink_mission_request_list_message(*ME, 7))
    assert odd.type == mav.MAV_MISSION_UNSUPPORTED
    empty = _one(gcs, "MISSION_ACK", mav.MAVLink_mission_count_message(*ME, 0, MISSION))
    assert empty.type == mav.MAV_MISSION_ACCEPTED
    too_many = _one(gcs, "MISSION_ACK", mav.MAVLink_mission_count_message(*ME, 5000, MISSION))
    assert too_many.type == mav.MAV_MISSION_NO_SPACE


@pytest.mark.quick
def test_float_items_are_kept_as_int_items() -> None:
    gcs = Gcs("px4")
    _one(gcs, "MISSION_REQUEST_INT", mav.MAVLink_mission_count_message(*ME, 1, MISSION))
    legacy = mav.MAVLink_mission_item_message(
        *ME, 0, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0,
        47.397742, 8.545594, 12.0, MISSION,
    )  # fmt: skip
    assert _one(gcs, "MISSION_ACK", legacy).type == mav.MAV_MISSION_ACCEPTED
    item = _one(gcs, "MISSION_ITEM_INT", mav.MAVLink_mission_request_int_message(*ME, 0, MISSION))
    # MISSION_ITEM's float32 degrees carry about 2 mm (20 units of 1e-7 degrees)
    assert abs(item.x - 473977420) <= 20 and abs(item.y - 85455940) <= 20 and item.z == 12.0


def _goto(gcs: Gcs, north: float, east: float, height: float, int_item: bool = True) -> object:
    """A guided goto (``current`` 2) to a point of the local frame, ``height`` above home."""
    from sim.autopilot.geo import ned_to_geodetic

    lat, lon, _ = ned_to_geodetic(gcs.ap.origin, north, east, 0.0)
    if int_item:
        item = mav.MAVLink_mission_item_int_message(
            *ME, 0, GLOBAL, mav.MAV_CMD_NAV_WAYPOINT, 2, 1, 0, 0, 0, 0,
            round(lat * 1e7), round(lon * 1e7), height, MISSION,
        )  # fmt: skip
    else:
        item = mav.MAVLink_mission_item_message(
            *ME, 0, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_CMD_NAV_WAYPOINT, 2, 1,
            0, 0, 0, 0, lat, lon, height, MISSION,
        )  # fmt: skip
    return _one(gcs, "MISSION_ACK", item)


@pytest.mark.parametrize("int_item", [True, False])
def test_ardupilot_flies_a_guided_goto_item_in_guided(int_item: bool) -> None:
    gcs = Gcs("ardupilot")
    gcs.take_off(1.5)
    home = gcs.ap.flight.home
    north, east = home.north_m + 4.0, home.east_m - 2.0
    assert _goto(gcs, north, east, 3.0, int_item).type == mav.MAV_MISSION_ACCEPTED
    gcs.run(12.0)
    s = gcs.ap.state
    assert (s.north_m, s.east_m) == pytest.approx((north, east), abs=0.1)
    assert home.down_m - s.down_m == pytest.approx(3.0, abs=0.1)
    assert gcs.ap.mode == "GUIDED"
    assert gcs.ap.missions.lists[MISSION] == []  # a goto is not a mission item


def test_a_guided_goto_outside_guided_is_an_error() -> None:
    gcs = Gcs("ardupilot")
    assert gcs.set_mode("LOITER").result == mav.MAV_RESULT_ACCEPTED
    assert _goto(gcs, 5.0, 0.0, 3.0).type == mav.MAV_MISSION_ERROR
    assert gcs.ap.state.north_m == pytest.approx(0.0, abs=0.01)


def _upload_items(gcs: Gcs, items: Sequence[tuple[Any, ...]]) -> Any:
    """Upload (frame, command, param1, north, east / height) items; the last reply."""
    from sim.autopilot.geo import ned_to_geodetic

    reply = _one(gcs, "MISSION_REQUEST_INT", mav.MAVLink_mission_count_message(*ME, len(items)))
    for seq, (frame, command, p1, north, east) in enumerate(items):
        lat, lon, _ = ned_to_geodetic(gcs.ap.origin, north, east, 0.0)
        x, y = (round(lat * 1e7), round(lon * 1e7)) if north or east else (0, 0)
        item = mav.MAVLink_mission_item_int_message(
            *ME, seq, frame, command, 0, 1, p1, 0, 0, 0, x, y, 3.0, MISSION
        )
        reply = gcs.exchange(item)
        kinds = [m for m in reply if m.get_type() in ("MISSION_REQUEST_INT", "MISSION_ACK")]
        reply = kinds[-1]
        if reply.get_type() == "MISSION_ACK":
            return reply
    return reply


WP, TAKEOFF, RTL = (
    mav.MAV_CMD_NAV_WAYPOINT,
    mav.MAV_CMD_NAV_TAKEOFF,
    mav.MAV_CMD_NAV_RETURN_TO_LAUNCH,
)
SPEED, MISSION_FRAME = mav.MAV_CMD_DO_CHANGE_SPEED, mav.MAV_FRAME_MISSION


@pytest.mark.quick
def test_px4_refuses_do_items_in_a_global_frame_and_unknown_commands() -> None:
    gcs = Gcs("px4")
    bad = _upload_items(gcs, [(GLOBAL, TAKEOFF, 0, 0, 0), (GLOBAL, SPEED, 0, 0, 0)])
    assert bad.type == mav.MAV_MISSION_UNSUPPORTED
    unknown = _upload_items(gcs, [(GLOBAL, TAKEOFF, 0, 0, 0), (MISSION_FRAME, 31000, 0, 0, 0)])
    assert unknown.type == mav.MAV_MISSION_UNSUPPORTED
    assert gcs.ap.missions.lists[MISSION] == []  # PX4 keeps the mission it had
    assert gcs.set_mode("AUTO.MISSION").result == mav.MAV_RESULT_DENIED  # nothing to fly
    ok = _upload_items(gcs, [(GLOBAL, TAKEOFF, 0, 0, 0), (MISSION_FRAME, SPEED, 0, 0, 0)])
    assert ok.type == mav.MAV_MISSION_ACCEPTED


@pytest.mark.quick
def test_ardupilot_keeps_the_items_before_an_unknown_one() -> None:
    gcs = Gcs("ardupilot")
    assert gcs.set_mode("AUTO").result == mav.MAV_RESULT_DENIED  # no mission yet
    items = [(GLOBAL, WP, 0, 0, 0), (GLOBAL, TAKEOFF, 0, 0, 0), (MISSION_FRAME, 31000, 0, 0, 0)]
    assert _upload_items(gcs, items).type == mav.MAV_MISSION_UNSUPPORTED
    assert len(gcs.ap.missions.lists[MISSION]) == 2
    assert gcs.set_mode("AUTO").result == mav.MAV_RESULT_ACCEPTED


def test_mission_set_current_jumps_and_an_rtl_item_lands_at_home(personality: Personality) -> None:
    gcs = Gcs(personality)
    home = [(GLOBAL, WP, 0, 0, 0)] if personality == "ardupilot" else []
    first = len(home)
    items = [*home, (GLOBAL, TAKEOFF, 0, 0, 0), (GLOBAL, WP, 0, 30.0, 0.0),
             (GLOBAL, WP, 0, 0.0, 3.0), (GLOBAL, RTL, 0, 0, 0)]  # fmt: skip
    assert _upload_items(gcs, items).type == mav.MAV_MISSION_ACCEPTED
    if personality == "ardupilot":
        gcs.set_param("RTL_ALT", 500, mav.MAV_PARAM_TYPE_INT32)  # return at 5 m
        gcs.set_mode("GUIDED")
    else:
        gcs.set_param("RTL_RETURN_ALT", 5.0)
    gcs.arm()
    assert gcs.command(mav.MAV_CMD_MISSION_START).result == mav.MAV_RESULT_ACCEPTED
    gcs.run(8.0)
    assert gcs.ap.missions.current == first + 1  # on its way to the far waypoint
    gcs.send(mav.MAVLink_mission_set_current_message(*ME, first + 2))
    current = gcs.run(0.1)
    assert any(m.get_type() == "MISSION_CURRENT" and m.seq == first + 2 for m in current)
    gcs.run(60.0, until=lambda g: not g.ap.armed)
    reached = [m.seq for m in gcs.of_type("MISSION_ITEM_REACHED")]
    assert reached[:2] == [first, first + 2]  # the far waypoint was skipped
    s = gcs.ap.state
    assert not gcs.ap.armed and s.on_ground
    assert math.hypot(s.north_m - gcs.ap.flight.home.north_m, s.east_m) < 0.5
    assert gcs.ap.state.north_m < 5.0


@pytest.mark.quick
@pytest.mark.parametrize(
    ("personality", "frame", "result"),
    [
        ("px4", mav.MAV_FRAME_LOCAL_NED, mav.MAV_MISSION_UNSUPPORTED_FRAME),
        ("ardupilot", mav.MAV_FRAME_LOCAL_NED, mav.MAV_MISSION_UNSUPPORTED_FRAME),
        ("px4", mav.MAV_FRAME_BODY_FRD, mav.MAV_MISSION_UNSUPPORTED_FRAME),
        ("px4", mav.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT, mav.MAV_MISSION_UNSUPPORTED_FRAME),
        ("ardupilot", mav.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT, mav.MAV_MISSION_ACCEPTED),
    ],
)
def test_mission_frames_each_firmware_takes(
    personality: Personality, frame: int, result: int
) -> None:
    gcs = Gcs(personality)
    home = [(GLOBAL, WP, 0, 0, 0)] if personality == "ardupilot" else []
    assert _upload_items(gcs, [*home, (frame, WP, 0, 4.0, 0.0)]).type == result


def test_set_mode_enters_the_mission(personality: Personality) -> None:
    """SET_MODE (pymavlink's ``set_mode``): ArduPilot into AUTO in the air flies on from the
    first item; PX4 in AUTO.MISSION on the ground takes off once armed."""
    gcs = Gcs(personality)
    home = [(GLOBAL, WP, 0, 0, 0)] if personality == "ardupilot" else []
    items = [*home, (GLOBAL, TAKEOFF, 0, 0, 0), (GLOBAL, WP, 0, 3.0, 0.0)]
    assert _upload_items(gcs, items).type == mav.MAV_MISSION_ACCEPTED
    if personality == "ardupilot":
        gcs.take_off(1.5)
        custom = 3
    else:
        custom = (4 << 16) | (4 << 24)
    base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    acks = gcs.of_type("COMMAND_ACK", gcs.exchange(mav.MAVLink_set_mode_message(1, base, custom)))
    assert [a.result for a in acks] == [mav.MAV_RESULT_ACCEPTED]
    if personality == "px4":
        assert gcs.arm().result == mav.MAV_RESULT_ACCEPTED  # PX4 arms in AUTO.MISSION
    gcs.run(15.0)
    assert [m.seq for m in gcs.of_type("MISSION_ITEM_REACHED")] == [len(home), len(home) + 1]
    assert gcs.ap.state.north_m == pytest.approx(3.0, abs=0.3)
    assert gcs.height_m == pytest.approx(3.0, abs=0.2)
