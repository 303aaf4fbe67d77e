"""The flight supervisor: who has the vehicle, as one pure state machine.

The daemon feeds it every fact that bears on authority over the vehicle (a tick of the
autonomy, a mode seen in the autopilot's HEARTBEAT, an autopilot failsafe message, the link
lost and back, an action of ours finished or failed, a person's resume, a restart of the
autopilot) through :meth:`Supervisor.on`; it answers with the :class:`Action` list to
perform, and says through :attr:`Supervisor.stream` what the tick may send. It never reads
a clock or does I/O: every event carries its time.

States (:class:`State`):

=================  =======================================================================
``grounded``       before take-off; only a take-off request leaves it
``taking_off``     our take-off is in progress
``holding``        the autopilot holds in the air and the daemon may take it (after our
                   take-off, our hold, a person's resume, or an outage the daemon detected
                   and the autopilot answered with a hold)
``velocity``       the autopilot is in our mode (OFFBOARD / GUIDED); setpoints stream
``link_lost``      the daemon hears nothing; zero velocity streams in case the autopilot
                   still hears us, until just before its own setpoint timeout runs out
``failsafe``       the autopilot's own failsafe (LAND, RTL, or a hold after its own
                   setpoint-loss message) has the vehicle
``foreign``        someone else changed the mode (a pilot's switch, another ground station)
``landing``        our landing is in progress
``done``           on the ground after flying, or the autopilot restarted
=================  =======================================================================

Rules that matter most:

- ``failsafe`` and ``foreign`` are final for the flight unless a person resumes (the MQTT
  ``resume`` command, the resume button): the daemon commands no mode and streams nothing.
- The daemon resumes by itself only from an outage it detected (``link_lost``) that the
  autopilot answered with a hold, or whose hold shows within ``outage_grace_s`` of the link
  coming back; never from the autopilot's LAND or RTL.
- An outage longer than the autopilot's own setpoint timeout is the autopilot's: our
  stream stops before that timeout runs out, so that no setpoint reaches it after it has
  acted (PX4 leaves its offboard-loss landing for OFFBOARD again as soon as setpoints come
  back), and after the outage the mode seen before it is not trusted: what follows is
  decided by the mode its next HEARTBEAT reports (the vehicle reports it, changed or not).
- A mode change during our own action is judged against what that action produces; any
  other change is recorded at once, even while an action is in flight (which is cancelled).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

__all__ = [
    "Action",
    "ActionDone",
    "ActionFailed",
    "Event",
    "FailsafeText",
    "LinkBack",
    "LinkLost",
    "ModeKind",
    "ModeSeen",
    "Rebooted",
    "Request",
    "Resume",
    "State",
    "Stop",
    "Stream",
    "Supervisor",
    "Tick",
    "mode_kind",
]


class State(StrEnum):
    GROUNDED = "grounded"
    TAKING_OFF = "taking_off"
    HOLDING = "holding"
    VELOCITY = "velocity"
    LINK_LOST = "link_lost"
    FAILSAFE = "failsafe"
    FOREIGN = "foreign"
    LANDING = "landing"
    DONE = "done"


class ModeKind(StrEnum):
    OURS = "ours"  # OFFBOARD, GUIDED: velocity setpoints are obeyed
    HOLD = "hold"  # AUTO.LOITER, BRAKE: the autopilot holds position
    LAND = "land"
    RTL = "rtl"
    TAKEOFF = "takeoff"
    OTHER = "other"  # anything a pilot or another station would choose


class Action(StrEnum):
    TAKE_OFF = "take_off"
    ENTER_VELOCITY = "enter_velocity"
    HOLD = "hold"
    LAND = "land"
    STOP_STREAM = "stop_stream"  # stop our setpoint stream; commands no mode
    CANCEL = "cancel"  # cancel the action in flight (its result is then ignored)


class Request(StrEnum):
    """What the autonomy or the daemon's own failsafes ask of the vehicle in a tick."""

    TAKEOFF = "takeoff"
    HOLD = "hold"
    LAND = "land"


class Stream(StrEnum):
    """What the tick sends: the decision's setpoint, zero velocity, or nothing; or, while
    our landing has been on its way for ``Supervisor.centre_after_s`` and the autopilot is
    still in our mode, the autonomy's landing setpoint (centring over the pad, slow) if the
    landing is the autonomy's, else zero."""

    SETPOINT = "setpoint"
    ZERO = "zero"
    NONE = "none"
    CENTRING = "centring"


