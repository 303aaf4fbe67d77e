"""Mission phases of the helipad task: the transitions, their reasons and timeouts.

::

    IDLE --start/takeoff--> TAKEOFF --altitude reached--> SEARCH --pad seen N frames--> APPROACH
    APPROACH --near for N frames--> SWITCH --pad in the downward camera--> ALIGN
    ALIGN --centred and slow for hold_s--> DESCEND --at touchdown height, centred, slow--> LAND
    LAND --on the ground--> LANDED
    APPROACH/SWITCH/ALIGN/DESCEND --pad lost > lost_after_s (or a timeout)--> LOST
    LOST --seen again--> APPROACH (forward camera) / ALIGN (downward); --search_after_s--> SEARCH
    LOST (forward camera) / SEARCH --pad estimate within switch_within_m--> SWITCH
    SEARCH --pad estimate in the forward camera's blind zone at the height flown--> SWITCH
    DESCEND --drifted off centre, or timeout--> ALIGN
    TAKEOFF/SEARCH/LAND timeout --> ABORT (TAKEOFF: to leave the ground, then the climb)
    commands: hold -> HOLD, abort -> ABORT, ...

"Seen N frames" counts the frames with the pad in a run that up to ``seen_gap_frames``
frames in a row without it do not break (a far pad is often found in every other frame).

:func:`next_phase` is the pure rule: given the phase, the time spent in it and this
tick's :class:`MissionFacts`, the next phase and the reason, or None. :class:`PhaseMachine`
keeps the current phase and a log of every :class:`PhaseChange` with its reason. The
pad estimate belongs to :mod:`control.autonomy`: a SWITCH that times out over it with
nothing in the downward view drops it, so the next SEARCH looks again instead of
switching straight back to the same empty spot.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

from control.geometry import FORWARD_GEOMETRY
from control.signals import CameraName, Phase

__all__ = [
    "FLYING_PHASES",
    "MissionConfig",
    "MissionFacts",
    "PhaseChange",
    "PhaseMachine",
    "PhaseTimeouts",
    "SearchScan",
    "camera_for",
    "link_lead_s",
    "next_phase",
]

FLYING_PHASES = frozenset(
    {
        Phase.TAKEOFF,
        Phase.SEARCH,
        Phase.APPROACH,
        Phase.SWITCH,
        Phase.ALIGN,
        Phase.DESCEND,
        Phase.LAND,
        Phase.LOST,
        Phase.HOLD,
        Phase.ABORT,
    }
)


@dataclass(frozen=True)
class PhaseTimeouts:
    """Longest time in each phase (s) before its timeout transition."""

    # from the take-off request to leaving the ground: arming, the take-off height and the
    # take-off command can each take the link's 4 s command deadline, retried every
    # request_retry_s (at 40 % loss a take-off was accepted 28 s after the first request,
    # its parameter lost in three deadlines running)
    takeoff_s: float = 60.0
    # from leaving the ground to the take-off altitude (counted apart, so a take-off
    # accepted late still has the whole climb)
    climb_s: float = 20.0
    search_s: float = 120.0
    approach_s: float = 60.0
    switch_s: float = 15.0  # time to fly to the estimate, and climb to look wider there
    align_s: float = 40.0
    descend_s: float = 40.0
    land_s: float = 20.0

    def __post_init__(self) -> None:
        for f in self.__dataclass_fields__:
            value = getattr(self, f)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"PhaseTimeouts.{f} must be > 0 s, got {value!r}")


def link_lead_s(link_delay_s: float) -> float:
    """How far ahead (s) a command must aim over a link ``link_delay_s`` long one way:
    what it was told is that old and the command takes as long again to arrive (an
    unknown or negative delay: none)."""
    d = link_delay_s if math.isfinite(link_delay_s) and link_delay_s > 0.0 else 0.0
    return 2.0 * d


@dataclass(frozen=True)
class MissionConfig:
    search_altitude_m: float = 1.5  # take-off target and search altitude
    takeoff_done_fraction: float = 0.85
    seen_frames_to_approach: int = 3
    near_frames_to_switch: int = 8
    seen_frames_to_align: int = 2
    # a run of frames with the pad survives this many frames in a row without it (a far
    # pad the detector finds in every other frame: measured on PX4 SIH at 6 m, where a
    # search facing the pad never counted three in a row and timed out)
    seen_gap_frames: int = 1
    lost_after_s: float = 1.0
    search_after_s: float = 4.0  # in LOST: back to the yaw-scan search after this
    centred_m: float = 0.05  # ALIGN -> DESCEND: offset below centred_m + centred_per_m * height
    centred_per_m: float = 0.06  # looser high up, tighter near the pad
    slow_m_s: float = 0.25
    centred_hold_s: float = 0.3
    # DESCEND keeps descending (at descend_slow_fraction of the rate) while the offset is
    # within descend_slow_factor x the centred radius and the speed within 2 x slow_m_s
    descend_slow_factor: float = 2.0
    descend_slow_fraction: float = 0.4
    touchdown_height_m: float = 0.5  # DESCEND -> LAND at or below this height over the pad
    land_offset_m: float = 0.05  # ... when the stopping point is this close to the pad centre
    land_speed_m_s: float = 0.15  # ... and the vehicle this slow
    land_lookahead_s: float = 0.7  # the autopilot's stopping point: position + v * this
    # (plus twice the link's one-way delay, and not under the camera: stop_lookahead_s)
    land_relax_s: float = 8.0  # the land tolerance doubles over this long at touchdown height
    # LAND under the camera: no LAND asked of the autopilot; the centring law keeps the
    # vehicle over the pad and the setpoint descends at camera_touchdown_m_s to the ground,
    # where the autopilot's land detector ends the flight (for an autopilot whose own LAND
    # holds a position estimate that wanders: PX4 SIH's drifted 0.12-0.16 m/s). The pad is
    # where the newest downward frame placed it in the autopilot's local frame, moved by
    # the position the autopilot reports since, so a late frame, or the last before the pad
    # was too close to see, still holds the vehicle over it
    camera_touchdown: bool = False
    camera_touchdown_m_s: float = 0.3  # PX4's land detector wants >= 0.9 x MPC_LAND_CRWL
    # ... and with the pad out of the downward view (too close to see it whole, or gone):
    # down as fast as the envelope lets it, so the drift has little time, still centred
    # on where the newest frame placed the pad
    camera_blind_m_s: float = 0.5  # (the envelope's max_descent_m_s)
    # ... still subtracting the estimate's error the camera measured last, for this long
    # after that frame (replayed on 50 PX4 SIH landings, bench/bench_velocity_fix.py, the
    # blind descent's drift speed: RMS 0.16 m/s so, 0.29 m/s with a zero setpoint), and
    # moving the placed pad back by that error times the frame's age (as long)
    camera_blind_hold_s: float = 1.5
    off_centre_m: float = 0.3  # DESCEND -> ALIGN beyond this offset
    # LOST on the forward camera, or SEARCH, with the pad estimate closer than this: the pad
    # is below the forward view, so look for it with the downward camera (SWITCH) instead.
    # The SITL's forward camera (5 deg down, 27 deg half vertical view) at the search
    # altitude (1.5 m, the box top 0.3 m below it) sees the box top from 1.9 m on.
    switch_within_m: float = 2.0
    # SEARCH also switches when the estimate lies inside the forward camera's blind zone at
    # the height flown (higher than the search altitude after an outage, say), widened by
    # this margin (half the pad: the detector needs a fiducial wholly in view; the zone is
    # measured to the ground, not the box top): a search only turns in place, so it would
    # face a pad it cannot see until its timeout. forward_view_bottom_deg is the forward
    # camera's lowest ray below the horizon (control.geometry's mount).
    search_blind_margin_m: float = 0.25
    forward_view_bottom_deg: float = FORWARD_GEOMETRY.tilt_down_deg + math.degrees(
        math.atan(FORWARD_GEOMETRY.tan_half_v)
    )
    search_yaw_rate_rad_s: float = 0.4
    # SEARCH with no pad estimate: after a full turn with nothing seen, back off this fast
    # for this long (the pad may lie in the forward view's blind zone, too near to see),
    # then turn again; and so on until the search timeout
    search_back_m_s: float = 0.4
    search_back_s: float = 5.0
    # ... the first leg backwards (a pad in the blind zone); each later one to a point this
    # far from the take-off point, 120 degrees on round it from where the vehicle is, at
    # search_back_m_s, so that the legs look from new places near where the flight began
    # instead of all going one way (0: every leg backwards)
    search_ring_m: float = 2.5
    # SEARCH facing the pad estimate (within search_facing_rad) with nothing seen on either
    # camera for search_close_in_after_s: fly to the estimate at search_close_in_m_s (the
    # pad comes within the detector's range; within switch_within_m SEARCH switches)
    search_facing_rad: float = 0.3
    search_close_in_after_s: float = 4.0
    search_close_in_m_s: float = 0.4
    # SWITCH over the pad estimate this long with the pad not in the downward view: climb
    # to altitude.look to see wider (at once, it would upset every ordinary switch whose
    # detector needs a moment)
    switch_look_after_s: float = 2.0
    request_retry_s: float = 2.0
    timeouts: PhaseTimeouts = field(default_factory=PhaseTimeouts)

    def __post_init__(self) -> None:
        positive = (
            "search_altitude_m",
            "lost_after_s",
            "search_after_s",
            "centred_m",
            "slow_m_s",
            "touchdown_height_m",
            "land_offset_m",
            "land_speed_m_s",
            "land_relax_s",
            "camera_touchdown_m_s",
            "camera_blind_m_s",
            "camera_blind_hold_s",
            "descend_slow_factor",
            "off_centre_m",
            "switch_within_m",
            "request_retry_s",
        )
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"MissionConfig.{name} must be > 0, got {value!r}")
        names = (
            "centred_per_m",
            "centred_hold_s",
            "search_yaw_rate_rad_s",
            "land_lookahead_s",
            "search_blind_margin_m",
            "search_back_m_s",
            "search_back_s",
            "search_ring_m",
            "search_facing_rad",
            "search_close_in_after_s",
            "search_close_in_m_s",
            "switch_look_after_s",
        )
        for name in names:
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"MissionConfig.{name} must be >= 0, got {value!r}")
        for name in ("seen_frames_to_approach", "near_frames_to_switch", "seen_frames_to_align"):
            if getattr(self, name) < 1:
                raise ValueError(f"MissionConfig.{name} must be >= 1 frame")
        if self.seen_gap_frames < 0:
            raise ValueError("MissionConfig.seen_gap_frames must be >= 0 frames")
        if not 0.0 <= self.descend_slow_fraction <= 1.0:
            raise ValueError("MissionConfig.descend_slow_fraction must be in [0, 1]")
        if not 0.0 < self.takeoff_done_fraction <= 1.0:
            raise ValueError("MissionConfig.takeoff_done_fraction must be in (0, 1]")
        if self.touchdown_height_m >= self.search_altitude_m:
            raise ValueError("MissionConfig.touchdown_height_m must be below search_altitude_m")
        if not 0.0 < self.forward_view_bottom_deg < 90.0:
            raise ValueError(
                "MissionConfig.forward_view_bottom_deg must be in (0, 90), "
                f"got {self.forward_view_bottom_deg!r}"
            )

    def search_backs_off(self) -> bool:
        """Whether a SEARCH with no pad estimate backs off after each full turn."""
        return min(self.search_back_s, self.search_back_m_s, self.search_yaw_rate_rad_s) > 0.0

    def forward_blind_m(self, height_m: float) -> float:
        """How far the ground stays below the forward camera's view from ``height_m`` (0
        for an unknown or negative height)."""
        if not (math.isfinite(height_m) and height_m > 0.0):
            return 0.0
        return height_m / math.tan(math.radians(self.forward_view_bottom_deg))

    def centred_radius_m(self, height_m: float) -> float:
        h = height_m if math.isfinite(height_m) else 0.0
        return self.centred_m + self.centred_per_m * max(h, 0.0)

    def stop_lookahead_s(self, link_delay_s: float) -> float:
        """How far ahead (s) the stopping point lies for LAND: the autopilot's own stop
        (``land_lookahead_s``; none for the touchdown under the camera, where no autopilot
        LAND holds a stopping point and the centring goes on down to the ground) plus
        twice the link's one-way delay, for the velocity is as old as that and the command
        takes as long again to arrive, the vehicle flying on meanwhile (an unknown or
        negative delay: none). Over a 200 ms link the autopilot's stop taken in for the
        touchdown under the camera asked 1.1 s of look-ahead of a vehicle swinging at
        0.1 m/s at the touchdown height: PX4 seed 3 waited there 110 s, losing the pad in
        the small view 20 times, and landed off the box; without it 32 s, 0.059 m."""
        own = 0.0 if self.camera_touchdown else self.land_lookahead_s
        return own + link_lead_s(link_delay_s)

    def land_tolerance_m(self, low_for_s: float) -> float:
        """The stopping point's largest offset for LAND after ``low_for_s`` at the height."""
        t = low_for_s if math.isfinite(low_for_s) else 0.0
        return self.land_offset_m * (1.0 + min(max(t, 0.0) / self.land_relax_s, 1.0))


