"""Tests for control.autonomy: commands, a kinematic flight, and the tick's properties."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from control.autonomy import Autonomy, AutonomyConfig, PadEstimate
from control.drone_policy import DronePolicy, DronePolicyConfig
from control.geometry import DOWN_GEOMETRY, image_from_body
from control.grid import GridConfig, Zone
from control.guidance import local_from_body
from control.safety import BORDERS, near_borders
from control.signals import (
    Authority,
    CameraName,
    Decision,
    Mode,
    Observation,
    Phase,
    PilotInput,
    Telemetry,
    VehicleRequest,
)
from tests.control.kinematic import World, fly
from tests.control.test_arbiter import inside

SEED = 2016
any_float = st.floats(allow_nan=True, allow_infinity=True)


def tel(now: float = 0.0, alt: float = 1.2, in_air: bool = True) -> Telemetry:
    return Telemetry(now, alt, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, True, in_air)


def in_phase(phase: Phase, config: AutonomyConfig | None = None, **kw: object) -> Autonomy:
    """An autonomy put straight into ``phase`` (camera switched) for property tests."""
    a = Autonomy(config, **kw)  # type: ignore[arg-type]
    a.start(0.0)
    a.machine.go(phase, "test", 0.0)
    camera = CameraName.FORWARD if phase == Phase.APPROACH else CameraName.DOWN
    a.step(Observation(camera, 0.0, 0.3, 0.01, 0.9, 0.0), tel(0.0), None, 0.0)
    return a


def test_commands_and_their_refusals() -> None:
    a = Autonomy()
    assert not a.command("land", {}, 0.0).ok  # not flying: nothing changes
    assert a.phase == Phase.IDLE
    assert not a.command("fly-to-moon", {}, 0.0).ok
    bad = a.command("set_mode", {"mode": "turbo"}, 0.0)
    assert not bad.ok and "autonomous" in bad.message
    assert a.start(0.0).ok and a.phase == Phase.TAKEOFF  # type: ignore[comparison-overlap]
    d = a.step(None, tel(0.0, 0.0, False), None, 0.0)
    assert d.request == VehicleRequest.TAKEOFF and d.takeoff_altitude_m == 1.5
    assert "phase idle->takeoff: takeoff command" in d.events
    assert a.step(None, tel(0.1, 0.0, False), None, 0.1).request is None  # an edge
    assert a.step(None, tel(2.2, 0.0, False), None, 2.2).request == VehicleRequest.TAKEOFF
    assert not a.command("takeoff", {}, 1.0).ok
    assert a.command("hold", {}, 3.0).ok and a.phase == Phase.HOLD
    d = a.step(None, tel(3.0), None, 3.0)
    assert d.request == VehicleRequest.HOLD and d.setpoint.forward_m_s == 0.0
    assert a.command("resume", {}, 4.0).ok and a.phase == Phase.TAKEOFF
    assert not a.command("resume", {}, 4.1).ok  # nothing to resume
    assert a.command("abort", {}, 5.0).ok and a.phase == Phase.ABORT
    assert a.command("land", {}, 6.0).ok and a.phase == Phase.LAND
    assert a.step(None, tel(6.0), None, 6.0).request == VehicleRequest.LAND
    assert a.command("set_mode", {"mode": "manual"}, 7.0).ok and a.mode == Mode.MANUAL
    assert a.authority == Authority.PILOT
    assert a.command("resume", {}, 8.0).ok and a.authority == Authority.AUTONOMY


def test_a_take_off_accepted_late_still_has_its_whole_climb() -> None:
    """On a lossy link the take-off can be accepted just before the time to leave the
    ground runs out (measured: 28 s at 40 % loss); the climb is timed from leaving it."""
    a = Autonomy()
    a.start(0.0)
    t = a.config.mission.timeouts
    now = 0.0
    while now < t.takeoff_s - 2.0:  # on the ground, the take-off retried
        a.step(None, tel(now, 0.0, False), None, now)
        now += 0.5
    assert a.phase == Phase.TAKEOFF
    start = now
    while now < start + t.climb_s - 1.0:  # airborne, climbing slowly
        a.step(None, tel(now, 0.6, True), None, now)
        now += 0.5
    assert a.phase == Phase.TAKEOFF  # past takeoff_s since the request, yet not aborted
    a.step(None, tel(now + 2.0, 0.6, True), None, now + 2.0)
    assert a.phase == Phase.ABORT  # type: ignore[comparison-overlap]
    assert "climb timeout" in a.machine.history[-1].reason
    b = Autonomy()
    b.start(0.0)
    for i in range(int(t.takeoff_s * 2) + 3):  # never leaves the ground
        b.step(None, tel(i * 0.5, 0.0, False), None, i * 0.5)
    assert b.phase == Phase.ABORT


@pytest.mark.parametrize("grid", [5, 10])
def test_kinematic_flight_lands_on_the_pad(grid: int) -> None:
    rng = np.random.default_rng(SEED + grid)
    print("seed", SEED + grid)
    for k in range(3):
        bearing, dist = rng.uniform(0, 2 * math.pi), rng.uniform(3, 8)
        world = World(
            pad_north_m=dist * math.cos(bearing),
            pad_east_m=dist * math.sin(bearing),
            yaw_rad=rng.uniform(-math.pi, math.pi),
            noise_px=0.5,
            drop_fraction=0.03,
            wind_n_m_s=0.1,
        )
        a = Autonomy(AutonomyConfig(grid=GridConfig(grid)))
        decisions = fly(a, world, 120.0, rng)
        assert decisions[-1].phase == Phase.LANDED, [str(c) for c in a.machine.history]
        error = math.hypot(world.north_m - world.pad_north_m, world.east_m - world.pad_east_m)
        assert error < 0.1, f"flight {k}: {error:.3f} m off"
        phases = [c.to_phase for c in a.machine.history]
        for p in (Phase.SEARCH, Phase.APPROACH, Phase.SWITCH, Phase.ALIGN, Phase.DESCEND):
            assert p in phases
        assert any(d.request == VehicleRequest.LAND for d in decisions)
        summary = a.deviation.summary()
        assert summary.reached >= 1 and summary.transitions >= 2


def test_flight_with_a_policy_and_online_learning() -> None:
    rng = np.random.default_rng(SEED)
    print("seed", SEED)
    policy = DronePolicy(DronePolicyConfig())
    before = policy.w.copy()
    a = Autonomy(AutonomyConfig(learn_online=True, explore=True), policy, rng)
    world = World(pad_north_m=4.0, pad_east_m=1.0, noise_px=0.5)
    decisions = fly(a, world, 150.0, rng)
    assert decisions[-1].phase == Phase.LANDED
    assert not np.array_equal(before, policy.w)  # it learnt in flight
    assert any(d.rewards for d in decisions)


def test_lost_pad_climbs_and_searches() -> None:
    a = in_phase(Phase.ALIGN)
    obs = Observation(CameraName.DOWN, 0.1, 0.1, 0.2, 0.9, 0.0)
    a.step(obs, tel(0.0), None, 0.0)
    d = a.step(None, tel(1.5), None, 1.5)
    assert d.phase == Phase.LOST and d.camera == CameraName.DOWN
    d = a.step(None, tel(1.6, alt=1.0), None, 1.6)
    assert d.setpoint.down_m_s < 0  # climbing
    d = a.step(None, tel(6.0), None, 6.0)
    assert d.phase == Phase.SEARCH and d.camera == CameraName.FORWARD
    assert d.setpoint.yaw_rate_rad_s != 0.0


def test_policy_grid_must_match() -> None:
    with pytest.raises(ValueError, match="grid"):
        Autonomy(AutonomyConfig(), DronePolicy(DronePolicyConfig(GridConfig(10))))
    with pytest.raises(ValueError, match="rng"):
        Autonomy(AutonomyConfig(explore=True))
    with pytest.raises(ValueError, match="policy_zones"):
        AutonomyConfig(policy_zones=(Zone.GOAL,))


obs_st = st.one_of(
    st.none(),
    st.builds(Observation, st.sampled_from(list(CameraName)), any_float, any_float, any_float,
              any_float, any_float),
)  # fmt: skip
tel_st = st.builds(Telemetry, any_float, any_float, any_float, any_float, any_float, any_float,
                   any_float, any_float, st.booleans(), st.booleans(), any_float, st.booleans(),
                   any_float, any_float)  # fmt: skip
pilot_st = st.one_of(
    st.none(),
    st.builds(PilotInput, any_float, any_float, any_float, any_float, any_float,
              st.just("test"), st.booleans()),
)  # fmt: skip


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(list(Phase)), st.lists(st.tuples(obs_st, tel_st, pilot_st, any_float),
       min_size=1, max_size=8))  # fmt: skip
def test_every_setpoint_is_finite_and_inside_the_envelope(
    phase: Phase,
    ticks: list[tuple[Observation | None, Telemetry, PilotInput | None, float]],
) -> None:
    a = in_phase(phase)
    env = a.config.arbiter.envelope
    for obs, t, pilot, now in ticks:
        d = a.step(obs, t, pilot, now)
        inside(env, d.setpoint, t)
        assert not any("autonomy error" in r for r in d.reasons), d.reasons


def _check_not_outward(camera: CameraName, d_limit: float, u: float, v: float, sp: object) -> None:
    f, r = sp.forward_m_s, sp.right_m_s  # type: ignore[attr-defined]
    du, dv = image_from_body(camera, f, r)
    for border, _ in near_borders(u, v, d_limit):
        nu, nv = BORDERS[border]
        assert du * nu + dv * nv <= 1e-9, (border, f, r)


near_edge = st.one_of(st.floats(-1.0, -0.82), st.floats(0.82, 1.0))
coord = st.floats(-1.0, 1.0)


@settings(max_examples=80, deadline=None)
@given(st.sampled_from([Phase.ALIGN, Phase.DESCEND, Phase.APPROACH]), near_edge, coord,
       st.booleans(), st.floats(-2, 2), st.floats(-2, 2), st.floats(0.3, 3.0))  # fmt: skip
def test_autonomous_moves_never_push_a_border_marker_out(
    phase: Phase, a_: float, b_: float, swap: bool, vf: float, vr: float, alt: float
) -> None:
    u, v = (b_, a_) if swap else (a_, b_)
    a = in_phase(phase)
    camera = CameraName.FORWARD if phase == Phase.APPROACH else CameraName.DOWN
    for k in range(3):
        now = 0.05 * (k + 1)
        t = Telemetry(now, alt, 0.0, 0.0, 0.0, vf, vr, 0.0, True, True)
        d = a.step(Observation(camera, u, v, 0.05, 0.9, now), t, None, now)
        assert d.authority == Authority.AUTONOMY
        assert d.phase == phase or (phase == Phase.DESCEND and d.phase == Phase.ALIGN)
        _check_not_outward(camera, a.config.safety.d0, u, v, d.setpoint)


@settings(max_examples=80, deadline=None)
@given(near_edge, coord, st.booleans(), st.floats(-1, 1), st.floats(-1, 1),
       st.sampled_from([Phase.ALIGN, Phase.APPROACH]))  # fmt: skip
def test_assisted_pilot_never_pushes_a_border_marker_out(
    a_: float, b_: float, swap: bool, sf: float, sr: float, phase: Phase
) -> None:
    u, v = (b_, a_) if swap else (a_, b_)
    a = in_phase(phase)
    camera = CameraName.FORWARD if phase == Phase.APPROACH else CameraName.DOWN
    now = 0.1
    pilot = PilotInput(sf, sr, 0.0, 0.0, now, "test")
    d = a.step(Observation(camera, u, v, 0.05, 0.9, now), tel(now), pilot, now)
    if d.authority == Authority.PILOT:
        assert d.mode == Mode.ASSISTIVE
    _check_not_outward(camera, a.config.safety.d_hard, u, v, d.setpoint)


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(list(Phase)), st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1),
       st.floats(-1, 1), obs_st)  # fmt: skip
def test_pilot_deflection_takes_authority_in_that_tick(
    phase: Phase, f: float, r: float, u: float, y: float, obs: Observation | None
) -> None:
    a = in_phase(phase)
    now = 0.2
    d = a.step(obs, tel(now), PilotInput(f, r, u, y, now, "test"), now)
    big = max(abs(f), abs(r), abs(u), abs(y)) > a.config.arbiter.takeover_threshold
    assert (d.authority == Authority.PILOT) == big
    if big:
        assert any("autonomy->pilot" in e for e in d.events)


def test_deadman_hovers_in_assistive_mode() -> None:
    a = in_phase(Phase.ALIGN)
    d = a.step(None, tel(0.1), PilotInput(0.8, 0.0, 0.0, 0.0, 0.1), 0.1)
    assert d.authority == Authority.PILOT and d.setpoint.forward_m_s > 0.5
    d = a.step(None, tel(0.7), None, 0.7)
    assert d.setpoint.forward_m_s == 0.0 and any("deadman" in e for e in d.events)
    d = a.step(None, tel(0.8), PilotInput(0.0, 0.0, 0.0, 0.0, 0.8, resume_autonomy=True), 0.8)
    assert d.authority == Authority.AUTONOMY and d.mode == Mode.AUTONOMOUS


@pytest.mark.parametrize(("altitude_m", "policy_moves"), [(1.0, True), (0.3, False)])
def test_the_centring_law_not_the_policy_holds_the_pad_at_touchdown_height(
    altitude_m: float, policy_moves: bool
) -> None:
    """Near the pad the image cells are a few cm wide: the policy's discrete moves would
    circle the centre, so below the touchdown height the centring law acts."""
    from control.policies import default_policy_path

    policy, _ = DronePolicy.load(default_policy_path())
    a = in_phase(Phase.DESCEND, policy=policy)
    t = 0.1
    for _ in range(3):  # the pad in the danger zone near the right border
        obs = Observation(CameraName.DOWN, 0.8, 0.05, 0.2, 0.9, t)
        d = a.step(obs, tel(t, altitude_m), None, t)
        t += 0.1
    used = any(r.startswith("policy: action") for r in d.reasons)
    assert used == policy_moves, d.reasons
    assert any(r.startswith("descend: centring") for r in d.reasons) != policy_moves


@pytest.mark.parametrize(("delay_s", "lands"), [(0.0, True), (0.4, False)])
def test_land_waits_while_the_links_delay_carries_the_stop_off_centre(
    delay_s: float, lands: bool
) -> None:
    """Over the centre at touchdown height, drifting at 0.05 m/s: the autopilot would stop
    0.035 m on (centred enough for LAND). With the link 0.4 s each way (200 ms at twice the
    speed) the command lands 0.4 s later and the velocity is 0.4 s old: it would stop
    0.075 m on, beyond the tolerance, so the centring goes on."""
    a = in_phase(Phase.DESCEND)
    t = 0.5  # apart from in_phase's own frame: the camera's rate starts afresh
    # the camera sees the drift too: the pad slides back under the vehicle at 0.05 m/s
    depth = 0.4 - DOWN_GEOMETRY.position_body_m[2]  # the camera's height over the pad
    for _ in range(4):
        v = 0.05 * (t - 0.5) / (depth * DOWN_GEOMETRY.tan_half_v)
        obs = Observation(CameraName.DOWN, 0.0, v, 0.05, 0.9, t)
        drifting = Telemetry(t, 0.4, 0.0, 0.0, 0.0, 0.05, 0.0, 0.0, True, True,
                             link_delay_s=delay_s)  # fmt: skip
        a.step(obs, drifting, None, t)
        t += 0.05
    assert (a.phase == Phase.LAND) == lands, [str(c) for c in a.machine.history]


def _swinging_over_the_pad(reported_delay_s: float) -> list[float]:
    """ALIGN over the pad at 1.2 m, swinging forward and back (0.15 m, 1.3 s period) with a
    velocity estimate that is exact, over a link 200 ms long each way: each frame shows
    the vehicle 0.2 s later than the telemetry arriving with it. The telemetry reports the
    link's delay as ``reported_delay_s`` (0: as if it had none, the frames compared with
    the telemetry of their arrival). The velocity fix's forward correction at every tick
    once it has one."""
    from control.geometry import pad_offset_level

    a = in_phase(Phase.ALIGN)
    depth = 1.2 - DOWN_GEOMETRY.position_body_m[2]
    probe = pad_offset_level(DOWN_GEOMETRY, 0.0, 0.1, depth)
    assert probe is not None
    per_v = probe[0] / 0.1  # forward metres per unit of image v (level, small angles)
    w, amp = 2 * math.pi / 1.3, 0.15
    fixes = []
    for k in range(1, 120):
        t = 0.5 + k / 30
        told = Telemetry(t, 1.2, amp * math.sin(w * t), 0.0, 0.0, amp * w * math.cos(w * t),
                         0.0, 0.0, True, True, link_delay_s=reported_delay_s)  # fmt: skip
        seen = -amp * math.sin(w * (t + 0.2)) / per_v  # the frame: the vehicle 0.2 s on
        a.step(Observation(CameraName.DOWN, 0.0, seen, 0.05, 0.9, t), told, None, t)
        fix = a._pad_rate.correction(t)
        if fix is not None:
            fixes.append(fix[0])
    return fixes


def test_the_velocity_fix_waits_for_the_telemetry_of_the_frames_moment() -> None:
    """The estimate is exact, so the fix should stay near zero. Compared with the telemetry
    that arrives with each frame, 0.2 s old, it takes the swing's change of velocity over
    the delay for an error of the estimate (about 0.4 m/s here); compared with the
    telemetry of the frame's own moment, once that has arrived, it stays small."""
    waiting = np.abs(_swinging_over_the_pad(0.2))
    at_arrival = np.abs(_swinging_over_the_pad(0.0))
    print(f"fix |max|: waiting {waiting.max():.3f} m/s, at arrival {at_arrival.max():.3f} m/s")
    assert len(waiting) > 60 and at_arrival.max() > 0.25
    assert waiting.max() < 0.3 * at_arrival.max()