_MODE_KINDS = {
    "OFFBOARD": ModeKind.OURS, "GUIDED": ModeKind.OURS,
    "AUTO.LOITER": ModeKind.HOLD, "BRAKE": ModeKind.HOLD,
    "AUTO.LAND": ModeKind.LAND, "AUTO.PRECLAND": ModeKind.LAND, "LAND": ModeKind.LAND,
    "AUTO.RTL": ModeKind.RTL, "RTL": ModeKind.RTL, "SMART_RTL": ModeKind.RTL,
    "AUTO_RTL": ModeKind.RTL,
    "AUTO.TAKEOFF": ModeKind.TAKEOFF,
}  # fmt: skip


def mode_kind(name: str) -> ModeKind:
    """The kind of a mode by the link's name for it (PX4 ``AUTO.LOITER``, ArduPilot ``BRAKE``)."""
    return _MODE_KINDS.get(name.upper(), ModeKind.OTHER)


# --- events ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Tick:
    """One autonomy tick. ``request``: take-off / hold / land asked this tick (or None);
    ``wants_velocity``: the autonomy flies (a flying phase, or the pilot through it);
    ``landed``: the autonomy's mission says it touched down."""

    now_s: float
    in_air: bool
    armed: bool
    link_ok: bool = True
    wants_velocity: bool = False
    request: Request | None = None
    landed: bool = False


@dataclass(frozen=True)
class ModeSeen:
    now_s: float
    name: str

    @property
    def kind(self) -> ModeKind:
        return mode_kind(self.name)


@dataclass(frozen=True)
class FailsafeText:
    """The autopilot said it is in a failsafe (its STATUSTEXT)."""

    now_s: float
    text: str


@dataclass(frozen=True)
class LinkLost:
    now_s: float


@dataclass(frozen=True)
class LinkBack:
    """The autopilot heard again; its mode comes next (a :class:`ModeSeen` from its next
    HEARTBEAT, whether the mode changed or not)."""

    now_s: float


@dataclass(frozen=True)
class ActionDone:
    now_s: float
    action: Action


@dataclass(frozen=True)
class ActionFailed:
    now_s: float
    action: Action
    reason: str


@dataclass(frozen=True)
class Resume:
    """A person gives the vehicle back to the daemon (MQTT ``resume``, the resume button)."""

    now_s: float
    by: str


@dataclass(frozen=True)
class Rebooted:
    """The autopilot restarted (its boot clock went back)."""

    now_s: float


@dataclass(frozen=True)
class Stop:
    """A stop signal (``action``: land or hold): the daemon performs it outside the
    supervisor, which from then on commands nothing. ``why`` is what the transition says
    (the daemon's own end of a flight, not a signal, says so)."""

    now_s: float
    action: str
    why: str = "stop signal"


Event = (
    Tick | ModeSeen | FailsafeText | LinkLost | LinkBack | ActionDone | ActionFailed | Resume
    | Rebooted | Stop
)  # fmt: skip

_FLYING = frozenset({State.HOLDING, State.VELOCITY, State.LINK_LOST})
_LANDING_WORDS = ("landing", "land ", "returning", "return", "rtl")
_FINAL = frozenset({State.FAILSAFE, State.FOREIGN})
# what each of our actions makes the autopilot show, besides the mode it started in
_EXPECTS: dict[Action, frozenset[ModeKind]] = {
    Action.TAKE_OFF: frozenset({ModeKind.TAKEOFF, ModeKind.HOLD, ModeKind.OURS}),
    Action.ENTER_VELOCITY: frozenset({ModeKind.OURS}),
    Action.HOLD: frozenset({ModeKind.HOLD}),
    Action.LAND: frozenset({ModeKind.LAND}),
}