@dataclass
class SearchScan:
    """SEARCH's scan with no pad estimate: turn in place until the heading turned while
    frames came adds up to a full turn, back off, and turn again. The first back-off goes
    backwards for ``search_back_s``; each later one to a point round the take-off point
    (``search_ring_m``, :attr:`target`), so the legs do not all go one way.

    The turn is counted from the heading the telemetry reports, in the scan's direction
    and only across ticks that brought a frame, not from the time spent: a vehicle that is
    not yet in velocity control does not turn, and a turn made while the video stalled saw
    nothing. Timed from the start of SEARCH, a "full turn" of the bundled SITL flying as PX4,
    at 40 % MAVLink loss (velocity control 6.7 s late) and in a 5 s video stall (the fault
    campaign, docs/reliability.md), covered 206 degrees or less,
    stopped short of the pad's bearing, and the back-off then took the vehicle out of the
    forward camera's range: it landed 14 m off. With no heading (NaN) a tick with a frame
    counts the scan's rate over its time.
    """

    turned_rad: float = 0.0  # in the scan's direction since the last back-off
    backing_until_s: float | None = None
    legs: int = 0  # back-offs begun in this SEARCH
    # the leg's goal (north, east from the take-off point); None: backwards
    target: tuple[float, float] | None = None
    _yaw_rad: float = math.nan
    _at_s: float = math.nan

    def restart(self) -> None:
        """A new SEARCH: the turn begins again."""
        self.turned_rad, self.backing_until_s, self.legs, self.target = 0.0, None, 0, None
        self._yaw_rad, self._at_s = math.nan, math.nan

    def backing(
        self,
        config: MissionConfig,
        now_s: float,
        yaw_rad: float,
        frame: bool,
        position: tuple[float, float] = (math.nan, math.nan),
    ) -> bool:
        """One SEARCH tick with no estimate at ``now_s``, the heading ``yaw_rad`` and the
        ``position`` (north, east from the take-off point; NaN unknown); ``frame``: the tick
        brought a frame. True: on a back-off leg this tick (no turn), to :attr:`target`, or
        backwards where it is None."""
        last_yaw, last_s = self._yaw_rad, self._at_s
        self._yaw_rad, self._at_s = yaw_rad, now_s
        if not config.search_backs_off():
            return False
        if self.backing_until_s is not None:
            if now_s < self.backing_until_s:
                return True
            self.turned_rad, self.backing_until_s, self.target = 0.0, None, None
            return False
        if frame:
            rate = config.search_yaw_rate_rad_s
            if math.isfinite(yaw_rad) and math.isfinite(last_yaw):
                step = math.remainder(yaw_rad - last_yaw, 2.0 * math.pi)
                self.turned_rad += math.copysign(1.0, rate) * step
            elif not math.isfinite(yaw_rad) and math.isfinite(last_s):
                self.turned_rad += abs(rate) * max(now_s - last_s, 0.0)
        if self.turned_rad < 2.0 * math.pi:
            return False
        self.legs += 1
        self.target = self._ring_point(config, position) if self.legs > 1 else None
        leg_s = config.search_back_s
        if self.target is not None:  # as long as the way there takes, and a second more
            n, e = position
            way = math.hypot(self.target[0] - n, self.target[1] - e)
            leg_s = way / config.search_back_m_s + 1.0
        self.backing_until_s = now_s + leg_s
        return True

    @staticmethod
    def _ring_point(
        config: MissionConfig, position: tuple[float, float]
    ) -> tuple[float, float] | None:
        """The next leg's goal: ``search_ring_m`` from the take-off point, a third of a
        turn on round it from the vehicle's bearing (None: no ring, or no position)."""
        n, e = position
        if config.search_ring_m <= 0.0 or not (math.isfinite(n) and math.isfinite(e)):
            return None
        bearing = math.atan2(e, n) if math.hypot(n, e) > 0.5 else 0.0
        on = bearing + 2.0 * math.pi / 3.0
        return config.search_ring_m * math.cos(on), config.search_ring_m * math.sin(on)