def _tilted(now: float, roll: float, north: float) -> Telemetry:
    return Telemetry(
        now, 1.2, north, 0.0, 0.0, 0.0, 0.0, 0.0, True, True, roll_rad=roll, pitch_rad=0.0
    )


def test_a_late_frame_is_placed_with_the_attitude_and_position_of_its_capture() -> None:
    """Frames reach the tick ~0.1 s after their exposure: the pad is placed with the roll
    and the position the vehicle had then, not with the newest telemetry."""
    seen = Observation(CameraName.DOWN, 0.2, 0.1, 0.01, 0.9, stamp_s=0.0)
    late = Autonomy()
    late.step(None, _tilted(0.0, 0.08, 0.0), None, 0.0)  # the frame's exposure
    late.step(seen, _tilted(0.1, 0.0, 0.05), None, 0.1)  # it arrives a tick later
    at_once = Autonomy()
    at_once.step(seen, _tilted(0.0, 0.08, 0.0), None, 0.0)
    assert late.estimate is not None and at_once.estimate is not None
    assert late.estimate.north_m == pytest.approx(at_once.estimate.north_m, abs=1e-9)
    assert late.estimate.east_m == pytest.approx(at_once.estimate.east_m, abs=1e-9)
    # placed with the newest telemetry instead, the pad would be 10 cm elsewhere
    naive = Autonomy()
    naive.step(seen, _tilted(0.1, 0.0, 0.05), None, 0.1)
    assert naive.estimate is not None
    moved = math.hypot(naive.estimate.north_m - late.estimate.north_m,
                       naive.estimate.east_m - late.estimate.east_m)  # fmt: skip
    assert moved > 0.05


