"""Tests for control.mission: the phase rule and its log."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from control.mission import (
    MissionConfig,
    MissionFacts,
    PhaseMachine,
    SearchScan,
    camera_for,
    next_phase,
)
from control.signals import CameraName, Phase

CFG = MissionConfig()


def facts(**kw: object) -> MissionFacts:
    base: dict[str, object] = dict(
        in_air=True, altitude_m=1.5, seen_run=0, lost_for_s=0.0, near_run=0,
        offset_m=math.nan, speed_m_s=0.0, centred_for_s=0.0,
    )  # fmt: skip
    base.update(kw)
    return MissionFacts(**base)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("phase", "kw", "to"),
    [
        (Phase.TAKEOFF, {"altitude_m": 1.4}, Phase.SEARCH),
        (Phase.TAKEOFF, {"altitude_m": 0.5}, None),
        (Phase.SEARCH, {"seen_run": 3}, Phase.APPROACH),
        (Phase.SEARCH, {"seen_run": 2}, None),
        (Phase.APPROACH, {"near_run": 8}, Phase.SWITCH),
        (Phase.APPROACH, {"lost_for_s": 1.2}, Phase.LOST),
        (Phase.SWITCH, {"seen_run": 2}, Phase.ALIGN),
        (Phase.ALIGN, {"centred_for_s": 0.6}, Phase.DESCEND),
        (Phase.ALIGN, {"lost_for_s": 1.5}, Phase.LOST),
        (Phase.DESCEND, {"altitude_m": 0.25, "offset_m": 0.03}, Phase.LAND),
        (Phase.DESCEND, {"altitude_m": 0.25, "offset_m": 0.1}, None),
        (Phase.DESCEND, {"offset_m": 0.4}, Phase.ALIGN),
        (Phase.DESCEND, {"in_air": False}, Phase.LANDED),
        (Phase.LAND, {"in_air": False}, Phase.LANDED),
        (Phase.LOST, {"seen_run": 2, "lost_camera": CameraName.DOWN}, Phase.ALIGN),
        (Phase.LOST, {"seen_run": 2, "lost_camera": CameraName.FORWARD}, Phase.APPROACH),
    ],
)
def test_transitions(phase: Phase, kw: dict[str, object], to: Phase | None) -> None:
    step = next_phase(CFG, phase, 0.1, facts(**kw))
    assert (None if step is None else step[0]) == to
    if step is not None:
        assert step[1]  # every transition has a reason


@pytest.mark.parametrize(
    ("phase", "elapsed", "to"),
    [
        (Phase.TAKEOFF, 61.0, Phase.ABORT),
        (Phase.SEARCH, 121.0, Phase.ABORT),
        (Phase.APPROACH, 61.0, Phase.LOST),
        (Phase.SWITCH, 16.0, Phase.LOST),
        (Phase.ALIGN, 41.0, Phase.LOST),
        (Phase.DESCEND, 41.0, Phase.ALIGN),
        (Phase.LAND, 21.0, Phase.ABORT),
        (Phase.LOST, 5.0, Phase.SEARCH),
    ],
)
def test_timeouts(phase: Phase, elapsed: float, to: Phase) -> None:
    step = next_phase(CFG, phase, elapsed, facts(altitude_m=0.9))
    assert step is not None and step[0] == to and ("timeout" in step[1] or "not found" in step[1])


@pytest.mark.parametrize(
    ("elapsed", "airborne_for", "altitude", "to"),
    [
        (59.0, math.nan, 0.0, None),  # still on the ground, within the take-off's time
        (61.0, math.nan, 0.0, Phase.ABORT),  # never left the ground
        (58.0, 19.0, 0.8, None),  # accepted late: the whole climb still to come
        (61.0, 3.0, 0.8, None),  # in the air before the take-off's time ran out
        (45.0, 21.0, 0.8, Phase.ABORT),  # in the air, not up in the climb's time
        (61.0, 21.0, 1.4, Phase.SEARCH),  # up: whatever the clocks say
    ],
)
def test_takeoff_times_leaving_the_ground_and_the_climb_apart(
    elapsed: float, airborne_for: float, altitude: float, to: Phase | None
) -> None:
    t = CFG.timeouts
    assert (t.takeoff_s, t.climb_s) == (60.0, 20.0)
    f = facts(altitude_m=altitude, airborne_for_s=airborne_for, in_air=altitude > 0.0)
    step = next_phase(CFG, Phase.TAKEOFF, elapsed, f)
    assert (None if step is None else step[0]) == to
    if to == Phase.ABORT:
        assert step is not None and "timeout" in step[1]


def test_idle_hold_abort_landed_never_move_on_their_own() -> None:
    for phase in (Phase.IDLE, Phase.HOLD, Phase.ABORT, Phase.LANDED):
        assert next_phase(CFG, phase, 1e6, facts(seen_run=99, near_run=99)) is None


def test_machine_logs_changes_with_reasons() -> None:
    m = PhaseMachine()
    assert m.go(Phase.TAKEOFF, "cmd", 1.0) is not None
    assert m.go(Phase.TAKEOFF, "again", 2.0) is None
    assert m.elapsed_s(3.0) == 2.0
    assert str(m.history[-1]) == "phase idle->takeoff: cmd"


def test_cameras_per_phase() -> None:
    assert camera_for(Phase.APPROACH, CameraName.DOWN, CameraName.DOWN) == CameraName.FORWARD
    assert camera_for(Phase.ALIGN, CameraName.FORWARD, CameraName.FORWARD) == CameraName.DOWN
    assert camera_for(Phase.LOST, CameraName.DOWN, CameraName.FORWARD) == CameraName.DOWN
    assert camera_for(Phase.HOLD, CameraName.DOWN, CameraName.FORWARD) == CameraName.FORWARD


def test_config_validation() -> None:
    with pytest.raises(ValueError, match="lost_after_s"):
        MissionConfig(lost_after_s=0.0)
    with pytest.raises(ValueError, match="touchdown_height_m must be below"):
        MissionConfig(touchdown_height_m=2.0)


def test_land_waits_for_the_stopping_point_and_a_slow_vehicle() -> None:
    low = {"altitude_m": CFG.touchdown_height_m - 0.05, "offset_m": 0.03}
    assert next_phase(CFG, Phase.DESCEND, 1.0, facts(**low)) is not None
    # still moving: the autopilot's LAND would stop beyond the tolerance
    moving = facts(**low, stop_offset_m=0.12, speed_m_s=0.1)
    assert next_phase(CFG, Phase.DESCEND, 1.0, moving) is None
    fast = facts(**low, stop_offset_m=0.03, speed_m_s=CFG.land_speed_m_s + 0.05)
    assert next_phase(CFG, Phase.DESCEND, 1.0, fast) is None
    # above the touchdown height: no LAND even when centred
    high = facts(altitude_m=CFG.touchdown_height_m + 0.1, offset_m=0.0)
    assert next_phase(CFG, Phase.DESCEND, 1.0, high) is None


def test_land_tolerance_relaxes_with_time_at_touchdown_height() -> None:
    off = 1.5 * CFG.land_offset_m
    low = {"altitude_m": CFG.touchdown_height_m - 0.05, "offset_m": off}
    assert next_phase(CFG, Phase.DESCEND, 1.0, facts(**low, low_for_s=0.0)) is None
    step = next_phase(CFG, Phase.DESCEND, 1.0, facts(**low, low_for_s=CFG.land_relax_s))
    assert step is not None and step[0] == Phase.LAND
    assert CFG.land_tolerance_m(1e9) == pytest.approx(2.0 * CFG.land_offset_m)
    assert CFG.land_tolerance_m(math.nan) == CFG.land_offset_m


def test_centred_radius_is_looser_high_up() -> None:
    assert CFG.centred_radius_m(1.2) > CFG.centred_radius_m(0.3) > CFG.centred_m


def test_lost_near_the_pad_estimate_switches_to_the_downward_camera() -> None:
    near = facts(lost_for_s=2.0, estimate_distance_m=CFG.switch_within_m - 0.1)
    step = next_phase(CFG, Phase.LOST, 0.5, near)
    assert step is not None and step[0] == Phase.SWITCH and "estimate" in step[1]
    far = facts(lost_for_s=2.0, estimate_distance_m=CFG.switch_within_m + 1.0)
    assert next_phase(CFG, Phase.LOST, 0.5, far) is None
    unknown = facts(lost_for_s=2.0)  # no estimate (NaN)
    assert next_phase(CFG, Phase.LOST, 0.5, unknown) is None
    lost_down = facts(lost_for_s=2.0, estimate_distance_m=0.1, lost_camera=CameraName.DOWN)
    assert next_phase(CFG, Phase.LOST, 0.5, lost_down) is None


def test_a_search_with_the_pad_estimate_below_the_forward_view_switches_cameras() -> None:
    """Facing a pad estimate too close for the forward camera, a search would turn to it
    and wait forever: it looks with the downward camera instead."""
    near = facts(lost_for_s=30.0, estimate_distance_m=CFG.switch_within_m - 0.2)
    step = next_phase(CFG, Phase.SEARCH, 10.0, near)
    assert step is not None and step[0] == Phase.SWITCH and "below the forward view" in step[1]
    far = facts(lost_for_s=30.0, estimate_distance_m=CFG.switch_within_m + 1.5)
    assert next_phase(CFG, Phase.SEARCH, 10.0, far) is None
    assert next_phase(CFG, Phase.SEARCH, 10.0, facts(lost_for_s=30.0)) is None  # no estimate


@pytest.mark.parametrize(
    ("height_m", "distance_m", "switches"),
    [
        (1.5, 1.9, True),  # within switch_within_m
        (1.5, 2.5, True),  # blind from 1.5 m: 2.41 m to the ground, plus the margin
        (1.5, 2.8, False),
        (3.0, 4.9, True),  # higher after an outage: blind to 4.82 m
        (3.0, 5.2, False),
        (math.nan, 1.9, True),  # no height: the fixed distance still holds
        (math.nan, 2.5, False),
        (1.5, math.nan, False),  # no estimate
    ],
)
def test_a_search_switches_when_the_estimate_is_in_the_forward_blind_zone(
    height_m: float, distance_m: float, switches: bool
) -> None:
    """The forward camera cannot see the ground nearer than the height over the tangent of
    its lowest ray; a search facing an estimate there would turn in place until its
    timeout, so it looks with the downward camera."""
    seen = facts(lost_for_s=30.0, altitude_m=height_m, estimate_distance_m=distance_m)
    step = next_phase(CFG, Phase.SEARCH, 10.0, seen)
    assert (step is not None and step[0] == Phase.SWITCH) == switches, step
    if switches:
        assert "below the forward view" in step[1]
    # LOST keeps its fixed distance: it flies towards the estimate meanwhile
    lost = next_phase(CFG, Phase.LOST, 0.5, seen)
    assert (lost is not None) == (distance_m <= CFG.switch_within_m), lost


def test_the_forward_blind_zone_follows_the_camera_geometry() -> None:
    bottom = math.radians(CFG.forward_view_bottom_deg)
    assert CFG.forward_blind_m(1.5) == pytest.approx(1.5 / math.tan(bottom))
    assert CFG.forward_blind_m(math.nan) == 0.0 and CFG.forward_blind_m(-1.0) == 0.0
    assert 31.0 < CFG.forward_view_bottom_deg < 33.0  # 5 deg tilt + 26.9 deg half view
    with pytest.raises(ValueError, match="forward_view_bottom_deg"):
        MissionConfig(forward_view_bottom_deg=90.0)
    with pytest.raises(ValueError, match="search_blind_margin_m"):
        MissionConfig(search_blind_margin_m=-0.1)


def test_the_forward_blind_zone_at_search_altitude_is_within_switch_distance() -> None:
    """switch_within_m covers the ground the SITL's forward camera cannot see from the
    search altitude (mount pitch and half the vertical field of view), to the box top."""
    from sim.render import WorldConfig
    from sim.render.camera import FORWARD_MOUNT

    model = FORWARD_MOUNT.model
    half_v = math.atan(model.height_px / 2.0 / model.fy_px)
    depression = math.radians(FORWARD_MOUNT.tilt_down_deg) + half_v
    box = WorldConfig().box
    assert box is not None
    box_m = box.height_m
    blind_m = (CFG.search_altitude_m - box_m) / math.tan(depression)
    assert blind_m <= CFG.switch_within_m <= blind_m + 0.5


def test_new_config_fields_are_validated() -> None:
    with pytest.raises(ValueError, match="descend_slow_fraction"):
        MissionConfig(descend_slow_fraction=1.5)
    with pytest.raises(ValueError, match="land_speed_m_s"):
        MissionConfig(land_speed_m_s=0.0)
    with pytest.raises(ValueError, match="switch_within_m"):
        MissionConfig(switch_within_m=math.nan)


def test_the_stopping_point_lies_a_link_round_trip_further_ahead() -> None:
    """The velocity is a link delay old and the LAND command a link delay late: the
    look-ahead grows by both; an unknown delay adds nothing."""
    assert CFG.stop_lookahead_s(0.0) == CFG.land_lookahead_s
    assert CFG.stop_lookahead_s(0.4) == pytest.approx(CFG.land_lookahead_s + 0.8)
    for unknown in (math.nan, math.inf, -0.2):
        assert CFG.stop_lookahead_s(unknown) == CFG.land_lookahead_s


def test_under_the_camera_no_autopilot_stop_is_looked_ahead_only_the_link() -> None:
    """The touchdown under the camera asks no LAND of the autopilot: the centring goes on
    to the ground, so only the link's round trip lies ahead."""
    camera = MissionConfig(camera_touchdown=True)
    assert camera.stop_lookahead_s(0.0) == 0.0
    assert camera.stop_lookahead_s(0.2) == pytest.approx(0.4)
    assert camera.stop_lookahead_s(math.nan) == 0.0


