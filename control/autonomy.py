"""One pure autonomy tick for the helipad task: ``Autonomy.step(...) -> Decision``.

``step(observation, telemetry, pilot, now_s)`` runs, in order: the arbiter (pilot takeover,
resume, deadman), perception (image-grid cell and zone, deviation log, near/far, the pad
estimate), the mission phase rule, the phase's guidance law, the optional GPFMORL policy,
the potential-field safety layer, and last the safety envelope. No clock, no I/O; all
randomness comes from the ``rng`` given to the constructor (used only when exploring).

Conventions the shells follow (see also ``/work/plan/AUTONOMY_API.md``):

- Call ``step`` once per camera frame of the camera ``Decision.camera`` asked for, with that
  frame's :class:`Observation` or ``None`` when the detector found nothing. Passing the same
  observation again (same ``stamp_s``) means "no new frame": it is used but not counted.
  Observations from the other camera only refine the pad estimate; older than
  ``guidance.max_observation_age_s`` they are ignored.
- ``telemetry.altitude_m`` is the height above the surface under the vehicle (the box top
  when over the box), like a rangefinder; ``north_m``/``east_m`` are from the take-off point.
- The mission starts from IDLE by :meth:`Autonomy.start` or the ``"takeoff"`` command.
- ``Decision.request`` is an edge: emitted on the tick a vehicle action is first needed
  (take-off on entering TAKEOFF, land on entering LAND, hold on entering HOLD/ABORT) and
  re-emitted every ``mission.request_retry_s`` while take-off or landing has not happened.
- ``Decision.rewards`` is the (goal, danger, lost) reward of the grid transition completed at
  this tick, ``()`` when the marker's state did not change.

``step`` never raises: an internal error gives a hover decision with the reason.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from control.arbiter import Arbiter, ArbiterConfig, clamp_setpoint
from control.drone_policy import DronePolicy, transition_rewards
from control.fuzzy_control import (
    AltitudeConfig,
    AltitudeModeConfig,
    SpeedConfig,
    altitude_climb,
    speed_m_s,
)
from control.geometry import DOWN_GEOMETRY, FORWARD_GEOMETRY, CameraGeometry, pad_offset_level
from control.grid import DeviationLog, GridConfig, Zone, cell_of, zone_of
from control.guidance import (
    CentringConfig,
    GuidanceConfig,
    approach_integral,
    approach_move,
    body_from_local,
    centring_move,
    final_weight,
    local_from_body,
    search_yaw_rate,
    toward_move,
    wrap_pi,
)
from control.history import OffsetRate, TelemetryHistory
from control.mission import (
    FLYING_PHASES,
    MissionConfig,
    MissionFacts,
    PhaseMachine,
    SearchScan,
    camera_for,
    link_lead_s,
    next_phase,
)
from control.near_far import NearFarClassifier, NearFarConfig
from control.safety import FieldConfig, Move, shape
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

log = logging.getLogger(__name__)

__all__ = ["Autonomy", "AutonomyConfig", "CommandResult", "PadEstimate"]

_TRACKING = frozenset({Phase.APPROACH, Phase.ALIGN, Phase.DESCEND, Phase.LAND, Phase.LOST})
_DOWN_PHASES = frozenset({Phase.SWITCH, Phase.ALIGN, Phase.DESCEND, Phase.LAND})
_OVER_PAD = frozenset({Phase.ALIGN, Phase.DESCEND, Phase.LAND})  # the downward camera on it


@dataclass(frozen=True)
class AutonomyConfig:
    """Everything the tick needs, one frozen config per component."""

    grid: GridConfig = field(default_factory=GridConfig)
    safety: FieldConfig = field(default_factory=FieldConfig)
    speed: SpeedConfig = field(default_factory=SpeedConfig)
    altitude: AltitudeConfig = field(default_factory=AltitudeConfig)
    near_far: NearFarConfig = field(default_factory=NearFarConfig)
    mission: MissionConfig = field(default_factory=MissionConfig)
    arbiter: ArbiterConfig = field(default_factory=ArbiterConfig)
    centring: CentringConfig = field(default_factory=CentringConfig)
    guidance: GuidanceConfig = field(default_factory=GuidanceConfig)
    forward_camera: CameraGeometry = FORWARD_GEOMETRY
    down_camera: CameraGeometry = DOWN_GEOMETRY
    learn_online: bool = False  # update the policy from its transitions in flight
    explore: bool = False  # act with GPFMORL's exploration (needs rng) instead of greedily
    policy_step_s: float = 1.0  # a policy step also ends after this long in one cell
    # where the policy flies over the pad (elsewhere the centring law does): the danger ring
    policy_zones: tuple[Zone, ...] = (Zone.DANGER,)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.policy_step_s) and self.policy_step_s > 0.0):
            raise ValueError(f"AutonomyConfig.policy_step_s must be > 0, got {self.policy_step_s}")
        if not set(self.policy_zones) <= {Zone.SAFE, Zone.DANGER}:
            raise ValueError("AutonomyConfig.policy_zones may hold only Zone.SAFE and Zone.DANGER")

    def geometry(self, camera: CameraName) -> CameraGeometry:
        return self.down_camera if camera == CameraName.DOWN else self.forward_camera


@dataclass(frozen=True)
class CommandResult:
    ok: bool
    message: str


@dataclass(frozen=True)
class PadEstimate:
    """The pad's estimated position, metres from the take-off point."""

    north_m: float
    east_m: float
    at_s: float
    camera: CameraName


@dataclass
class _Track:
    """What one camera has seen lately."""

    last_seen_s: float = -math.inf
    last_stamp_s: float = math.nan
    seen_run: int = 0
    missed: int = 0  # frames in a row without the pad since it was last seen
    uv: tuple[float, float] | None = None

    def see(self) -> None:
        """A new frame with the pad."""
        self.seen_run, self.missed = self.seen_run + 1, 0

    def miss(self, gap_frames: int) -> None:
        """A frame (or a tick without one) that did not show the pad."""
        self.missed += 1
        if self.missed > gap_frames:
            self.seen_run = 0

    def restart(self) -> None:
        """Another camera's frame: this one's run begins again."""
        self.seen_run, self.missed = 0, 0