def test_an_error_in_a_tick_hovers_counts_and_logs_or_raises_when_strict(
    caplog: pytest.LogCaptureFixture,
) -> None:
    from unittest import mock

    a = Autonomy()
    with mock.patch.object(Autonomy, "_step", side_effect=ZeroDivisionError("boom")):
        d = a.step(None, tel(0.0), None, 0.0)
    assert d.setpoint.forward_m_s == 0.0 and any("autonomy error" in r for r in d.reasons)
    assert a.errors == 1 and "ZeroDivisionError: boom" in caplog.text
    strict = Autonomy(strict=True)
    with (
        mock.patch.object(Autonomy, "_step", side_effect=ZeroDivisionError("boom")),
        pytest.raises(ZeroDivisionError),
    ):
        strict.step(None, tel(0.0), None, 0.0)


def test_frames_seen_while_the_link_is_lost_do_not_move_the_pad_estimate() -> None:
    """In an outage the position is the last one heard while the vehicle drifts on: a pad
    placed with it would be off by the drift (1.4 m after a 10 s blackout), and the
    downward camera would then look for it in the wrong place for the rest of the flight."""
    a = Autonomy()
    seen = Observation(CameraName.FORWARD, 0.0, 0.3, 0.01, 0.9, stamp_s=0.0)
    a.step(seen, _tilted(0.0, 0.0, 0.0), None, 0.0)
    assert a.estimate is not None
    before = (a.estimate.north_m, a.estimate.east_m)
    t = 0.1
    for _ in range(20):  # the link is lost; the camera still sees the pad, nearer each frame
        obs = Observation(CameraName.FORWARD, 0.0, 0.5, 0.02, 0.9, stamp_s=t)
        stale = Telemetry(t, 1.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, True, True, link_ok=False)
        a.step(obs, stale, None, t)
        t += 0.1
    assert (a.estimate.north_m, a.estimate.east_m) == before
    heard = Observation(CameraName.FORWARD, 0.0, 0.5, 0.02, 0.9, stamp_s=t)
    a.step(heard, _tilted(t, 0.0, 1.0), None, t)  # heard again: frames place the pad again
    assert (a.estimate.north_m, a.estimate.east_m) != before