def scan_run(ticks: list[tuple[float, float, bool]], config: MissionConfig = CFG) -> list[bool]:
    """SearchScan over (now_s, yaw_rad, frame) ticks: backing off at each."""
    scan = SearchScan()
    return [scan.backing(config, now, yaw, frame) for now, yaw, frame in ticks]


def turning(t0: float, t1: float, rate: float = 0.4, frame: bool = True, hz: float = 10.0):
    """Ticks of a vehicle turning at ``rate`` from heading 0 at ``t0`` (wrapped to +-pi)."""
    n = round((t1 - t0) * hz)
    return [
        (t0 + i / hz, math.remainder(rate * (t0 + i / hz), 2 * math.pi), frame) for i in range(n)
    ]


def test_a_full_turn_with_frames_then_five_seconds_backing_off_then_turning_again() -> None:
    # at 0.4 rad/s a full turn takes 15.71 s; then 5 s backing off, and the turn again
    ticks = turning(0.0, 15.6) + turning(15.8, 15.9) + turning(20.6, 20.7) + turning(20.8, 20.9)
    backing = scan_run(ticks)
    assert not any(backing[:156])
    assert backing[156]  # 15.8 s: the heading has gone round
    assert backing[157]  # 20.6 s: still backing off
    assert not backing[158]  # 20.8 s: turning again, the count from zero


