"""The closed-loop harness: scenario draws, the autopilot shell, perception, whole flights.

Seeds are fixed in each test (printed in the ids). Controllers here are test fakes of the
autonomy port; the real detector, renderer and vehicle model do the rest.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from control.signals import (
    Authority,
    CameraName,
    Decision,
    Mode,
    Observation,
    Phase,
    PilotInput,
    Setpoint,
    Telemetry,
    VehicleRequest,
)
from sim.closedloop import (
    DEFAULT_SCENARIO,
    AutopilotShell,
    EpisodeOptions,
    RenderedCameras,
    ScenarioConfig,
    ScenarioError,
    draw_flight,
    run_episode,
    telemetry_of,
)
from sim.vehicle import VehicleModel


def _decision(
    sp: Setpoint | None = None,
    request: VehicleRequest | None = None,
    phase: Phase = Phase.APPROACH,
    camera: CameraName = CameraName.DOWN,
) -> Decision:
    sp = sp if sp is not None else Setpoint()
    return Decision(sp, phase, Mode.AUTONOMOUS, Authority.AUTONOMY, camera, request=request)


class TruthLander:
    """Flies by telemetry to the pad it was told about, then asks the autopilot to land."""

    def __init__(self, pad_from_start_ne: tuple[float, float]) -> None:
        self.pad = pad_from_start_ne
        self.seen: list[Observation | None] = []
        self.landing = False

    def step(
        self,
        observation: Observation | None,
        telemetry: Telemetry,
        pilot: PilotInput | None,
        now_s: float,
    ) -> Decision:
        self.seen.append(observation)
        if not telemetry.in_air and telemetry.altitude_m < 0.05 and now_s < 1.0:
            return _decision(request=VehicleRequest.TAKEOFF, phase=Phase.TAKEOFF)
        dn, de = self.pad[0] - telemetry.north_m, self.pad[1] - telemetry.east_m
        c, s = math.cos(telemetry.yaw_rad), math.sin(telemetry.yaw_rad)
        fwd, right = c * dn + s * de, -s * dn + c * de
        self.landing = self.landing or (math.hypot(dn, de) < 0.08 and telemetry.altitude_m < 1.3)
        if self.landing:
            return _decision(request=VehicleRequest.LAND, phase=Phase.LAND)
        k = 0.8
        sp = Setpoint(
            max(-1.0, min(1.0, k * fwd)),
            max(-1.0, min(1.0, k * right)),
            0.8 * (telemetry.altitude_m - 1.0),
            0.0,
        )
        return _decision(sp, phase=Phase.ALIGN if telemetry.altitude_m > 0.5 else Phase.TAKEOFF)


def _truth_lander_factory(seed: int, scenario: ScenarioConfig = DEFAULT_SCENARIO):  # type: ignore[no-untyped-def]
    setup = draw_flight(scenario, seed)
    pn, pe = scenario.pad_center_ne_m
    pad = (pn - setup.start_north_m, pe - setup.start_east_m)
    return lambda rng: TruthLander(pad)


SHORT = replace(DEFAULT_SCENARIO, start_distance_m=(3.0, 3.5), max_flight_s=40.0)


def test_default_scenario_is_the_issue_s() -> None:
    s = DEFAULT_SCENARIO
    assert s.start_distance_m == (3.0, 8.0) and s.start_height_m == 0.0
    assert (s.wind_speed_m_s, s.gust_sigma_m_s, s.gust_correlation_s) == (1.0, 0.4, 2.0)
    r = s.realism
    assert r.noise is not None and r.motion_blur is not None and r.exposure is not None
    for seed in range(50):
        f = draw_flight(s, seed)
        assert 3.0 <= f.start_distance_m <= 8.0
        wind = f.vehicle.wind
        assert math.hypot(wind.steady_north_m_s, wind.steady_east_m_s) == pytest.approx(1.0)
        assert wind.gust_model == "gauss_markov" and wind.gust_sigma_m_s == 0.4
    assert draw_flight(s, 7) == draw_flight(s, 7)
    assert draw_flight(s, 7) != draw_flight(s, 8)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"start_distance_m": (5.0, 3.0)}, "start_distance_m"),
        ({"wind_speed_m_s": -1.0}, "wind_speed_m_s"),
        ({"camera_rate_hz": 0.0}, "camera_rate_hz"),
        ({"start_distance_m": (3.0, 20.0)}, "geofence"),
    ],
)
def test_bad_scenarios_say_how_to_fix(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ScenarioError, match=message):
        ScenarioConfig(**kwargs)  # type: ignore[arg-type]


def test_shell_takes_off_holds_and_lands_disarming() -> None:
    model = VehicleModel()
    shell = AutopilotShell(model)
    state = model.initial_state()
    for _ in range(40):  # 8 s of take-off at 5 Hz decisions
        state = model.advance(
            state, shell.command(_decision(request=VehicleRequest.TAKEOFF), state), 40
        )
        shell.after_step(state)
    assert shell.armed and shell.behaviour == "hold"
    assert -state.down_m == pytest.approx(1.5, abs=0.12)
    t0, h0 = state.time_s, -state.down_m
    times = []
    while not shell.landed and state.time_s < t0 + 10.0:
        state = model.advance(
            state,
            shell.command(_decision(request=VehicleRequest.LAND, phase=Phase.LAND), state),
            20,
        )
        shell.after_step(state)
        times.append(state.time_s)
    assert shell.landed and not shell.armed
    td = state.last_touchdown
    assert td is not None and math.hypot(td.north_m, td.east_m) < 0.05
    descent_s = td.time_s - t0
    assert h0 / descent_s == pytest.approx(0.7, rel=0.25)  # PX4's MPC_LAND_SPEED


def test_shell_streams_setpoints_and_refuses_non_finite_ones() -> None:
    model = VehicleModel()
    shell = AutopilotShell(model)
    state = model.initial_state(height_above_surface_m=1.5)
    shell.armed, shell.behaviour = True, "hold"
    for _ in range(30):
        state = model.advance(state, shell.command(_decision(Setpoint(forward_m_s=1.0)), state), 20)
    assert state.v_north_m_s == pytest.approx(1.0, abs=0.1)  # yaw 0: forward is north
    state = model.advance(state, shell.command(_decision(Setpoint(right_m_s=math.nan)), state), 400)
    assert shell.rejected_setpoints == 1 and shell.behaviour == "hold"
    assert abs(state.v_north_m_s) < 0.1 and abs(state.v_east_m_s) < 0.1


@pytest.mark.parametrize(("down_m_s", "lands"), [(0.3, True), (0.0, False)])
def test_shell_detects_a_landing_flown_down_with_setpoints(down_m_s: float, lands: bool) -> None:
    """PX4's land detector works in offboard too (PX4 SIH flown down onto the ground with
    velocity setpoints was landed and disarmed): resting while the setpoint descends."""
    model = VehicleModel()
    shell = AutopilotShell(model)
    state = model.initial_state(height_above_surface_m=0.3)
    shell.armed, shell.behaviour = True, "offboard"
    for _ in range(50):  # 5 s at 10 Hz decisions
        state = model.advance(
            state, shell.command(_decision(Setpoint(down_m_s=down_m_s)), state), 40
        )
        shell.after_step(state)
    assert shell.landed == lands and shell.armed != lands


def test_telemetry_is_relative_to_the_take_off_point_and_the_surface_below() -> None:
    model = VehicleModel(draw_flight(DEFAULT_SCENARIO, 0).vehicle)
    state = model.initial_state(north_m=0.1, east_m=0.0, height_above_surface_m=1.0)
    tel = telemetry_of(model, state, (2.0, 3.0), armed=True)
    assert tel.altitude_m == pytest.approx(1.0)  # over the box top
    assert (tel.north_m, tel.east_m) == pytest.approx((-1.9, -3.0))
    assert tel.in_air and tel.armed


def test_the_rig_translates_a_real_detection_into_an_observation() -> None:
    rng = np.random.default_rng(3)
    rig = RenderedCameras(DEFAULT_SCENARIO, rng)
    model = VehicleModel(draw_flight(DEFAULT_SCENARIO, 0).vehicle)
    state = model.initial_state(
        north_m=0.15, east_m=-0.1, yaw_rad=0.4, height_above_surface_m=1.2, rng=rng
    )
    obs, sight = rig.see(CameraName.DOWN, state, rng)
    frame = rig.last_frame
    assert obs is not None and sight.detected and sight.pad_in_view and frame is not None
    assert obs.camera is CameraName.DOWN and obs.stamp_s == frame.time_s
    assert sight.true_offset is not None
    assert obs.u == pytest.approx(sight.true_offset[0], abs=0.02)
    assert obs.v == pytest.approx(sight.true_offset[1], abs=0.02)
    corners = frame.pad_corners_px
    assert corners is not None
    x, y = corners[:, 0], corners[:, 1]
    true_area = 0.5 * abs(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1))) / (320 * 240)
    assert obs.area == pytest.approx(true_area, rel=0.05)
    assert obs.distance_m is not None and obs.distance_m == pytest.approx(1.2 - 0.03, abs=0.1)
    # looking away: nothing decodable in view, no detection
    state = model.initial_state(
        north_m=4.0, east_m=0.0, yaw_rad=0.0, height_above_surface_m=1.5, rng=rng
    )
    runs = rig.detector_runs
    obs, sight = rig.see(CameraName.FORWARD, state, rng)
    assert obs is None and not sight.pad_visible and not sight.false_detection
    assert rig.detector_runs == runs + 1  # searched all the same


def test_a_flight_lands_on_the_pad_and_is_measured_against_its_centre() -> None:
    seed = 4
    result = run_episode(seed, _truth_lander_factory(seed, SHORT), EpisodeOptions(SHORT))
    assert result.outcome == "landed_on_pad", result.outcome
    assert result.landed and result.on_pad and not result.geofence_breach
    assert result.touchdown_error_m < 0.25  # PX4-style LAND holds the spot against the gusts
    assert result.touchdown_error_m == pytest.approx(
        math.hypot(result.touchdown_north_m, result.touchdown_east_m)
    )
    assert 5.0 < result.time_to_land_s < result.duration_s
    log = result.log
    assert len(log.time_s) == len(log.phase) == log.setpoint.shape[0]
    dt = np.diff(log.frame_s)  # 30 Hz on the 200 Hz physics grid: 6 or 7 steps
    assert np.mean(dt) == pytest.approx(1 / 30, abs=1e-3) and np.all((dt > 0.0299) & (dt < 0.0351))
    # each frame decided on 60-120 ms after its exposure, on the physics grid, in order
    age = log.time_s - log.frame_s
    assert np.all(age >= 0.06 - 1e-9) and np.all(age <= 0.12 + 0.0051)
    assert np.all(np.diff(log.time_s) >= 0.0)
    assert result.false_detections == 0
    # over the pad the real detector saw it in the downward camera
    over = (np.hypot(log.north_m, log.east_m) < 0.1) & (log.altitude_m > 0.6)
    assert over.sum() > 10 and log.detected[over].mean() > 0.9 and log.camera[-1] == "down"


def test_leaving_the_geofence_ends_the_flight() -> None:
    class Runaway:
        def step(self, observation, telemetry, pilot, now_s):  # type: ignore[no-untyped-def]
            if not telemetry.in_air:
                return _decision(request=VehicleRequest.TAKEOFF, phase=Phase.TAKEOFF)
            return _decision(Setpoint(forward_m_s=5.0))

    scenario = replace(SHORT, geofence_radius_m=6.0)
    result = run_episode(1, lambda rng: Runaway(), EpisodeOptions(scenario))
    assert result.outcome == "geofence" and result.geofence_breach and not result.landed
    assert math.isnan(result.touchdown_error_m)


def test_same_seed_same_flight_other_seed_other_flight() -> None:
    scenario = replace(SHORT, max_flight_s=6.0)
    a = run_episode(11, _truth_lander_factory(11, scenario), EpisodeOptions(scenario))
    b = run_episode(11, _truth_lander_factory(11, scenario), EpisodeOptions(scenario))
    c = run_episode(12, _truth_lander_factory(12, scenario), EpisodeOptions(scenario))
    for name in ("time_s", "north_m", "east_m", "altitude_m", "cell", "setpoint"):
        np.testing.assert_array_equal(getattr(a.log, name), getattr(b.log, name))
    assert a.transitions == b.transitions
    assert not np.array_equal(a.log.north_m, c.log.north_m)


def test_max_transitions_stops_the_flight() -> None:
    class Wobble:
        def step(self, observation, telemetry, pilot, now_s):  # type: ignore[no-untyped-def]
            cell = None if observation is None else int(now_s * 10) % 25 + 1
            return Decision(
                Setpoint(),
                Phase.HOLD,
                Mode.AUTONOMOUS,
                Authority.AUTONOMY,
                CameraName.DOWN,
                cell=cell,
                deviation=1 if cell else 3,
            )

    scenario = replace(
        DEFAULT_SCENARIO, start_distance_m=(0.1, 0.2), start_height_m=1.2, max_flight_s=20.0
    )
    result = run_episode(
        2, lambda rng: Wobble(), EpisodeOptions(scenario, max_transitions=12, start_armed=True)
    )
    assert result.outcome == "transitions"
    assert result.transitions.count == 12