def test_frames_seen_while_no_new_position_arrives_do_not_move_the_pad_estimate() -> None:
    """The link goes silent before it counts as lost (1.5 s with ArduPilot): once the last
    position report is older than ``max_pose_age_s``, frames stop placing the pad."""
    a = Autonomy()
    a.step(Observation(CameraName.FORWARD, 0.0, 0.3, 0.01, 0.9, stamp_s=0.0),
           _tilted(0.0, 0.0, 0.0), None, 0.0)  # fmt: skip
    assert a.estimate is not None
    frozen = _tilted(0.0, 0.0, 0.0)  # the same report (stamp 0) over and over
    placed = []
    for i in range(1, 21):
        t = 0.05 * i
        a.step(Observation(CameraName.FORWARD, 0.0, 0.5, 0.02, 0.9, stamp_s=t), frozen, None, t)
        placed.append((round(t, 2), a.estimate.north_m))
    moving = [n for t, n in placed if t <= 0.5]
    still = [n for t, n in placed if t > 0.55]
    assert len(set(moving)) > 1, placed  # fresh enough: the estimate follows the frames
    assert len(set(still)) == 1, placed  # stale: it stays where it was


@pytest.mark.parametrize(
    ("north_m", "dropped"),
    [(0.2, True), (0.35, True), (1.5, False)],  # the downward view at 1 m reaches 0.375 m
)
def test_a_switch_that_finds_nothing_over_the_estimate_drops_it(
    north_m: float, dropped: bool
) -> None:
    """After a long outage a wrong pad estimate sent every SEARCH back to the same empty
    spot (SEARCH -> SWITCH -> LOST -> SEARCH until the flight's limit). A SWITCH that
    hovered over the estimate with nothing in the downward view forgets it; one that had
    not got there keeps it."""
    a = Autonomy()
    a.start(0.0)
    a.machine.go(Phase.SWITCH, "test", 0.0)
    a.estimate = PadEstimate(north_m, 0.0, 0.0, CameraName.FORWARD)
    timeout = a.config.mission.timeouts.switch_s
    d = a.step(None, tel(timeout + 0.5, alt=1.0), None, timeout + 0.5)
    assert d.phase == Phase.LOST
    assert (a.estimate is None) == dropped
    t = timeout + 0.5 + a.config.mission.search_after_s + 0.5
    d = a.step(None, tel(t, alt=1.5), None, t)  # carries the last tick's events
    assert any("estimate dropped" in e for e in d.events) == dropped, d.events
    assert d.phase == Phase.SEARCH
    d = a.step(None, tel(t + 0.1, alt=1.5), None, t + 0.1)
    assert d.phase == (Phase.SEARCH if dropped else Phase.SWITCH)