@dataclass
class Supervisor:
    """See the module docstring. ``outage_grace_s``: how long after the link comes back a
    hold still counts as the autopilot's answer to the outage; ``retry_s``: how long to wait
    before entering velocity control again after a failed attempt; ``failsafe_text_s``: how
    recent an autopilot failsafe message must be to explain a hold; ``setpoint_loss_s``: the
    autopilot's own timeout on our setpoints (PX4 ``COM_OF_LOSS_T``, ArduPilot
    ``GUID_TIMEOUT``; its seconds) and ``link_timeout_s`` how long the daemon takes to see
    an outage: an outage's zero stream stops at ``stream_share`` of the autopilot's timeout
    from the outage's start (a little before it runs out: detection runs late on a loaded
    machine)."""

    outage_grace_s: float = 3.0
    retry_s: float = 1.0
    failsafe_text_s: float = 5.0  # a failsafe message this recent explains a hold
    # on the ground, and not after our own landing: over only after this long, so that an
    # autopilot restart (which first shows as a vehicle disarmed on the ground, its mode
    # changed) is told from a landing
    ground_settle_s: float = 2.0
    # ... and this long while it has never been airborne: an accepted take-off can sit on
    # the ground for seconds (arming, the autopilot's own take-off delay, a lossy link that
    # keeps the armed flag of the last HEARTBEAT heard); over at once, the flight ended
    # just as the vehicle rose (PX4 at 40 % loss: "on the ground, never airborne" 2.0 s
    # after its take-off was accepted, 0.1 s after it entered AUTO.TAKEOFF)
    never_airborne_settle_s: float = 10.0
    setpoint_loss_s: float = math.inf
    link_timeout_s: float = 0.0
    stream_share: float = 0.8
    # our landing, the autopilot still in our mode: zero velocity streams for this long
    # (the autopilot then lands where the vehicle stopped), then the autonomy's centring
    # over the pad (a lossy link can take many tries to carry the command; meanwhile a
    # vehicle told to stand still drifts)
    centre_after_s: float = 1.0
    state: State = State.GROUNDED
    mode: str = ""
    pending: Action | None = None  # our action in flight
    reason: str = ""  # why the state is what it is (for failsafe, foreign, done)
    notes: list[str] = field(default_factory=list)  # what the last event changed, in words
    took_off: bool = False
    rebooted: bool = False
    stopping: bool = False  # a stop signal came: the daemon's safe action, nothing more
    airborne: bool = False  # seen in the air since the take-off
    resumes: int = 0
    _before_outage: State = State.VELOCITY
    _warm: bool = False  # holding after an outage with our stream still up
    _ground_since_s: float = math.inf
    _land_failed: bool = False
    _takeoff_tried: bool = False
    _held_in_outage: bool = False
    _link_back_s: float = -math.inf
    _lost_s: float = -math.inf
    _cold: bool = False  # the outage outlasted our zero stream: it has stopped
    _awaiting_mode: bool = False  # heard again, the autopilot's mode not reported yet
    _retry_at_s: float = -math.inf
    _failsafe_text: str = ""
    _failsafe_s: float = -math.inf
    _landing_s: float = math.inf  # when our landing began
    _now_s: float = -math.inf  # the last tick's time
    history: list[tuple[float, State, str]] = field(default_factory=list)

    # --- the one entry point ----------------------------------------------------------

    def on(self, event: Event) -> list[Action]:
        """Apply ``event``; the actions to perform, in order. ``notes`` says what changed."""
        self.notes = []
        if self.state is State.DONE:
            return []
        match event:
            case Tick():
                return self._tick(event)
            case ModeSeen():
                return self._mode(event)
            case FailsafeText():
                return self._failsafe(event)
            case LinkLost():
                return self._link_lost(event)
            case LinkBack():
                return self._link_back(event)
            case ActionDone():
                return self._done(event)
            case ActionFailed():
                return self._failed(event)
            case Resume():
                return self._resume(event)
            case Rebooted():
                self.rebooted = True
                if self.took_off:
                    return self._go(event.now_s, State.DONE, "the autopilot restarted mid-flight",
                                    [Action.CANCEL] if self.pending else [])  # fmt: skip
                return []
            case Stop():
                return self._stop(event)
        raise TypeError(f"not a supervisor event: {event!r}")

    @property
    def stream(self) -> Stream:
        """What the tick sends now."""
        if self.state is State.VELOCITY and self.pending is None:
            return Stream.SETPOINT
        if self.state is State.LINK_LOST:
            warm = self._before_outage is State.VELOCITY and not self._cold
            return Stream.ZERO if warm else Stream.NONE
        if self.state is State.HOLDING and self._warm:
            return Stream.ZERO  # back from an outage: the stream stays up for the re-entry
        if self.state is State.LANDING and not self.stopping and self._in_our_mode():
            late = self._now_s - self._landing_s >= self.centre_after_s
            return Stream.CENTRING if late else Stream.ZERO
        return Stream.NONE

    def _in_our_mode(self) -> bool:
        return mode_kind(self.mode) is ModeKind.OURS

    @property
    def final(self) -> bool:
        """The autopilot or someone else has the vehicle until a person resumes."""
        return self.state in _FINAL

    @property
    def taken_over(self) -> str | None:
        """Why the autopilot's failsafe or someone else last had the vehicle this flight
        (the transition's words), even when the flight went on to end on the ground or a
        person resumed; None: never."""
        reasons = [why for _, to, why in self.history if to in _FINAL]
        return reasons[-1] if reasons else None

    # --- handlers ---------------------------------------------------------------------

    def _go(self, now_s: float, to: State, reason: str, actions: list[Action]) -> list[Action]:
        if to is not State.HOLDING:
            self._warm = False
        if to is not State.LINK_LOST:
            self._cold = self._awaiting_mode = False
        if to is not self.state:
            if to is State.LANDING:
                self._landing_s = now_s
            self.notes.append(f"{self.state} -> {to}: {reason}")
            self.history.append((now_s, to, reason))
            if to in _FINAL or to is State.DONE:
                self.reason = reason
            self.state = to
        if Action.CANCEL in actions:
            self.pending = None
        return actions

    def _start(self, action: Action) -> list[Action]:
        self.pending = action
        self._takeoff_tried = self._takeoff_tried or action is Action.TAKE_OFF
        return [action]

    def _failsafe(self, e: FailsafeText) -> list[Action]:
        """The autopilot's failsafe message. One that lands or returns is final at once,
        before its mode shows (a HEARTBEAT may be a second away, and an entry into velocity
        control in flight would take the vehicle out of it); a hold's is remembered."""
        self._failsafe_text, self._failsafe_s = e.text, e.now_s
        landing = any(word in e.text.lower() for word in _LANDING_WORDS)
        if not landing or self.state not in (*_FLYING, State.TAKING_OFF):
            return []
        cancel = [Action.CANCEL] if self.pending else []
        return self._go(e.now_s, State.FAILSAFE,
                        f"the autopilot's failsafe ({e.text}): not resuming (its landing stands)",
                        [*cancel, Action.STOP_STREAM])  # fmt: skip

    def _stop(self, e: Stop) -> list[Action]:
        """A stop signal: the daemon performs its safe action itself (unless the autopilot
        or someone else has the vehicle); from now on the supervisor commands nothing."""
        self.stopping = True
        cancel = [Action.CANCEL] if self.pending else []
        if not self.took_off:
            return self._go(e.now_s, State.DONE, f"stopped ({e.action}) before flying", cancel)
        if self.final:
            return cancel
        to = State.LANDING if e.action == "land" else State.HOLDING
        return self._go(e.now_s, to, f"{e.why}: {e.action}", cancel)

    def _settle_s(self) -> float:
        return self.ground_settle_s if self.airborne else self.never_airborne_settle_s

    def _tick(self, t: Tick) -> list[Action]:
        self._now_s = t.now_s
        s = self.state
        self.airborne = self.airborne or (self.took_off and t.in_air)
        grounded = self.took_off and not t.in_air and s is not State.TAKING_OFF
        expected = s is State.LANDING or t.landed or self.stopping
        final = s in _FINAL  # the autopilot's or someone's landing: it ends disarmed
        if not (grounded and (expected or final or not t.armed)):
            self._ground_since_s = math.inf
        elif expected or t.now_s - min(self._ground_since_s, t.now_s) >= self._settle_s():
            cancel = [Action.CANCEL] if self.pending else []
            why = "on the ground" if self.airborne else "on the ground, never airborne"
            return self._go(t.now_s, State.DONE, why, cancel)
        else:  # disarmed on the ground mid-flight: a restart shows as that first; wait
            self._ground_since_s = min(self._ground_since_s, t.now_s)
        if self.stopping:
            return []
        if s is State.GROUNDED:
            if self._takeoff_tried and t.in_air and t.armed and self.pending is None:
                self.took_off = True  # the take-off went through; its answer was lost
                return self._go(t.now_s, State.HOLDING, "airborne after the take-off", [])
            if t.request is Request.TAKEOFF and self.pending is None:
                self._go(t.now_s, State.TAKING_OFF, "take-off requested", [])
                return self._start(Action.TAKE_OFF)
            return []
        if s is State.LANDING:  # our landing command failed (a lossy link): once more
            again = self.pending is None and t.now_s >= self._retry_at_s
            if again and mode_kind(self.mode) is not ModeKind.LAND and self._land_failed:
                self.notes.append("landing again")
                return self._start(Action.LAND)
            return []
        if s in _FINAL or s is State.TAKING_OFF:
            return []
        if s is State.LINK_LOST and not self._cold and t.now_s >= self._stream_until_s():
            self._cold = True
            self.notes.append(
                f"no link for most of the autopilot's own setpoint timeout "
                f"({self.setpoint_loss_s:g} s): the zero stream stops, the autopilot "
                "answers the outage"
            )
            return [Action.STOP_STREAM]
        if t.request is Request.LAND:
            actions = [Action.CANCEL] if self.pending else []
            self._go(t.now_s, State.LANDING, "landing requested", actions)
            return [*actions, *self._start(Action.LAND)]
        if t.request is Request.HOLD:
            held = s is State.HOLDING and mode_kind(self.mode) is ModeKind.HOLD
            if s is State.LINK_LOST or held or self.pending is Action.HOLD:
                return []  # already holding; in an outage the autopilot answers itself
            actions = [Action.CANCEL] if self.pending else []
            self._go(t.now_s, State.HOLDING, "hold requested", actions)
            return [*actions, *self._start(Action.HOLD)]
        wants = t.wants_velocity and t.in_air and t.link_ok
        if s is State.HOLDING and wants and self.pending is None and t.now_s >= self._retry_at_s:
            self.notes.append("entering velocity control")
            return self._start(Action.ENTER_VELOCITY)
        return []

    def _mode(self, m: ModeSeen) -> list[Action]:
        previous, self.mode = self.mode, m.name
        kind = m.kind
        s = self.state
        if s is State.LINK_LOST and self._awaiting_mode:  # its mode after the outage
            self._awaiting_mode = False
            self._held_in_outage = self._held_in_outage or (
                kind is ModeKind.HOLD and m.name != previous
            )
            return self._after_outage(m.now_s)
        if m.name == previous:
            return []
        expected = self.pending is not None and kind in _EXPECTS.get(self.pending, frozenset())
        if expected or s is State.GROUNDED:
            return []
        cancel = [Action.CANCEL] if self.pending else []
        if s is State.LINK_LOST:
            if kind is ModeKind.HOLD:
                self._held_in_outage = True
                self.notes.append(f"the autopilot holds ({m.name}) during the outage")
                return []
            if kind is ModeKind.OURS:
                self._held_in_outage = False
                return []
            return self._final_for(m, cancel)
        if s in _FINAL:
            if kind in (ModeKind.LAND, ModeKind.RTL):
                self.notes.append(f"the vehicle is landing or returning ({m.name})")
            return []
        if kind is ModeKind.OURS:
            if s is State.VELOCITY:
                return []
            if s is State.HOLDING and self.pending is None:
                return []  # someone put it in our mode: wait for our own entry
        if kind is ModeKind.HOLD and s in (State.VELOCITY, State.HOLDING):
            if s is State.HOLDING:
                return []  # still holding, as expected
            if m.now_s - self._link_back_s <= self.outage_grace_s:
                self._before_outage = State.HOLDING
                self._warm = True
                return self._go(m.now_s, State.HOLDING,
                                f"the autopilot held ({m.name}) after the outage: resuming",
                                cancel)  # fmt: skip
        if kind is ModeKind.TAKEOFF and s is State.HOLDING:
            return []
        if s is State.LANDING and kind is ModeKind.LAND:
            return []
        return self._final_for(m, cancel)

    def _final_for(self, m: ModeSeen, cancel: list[Action]) -> list[Action]:
        kind = m.kind
        actions = [*cancel, Action.STOP_STREAM]
        if kind in (ModeKind.LAND, ModeKind.RTL):
            return self._go(m.now_s, State.FAILSAFE,
                            f"the autopilot is in {m.name}: not resuming (its landing stands)",
                            actions)  # fmt: skip
        said = m.now_s - self._failsafe_s <= self.failsafe_text_s
        if kind is ModeKind.HOLD and said:
            return self._go(m.now_s, State.FAILSAFE,
                            f"the autopilot's failsafe ({self._failsafe_text}) holds in {m.name}: "
                            "not resuming", actions)  # fmt: skip
        return self._go(m.now_s, State.FOREIGN,
                        f"the mode was changed to {m.name} by someone else: not resuming",
                        actions)  # fmt: skip

    def _link_lost(self, e: LinkLost) -> list[Action]:
        if self.state is State.LINK_LOST:  # lost again before its mode was reported
            self._awaiting_mode = False
            return []
        if self.state not in _FLYING and self.state is not State.TAKING_OFF:
            return []
        self._lost_s, self._cold = e.now_s, False
        if self.state is not State.TAKING_OFF:
            self._before_outage = self.state
        else:
            self._before_outage = State.HOLDING
        self._held_in_outage = False
        cancel = [Action.CANCEL] if self.pending is Action.ENTER_VELOCITY else []
        return self._go(e.now_s, State.LINK_LOST, "no message from the autopilot", cancel)

    def _link_back(self, e: LinkBack) -> list[Action]:
        self._link_back_s = e.now_s
        if self.state is not State.LINK_LOST:
            return []
        self._awaiting_mode = True
        self.notes.append("the autopilot heard again: waiting for its HEARTBEAT's mode")
        return []

    def _stream_until_s(self) -> float:
        """When an outage's zero stream stops (the daemon's clock)."""
        share = self.stream_share * self.setpoint_loss_s - self.link_timeout_s
        return self._lost_s + max(0.0, share)

    def _after_outage(self, now_s: float) -> list[Action]:
        """The outage is over and the autopilot's mode is known (``self.mode``)."""
        kind = mode_kind(self.mode)
        if kind is ModeKind.OURS and self._before_outage is State.VELOCITY:
            if self._cold:  # our stream stopped: entered again, as after a hold
                self._warm = True
                return self._go(now_s, State.HOLDING,
                                f"link back, still in {self.mode}: entering velocity control "
                                "again", [])  # fmt: skip
            return self._go(now_s, State.VELOCITY, "link back, still in velocity control", [])
        was_holding = self._before_outage is State.HOLDING
        if kind is ModeKind.HOLD or (kind is ModeKind.OURS and was_holding):
            why = "the autopilot held during the outage" if self._held_in_outage else "link back"
            self._warm = self._before_outage is State.VELOCITY
            return self._go(now_s, State.HOLDING, f"{why}: resuming", [])
        if kind is ModeKind.TAKEOFF:
            return self._go(now_s, State.HOLDING, "link back during the take-off", [])
        return self._final_for(ModeSeen(now_s, self.mode), [])

    def _done(self, e: ActionDone) -> list[Action]:
        if e.action is not self.pending:
            return []  # cancelled: its outcome no longer counts
        self.pending = None
        if e.action is Action.TAKE_OFF:
            self.took_off = True
            return self._go(e.now_s, State.HOLDING, "take-off accepted", [])
        if e.action is Action.ENTER_VELOCITY and self.state is State.HOLDING:
            return self._go(e.now_s, State.VELOCITY, "velocity control", [])
        return []

    def _failed(self, e: ActionFailed) -> list[Action]:
        if e.action is not self.pending:
            return []
        self.pending = None
        self.notes.append(f"{e.action} failed: {e.reason}")
        if e.action is Action.TAKE_OFF:
            return self._go(e.now_s, State.GROUNDED, f"take-off failed: {e.reason}", [])
        if e.action in (Action.ENTER_VELOCITY, Action.LAND):
            self._retry_at_s = e.now_s + self.retry_s
            self._land_failed = e.action is Action.LAND
        return []

    def _resume(self, e: Resume) -> list[Action]:
        if self.state not in _FINAL and self.state is not State.HOLDING:
            return []
        self.resumes += 1
        self._failsafe_s = -math.inf
        self._retry_at_s = -math.inf
        return self._go(e.now_s, State.HOLDING, f"resumed by {e.by}", [])
