"""The bundled autopilots' precision landing on LANDING_TARGET, as the real firmwares do it:
PX4 in AUTO.PRECLAND (a LOCAL_NED position), ArduPilot in LAND with PLND_ENABLED 1 and
PLND_TYPE 1 (a MAV_FRAME_BODY_FRD offset). The target lies 1 m north of where the landing
begins; a plain landing comes down where it began."""

from __future__ import annotations

import math

import pytest
from autopilot_harness import Gcs, command_long

from control.geometry import level_from_body
from sim.autopilot import mav
from sim.autopilot.firmware import Personality

NAN = math.nan
TARGET_NORTH_M = 1.0


def _target_message(gcs: Gcs, north: float, east: float) -> object:
    """The LANDING_TARGET a companion computer would send for a pad at (north, east) on
    the ground, from the vehicle's true state (PX4: local; ArduPilot: the body frame)."""
    s = gcs.ap.state
    height = -s.down_m
    q = [1.0, 0.0, 0.0, 0.0]
    vision = mav.LANDING_TARGET_TYPE_VISION_FIDUCIAL
    if gcs.personality == "px4":
        return mav.MAVLink_landing_target_message(
            0, 0, mav.MAV_FRAME_LOCAL_NED, 0, 0, height, 0, 0, north, east, 0.0, q, vision, 1
        )
    dn, de = north - s.north_m, east - s.east_m
    c, sn = math.cos(s.yaw_rad), math.sin(s.yaw_rad)
    lf, lr = dn * c + de * sn, -dn * sn + de * c  # level frame; then into the tilted body
    f, r, d = _body_from_level(lf, lr, height, s.roll_rad, s.pitch_rad)
    distance = math.sqrt(f * f + r * r + d * d)
    return mav.MAVLink_landing_target_message(
        0, 0, mav.MAV_FRAME_BODY_FRD, math.atan2(r, d), math.atan2(-f, d), distance, 0, 0,
        f, r, d, q, vision, 1,
    )  # fmt: skip


def _body_from_level(
    f: float, r: float, d: float, roll: float, pitch: float
) -> tuple[float, float, float]:
    """The inverse of level_from_body (its transpose), checked against it below."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    return (cp * f - sp * d, sp * sr * f + cr * r + cp * sr * d, sp * cr * f - sr * r + cp * cr * d)


def test_body_from_level_inverts_level_from_body() -> None:
    back = level_from_body(*_body_from_level(0.3, -0.7, 1.2, 0.1, -0.2), 0.1, -0.2)
    assert back == pytest.approx((0.3, -0.7, 1.2))


def _land(
    personality: Personality, *, precision: bool, track: list[tuple[float, float]] | None = None
) -> Gcs:
    """Take off to 2 m and land with a target 1 m north; ``track`` gets (the distance off
    the target, the height) every 0.1 s of the descent."""
    gcs = Gcs(personality)
    if personality == "ardupilot" and precision:
        gcs.set_param("PLND_ENABLED", 1, mav.MAV_PARAM_TYPE_INT8)
        gcs.set_param("PLND_TYPE", 1, mav.MAV_PARAM_TYPE_INT8)
    gcs.take_off(2.0)
    gcs.run(2.0)
    north, east = gcs.ap.state.north_m + TARGET_NORTH_M, gcs.ap.state.east_m
    if personality == "px4":
        mode = "AUTO.PRECLAND" if precision else "AUTO.LAND"
        assert gcs.set_mode(mode).result == mav.MAV_RESULT_ACCEPTED
    else:
        ack = gcs.command(mav.MAV_CMD_NAV_LAND, 0, 0, 0, NAN, NAN, NAN, NAN)
        assert ack.result == mav.MAV_RESULT_ACCEPTED and gcs.ap.mode == "LAND"
    for _ in range(150):  # 10 Hz targets while it comes down
        gcs.send(_target_message(gcs, north, east))  # type: ignore[arg-type]
        gcs.run(0.1)
        if track is not None:
            s = gcs.ap.state
            track.append((math.hypot(north - s.north_m, east - s.east_m), -s.down_m))
    gcs.run(1.0)
    assert gcs.ap.state.on_ground
    return gcs


def test_px4_approaches_the_target_at_its_height_then_descends() -> None:
    """PX4's precision landing flies over the target first and descends once within
    PLD_HACC_RAD (0.2 m) of it; ArduPilot's descends at once, correcting on the way."""
    px4: list[tuple[float, float]] = []
    ardupilot: list[tuple[float, float]] = []
    _land("px4", precision=True, track=px4)
    _land("ardupilot", precision=True, track=ardupilot)
    far = [height for off, height in px4 if off > 0.25]
    assert far and min(far) > 1.9  # taken off to 2 m: held there while 0.25 m or more off
    assert any(off < 0.2 and height < 1.0 for off, height in px4)
    assert any(off > 0.4 and height < 1.8 for off, height in ardupilot)


@pytest.mark.parametrize("personality", ["px4", "ardupilot"])
def test_a_precision_landing_comes_down_on_the_target(personality: Personality) -> None:
    start = Gcs(personality)
    plain = _land(personality, precision=False)
    precise = _land(personality, precision=True)
    north0 = start.ap.state.north_m
    assert plain.ap.state.north_m - north0 == pytest.approx(0.0, abs=0.1)
    assert precise.ap.state.north_m - north0 == pytest.approx(TARGET_NORTH_M, abs=0.05)
    assert precise.ap.state.east_m == pytest.approx(start.ap.state.east_m, abs=0.05)


def test_px4_precland_mode_is_reported_and_left_for_hold_on_disarm() -> None:
    gcs = _land("px4", precision=True)
    assert gcs.ap.mode in ("AUTO.PRECLAND", "AUTO.LOITER")
    beats = [m for m in gcs.of_type("HEARTBEAT") if m.get_srcComponent() == 1]
    assert any(m.custom_mode == (4 << 16 | 9 << 24) for m in beats)


def test_ardupilot_lands_plainly_without_plnd_enabled() -> None:
    gcs = Gcs("ardupilot")
    gcs.take_off(2.0)
    gcs.run(2.0)
    north0 = gcs.ap.state.north_m
    gcs.send(command_long(mav.MAV_CMD_NAV_LAND, 0, 0, 0, NAN, NAN, NAN, NAN))
    for _ in range(100):
        gcs.send(_target_message(gcs, north0 + TARGET_NORTH_M, gcs.ap.state.east_m))  # type: ignore[arg-type]
        gcs.run(0.1)
    assert gcs.ap.state.on_ground and abs(gcs.ap.state.north_m - north0) < 0.1