def _fly_with_a_wandering_estimate(feedforward_max_m_s: float, seed: int) -> tuple[float, int]:
    """Seconds to land and DESCEND -> ALIGN drifts, with PX4 SIH's wandering estimate."""
    from control.guidance import CentringConfig

    rng = np.random.default_rng(SEED + seed)
    world = World(pad_north_m=4.0, noise_px=0.5, v_error_m_s=0.2, v_error_seed=seed)
    centring = CentringConfig(estimate_feedforward_max_m_s=feedforward_max_m_s)
    a = Autonomy(AutonomyConfig(centring=centring))
    decisions = fly(a, world, 150.0, rng)
    assert decisions[-1].phase == Phase.LANDED, [str(c) for c in a.machine.history]
    drifts = sum("drifted off centre" in c.reason for c in a.machine.history)
    return len(decisions) / 30.0, drifts


def test_setpoints_fly_through_a_velocity_estimate_that_wanders() -> None:
    """PX4 SIH's velocity estimate wanders about 0.3 m/s off the truth (2 s correlation),
    and its velocity loop holds the estimate, not the truth, at the setpoint: over the pad
    the vehicle drifted, and DESCEND went back to ALIGN again and again. The downward camera
    measures the error (``OffsetRate``) and the setpoint subtracts it."""
    seeds = range(4)
    with_ff = [_fly_with_a_wandering_estimate(0.5, s) for s in seeds]
    without = [_fly_with_a_wandering_estimate(0.0, s) for s in seeds]
    print("with:", with_ff, "without:", without)
    assert sum(d for _, d in with_ff) < sum(d for _, d in without)
    assert np.median([t for t, _ in with_ff]) < np.median([t for t, _ in without])


def test_a_switch_over_the_estimate_with_nothing_in_view_climbs_to_see_wider() -> None:
    a = Autonomy()
    a.start(0.0)
    a.machine.go(Phase.SWITCH, "test", 0.0)
    a.estimate = PadEstimate(1.5, 0.0, 0.0, CameraName.FORWARD)
    far = a.step(None, tel(0.1, alt=1.2), None, 0.1)  # not there yet: the align height
    assert far.setpoint.forward_m_s > 0.0 and far.setpoint.down_m_s == pytest.approx(0.0)
    a.estimate = PadEstimate(0.1, 0.0, 0.0, CameraName.FORWARD)
    arrived = a.step(None, tel(0.2, alt=1.2), None, 0.2)  # the detector gets a moment
    assert arrived.setpoint.down_m_s == pytest.approx(0.0)
    t = 0.2 + a.config.mission.switch_look_after_s
    over = a.step(None, tel(t, alt=1.2), None, t)
    assert over.setpoint.down_m_s < -0.3, over.reasons  # climbing towards 2.5 m
    assert any("see wider" in r for r in over.reasons)


def scan_until_backing(a: Autonomy, stall: tuple[float, float] = (0.0, 0.0)) -> float:
    """Ticks of a SEARCH whose vehicle turns at the scan's rate (no frames while ``stall``
    lasts): when the first back-off came."""
    for i in range(1, 400):
        now = 0.1 * i
        turned = replace(tel(now, alt=1.5), yaw_rad=math.remainder(0.4 * now, 2 * math.pi))
        d = a.step(None, turned, None, now, frame=not stall[0] <= now < stall[1])
        if d.setpoint.forward_m_s < 0.0:
            assert d.phase == Phase.SEARCH and d.setpoint.yaw_rate_rad_s == 0.0
            return now
        assert d.setpoint.yaw_rate_rad_s > 0.0 and d.setpoint.forward_m_s == 0.0
    raise AssertionError("no back-off in 40 s")


