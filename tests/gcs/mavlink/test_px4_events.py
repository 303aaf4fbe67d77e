"""PX4's EVENT messages in words, against the PX4 metadata that ships with the package
(the firmware the tests fly): arguments unpacked by type, numbers with their units, enums
and bitfields by their descriptions, markup removed; the telemetry state says them as the
autopilot's words and keeps an arming check's failure as a pre-arm reason."""

from __future__ import annotations

import struct

import pytest

from gcs.mavlink.codec import Codec
from gcs.mavlink.dialect import mav
from gcs.mavlink.px4_events import EventCatalog, default_catalog, severity_of
from gcs.vehicle.port import EventKind
from gcs.vehicle.state import TelemetryState

PX4 = 1 << 24  # the PX4 component's events


def _id(name: str) -> int:
    catalog = default_catalog()
    for event_id in catalog._events:
        if catalog.decode(event_id, b"").name == name:
            return event_id
    raise AssertionError(name)


@pytest.mark.quick
@pytest.mark.parametrize(
    ("name", "arguments", "message"),
    [
        ("check_cpuload_too_high", struct.pack("<IBf", 3, 5, 95.34), "CPU load too high: 95.3%"),
        ("commander_disarmed_by", struct.pack("<B", 14), "Disarmed by failsafe"),
        ("check_wind_too_high", struct.pack("<IBf", 1, 2, 12.34),
         "Wind speed is above limit (12.3 m/s)"),
        ("fixedwing_position_control_conf_invalid_airspeed_bounds", b"",
         "Invalid configuration: Airspeed max < 5 m/s or min > 100 m/s"),
        ("check_modes_global_pos", struct.pack("<IB", 1, 0),
         "Navigation error: No valid global position estimate"),
    ],
)  # fmt: skip
def test_events_read_as_their_words(name: str, arguments: bytes, message: str) -> None:
    decoded = default_catalog().decode(_id(name), arguments + bytes(40 - len(arguments)))
    assert (decoded.known, decoded.name, decoded.message) == (True, name, message)


@pytest.mark.quick
def test_bitfields_enums_and_missing_arguments() -> None:
    catalog = EventCatalog({"components": {"1": {
        "namespace": "px4",
        "enums": {"sides_t": {"type": "uint8_t", "is_bitfield": True, "entries": {
            "1": {"description": "Tail Down"}, "4": {"description": "Nose Up"}}},
            "mode_t": {"type": "uint16_t", "entries": {"7": {"name": "hold"}}}},
        "event_groups": {"default": {"events": {"5": {
            "name": "demo", "arguments": [{"type": "sides_t"}, {"type": "px4::mode_t"},
                                          {"type": "int32_t"}],
            "message": "sides {1}, mode {2}, climb to {3m_v} <param>MPC_Z</param>"
                       '<profile name="dev"> (dev only)</profile>'}}}},
    }}})  # fmt: skip
    assert catalog.decode(PX4 | 5, struct.pack("<BHi", 5, 7, -3)).message == (
        "sides Tail Down, Nose Up, mode hold, climb to -3 m MPC_Z"
    )
    assert catalog.decode(PX4 | 5, b"\x01").message == ("sides Tail Down, mode ?, climb to ? MPC_Z")
    unknown = catalog.decode(PX4 | 6, b"")
    assert not unknown.known and unknown.message == "event 1:6 (not in the metadata)"


@pytest.mark.quick
def test_the_shipped_metadata_is_px4s() -> None:
    assert len(default_catalog()) > 300
    assert severity_of(0x64) == 4 and severity_of(0x09) == 7


def _event(event_id: int, arguments: bytes, levels: int = 0x33) -> object:
    msg = mav.MAVLink_event_message(0, 0, event_id, 1000, 1, levels,
                                    list(arguments + bytes(40 - len(arguments))))  # fmt: skip
    (parsed,) = Codec(245, 191).feed_datagram(Codec(1, 1).encode(msg))
    return parsed


@pytest.mark.quick
def test_the_state_says_an_event_and_keeps_an_arming_check_as_a_prearm_reason() -> None:
    s = TelemetryState(3.0)
    heartbeat = mav.MAVLink_heartbeat_message(2, mav.MAV_AUTOPILOT_PX4, 1, 0, 3, 3)
    s.on_message(Codec(245, 191).feed_datagram(Codec(1, 1).encode(heartbeat))[0], 0.0)
    events = s.on_message(_event(_id("check_modes_global_pos"), struct.pack("<IB", 1, 0)), 1.0)
    said = [e for e in events if e.kind is EventKind.STATUSTEXT]
    assert [e.text for e in said] == ["Navigation error: No valid global position estimate"]
    assert said[0].severity == 3
    assert s.prearm_failures(2.0) == [
        "Preflight Fail: Navigation error: No valid global position estimate"
    ]
    summary = _event(_id("commander_arming_check_summary"), bytes(40))
    assert s.on_message(summary, 1.5) == []  # bookkeeping of the checks, not words
    failsafe = _id("commander_failsafe_enter_generic")
    events = s.on_message(_event(failsafe, struct.pack("<IB", 0, 4)), 2.0)
    assert EventKind.FAILSAFE in {e.kind for e in events}
