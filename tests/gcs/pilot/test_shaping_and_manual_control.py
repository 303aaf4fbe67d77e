"""Stick shaping and the MANUAL_CONTROL converter, through real pymavlink messages."""

from __future__ import annotations

import math
import os

os.environ.setdefault("MAVLINK20", "1")

import pytest
from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink

from gcs.pilot import (
    ManualControlSource,
    check_pilot_source,
    manual_control_to_pilot,
    shape_axis,
)

unit = st.floats(-1.0, 1.0)


def test_dead_zone_expo_and_ends() -> None:
    assert shape_axis(0.05, 0.08, 0.3) == 0.0
    assert shape_axis(-0.08, 0.08, 0.3) == 0.0
    assert shape_axis(1.0, 0.08, 0.3) == pytest.approx(1.0)
    assert shape_axis(-1.0, 0.08, 0.0) == pytest.approx(-1.0)
    assert shape_axis(0.081, 0.08, 0.0) == pytest.approx(0.001 / 0.92)  # no jump past it
    assert shape_axis(0.5, 0.0, 1.0) == pytest.approx(0.125)  # full expo is cubic
    assert shape_axis(math.nan, 0.1, 0.3) == 0.0
    assert shape_axis(7.0, 0.1, 0.3) == pytest.approx(1.0)


@given(a=unit, b=unit, dz=st.floats(0.0, 0.45), expo=st.floats(0.0, 1.0))
def test_shaping_is_odd_monotone_and_bounded(a: float, b: float, dz: float, expo: float) -> None:
    lo, hi = sorted((a, b))
    assert shape_axis(lo, dz, expo) <= shape_axis(hi, dz, expo) + 1e-12
    assert shape_axis(-a, dz, expo) == pytest.approx(-shape_axis(a, dz, expo))
    assert -1.0 <= shape_axis(a, dz, expo) <= 1.0


def test_manual_control_fields_to_pilot_input() -> None:
    p = manual_control_to_pilot(x=500, y=-1000, z=500, r=250, buttons=0, stamp_s=3.0)
    assert (p.forward, p.right, p.up, p.yaw) == (0.5, -1.0, 0.0, 0.25)
    assert (p.stamp_s, p.source, p.resume_autonomy) == (3.0, "manual_control", False)
    assert manual_control_to_pilot(0, 0, 1000, 0, 0, 0.0).up == 1.0
    assert manual_control_to_pilot(0, 0, 0, 0, 0, 0.0).up == -1.0
    assert manual_control_to_pilot(0, 0, 32767, 0, 0, 0.0).up == 0.0  # INT16_MAX = unused axis
    assert manual_control_to_pilot(32767, 0, 500, 0, 0, 0.0).forward == 0.0
    assert manual_control_to_pilot(2000, 0, 500, 0, 0, 0.0).forward == 1.0  # clamped
    assert manual_control_to_pilot(0, 0, 500, 0, 0b100, 0.0, resume_button=2).resume_autonomy
    assert not manual_control_to_pilot(0, 0, 500, 0, 0b100, 0.0, resume_button=0).resume_autonomy


def _over_the_wire(x: int, y: int, z: int, r: int, buttons: int) -> mavlink.MAVLink_message:
    """Encode a MANUAL_CONTROL as another ground station would and decode it again."""
    link = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    data = mavlink.MAVLink_manual_control_message(1, x, y, z, r, buttons).pack(link)
    decoded = mavlink.MAVLink(None).parse_buffer(data)
    assert decoded is not None and len(decoded) == 1
    return decoded[0]


def test_manual_control_source_conforms_and_goes_silent_after_half_a_second() -> None:
    source = ManualControlSource()
    clock = [100.0]

    def drive(forward: float, right: float, up: float, yaw: float, resume: bool, t: float) -> None:
        msg = _over_the_wire(
            round(forward * 1000), round(right * 1000), round(500 + up * 500), round(yaw * 1000),
            1 if resume else 0,
        )  # fmt: skip
        source.push_message(msg, t)

    check_pilot_source(source, drive, lambda: clock[0])
    drive(0.3, 0.0, 0.0, 0.0, False, clock[0])
    assert source.latest(clock[0] + 0.49) is not None
    assert source.latest(clock[0] + 0.51) is None  # silence: sticks centred, no input