def test_a_search_with_no_estimate_backs_off_after_a_full_turn() -> None:
    a = Autonomy()
    a.start(0.0)
    a.machine.go(Phase.SEARCH, "test", 0.0)
    assert scan_until_backing(a) == pytest.approx(2 * math.pi / 0.4, abs=0.25)
    a.estimate = PadEstimate(3.0, 3.0, 17.0, CameraName.FORWARD)
    towards = a.step(None, tel(17.1, alt=1.5), None, 17.1)  # with an estimate: no backing
    assert towards.setpoint.forward_m_s == 0.0 and towards.setpoint.yaw_rate_rad_s != 0.0


def test_a_second_full_turn_with_nothing_seen_flies_round_the_take_off_point() -> None:
    a = Autonomy()
    a.start(0.0)
    a.machine.go(Phase.SEARCH, "test", 0.0)
    south = replace(tel(0.0, alt=1.5), north_m=-3.0)  # 3 m south of the take-off point
    legs: list[tuple[Decision, float]] = []
    for i in range(1, 600):
        now, yaw = 0.1 * i, math.remainder(0.4 * 0.1 * i, 2 * math.pi)
        d = a.step(None, replace(south, stamp_s=now, yaw_rad=yaw), None, now)
        if d.setpoint.yaw_rate_rad_s == 0.0 and (not legs or legs[-1][0].reasons != d.reasons):
            legs.append((d, yaw))
        if len(legs) == 2:
            break
    assert legs[0][0].reasons[0] == "search: a full turn saw nothing, backing off"
    second, yaw = legs[1]
    assert second.reasons[0].startswith(
        "search: 2 full turns saw nothing, looking from (1.2, -2.2)"
    )
    sp = second.setpoint  # towards (1.25, -2.17) from (-3, 0)
    assert math.hypot(sp.forward_m_s, sp.right_m_s) == pytest.approx(0.4)
    dn, de = local_from_body(sp.forward_m_s, sp.right_m_s, yaw)
    assert math.atan2(de, dn) == pytest.approx(math.atan2(-2.165, 4.25), abs=0.01)


def test_a_search_counts_no_turn_without_frames_nor_one_the_vehicle_did_not_make() -> None:
    stalled = Autonomy()
    stalled.start(0.0)
    stalled.machine.go(Phase.SEARCH, "test", 0.0)
    assert scan_until_backing(stalled, stall=(3.0, 7.4)) == pytest.approx(15.71 + 4.4, abs=0.25)
    still = Autonomy()  # velocity control not yet taken: frames, but the heading stays
    still.start(0.0)
    still.machine.go(Phase.SEARCH, "test", 0.0)
    for i in range(1, 300):
        d = still.step(None, tel(0.1 * i, alt=1.5), None, 0.1 * i)
        assert d.setpoint.forward_m_s == 0.0
    assert d.reasons[0] == "search: yaw scan (0 deg of a full turn with frames)"


@pytest.mark.parametrize(
    ("frames", "gap", "approach_at"),
    [
        ("XXX", 1, 2),  # three in a row
        ("X.X.X", 1, 4),  # a far pad found in every other frame (PX4 SIH at 6 m)
        ("X.X..X.XX", 1, 8),  # two misses in a row begin the run again
        ("X.X.X.X", 0, None),  # no gap allowed: never three in a row
        ("XX..XX", 1, None),
    ],
)
def test_a_run_of_sightings_bridges_single_missed_frames(
    frames: str, gap: int, approach_at: int | None
) -> None:
    """SEARCH -> APPROACH after ``seen_frames_to_approach`` frames with the pad, in a run
    that ``seen_gap_frames`` frames in a row without it do not break."""
    base = AutonomyConfig()
    a = Autonomy(replace(base, mission=replace(base.mission, seen_gap_frames=gap)))
    a.start(0.0)
    a.machine.go(Phase.SEARCH, "test", 0.0)
    approached = None
    for i, frame in enumerate(frames):
        now = 0.05 * (i + 1)
        obs = Observation(CameraName.FORWARD, 0.0, 0.3, 0.01, 0.9, now) if frame == "X" else None
        d = a.step(obs, tel(now, 1.5), None, now)
        if d.phase == Phase.APPROACH and approached is None:
            approached = i
    assert approached == approach_at


@pytest.mark.parametrize(
    ("estimate_ne", "closes_in"),
    [((5.0, 0.0), True), ((5.0, 1.0), True), ((-5.0, 0.0), False), ((0.0, 5.0), False)],
)
def test_a_search_facing_an_estimate_it_cannot_see_closes_in(
    estimate_ne: tuple[float, float], closes_in: bool
) -> None:
    """Facing the estimate of a far sighting, with nothing seen since, a SEARCH flies to
    it after ``search_close_in_after_s``; not facing it, it only turns to it."""
    a = Autonomy()
    a.start(0.0)
    a.machine.go(Phase.SEARCH, "test", 0.0)
    a.step(Observation(CameraName.FORWARD, 0.0, 0.3, 0.01, 0.9, 0.0), tel(0.0, 1.5), None, 0.0)
    a.estimate = PadEstimate(*estimate_ne, 0.0, CameraName.FORWARD)
    m = a.config.mission
    early = a.step(None, tel(m.search_close_in_after_s - 0.5, 1.5), None, 3.5)
    assert early.setpoint.forward_m_s == 0.0 and early.setpoint.right_m_s == 0.0
    t = m.search_close_in_after_s + 0.5
    late = a.step(None, tel(t, 1.5), None, t)
    assert late.phase == Phase.SEARCH
    speed = math.hypot(late.setpoint.forward_m_s, late.setpoint.right_m_s)
    if closes_in:
        assert late.setpoint.forward_m_s > 0.0 and speed <= m.search_close_in_m_s + 1e-9
        assert any("closing in" in r for r in late.reasons), late.reasons
    else:
        assert speed == 0.0 and late.setpoint.yaw_rate_rad_s != 0.0, late.reasons