@dataclass(frozen=True)
class MissionFacts:
    """What the phase rule needs from one tick (NaN / inf where unknown)."""

    in_air: bool
    altitude_m: float
    # new frames with the pad on the phase's camera, in a run that no more than
    # seen_gap_frames frames in a row without it broke
    seen_run: int
    lost_for_s: float  # since the pad was last seen on the phase's camera (inf: never)
    near_run: int  # consecutive near frames (forward camera)
    offset_m: float  # horizontal pad offset from the foot point (downward camera)
    speed_m_s: float  # horizontal ground speed
    centred_for_s: float  # how long the vehicle has been centred and slow
    lost_camera: CameraName = CameraName.FORWARD  # in LOST: the camera it was lost on
    stop_offset_m: float = math.nan  # offset of the stopping point (NaN: use offset_m)
    low_for_s: float = 0.0  # how long DESCEND has been at or below the touchdown height
    estimate_distance_m: float = math.nan  # ground distance to the pad estimate (NaN: none)
    airborne_for_s: float = math.nan  # TAKEOFF: how long since it left the ground (NaN: not yet)


@dataclass(frozen=True)
class PhaseChange:
    at_s: float
    from_phase: Phase
    to_phase: Phase
    reason: str

    def __str__(self) -> str:
        return f"phase {self.from_phase}->{self.to_phase}: {self.reason}"