def test_a_vehicle_that_does_not_turn_never_backs_off() -> None:
    # PX4 not yet in OFFBOARD: frames come, the heading stays: no "full turn" by the clock
    still = [(i / 10, 0.3 + 0.002 * (-1) ** i, True) for i in range(400)]
    assert not any(scan_run(still))


def test_a_turn_made_without_frames_is_not_counted() -> None:
    # 4.4 s of the turn with the video stalled: the scan goes on that much longer
    ticks = turning(0.0, 5.0) + turning(5.0, 9.4, frame=False) + turning(9.4, 25.0)
    backing = scan_run(ticks)
    first = next(i for i, b in enumerate(backing) if b)
    assert ticks[first][0] == pytest.approx(15.71 + 4.4, abs=0.15)


def test_turning_back_against_the_scan_undoes_the_count() -> None:
    there = turning(0.0, 10.0)
    back = [(10.0 + i / 10, 4.0 - 0.4 * i / 10, True) for i in range(50)]
    scan = SearchScan()
    for now, yaw, frame in there + back:
        scan.backing(CFG, now, yaw, frame)
    assert scan.turned_rad == pytest.approx(4.0 - 0.4 * 4.9, abs=1e-6)


def test_without_a_heading_the_scan_counts_its_rate_over_the_ticks_with_frames() -> None:
    ticks = [(i / 10, math.nan, i < 50 or i >= 94) for i in range(250)]
    backing = scan_run(ticks)
    first = next(i for i, b in enumerate(backing) if b)
    assert ticks[first][0] == pytest.approx(15.71 + 4.4, abs=0.15)