def _touchdown_with_a_wandering_estimate(camera: bool, seed: int) -> tuple[float, Autonomy]:
    """Where a landing touches down (m from the pad centre) with PX4 SIH's wandering
    estimate: handed to the autopilot's LAND at the touchdown height, or flown to the
    ground under the camera."""
    from dataclasses import replace

    from control.mission import MissionConfig

    rng = np.random.default_rng(SEED + seed)
    world = World(pad_north_m=4.0, noise_px=0.5, v_error_m_s=0.2, v_error_seed=seed)
    a = Autonomy(AutonomyConfig(mission=replace(MissionConfig(), camera_touchdown=camera)))
    decisions = fly(a, world, 150.0, rng)
    assert decisions[-1].phase == Phase.LANDED, [str(c) for c in a.machine.history]
    asked = any(d.request == VehicleRequest.LAND for d in decisions)
    assert asked != camera  # under the camera the autopilot is never asked to land
    return math.hypot(world.north_m - world.pad_north_m, world.east_m - world.pad_east_m), a


def test_a_touchdown_under_the_camera_does_not_drift_with_the_estimate() -> None:
    """The autopilot's LAND holds its position estimate, which wanders with the velocity
    estimate's error (PX4 SIH's drifted 0.12-0.16 m/s on the way down); flown to the
    ground under the camera, the centring keeps correcting until the pad leaves the view."""
    seeds = range(6)
    camera = [_touchdown_with_a_wandering_estimate(True, s)[0] for s in seeds]
    autopilot = [_touchdown_with_a_wandering_estimate(False, s)[0] for s in seeds]
    print("camera:", np.round(camera, 3), "autopilot:", np.round(autopilot, 3))
    assert np.median(camera) < np.median(autopilot)


def test_a_touchdown_under_the_camera_descends_through_the_floor_and_blind() -> None:
    """In LAND under the camera the envelope's floor does not stop the descent, and with
    the pad out of view (too close) the vehicle goes straight down."""
    from dataclasses import replace

    from control.mission import MissionConfig

    config = AutonomyConfig(mission=replace(MissionConfig(), camera_touchdown=True))
    a = Autonomy(config)
    a.start(0.0)
    a.machine.go(Phase.LAND, "test", 0.0)
    low = a.step(None, tel(0.1, alt=0.1), None, 0.1)
    rate = config.mission.camera_blind_m_s
    assert low.setpoint.down_m_s == pytest.approx(rate), low.reasons
    assert (low.setpoint.forward_m_s, low.setpoint.right_m_s) == (0.0, 0.0)
    assert any("descending straight" in r for r in low.reasons)
    assert low.request != VehicleRequest.LAND
    handed = in_phase(Phase.LAND)  # the autopilot's LAND: the floor stops our descent
    d = handed.step(None, tel(0.1, alt=0.1), None, 0.1)
    assert d.setpoint.down_m_s <= 0.0


def test_a_land_command_under_the_pilots_authority_is_the_autopilots_landing() -> None:
    """The touchdown under the camera is flown by the autonomy's setpoints; while the pilot
    has authority (here its deadman hovers: no input since the takeover) a land command
    asks the autopilot to land, and so does a land command in a LAND the autonomy began
    under the camera before the pilot took over. With the autonomy flying, no request."""
    from dataclasses import replace

    from control.mission import MissionConfig

    config = AutonomyConfig(mission=replace(MissionConfig(), camera_touchdown=True))
    stick = PilotInput(0.0, 0.9, 0.0, 0.0, 1.0)
    a = Autonomy(config)
    a.start(0.0)
    a.machine.go(Phase.APPROACH, "test", 0.0)
    assert a.step(None, tel(1.0), stick, 1.0).authority == Authority.PILOT
    hover = a.step(None, tel(2.0), None, 2.0)
    assert "deadman: no pilot input, hover" in hover.reasons
    assert a.command("land", {}, 2.1).ok and a.phase == Phase.LAND
    assert a.step(None, tel(2.2), None, 2.2).request == VehicleRequest.LAND

    b = Autonomy(config)
    b.start(0.0)
    b.machine.go(Phase.DESCEND, "test", 0.0)
    assert b.command("land", {}, 0.5).ok
    assert b.step(None, tel(0.6), None, 0.6).request is None  # the autonomy flies it down
    assert b.step(None, tel(1.0), stick, 1.0).authority == Authority.PILOT
    assert b.command("land", {}, 2.1).ok and b.phase == Phase.LAND
    assert b.step(None, tel(2.2), None, 2.2).request == VehicleRequest.LAND
    again = b.command("land", {}, 2.3)  # requested now: the usual refusal
    assert not again.ok and "already" in again.message


def test_the_blind_touchdown_still_subtracts_the_estimates_last_error() -> None:
    """The autopilot holds its estimate at the setpoint: with the pad too close to see, a
    zero setpoint would fly the estimate's error, so the last measured correction is still
    taken off for ``camera_blind_hold_s`` after its frame, then no more."""
    from dataclasses import replace

    from control.mission import MissionConfig

    config = AutonomyConfig(mission=replace(MissionConfig(), camera_touchdown=True))
    a = Autonomy(config)
    a.start(0.0)
    a.machine.go(Phase.LAND, "test", 0.0)
    # the camera sees the vehicle move forward at 0.2 m/s for 3 s, told 0 (long enough for
    # the correction's prior spread after a fresh start to have given way to its own)
    for i in range(90):
        a._pad_rate.update(0.3 - 0.2 * i / 30, 0.0, 0.0, i / 30)
    seen_at = 89 / 30
    hold = config.mission.camera_blind_hold_s
    blind = a.step(None, tel(seen_at + 0.8, alt=0.1), None, seen_at + 0.8)
    assert any("descending straight" in r for r in blind.reasons)
    assert blind.setpoint.forward_m_s == pytest.approx(-0.2, abs=0.02)  # less the error
    later = a.step(None, tel(seen_at + hold + 0.1, alt=0.1), None, seen_at + hold + 0.1)
    assert (later.setpoint.forward_m_s, later.setpoint.right_m_s) == (0.0, 0.0)