def camera_for(phase: Phase, lost_camera: CameraName, last: CameraName) -> CameraName:
    """The camera a phase wants frames from."""
    if phase in (Phase.TAKEOFF, Phase.SEARCH, Phase.APPROACH):
        return CameraName.FORWARD
    if phase in (Phase.SWITCH, Phase.ALIGN, Phase.DESCEND, Phase.LAND, Phase.LANDED):
        return CameraName.DOWN
    if phase == Phase.LOST:
        return lost_camera
    return last


def _lost(config: MissionConfig, facts: MissionFacts) -> tuple[Phase, str] | None:
    if facts.lost_for_s > config.lost_after_s:
        return Phase.LOST, f"pad lost for {min(facts.lost_for_s, 999.0):.1f} s"
    return None


def _below_forward_view(config: MissionConfig, facts: MissionFacts) -> tuple[Phase, str] | None:
    d = facts.estimate_distance_m
    if d <= config.switch_within_m:  # False for NaN: no estimate
        return Phase.SWITCH, f"pad estimate {d:.1f} m away, below the forward view"
    return None


def _search_blind(config: MissionConfig, facts: MissionFacts) -> tuple[Phase, str] | None:
    """SEARCH: the estimate inside the forward view's blind zone at the height flown."""
    d = facts.estimate_distance_m
    blind = config.forward_blind_m(facts.altitude_m)
    if d <= blind + config.search_blind_margin_m:  # False for NaN: no estimate
        return Phase.SWITCH, (
            f"pad estimate {d:.1f} m away, below the forward view from {facts.altitude_m:.1f} m"
        )
    return None