def test_a_restart_begins_the_turn_again() -> None:
    scan = SearchScan()
    for now, yaw, frame in turning(0.0, 15.0):
        scan.backing(CFG, now, yaw, frame)
    scan.restart()
    assert scan.turned_rad == 0.0
    assert not any(scan.backing(CFG, now, yaw, f) for now, yaw, f in turning(15.0, 25.0))


@given(
    st.lists(
        st.tuples(st.floats(0.0, 0.5), st.floats(-0.3, 0.3), st.booleans()),
        min_size=1,
        max_size=300,
    )
)
def test_the_count_is_the_heading_turned_with_frames(
    steps: list[tuple[float, float, bool]],
) -> None:
    """Whatever the ticks, until the first back-off the count is the sum of the heading's
    steps in the scan's direction over the ticks with a frame."""
    scan = SearchScan()
    now, yaw, expected = 0.0, 0.0, 0.0
    scan.backing(CFG, now, yaw, True)
    for dt, dyaw, frame in steps:
        now, yaw = now + dt, yaw + dyaw
        if scan.backing(CFG, now, math.remainder(yaw, 2 * math.pi), frame):
            assert expected + (dyaw if frame else 0.0) >= 2 * math.pi - 1e-9
            return
        expected += dyaw if frame else 0.0
        assert scan.turned_rad == pytest.approx(expected, abs=1e-9)


