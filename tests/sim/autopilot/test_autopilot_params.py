"""The minimal parameter protocol: read, list, set, under the firmware's names and encodings."""

from __future__ import annotations

import math
import struct

import pytest
from autopilot_harness import Gcs

from sim.autopilot import Autopilot, AutopilotConfig, AutopilotConfigError, mav
from sim.autopilot.firmware import Personality

PX4_NAMES = {"MIS_TAKEOFF_ALT", "COM_OF_LOSS_T", "MPC_XY_VEL_MAX", "MPC_Z_VEL_MAX_UP",
             "MPC_LAND_SPEED", "NAV_RCL_ACT", "COM_OBL_RC_ACT", "COM_DISARM_LAND"}  # fmt: skip
ARDUPILOT_NAMES = {"GUID_TIMEOUT", "WPNAV_SPEED", "WPNAV_SPEED_UP", "LAND_SPEED", "RTL_ALT",
                   "PILOT_SPEED_UP", "DISARM_DELAY"}  # fmt: skip


def read(gcs: Gcs, name: str = "", index: int = -1) -> list[object]:
    msg = mav.MAVLink_param_request_read_message(1, 1, name.encode(), index)
    return gcs.of_type("PARAM_VALUE", gcs.exchange(msg))


def test_request_list_serves_every_parameter_once(personality: Personality) -> None:
    gcs = Gcs(personality)
    values = gcs.of_type("PARAM_VALUE", gcs.exchange(mav.MAVLink_param_request_list_message(1, 1)))
    names = {v.param_id for v in values}
    assert names >= (PX4_NAMES if personality == "px4" else ARDUPILOT_NAMES)
    assert sorted(v.param_index for v in values) == list(range(len(values)))
    assert {v.param_count for v in values} == {len(values)}
    assert all(v.get_srcComponent() == 1 for v in values)


def test_read_by_name_and_by_index(personality: Personality) -> None:
    gcs = Gcs(personality)
    name = "MIS_TAKEOFF_ALT" if personality == "px4" else "GUID_TIMEOUT"
    (by_name,) = read(gcs, name)
    assert by_name.param_id == name
    assert by_name.param_type == mav.MAV_PARAM_TYPE_REAL32
    assert by_name.param_value == pytest.approx(2.5 if personality == "px4" else 3.0)
    (by_index,) = read(gcs, index=by_name.param_index)
    assert (by_index.param_id, by_index.param_value) == (name, by_name.param_value)
    assert read(gcs, "NO_SUCH_PARAM") == []  # no answer, as the firmware does
    assert read(gcs, index=10_000) == []


def test_set_replies_with_the_new_value_and_takes_effect() -> None:
    gcs = Gcs("px4")
    (reply,) = gcs.set_param("MIS_TAKEOFF_ALT", 3.25)
    assert (reply.param_id, reply.param_value) == ("MIS_TAKEOFF_ALT", 3.25)
    (again,) = read(gcs, "MIS_TAKEOFF_ALT")
    assert again.param_value == 3.25
    gcs.arm()
    gcs.command(mav.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7)
    gcs.run(15.0, until=lambda g: g.ap.mode == "AUTO.LOITER")
    assert gcs.height_m == pytest.approx(3.25, abs=0.1)


def test_px4_integers_are_bytewise_and_ardupilot_integers_are_cast() -> None:
    px4 = Gcs("px4")
    (value,) = read(px4, "COM_OBL_RC_ACT")
    assert value.param_type == mav.MAV_PARAM_TYPE_INT32
    assert struct.unpack("<i", struct.pack("<f", value.param_value))[0] == 4
    (reply,) = px4.set_param("NAV_RCL_ACT", 3, mav.MAV_PARAM_TYPE_INT32)
    assert struct.unpack("<i", struct.pack("<f", reply.param_value))[0] == 3
    assert px4.ap.params.get("NAV_RCL_ACT") == 3

    ardupilot = Gcs("ardupilot")
    (value,) = read(ardupilot, "RTL_ALT")
    assert (value.param_type, value.param_value) == (mav.MAV_PARAM_TYPE_INT32, 1500.0)
    (reply,) = ardupilot.set_param("LAND_SPEED", 70, mav.MAV_PARAM_TYPE_INT16)
    assert reply.param_value == 70.0
    assert ardupilot.ap.firmware.land_speed_m_s(ardupilot.ap.params) == pytest.approx(0.7)