def _timeout(phase: Phase, elapsed_s: float, limit_s: float, to: Phase) -> tuple[Phase, str] | None:
    if elapsed_s > limit_s:
        return to, f"{phase} timeout ({limit_s:.0f} s)"
    return None


def next_phase(
    config: MissionConfig, phase: Phase, elapsed_s: float, facts: MissionFacts
) -> tuple[Phase, str] | None:
    """The phase to go to and why, or None to stay (see the module docstring)."""
    t = config.timeouts
    if phase == Phase.TAKEOFF:
        target = config.takeoff_done_fraction * config.search_altitude_m
        if facts.in_air and facts.altitude_m >= target:
            return Phase.SEARCH, f"take-off altitude reached ({facts.altitude_m:.2f} m)"
        if facts.airborne_for_s >= 0.0:  # False for NaN: still on the ground
            if facts.airborne_for_s > t.climb_s:
                return Phase.ABORT, f"take-off climb timeout ({t.climb_s:.0f} s in the air)"
            return None
        return _timeout(phase, elapsed_s, t.takeoff_s, Phase.ABORT)
    if phase == Phase.SEARCH:
        if facts.seen_run >= config.seen_frames_to_approach:
            return Phase.APPROACH, f"pad seen for {facts.seen_run} frames"
        below = _below_forward_view(config, facts) or _search_blind(config, facts)
        return below or _timeout(phase, elapsed_s, t.search_s, Phase.ABORT)
    if phase == Phase.APPROACH:
        if facts.near_run >= config.near_frames_to_switch:
            return Phase.SWITCH, f"near for {facts.near_run} frames"
        return _lost(config, facts) or _timeout(phase, elapsed_s, t.approach_s, Phase.LOST)
    if phase == Phase.SWITCH:
        if facts.seen_run >= config.seen_frames_to_align:
            return Phase.ALIGN, "pad in the downward camera"
        return _timeout(phase, elapsed_s, t.switch_s, Phase.LOST)
    if phase in (Phase.ALIGN, Phase.DESCEND) and not facts.in_air:
        return Phase.LANDED, "on the ground"
    if phase == Phase.ALIGN:
        if facts.centred_for_s >= config.centred_hold_s:
            return Phase.DESCEND, f"centred and slow for {facts.centred_for_s:.1f} s"
        return _lost(config, facts) or _timeout(phase, elapsed_s, t.align_s, Phase.LOST)
    if phase == Phase.DESCEND:
        return _descend_rule(config, elapsed_s, facts)
    if phase == Phase.LAND:
        if not facts.in_air:
            return Phase.LANDED, "on the ground"
        return _timeout(phase, elapsed_s, t.land_s, Phase.ABORT)
    if phase == Phase.LOST:
        if facts.seen_run >= config.seen_frames_to_align:
            back = Phase.ALIGN if facts.lost_camera == CameraName.DOWN else Phase.APPROACH
            return back, f"pad found again on the {facts.lost_camera} camera"
        below = _below_forward_view(config, facts)
        if facts.lost_camera == CameraName.FORWARD and below:
            return below
        if elapsed_s > config.search_after_s:
            return Phase.SEARCH, f"not found again in {config.search_after_s:.0f} s"
    return None