@dataclass
class _PolicyStep:
    state: tuple[float, float] | None = None
    zone: Zone | None = None
    action: int | None = None
    since_s: float = 0.0


def _finite_or(x: float, default: float) -> float:
    return x if math.isfinite(x) else default


class Autonomy:
    """The helipad autonomy: one :meth:`step` per frame, :meth:`command` for operators."""

    def __init__(
        self,
        config: AutonomyConfig | None = None,
        policy: DronePolicy | None = None,
        rng: np.random.Generator | None = None,
        *,
        strict: bool = False,
    ) -> None:
        self.config = config or AutonomyConfig()
        # strict: an error inside a tick is raised (tests, simulations); otherwise the tick
        # hovers, logs the error with its traceback and counts it in ``errors``
        self.strict = strict
        self.errors = 0
        if policy is not None and policy.config.grid != self.config.grid:
            raise ValueError(
                f"the policy was trained on a {policy.config.grid.n}x{policy.config.grid.n} "
                f"grid but the autonomy uses {self.config.grid.n}x{self.config.grid.n}; "
                "pass AutonomyConfig(grid=policy.config.grid) or load a matching policy"
            )
        if self.config.explore and rng is None:
            raise ValueError("AutonomyConfig.explore needs an rng: Autonomy(..., rng=...)")
        self.policy = policy
        self.rng = rng
        self.arbiter = Arbiter(self.config.arbiter)
        self.machine = PhaseMachine(Phase.IDLE, 0.0)
        self.near_far = NearFarClassifier(self.config.near_far)
        self.deviation = DeviationLog()
        self.estimate: PadEstimate | None = None
        self._tracks = {c: _Track() for c in CameraName}
        self._camera = CameraName.FORWARD
        self._lost_camera = CameraName.FORWARD
        self._resume_phase = Phase.SEARCH
        self._pending: list[str] = []
        self._request: tuple[VehicleRequest, float] | None = None
        self._request_due = False
        self._integral = (0.0, 0.0)
        self._centred_since: float | None = None
        self._airborne_since: float | None = None  # TAKEOFF: when it left the ground
        self._low_since: float | None = None
        self._over_estimate_since: float | None = None  # SWITCH: over the estimate, unseen
        self._scan = SearchScan()  # SEARCH with no estimate: the turn so far, the back-off
        self._approach_integral = 0.0
        self._down_offset: tuple[float, float, float] | None = None  # (f, r, at_s)
        # ... and where that frame placed the pad in the autopilot's local frame (n, e, at_s)
        self._down_placed: tuple[float, float, float] | None = None
        self._pad_rate = OffsetRate()  # how wrong the velocity estimate is over the pad
        # downward offsets (f, r, capture stamp) not yet compared with the velocity told of
        # their moment: over a link ``link_delay_s`` long, it comes that much after the frame
        self._rate_frames: deque[tuple[float, float, float]] = deque(maxlen=32)
        # a frame is placed with the telemetry of its capture (attitude, height, position)
        self._history = TelemetryHistory()
        self._pose_stamp, self._pose_heard_s = math.nan, -math.inf  # the newest position's
        self._last_now = 0.0
        self._last_zone: Zone | None = None
        self._policy_step = _PolicyStep()
        self._deadman = False

    # --- public state -------------------------------------------------------------------

    @property
    def phase(self) -> Phase:
        return self.machine.phase

    @property
    def mode(self) -> Mode:
        return self.arbiter.mode

    @property
    def authority(self) -> Authority:
        return self.arbiter.authority

    @property
    def camera(self) -> CameraName:
        return self._camera

    # --- commands -----------------------------------------------------------------------

    def start(self, now_s: float) -> CommandResult:
        """Begin the mission from IDLE (or LANDED): the same as the "takeoff" command."""
        return self.command("takeoff", {}, now_s)

    def command(self, name: str, args: Mapping[str, object], now_s: float) -> CommandResult:
        """An operator command: takeoff, land, hold, resume, set_mode {"mode"}, abort.

        A command that is not valid now returns ok=False with the reason and changes nothing.
        """
        phase = self.phase
        if name == "takeoff":
            if phase not in (Phase.IDLE, Phase.LANDED):
                return CommandResult(False, f"takeoff needs idle or landed, phase is {phase}")
            self._go(Phase.TAKEOFF, "takeoff command", now_s)
            note = "" if self.authority == Authority.AUTONOMY else " (pilot has authority)"
            return CommandResult(
                True, f"taking off to {self.config.mission.search_altitude_m} m{note}"
            )
        if name in ("land", "hold", "abort"):
            target = {"land": Phase.LAND, "hold": Phase.HOLD, "abort": Phase.ABORT}[name]
            if phase not in FLYING_PHASES:
                return CommandResult(False, f"{name} needs a flying vehicle, phase is {phase}")
            if phase == target:
                if target == Phase.LAND and self._pilot_touchdown():
                    # LAND was entered for a touchdown under the camera, but the pilot has
                    # authority (a deadman hover never comes down): the autopilot lands
                    self._request, self._request_due = (VehicleRequest.LAND, now_s), True
                    return CommandResult(True, "land: the autopilot lands (pilot has authority)")
                return CommandResult(False, f"already in {phase}")
            if target == Phase.HOLD:
                self._resume_phase = phase if phase != Phase.ABORT else Phase.SEARCH
            self._go(target, f"{name} command", now_s)
            return CommandResult(True, f"{name}: phase {target}")
        if name == "resume":
            return self._resume(now_s)
        if name == "set_mode":
            raw = args.get("mode")
            try:
                mode = Mode(str(raw))
            except ValueError:
                valid = ", ".join(m.value for m in Mode)
                return CommandResult(False, f"set_mode needs args mode in {valid}, got {raw!r}")
            self._pending.extend(self.arbiter.set_mode(mode, now_s))
            return CommandResult(True, f"mode {mode}")
        known = "takeoff, land, hold, resume, set_mode, abort"
        return CommandResult(False, f"unknown command {name!r}; known: {known}")

    def _resume(self, now_s: float) -> CommandResult:
        phase = self.phase
        events = self.arbiter.resume(now_s)
        if phase in (Phase.HOLD, Phase.ABORT):
            back = self._resume_phase if phase == Phase.HOLD else Phase.SEARCH
            self._pending.extend(events)
            self._go(back, "resume command", now_s)
            return CommandResult(True, f"resumed: phase {back}")
        if events:
            self._pending.extend(events)
            return CommandResult(True, "resumed: autonomy has authority")
        return CommandResult(False, f"nothing to resume (phase {phase}, autonomy has authority)")

    def _pilot_touchdown(self) -> bool:
        """In LAND for a touchdown under the camera (no LAND requested), the pilot flying."""
        return (
            self.phase == Phase.LAND
            and self.authority == Authority.PILOT
            and (self._request is None or self._request[0] != VehicleRequest.LAND)
        )

    def _go(self, to: Phase, reason: str, now_s: float) -> None:
        previous = self.phase
        change = self.machine.go(to, reason, now_s)
        if change is None:
            return
        self._pending.append(str(change))
        if to == Phase.LOST:
            self._lost_camera = CameraName.DOWN if previous in _DOWN_PHASES else CameraName.FORWARD
        if to in (Phase.ALIGN, Phase.SWITCH, Phase.SEARCH) and previous != Phase.DESCEND:
            self._integral = (0.0, 0.0)  # DESCEND -> ALIGN keeps it: the same wind blows
        if to == Phase.LAND and self.config.mission.camera_touchdown:
            # down under the camera from a standstill over the pad: what the integral took
            # up above (the autopilot's velocity loop holds the wind itself) flew the
            # vehicle through the centre and on, 0.1-0.2 m/s, before the pad left the view
            self._integral = (0.0, 0.0)
        if to == Phase.SEARCH:
            self._scan.restart()
        if to == Phase.APPROACH or to == Phase.SEARCH:
            self.near_far.reset()
            self._approach_integral = 0.0
        self._centred_since = None
        self._low_since = None
        self._over_estimate_since = None
        self._airborne_since = None
        # the touchdown under the camera is flown by the autonomy's setpoints; with the
        # pilot's authority (a land command while the pilot flies, or a deadman hover)
        # nothing would come down, so the autopilot lands
        under_camera = self.config.mission.camera_touchdown and self.authority == Authority.AUTONOMY
        request = {
            Phase.TAKEOFF: VehicleRequest.TAKEOFF,
            Phase.LAND: None if under_camera else VehicleRequest.LAND,
            Phase.HOLD: VehicleRequest.HOLD,
            Phase.ABORT: VehicleRequest.HOLD,
        }.get(to)
        self._request = None if request is None else (request, now_s)
        self._request_due = request is not None

    # --- the tick -----------------------------------------------------------------------

    def step(
        self,
        observation: Observation | None,
        telemetry: Telemetry,
        pilot: PilotInput | None,
        now_s: float,
        *,
        frame: bool = True,
    ) -> Decision:
        """One tick (see the module docstring). Never raises unless ``strict``.

        ``frame``: the tick brought a frame from a camera (searched, the pad found in it or
        not); False for a tick without one (the video stalled, a frame late), which the
        search's scan does not count as having looked."""
        now = now_s if math.isfinite(now_s) else self._last_now
        try:
            decision = self._step(observation, telemetry, pilot, now, frame)
        except Exception as err:  # a tick must always produce a safe decision
            if self.strict:
                raise
            self.errors += 1
            log.exception("autonomy tick failed at t=%.3f s (phase %s): hover", now, self.phase)
            reason = f"autonomy error ({type(err).__name__}: {err}): hover"
            try:
                hover, _ = clamp_setpoint(self.config.arbiter.envelope, Setpoint(), telemetry)
            except Exception:  # not even the envelope: a plain hover
                hover = Setpoint()
            decision = Decision(
                hover,
                self.phase,
                self.mode,
                self.authority,
                self._camera,
                reasons=(reason,),
                events=(reason,),
            )
        self._last_now = now
        return decision

    def _step(
        self,
        obs: Observation | None,
        tel: Telemetry,
        pilot: PilotInput | None,
        now: float,
        frame: bool,
    ) -> Decision:
        events = self._pending
        self._pending = []
        tel = self._height_over_pad(tel)
        self._history.push(now, tel)
        if tel.stamp_s != self._pose_stamp:  # a new position report
            self._pose_stamp, self._pose_heard_s = tel.stamp_s, now
        events.extend(self.arbiter.update(pilot, now))
        camera = self._camera
        marker = self._perceive(obs, tel, now, camera)
        # the velocity fix takes the downward frames whose moment the telemetry has reached
        # (this tick's own without a link delay), before anything of this tick reads it
        self._compare_rate_frames(now, tel)
        cell, zone, rewards = self._deviation(marker, camera, now)
        if self.authority == Authority.AUTONOMY:
            self._advance_phase(tel, now, camera)
        reasons: list[str] = []
        if self.authority == Authority.AUTONOMY:
            sp = self._autonomous(marker, zone, tel, now, reasons, frame)
        else:
            sp = self._piloted(marker, camera, now, reasons)
        deadman = self.arbiter.deadman_fired(now)
        if deadman and not self._deadman:
            events.append(f"deadman: no pilot input for {self.config.arbiter.deadman_s} s: hover")
        self._deadman = deadman
        touchdown = (
            self.authority == Authority.AUTONOMY
            and self.phase in (Phase.LAND, Phase.LANDED)
            and self.config.mission.camera_touchdown
        )
        sp, env_reasons = clamp_setpoint(self.config.arbiter.envelope, sp, tel, touchdown)
        reasons.extend(env_reasons)
        self._camera = camera_for(self.phase, self._lost_camera, camera)
        return Decision(
            setpoint=sp,
            phase=self.phase,
            mode=self.mode,
            authority=self.authority,
            camera=self._camera,
            request=self._take_request(tel, now),
            takeoff_altitude_m=self.config.mission.search_altitude_m,
            cell=cell,
            deviation=int(zone),
            rewards=rewards,
            reasons=tuple(reasons),
            events=tuple(events),
        )

    # --- perception ---------------------------------------------------------------------

    def _perceive(
        self, obs: Observation | None, tel: Telemetry, now: float, camera: CameraName
    ) -> tuple[float, float] | None:
        """Update the tracks and pad estimate; the marker (u, v) on ``camera`` if current."""
        g = self.config.guidance
        usable = (
            obs is not None
            and math.isfinite(obs.u)
            and math.isfinite(obs.v)
            and math.isfinite(obs.stamp_s)
            and now - obs.stamp_s <= g.max_observation_age_s
        )
        track = self._tracks[camera]
        gap = self.config.mission.seen_gap_frames
        if obs is None or not usable:
            if obs is None or obs.camera == camera:
                track.miss(gap)
        else:
            u, v = min(max(obs.u, -1.0), 1.0), min(max(obs.v, -1.0), 1.0)
            t = self._tracks[obs.camera]
            new = obs.stamp_s != t.last_stamp_s
            t.last_seen_s, t.last_stamp_s, t.uv = now, obs.stamp_s, (u, v)
            if new:
                t.see()
                self._update_estimate(obs, (u, v), tel, now)
                if obs.camera == CameraName.FORWARD and math.isfinite(obs.area):
                    self.near_far.update(obs.area, obs.stamp_s)
            if obs.camera != camera:
                track.restart()
        if now - track.last_seen_s <= g.lost_grace_s:
            return track.uv
        return None

    def _update_estimate(
        self, obs: Observation, uv: tuple[float, float], tel: Telemetry, now: float
    ) -> None:
        g = self.config.guidance
        tel = self._history.at(obs.stamp_s, tel)
        down = obs.camera == CameraName.DOWN
        height = tel.altitude_m if down else tel.altitude_m - g.pad_height_m
        offset = pad_offset_level(
            self.config.geometry(obs.camera), uv[0], uv[1], height, tel.roll_rad, tel.pitch_rad
        )
        if offset is None:
            return
        if down:
            self._down_offset = (offset[0], offset[1], obs.stamp_s)
            self._down_placed = None
            self._rate_frames.append((offset[0], offset[1], obs.stamp_s))
        if not all(math.isfinite(x) for x in (tel.north_m, tel.east_m, tel.yaw_rad)):
            return
        stale = now - self._pose_heard_s > g.max_pose_age_s
        if stale or not tel.link_ok:  # the position is the last one heard, not where the
            return  # frame was taken: placed with it, the pad would move by the drift since
        dn, de = local_from_body(offset[0], offset[1], tel.yaw_rad)
        n, e = tel.north_m + dn, tel.east_m + de
        if down:
            self._down_placed = (n, e, obs.stamp_s)
        blend = 1.0 if down else g.estimate_blend
        old = self.estimate
        if old is not None and old.camera == obs.camera and now - old.at_s < 2.0:
            n = old.north_m + blend * (n - old.north_m)
            e = old.east_m + blend * (e - old.east_m)
        self.estimate = PadEstimate(n, e, now, obs.camera)

    def _compare_rate_frames(self, now: float, latest: Telemetry) -> None:
        """Feed the velocity fix the downward frames whose moment the telemetry has reached.

        A frame is stamped on the tick clock when it arrives, but the telemetry arriving
        with it is the link's one-way delay old: the velocity told of the frame's own moment
        arrives that much later. Compared with the older one, the fix took the vehicle's
        acceleration over the delay for the estimate's error (200 ms each way: an error of
        0.3-0.8 m/s that the centring fed through, and the vehicle swung over the pad for
        minutes). Without a delay each frame is compared in its own tick, as it arrives."""
        delay = latest.link_delay_s if math.isfinite(latest.link_delay_s) else 0.0
        delay = min(max(delay, 0.0), 1.0)
        frames = self._rate_frames
        while frames and frames[0][2] + delay <= now + 1e-9:
            f, r, stamp = frames.popleft()
            tel = self._history.at(stamp + delay, latest)
            told = (_finite_or(tel.v_forward_m_s, 0.0), _finite_or(tel.v_right_m_s, 0.0))
            self._pad_rate.update(f, r, tel.yaw_rad, stamp, told)

    def _deviation(
        self, marker: tuple[float, float] | None, camera: CameraName, now: float
    ) -> tuple[int | None, Zone, tuple[float, ...]]:
        grid = self.config.grid
        cell = None if marker is None else cell_of(grid, *marker)
        zone = zone_of(grid, camera, cell)
        rewards: tuple[float, ...] = ()
        if (marker is not None or len(self.deviation)) and self.deviation.record(cell, zone):
            rewards = transition_rewards(self._last_zone, zone)
            self._last_zone = zone
        self._policy_tick(marker, zone, camera, now, bool(rewards))
        return cell, zone, rewards

    # --- the mission --------------------------------------------------------------------

    def _offset_now(self, tel: Telemetry, now: float) -> tuple[float, float] | None:
        """The latest downward pad offset, moved by the vehicle's motion since its frame."""
        if self._down_offset is None:
            return None
        f, r, at = self._down_offset
        if now - at > self.config.mission.lost_after_s:
            return None
        dt = min(max(now - at, 0.0), 0.5)
        vf, vr = self._velocity_over_pad(tel, now)
        return f - vf * dt, r - vr * dt

    def _offset_placed(self, tel: Telemetry, now: float) -> tuple[float, float] | None:
        """The pad's offset from where the newest downward frame placed it in the
        autopilot's local frame, against the position reported now: the vehicle's motion
        since that frame as the autopilot measured it, of any age, less the drift of its
        estimate the camera measured last (for ``camera_blind_hold_s``). None without a
        placed frame or a position."""
        placed = self._down_placed
        if placed is None or not all(
            math.isfinite(x) for x in (tel.north_m, tel.east_m, tel.yaw_rad)
        ):
            return None
        n, e, at = placed
        f, r = body_from_local(n - tel.north_m, e - tel.east_m, tel.yaw_rad)
        # the position is the link's delay old and the setpoint acts that much later: the
        # offset where the vehicle will be then
        lead = link_lead_s(tel.link_delay_s)
        if lead > 0.0:
            vf, vr = self._velocity_over_pad(tel, now)
            f, r = f - vf * lead, r - vr * lead
        hold = self.config.mission.camera_blind_hold_s
        fix = self._pad_rate.held(now, hold)
        if fix is not None:  # truth = estimate + fix: the pad falls back by fix x time
            dt = min(max(now - at, 0.0), hold)
            f, r = f - fix[0] * dt, r - fix[1] * dt
        return f, r

    def _velocity_over_pad(self, tel: Telemetry, now: float) -> tuple[float, float]:
        """The vehicle's velocity over the pad: the autopilot's estimate (NaN as 0), and
        while the downward camera sees the pad, corrected by what the camera says of it."""
        vf, vr = _finite_or(tel.v_forward_m_s, 0.0), _finite_or(tel.v_right_m_s, 0.0)
        fix = self._pad_rate.correction(now)
        return (vf, vr) if fix is None else (vf + fix[0], vr + fix[1])

    def _speed_over_pad(self, tel: Telemetry, now: float) -> float:
        """The horizontal speed over the pad, camera-corrected; NaN while the autopilot's
        velocity is unknown (not known to be slow)."""
        if not math.isfinite(tel.v_forward_m_s + tel.v_right_m_s):
            return math.nan
        return math.hypot(*self._velocity_over_pad(tel, now))

    def _facts(self, tel: Telemetry, now: float, camera: CameraName) -> MissionFacts:
        phase = self.phase
        wanted = camera_for(phase, self._lost_camera, camera)
        track = self._tracks[wanted]
        offset = self._offset_now(tel, now) if wanted == CameraName.DOWN else None
        off = math.hypot(*offset) if offset is not None else math.nan
        m = self.config.mission
        speed = (
            self._speed_over_pad(tel, now)
            if wanted == CameraName.DOWN
            else math.hypot(tel.v_forward_m_s, tel.v_right_m_s)  # NaN: not known to be slow
        )
        radius = m.centred_radius_m(tel.altitude_m)
        centred = off <= radius and speed <= m.slow_m_s
        if not centred:
            self._centred_since = None
        elif self._centred_since is None:
            self._centred_since = now
        stop = math.nan
        if offset is not None:
            la = m.stop_lookahead_s(tel.link_delay_s)
            vf, vr = self._velocity_over_pad(tel, now)
            stop = math.hypot(offset[0] - vf * la, offset[1] - vr * la)
        low = phase == Phase.DESCEND and tel.altitude_m <= m.touchdown_height_m
        if not low:
            self._low_since = None
        elif self._low_since is None:
            self._low_since = now
        if phase != Phase.TAKEOFF or not tel.in_air:
            self._airborne_since = None
        elif self._airborne_since is None:
            self._airborne_since = now
        return MissionFacts(
            in_air=tel.in_air,
            altitude_m=_finite_or(tel.altitude_m, math.nan),
            seen_run=track.seen_run if wanted == camera else 0,
            lost_for_s=now - track.last_seen_s,
            near_run=self.near_far.near_run,
            offset_m=off,
            speed_m_s=speed,
            centred_for_s=0.0 if self._centred_since is None else now - self._centred_since,
            lost_camera=self._lost_camera,
            stop_offset_m=stop,
            low_for_s=0.0 if self._low_since is None else now - self._low_since,
            estimate_distance_m=self._estimate_distance(tel),
            airborne_for_s=math.nan if self._airborne_since is None else now - self._airborne_since,
        )

    def _estimate_distance(self, tel: Telemetry) -> float:
        est = self.estimate
        if est is None or not (math.isfinite(tel.north_m) and math.isfinite(tel.east_m)):
            return math.nan
        return math.hypot(est.north_m - tel.north_m, est.east_m - tel.east_m)

    def _advance_phase(self, tel: Telemetry, now: float, camera: CameraName) -> None:
        phase = self.phase
        if phase in (Phase.IDLE, Phase.LANDED, Phase.HOLD, Phase.ABORT):
            return
        facts = self._facts(tel, now, camera)
        step = next_phase(self.config.mission, phase, self.machine.elapsed_s(now), facts)
        if step is None:
            return
        if phase == Phase.SWITCH and step[0] == Phase.LOST:
            self._drop_unseen_estimate(facts)
        self._go(step[0], step[1], now)

    def _down_view_radius_m(self, height_m: float) -> float:
        """How far from the foot point the downward camera sees the pad centre (NaN
        height: NaN)."""
        down = self.config.down_camera
        return height_m * min(down.tan_half_u, down.tan_half_v)

    def _drop_unseen_estimate(self, facts: MissionFacts) -> None:
        """A SWITCH that hovered over the pad estimate without the downward camera seeing
        the pad: the estimate is wrong (placed by a stale pose, a wall code, a drift), so
        forget it. Kept, it would send every later SEARCH straight back to the same empty
        spot (SEARCH -> SWITCH -> LOST -> SEARCH until the flight's limit); without it the
        search turns and looks with the forward camera again."""
        d, h = facts.estimate_distance_m, facts.altitude_m
        if d <= self._down_view_radius_m(h):  # False for NaN: no estimate or height
            self.estimate = None
            self._pending.append(
                f"pad estimate dropped: the downward camera did not find the pad {d:.2f} m "
                f"from it at {h:.1f} m"
            )

    def _height_over_pad(self, tel: Telemetry) -> Telemetry:
        """Over the pad (ALIGN, DESCEND, LAND) the heights that matter are above its face:
        a rangefinder that sees the pad measures that; an altitude above the take-off point
        (no rangefinder: most firmware SITLs, many vehicles), or a range that passes the pad
        (``GuidanceConfig.rangefinder_sees_pad`` False), is the pad's height more. Measured
        against it, a 0.3 m box under a vehicle 0.5 m up made every offset 2.5 times too
        large."""
        g = self.config.guidance
        if self.phase not in _OVER_PAD or not math.isfinite(tel.altitude_m):
            return tel
        face = g.face_height_m(tel.altitude_m, tel.ranged)
        return tel if face == tel.altitude_m else replace(tel, altitude_m=face)

    def _take_request(self, tel: Telemetry, now: float) -> VehicleRequest | None:
        if self._request is None:
            return None
        kind, at = self._request
        if self._request_due:
            self._request_due = False
            self._request = (kind, now)
            return kind
        pending = (kind == VehicleRequest.TAKEOFF and not tel.in_air) or (
            kind == VehicleRequest.LAND and tel.in_air
        )
        if pending and now - at >= self.config.mission.request_retry_s:
            self._request = (kind, now)
            return kind
        return None

    # --- setpoints ----------------------------------------------------------------------

    def _climb(self, tel: Telemetry, blend: tuple[tuple[AltitudeModeConfig, float], ...]) -> float:
        return altitude_climb(blend, tel.altitude_m, -tel.v_down_m_s)

    def _autonomous(
        self,
        marker: tuple[float, float] | None,
        zone: Zone,
        tel: Telemetry,
        now: float,
        reasons: list[str],
        frame: bool,
    ) -> Setpoint:
        phase = self.phase
        alt = self.config.altitude
        m = self.config.mission
        g = self.config.guidance
        if phase == Phase.LANDED and m.camera_touchdown:  # as a pilot holds the throttle
            reasons.append("landed: pressing down until the autopilot's land detector disarms")
            return Setpoint(0.0, 0.0, m.camera_touchdown_m_s, 0.0)
        if phase in (Phase.IDLE, Phase.LANDED, Phase.HOLD, Phase.ABORT):
            reasons.append(f"{phase}: no motion")
            return Setpoint()
        if phase == Phase.TAKEOFF:
            # forward -0.0, as these setpoints have always been (the closed loop's digests)
            return Setpoint(-0.0, 0.0, -self._climb(tel, ((alt.cruise, 1.0),)), 0.0)
        if phase == Phase.SEARCH:
            return self._search(tel, now, reasons, frame)
        if phase == Phase.APPROACH:
            return self._approach(marker, tel, now, reasons)
        if phase == Phase.SWITCH:
            move = self._toward_estimate(tel, g.switch_max_m_s, reasons, blind=True)
            target = alt.align
            if self._estimate_distance(tel) <= self._down_view_radius_m(tel.altitude_m):
                if self._over_estimate_since is None:
                    self._over_estimate_since = now
                if now - self._over_estimate_since >= m.switch_look_after_s:
                    target = alt.look  # over the estimate and still nothing: look wider
                    reasons.append("switch: over the pad estimate, climbing to see wider")
            return Setpoint(
                move.forward_m_s, move.right_m_s, -self._climb(tel, ((target, 1.0),)), 0.0
            )
        if phase == Phase.LOST:
            move = self._toward_estimate(tel, g.lost_max_m_s, reasons, blind=False)
            return Setpoint(
                move.forward_m_s, move.right_m_s, -self._climb(tel, ((alt.cruise, 1.0),)), 0.0
            )
        return self._over_pad(marker, zone, tel, now, reasons)

    def _search(self, tel: Telemetry, now: float, reasons: list[str], frame: bool) -> Setpoint:
        """SEARCH at the cruise height: turn to the pad estimate and close in on it, or with
        none scan (:class:`SearchScan`: a full turn with frames, then a back-off leg)."""
        m, g = self.config.mission, self.config.guidance
        climb = self._climb(tel, ((self.config.altitude.cruise, 1.0),))
        yaw = search_yaw_rate(g, m.search_yaw_rate_rad_s, self._bearing_error(tel))
        scan = self._scan
        if self.estimate is None:
            if not scan.backing(m, now, tel.yaw_rad, frame, (tel.north_m, tel.east_m)):
                turned = math.degrees(max(scan.turned_rad, 0.0))
                reasons.append(f"search: yaw scan ({turned:.0f} deg of a full turn with frames)")
                return Setpoint(-0.0, 0.0, -climb, yaw)
            if scan.target is None:
                reasons.append("search: a full turn saw nothing, backing off")
                return Setpoint(-m.search_back_m_s, 0.0, -climb, 0.0)
            n, e = scan.target
            reasons.append(
                f"search: {scan.legs} full turns saw nothing, looking from "
                f"({n:.1f}, {e:.1f}) m off the take-off point"
            )
            dn, de = n - tel.north_m, e - tel.east_m
            move = toward_move(dn, de, tel.yaw_rad, g.switch_gain_per_s, m.search_back_m_s)
            return Setpoint(move.forward_m_s, move.right_m_s, -climb, 0.0)
        scan.restart()  # turning to the estimate is no scan
        if self._closing_in(tel, now):
            reasons.append("search: facing the pad estimate, nothing seen: closing in")
            move = self._toward_estimate(tel, m.search_close_in_m_s, reasons, False)
            return Setpoint(move.forward_m_s, move.right_m_s, -climb, yaw)
        scanning = yaw == m.search_yaw_rate_rad_s
        reasons.append("search: yaw scan" if scanning else "search: turning to the pad estimate")
        return Setpoint(-0.0, 0.0, -climb, yaw)

    def _closing_in(self, tel: Telemetry, now: float) -> bool:
        """SEARCH facing the pad estimate with nothing seen for ``search_close_in_after_s``:
        the estimate of a sighting far off (a few frames at the detector's range) lies
        beyond what the camera resolves from here, and a vehicle that only turns to it
        drifts further off (measured on PX4 SIH: seen twice at 7 m, then 110 s facing it
        while drifting to 10 m)."""
        m = self.config.mission
        bearing = self._bearing_error(tel)
        if bearing is None or abs(wrap_pi(bearing)) > m.search_facing_rad:
            return False
        last = max(track.last_seen_s for track in self._tracks.values())
        return now - last > m.search_close_in_after_s

    def _bearing_error(self, tel: Telemetry) -> float | None:
        est = self.estimate
        if est is None or not all(math.isfinite(x) for x in (tel.north_m, tel.east_m, tel.yaw_rad)):
            return None
        dn, de = est.north_m - tel.north_m, est.east_m - tel.east_m
        if math.hypot(dn, de) < 0.5:
            return None
        return math.atan2(de, dn) - tel.yaw_rad

    def _approach(
        self, marker: tuple[float, float] | None, tel: Telemetry, now: float, reasons: list[str]
    ) -> Setpoint:
        cfg = self.config
        p = self.near_far.p_near
        goal = cfg.grid.goal_uv(CameraName.FORWARD)
        low = final_weight(cfg.guidance, None if marker is None else marker[1], goal[1], p)
        climb = self._climb(tel, ((cfg.altitude.cruise, 1.0 - low), (cfg.altitude.final, low)))
        if marker is None:
            reasons.append("approach: marker not in view, hovering")
            return Setpoint(0.0, 0.0, -climb, 0.0)
        g = cfg.guidance
        move = approach_move(g, cfg.safety, cfg.speed, marker, goal, p, self._approach_integral)
        self._approach_integral = approach_integral(
            g, self._approach_integral, marker[1], goal[1], now - self._last_now
        )
        verdict = shape(cfg.safety, CameraName.FORWARD, Mode.AUTONOMOUS, move, marker, goal)
        reasons.append(f"approach: P(near) {p:.2f}")
        reasons.extend(verdict.reasons)
        mv = verdict.move
        return Setpoint(mv.forward_m_s, mv.right_m_s, -climb, mv.yaw_rate_rad_s)

    def _toward_estimate(
        self, tel: Telemetry, max_m_s: float, reasons: list[str], blind: bool
    ) -> Move:
        est = self.estimate
        g = self.config.guidance
        if est is not None and all(math.isfinite(x) for x in (tel.north_m, tel.east_m)):
            reasons.append("flying to the pad estimate")
            dn, de = est.north_m - tel.north_m, est.east_m - tel.east_m
            return toward_move(dn, de, tel.yaw_rad, g.switch_gain_per_s, max_m_s)
        if blind:
            reasons.append("no position: flying forward blind")
            return Move(g.switch_blind_m_s, 0.0, 0.0)
        return Move()

    def _over_pad(
        self,
        marker: tuple[float, float] | None,
        zone: Zone,
        tel: Telemetry,
        now: float,
        reasons: list[str],
    ) -> Setpoint:
        cfg = self.config
        phase = self.phase
        offset = self._offset_now(tel, now)
        alt = cfg.altitude
        blind = offset is None
        touchdown = phase == Phase.LAND and cfg.mission.camera_touchdown
        if touchdown:
            # down to the ground under the camera: the pad where the newest frame placed it,
            # moved by the position the autopilot reports, so a frame that is late, or the
            # last before the pad was too close to see, still holds the vehicle over it
            offset = self._offset_placed(tel, now) or offset
        if offset is None:
            if touchdown:
                reasons.append("land: pad not in view near the ground, descending straight")
                # the autopilot holds its estimate at the setpoint: still subtract the
                # estimate's last measured error, or the vehicle flies that error
                ff, fr = self._through_estimate_error(now, reasons, cfg.mission.camera_blind_hold_s)
                return Setpoint(ff, fr, cfg.mission.camera_blind_m_s, 0.0)
            reasons.append(f"{phase}: pad not in view, holding")
            return Setpoint(0.0, 0.0, -self._climb(tel, ((alt.align, 1.0),)), 0.0)
        goal = cfg.grid.goal_uv(CameraName.DOWN)
        uv = marker if marker is not None else goal
        error = math.hypot(uv[0] - goal[0], uv[1] - goal[1])
        cap = speed_m_s(cfg.speed, error, 1.0)
        # the fuzzy cap vanishes at the goal; the centring law there has its own cap
        full = zone == Zone.GOAL or touchdown  # the pad placed: nothing in view to lose
        cap = max(cap, cfg.centring.max_speed_m_s) if full else max(cap, 0.15)
        dt = now - self._last_now
        move, self._integral = centring_move(
            cfg.centring,
            offset,
            self._velocity_over_pad(tel, now),
            self._integral,
            dt,
            tel.altitude_m,
            cap,
        )
        action = self._policy_step.action
        # at the touchdown height the image cells are a few cm wide: the policy's discrete
        # moves (>= 0.1 m/s) would circle the centre, so the centring law holds the position
        low = _finite_or(tel.altitude_m, math.inf) <= cfg.mission.touchdown_height_m
        if self.policy is not None and action is not None and zone in cfg.policy_zones and not low:
            # the policy picks the direction; the speed is the centring law's (>= 0.1 m/s)
            df, dr = self.policy.direction(action)
            speed = max(move.speed_m_s, 0.1)
            move = Move(df * speed, dr * speed, 0.0)
            reasons.append(f"policy: action {action}")
        else:
            reasons.append(f"{phase}: centring on the pad ({math.hypot(*offset):.3f} m off)")
        scale = min(
            max(_finite_or(tel.altitude_m, 1.0) / cfg.guidance.field_height_ref_m, 0.2), 1.5
        )
        # the estimate's error: shaped too (the field has the last say); blind, the last
        # measured one still (the autopilot holds its estimate at the setpoint)
        hold = cfg.mission.camera_blind_hold_s if touchdown and blind else 0.0
        ff, fr = self._through_estimate_error(now, reasons, hold)
        move = Move(move.forward_m_s + ff, move.right_m_s + fr, move.yaw_rate_rad_s)
        verdict = shape(cfg.safety, CameraName.DOWN, Mode.AUTONOMOUS, move, marker, goal, scale)
        reasons.extend(verdict.reasons)
        mv = verdict.move
        if touchdown and blind:
            reasons.append("land: pad not in view near the ground, descending over where it was")
            down = cfg.mission.camera_blind_m_s  # straight on down: the drift has little time
        else:
            down = self._down_rate(offset, tel, now, reasons)
        return Setpoint(mv.forward_m_s, mv.right_m_s, down, 0.0)

    def _through_estimate_error(
        self, now: float, reasons: list[str], hold_s: float = 0.0
    ) -> tuple[float, float]:
        """What to add to a velocity setpoint so the vehicle flies it over the pad: the
        autopilot's velocity loop holds its own estimate at the setpoint, so an estimate
        wrong by ``c`` (truth = estimate + c, from the downward camera) flies setpoint + c;
        asking for setpoint - c flies the setpoint. Capped at
        ``centring.estimate_feedforward_max_m_s``; zero without a correction. ``hold_s``:
        the correction of a frame up to this old (the pad out of view), not only a fresh one."""
        fix = self._pad_rate.held(now, hold_s) if hold_s > 0.0 else self._pad_rate.correction(now)
        cap = self.config.centring.estimate_feedforward_max_m_s
        if fix is None or cap <= 0.0:
            return 0.0, 0.0
        size = math.hypot(*fix)
        k = min(1.0, cap / size) if size > 0.0 else 0.0
        if size >= 0.05:
            reasons.append(f"centring: through the autopilot's velocity error ({size:.2f} m/s)")
        return -fix[0] * k, -fix[1] * k

    def _down_rate(
        self, offset: tuple[float, float], tel: Telemetry, now: float, reasons: list[str]
    ) -> float:
        cfg = self.config
        phase = self.phase
        if phase == Phase.ALIGN:
            return -self._climb(tel, ((cfg.altitude.align, 1.0),))
        m = cfg.mission
        if phase == Phase.LAND and not m.camera_touchdown:
            return -cfg.altitude.descent.levels_m_s[1]  # a gentle descent; the autopilot lands
        alt = tel.altitude_m
        if phase == Phase.LAND:  # down to the ground under the camera: no pause (measured
            # on PX4 SIH, a pause low over the pad let its estimate's error carry the pad
            # out of the small view; 2 of 5 on the pad against 3 and 4 of 5 without)
            reasons.append("land: descending to the ground under the camera")
            return m.camera_touchdown_m_s
        if math.isfinite(alt) and alt <= m.touchdown_height_m:
            # hold just below the touchdown height until LAND (centred and slow)
            target = 0.9 * m.touchdown_height_m
            reasons.append("descend: at touchdown height, waiting until centred and slow")
            return -min(max(1.0 * (target - alt), -0.1), 0.1)
        radius = m.centred_radius_m(alt)
        speed = self._speed_over_pad(tel, now)
        off = math.hypot(*offset)
        descent = -self._climb(tel, ((cfg.altitude.descent, 1.0),))
        if off <= radius and speed <= m.slow_m_s:
            return descent
        if off <= m.descend_slow_factor * radius and speed <= 2.0 * m.slow_m_s:
            reasons.append("descend: slowly, not yet centred and slow")
            return m.descend_slow_fraction * descent
        reasons.append("descend: paused until centred and slow")
        return 0.0

    def _piloted(
        self,
        marker: tuple[float, float] | None,
        camera: CameraName,
        now: float,
        reasons: list[str],
    ) -> Setpoint:
        sp = self.arbiter.pilot_command(now)
        if sp is None:
            reasons.append("deadman: no pilot input, hover")
            return Setpoint()
        if self.mode == Mode.MANUAL:
            reasons.append("manual: pilot sticks")
            return sp
        cfg = self.config
        goal = cfg.grid.goal_uv(camera)
        move = Move(sp.forward_m_s, sp.right_m_s, sp.yaw_rate_rad_s)
        if marker is None:  # a gap: keep shaping with where the pad was last seen
            track = self._tracks[camera]
            if now - track.last_seen_s <= cfg.guidance.assist_memory_s and track.uv is not None:
                marker = track.uv
                reasons.append("assist: pad not seen, field on its last position")
        verdict = shape(cfg.safety, camera, Mode.ASSISTIVE, move, marker, goal)
        reasons.extend(verdict.reasons)
        mv = verdict.move
        return Setpoint(mv.forward_m_s, mv.right_m_s, sp.down_m_s, mv.yaw_rate_rad_s)

    # --- the policy ---------------------------------------------------------------------

    def _policy_tick(
        self,
        marker: tuple[float, float] | None,
        zone: Zone,
        camera: CameraName,
        now: float,
        transition: bool,
    ) -> None:
        policy = self.policy
        if policy is None or camera != policy.config.camera or self.phase not in _TRACKING:
            self._policy_step = _PolicyStep()
            return
        ps = self._policy_step
        timed_out = now - ps.since_s >= self.config.policy_step_s
        if ps.action is not None and not (transition or timed_out):
            return
        if self.config.learn_online and ps.action is not None:
            rewards = transition_rewards(ps.zone, zone)
            policy.learn(ps.state, ps.action, rewards, marker, zone == Zone.LOST)
        rng = self.rng if self.config.explore else None
        action = None if marker is None else policy.act(marker, rng)
        self._policy_step = _PolicyStep(marker, zone, action, now)