def legs_from(position: tuple[float, float], config: MissionConfig = CFG, turns: int = 4):
    """The back-off legs of ``turns`` full turns made at ``position``: (target, length s)."""
    scan, now, legs = SearchScan(), 0.0, []
    for _ in range(turns):
        for i in range(160):  # a full turn at 0.4 rad/s, 10 ticks a second
            now += 0.1
            if scan.backing(config, now, math.remainder(0.04 * i, 2 * math.pi), True, position):
                legs.append((scan.target, scan.backing_until_s - now))
                break
        while scan.backing(config, now, 0.0, True, position):  # the leg, then the next turn
            now += 0.1
    return legs


def test_the_first_leg_goes_backwards_the_later_ones_round_the_take_off_point() -> None:
    legs = legs_from((-3.0, 0.0))  # 3 m south of the take-off point
    assert legs[0] == (None, pytest.approx(5.0))  # backwards, search_back_s
    ring = [target for target, _ in legs[1:]]
    assert all(t is not None and math.hypot(*t) == pytest.approx(2.5) for t in ring)
    # a third of a turn on from the vehicle's bearing (south: 180 degrees) each time
    assert math.degrees(math.atan2(ring[0][1], ring[0][0])) % 360 == pytest.approx(300.0)
    way = math.hypot(ring[0][0] + 3.0, ring[0][1])
    assert legs[1][1] == pytest.approx(way / CFG.search_back_m_s + 1.0)


def test_legs_from_the_take_off_point_or_without_a_position() -> None:
    at_home = legs_from((0.0, 0.0), turns=2)
    assert at_home[1][0] is not None  # from the take-off point itself: bearing 0, then on
    assert math.degrees(math.atan2(at_home[1][0][1], at_home[1][0][0])) == pytest.approx(120.0)
    blind = legs_from((math.nan, math.nan), turns=3)
    assert [t for t, _ in blind] == [None, None, None]  # no position: every leg backwards
    no_ring = legs_from((-3.0, 0.0), MissionConfig(search_ring_m=0.0), turns=3)
    assert [t for t, _ in no_ring] == [None, None, None]


@pytest.mark.parametrize("off", ["search_back_s", "search_back_m_s", "search_yaw_rate_rad_s"])
def test_no_back_off_when_it_is_switched_off(off: str) -> None:
    assert not any(scan_run(turning(0.0, 40.0), MissionConfig(**{off: 0.0})))