@pytest.mark.parametrize("value", [math.nan, math.inf, -5.0, 1e9])
def test_bad_values_are_refused_with_the_old_value_and_a_reason(value: float) -> None:
    gcs = Gcs("ardupilot")
    (reply,) = gcs.set_param("GUID_TIMEOUT", value)
    assert reply.param_value == 3.0
    assert gcs.ap.params.get("GUID_TIMEOUT") == 3.0
    assert any("GUID_TIMEOUT refused" in t for t in gcs.texts())


def test_set_of_unknown_parameter_has_no_value_reply_but_a_reason() -> None:
    gcs = Gcs("px4")
    assert gcs.set_param("NOT_A_PARAM", 1.0) == []
    assert any("not found" in t for t in gcs.texts())


def test_set_for_another_system_is_ignored() -> None:
    gcs = Gcs("px4")
    msg = mav.MAVLink_param_set_message(7, 1, b"MIS_TAKEOFF_ALT", 9.0, 9)
    assert not gcs.of_type("PARAM_VALUE", gcs.exchange(msg))
    assert gcs.ap.params.get("MIS_TAKEOFF_ALT") == 2.5


def test_param_overrides_at_boot_are_validated() -> None:
    ap = Autopilot("px4", AutopilotConfig(param_overrides=(("COM_OF_LOSS_T", 0.5),)))
    assert ap.params.get("COM_OF_LOSS_T") == 0.5
    with pytest.raises(AutopilotConfigError, match="GUID_TIMEOUT not found"):
        Autopilot("px4", AutopilotConfig(param_overrides=(("GUID_TIMEOUT", 1.0),)))
    with pytest.raises(AutopilotConfigError, match="out of range"):
        Autopilot("ardupilot", AutopilotConfig(param_overrides=(("GUID_TIMEOUT", 99.0),)))


@pytest.mark.quick
@pytest.mark.parametrize(
    ("personality", "name", "value", "param_type"),
    [
        ("ardupilot", "BATT_CAPACITY", 3300, mav.MAV_PARAM_TYPE_INT32),
        ("ardupilot", "FENCE_ENABLE", 0, mav.MAV_PARAM_TYPE_INT8),
        ("ardupilot", "SYSID_THISMAV", 7, mav.MAV_PARAM_TYPE_INT16),
        ("px4", "SYS_AUTOSTART", 10040, mav.MAV_PARAM_TYPE_INT32),
        ("px4", "COM_FLTMODE1", -1, mav.MAV_PARAM_TYPE_INT32),
        ("px4", "MAV_SYS_ID", 7, mav.MAV_PARAM_TYPE_INT32),
    ],
)
def test_served_parameters_have_the_real_defaults_and_types(
    personality: Personality, name: str, value: int, param_type: int
) -> None:
    gcs = Gcs(personality, AutopilotConfig(system_id=7))
    gcs.codec = type(gcs.codec)(255, 190)
    msg = mav.MAVLink_param_request_read_message(7, 1, name.encode(), -1)
    (got,) = gcs.of_type("PARAM_VALUE", gcs.exchange(msg))
    wire = float(got.param_value)
    if personality == "px4":
        wire = struct.unpack("<i", struct.pack("<f", wire))[0]
    assert (wire, got.param_type) == (value, param_type)


@pytest.mark.quick
def test_ardupilot_clamps_and_truncates_a_served_integer_as_the_firmware_does() -> None:
    gcs = Gcs("ardupilot")
    (clamped,) = gcs.set_param("FLTMODE1", 300, mav.MAV_PARAM_TYPE_INT8)
    assert clamped.param_value == 127.0  # ArduCopter: 300 in an INT8 reads back 127
    (cut,) = gcs.set_param("FLTMODE1", 12.7, mav.MAV_PARAM_TYPE_REAL32)
    assert cut.param_value == 12.0 and cut.param_type == mav.MAV_PARAM_TYPE_INT8


@pytest.mark.quick
def test_px4_ignores_a_set_of_the_wrong_type() -> None:
    gcs = Gcs("px4")
    (reply,) = gcs.set_param("COM_OBL_RC_ACT", 3.0, mav.MAV_PARAM_TYPE_REAL32)
    assert gcs.ap.params.get("COM_OBL_RC_ACT") == 4  # unchanged, and said so
    assert struct.unpack("<i", struct.pack("<f", reply.param_value))[0] == 4