def _touchdown_pushed_east(
    east_m: float, v_right_m_s: float = 0.0, link_delay_s: float = 0.0
) -> list[Decision]:
    """LAND under the camera: five frames of the pad below at 0.3 m, then none while the
    autopilot reports the vehicle ``east_m`` east of where it was (moving east at
    ``v_right_m_s``, over a link ``link_delay_s`` long one way), at 0.45 s (the newest frame
    still the mission's) and 2.0 s (the pad out of view)."""
    from dataclasses import replace

    from control.mission import MissionConfig

    config = AutonomyConfig(mission=replace(MissionConfig(), camera_touchdown=True))
    a = Autonomy(config)
    a.start(0.0)
    a.machine.go(Phase.LAND, "test", 0.0)
    for i in range(5):
        t = i / 30
        a.step(Observation(CameraName.DOWN, 0.0, 0.0, 0.2, 0.9, t), tel(t, alt=0.3), None, t)
    out = []
    for t, alt in ((0.45, 0.2), (2.0, 0.1)):
        pushed = Telemetry(t, alt, 0.0, east_m, 0.0, 0.0, v_right_m_s, 0.0, True, True,
                           link_delay_s=link_delay_s)  # fmt: skip
        out.append(a.step(None, pushed, None, t))
    return out


def test_the_touchdown_under_the_camera_leads_the_links_delay() -> None:
    """The position is the link's delay old and the setpoint arrives as late: moving east,
    the vehicle is flown back as from where it will be then (twice the delay on)."""
    near, far = _touchdown_pushed_east(0.1, 0.2), _touchdown_pushed_east(0.1, 0.2, 0.2)
    for n, f in zip(near, far, strict=True):
        assert f.setpoint.right_m_s < n.setpoint.right_m_s - 0.05, (n.reasons, f.reasons)


def test_the_touchdown_under_the_camera_holds_over_where_the_frame_placed_the_pad() -> None:
    """Down to the ground under the camera the pad is where the newest frame placed it in
    the autopilot's local frame, against the position reported since: pushed 0.15 m east
    after the last frame, the vehicle is flown back west, while that frame is still fresh
    enough for the mission and, blind (straight down), 2 s after it."""
    still, pushed = _touchdown_pushed_east(0.0), _touchdown_pushed_east(0.15)
    for s, p in zip(still, pushed, strict=True):
        assert p.phase == Phase.LAND
        assert p.setpoint.right_m_s < s.setpoint.right_m_s - 0.1, (s.reasons, p.reasons)
        assert p.setpoint.forward_m_s == pytest.approx(s.setpoint.forward_m_s, abs=0.02)
    blind = pushed[-1]
    assert blind.setpoint.down_m_s == pytest.approx(AutonomyConfig().mission.camera_blind_m_s)
    assert any("descending over where it was" in r for r in blind.reasons), blind.reasons


@pytest.mark.parametrize("camera", [True, False])
def test_the_touchdown_under_the_camera_starts_without_the_integral_taken_up_above(
    camera: bool,
) -> None:
    """The centring integral taken up in DESCEND is dropped at LAND under the camera (it
    flew the vehicle through the centre and on); DESCEND -> ALIGN keeps it."""
    from dataclasses import replace

    from control.mission import MissionConfig

    config = AutonomyConfig(mission=replace(MissionConfig(), camera_touchdown=camera))
    a = in_phase(Phase.DESCEND, config)
    a._integral = (0.15, -0.1)
    a._go(Phase.LAND, "test", 0.1)
    assert a._integral == ((0.0, 0.0) if camera else (0.15, -0.1))
    b = in_phase(Phase.DESCEND, config)
    b._integral = (0.15, -0.1)
    b._go(Phase.ALIGN, "test", 0.1)
    assert b._integral == (0.15, -0.1)


@pytest.mark.parametrize(
    ("ranged", "sees_pad", "phase", "height"),
    [
        (True, True, Phase.DESCEND, 0.8),  # a rangefinder over the box: above its face
        (False, True, Phase.DESCEND, 0.5),  # above the take-off point: the box comes off
        (True, False, Phase.DESCEND, 0.5),  # a range past the pad to the floor: likewise
        (False, True, Phase.ALIGN, 0.5),
        (False, True, Phase.LAND, 0.5),
        (False, True, Phase.SWITCH, 0.8),  # not yet over the pad: as reported
        (False, True, Phase.APPROACH, 0.8),
    ],
)
def test_heights_over_the_pad_are_above_its_face(
    ranged: bool, sees_pad: bool, phase: Phase, height: float
) -> None:
    from dataclasses import replace

    from control.guidance import GuidanceConfig

    config = AutonomyConfig(guidance=replace(GuidanceConfig(), rangefinder_sees_pad=sees_pad))
    a = Autonomy(config)
    a.machine.go(phase, "test", 0.0)
    t = Telemetry(0.0, 0.8, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, True, True, ranged=ranged)
    assert a._height_over_pad(t).altitude_m == pytest.approx(height)