def _descend_rule(
    config: MissionConfig, elapsed_s: float, facts: MissionFacts
) -> tuple[Phase, str] | None:
    lost = _lost(config, facts)
    if lost:
        return lost
    off = facts.offset_m
    if math.isfinite(off) and off > config.off_centre_m:
        return Phase.ALIGN, f"drifted off centre ({off:.2f} m)"
    at_height = facts.altitude_m <= config.touchdown_height_m
    # both where it is and where it would stop (an autopilot's LAND holds the stopping point)
    stop = max(facts.stop_offset_m, off) if math.isfinite(facts.stop_offset_m) else off
    slow = not facts.speed_m_s > config.land_speed_m_s  # NaN speed: not known to be fast
    tolerance = config.land_tolerance_m(facts.low_for_s)
    if at_height and slow and math.isfinite(stop) and stop <= tolerance:
        return Phase.LAND, (
            f"at touchdown height ({facts.altitude_m:.2f} m), {stop:.3f} m off centre "
            f"(stopping point included; tolerance {tolerance:.3f} m)"
        )
    return _timeout(Phase.DESCEND, elapsed_s, config.timeouts.descend_s, Phase.ALIGN)


class PhaseMachine:
    """The current phase, since when, and the log of changes (the last ``keep`` of them)."""

    def __init__(self, phase: Phase = Phase.IDLE, now_s: float = 0.0, keep: int = 1000) -> None:
        self.phase = phase
        self.since_s = now_s
        self.history: deque[PhaseChange] = deque(maxlen=keep)

    def elapsed_s(self, now_s: float) -> float:
        return now_s - self.since_s

    def go(self, to: Phase, reason: str, now_s: float) -> PhaseChange | None:
        """Enter ``to`` (a change to the same phase is ignored); returns the logged change."""
        if to == self.phase:
            return None
        change = PhaseChange(now_s, self.phase, to, reason)
        self.history.append(change)
        self.phase, self.since_s = to, now_s
        return change
