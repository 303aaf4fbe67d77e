"""The ``Vehicle`` port: what the daemon needs from an autopilot link, whatever the backend.

Open one with :func:`gcs.vehicle.open_vehicle` (an async context manager); its normal exit
stops the setpoint stream and closes the link; its exceptional exit first commands the
configured safe action (hold or land) within ``safe_exit_timeout_s``, then closes.

Frames follow ``control.signals``: setpoints are body-frame velocities (FRD), telemetry
positions are metres north/east of the take-off point (the local position when the
vehicle armed; until then the first local position seen).

Errors (all :class:`VehicleError`)::

    VehicleError
    ├── ConnectTimeout        no autopilot HEARTBEAT within the timeout
    ├── CommandTimeout        no COMMAND_ACK (or confirmation) after the retries, by the deadline
    ├── CommandRejected       COMMAND_ACK with a result other than ACCEPTED (carries MAV_RESULT)
    ├── ModeChangeTimeout     the mode was accepted but the HEARTBEAT never showed it
    └── NotReadyToArm         the autopilot did not report itself ready to arm in time
    VehicleConfigError (also a ValueError): a bad VehicleConfig value, with how to fix it
"""

from __future__ import annotations

import math
from collections.abc import AsyncIterator
from dataclasses import dataclass
from enum import IntEnum, StrEnum
from types import TracebackType
from typing import Protocol, Self, runtime_checkable

from control.signals import PilotInput, Setpoint, Telemetry

__all__ = [
    "AutopilotKind",
    "CommandRejected",
    "CommandTimeout",
    "ConnectTimeout",
    "EventKind",
    "LandedState",
    "LandingTargetBody",
    "LinkCounters",
    "ManualControl",
    "ModeChangeTimeout",
    "NotReadyToArm",
    "Vehicle",
    "VehicleConfigError",
    "VehicleError",
    "VehicleEvent",
    "VehicleInfo",
    "VehicleLink",
    "VehicleTelemetry",
]


class AutopilotKind(StrEnum):
    PX4 = "px4"
    ARDUPILOT = "ardupilot"


class LandedState(IntEnum):
    """MAV_LANDED_STATE (EXTENDED_SYS_STATE.landed_state)."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


class EventKind(StrEnum):
    STATUSTEXT = "statustext"  # the autopilot said something (text, severity)
    MODE = "mode"  # the HEARTBEAT's mode changed, or its first after LINK_BACK (text = the mode)
    ARMED = "armed"
    DISARMED = "disarmed"
    FAILSAFE = "failsafe"  # a STATUSTEXT/mode change that reads as a failsafe
    LINK_LOST = "link_lost"  # no message for link_timeout_s of the autopilot's time
    LINK_BACK = "link_back"  # the autopilot heard again; a MODE event follows, changed or not
    REBOOTED = "rebooted"  # the autopilot's boot clock went back: it restarted
    SETPOINT_STALE = "setpoint_stale"  # the service stopped calling set_velocity: zero sent
    SETPOINT_HOLD = "setpoint_hold"  # ... for stale_hold_after_s: hold commanded
    GARBAGE = "garbage"  # malformed bytes dropped (rate-limited: at most one per second)


@dataclass(frozen=True)
class VehicleInfo:
    autopilot: AutopilotKind
    system_id: int
    component_id: int
    vehicle_type: int  # MAV_TYPE from the HEARTBEAT (2 = quadrotor)


@dataclass(frozen=True)
class VehicleEvent:
    kind: EventKind
    text: str
    t_s: float  # the event loop's clock (time.monotonic) when it happened
    severity: int | None = None  # MAV_SEVERITY for STATUSTEXT (0 emergency .. 7 debug)


@dataclass(frozen=True)
class VehicleTelemetry:
    """One telemetry update: the tick's :class:`Telemetry` plus what the shell needs."""

    telemetry: Telemetry  # stamp_s: the autopilot's clock (time_boot_ms / 1000)
    received_s: float  # the event loop's clock when the update arrived
    mode: str  # "OFFBOARD", "AUTO.LOITER", "GUIDED", "LAND", ... ("" until known)
    landed_state: LandedState
    relative_altitude_m: float  # above the take-off point
    range_m: float  # downward rangefinder (NaN when none or stale)
    local_ned_m: tuple[float, float, float]  # the autopilot's own LOCAL_POSITION_NED
    clock_rate: float = math.nan  # the autopilot's seconds per wall second, when measured


@dataclass(frozen=True)
class LinkCounters:
    """Cumulative link statistics."""

    bytes_in: int = 0
    messages_in: int = 0
    bad_frames: int = 0  # malformed frames (bad CRC, length, prefix) and garbage runs
    bad_bytes: int = 0  # bytes dropped as garbage or in malformed frames
    unknown_messages: int = 0  # well-framed messages of ids the dialect does not know
    frames_out: int = 0
    setpoints_out: int = 0
    heartbeats_in: int = 0


@dataclass(frozen=True)
class ManualControl:
    """A MANUAL_CONTROL (#69) sample from another ground station."""

    x: int  # forward, -1000..1000
    y: int  # right
    z: int  # throttle 0..1000, 500 = hold altitude
    r: int  # yaw, clockwise
    buttons: int
    source_system: int
    t_s: float  # the event loop's clock

    def to_pilot_input(self) -> PilotInput:
        def axis(value: float, span: float) -> float:
            return min(max(value / span, -1.0), 1.0)

        return PilotInput(
            forward=axis(self.x, 1000.0), right=axis(self.y, 1000.0),
            up=axis(self.z - 500.0, 500.0), yaw=axis(self.r, 1000.0),
            stamp_s=self.t_s, source="manual_control",
        )  # fmt: skip


@dataclass(frozen=True)
class LandingTargetBody:
    """Where the pad is, relative to the vehicle, in the level body frame (FRD, metres).

    The backend converts it to the autopilot's expected LANDING_TARGET: PX4 gets the pad's
    MAV_FRAME_LOCAL_NED position (position_valid 1); ArduPilot gets MAV_FRAME_BODY_FRD
    angles, distance and offset (position_valid 1).
    """

    forward_m: float
    right_m: float
    down_m: float  # > 0: the pad is below


class VehicleError(Exception):
    """Base of the vehicle link's errors."""


class ConnectTimeout(VehicleError):
    pass


class CommandTimeout(VehicleError):
    def __init__(self, command: int, what: str) -> None:
        super().__init__(what)
        self.command = command


class CommandRejected(VehicleError):
    """The autopilot answered with a MAV_RESULT other than ACCEPTED."""

    def __init__(self, command: int, result: int, what: str) -> None:
        super().__init__(what)
        self.command = command  # MAV_CMD
        self.result = result  # MAV_RESULT: 1 TEMPORARILY_REJECTED, 2 DENIED, 4 FAILED, ...


class ModeChangeTimeout(VehicleError):
    pass


class NotReadyToArm(VehicleError):
    """The autopilot never said it may arm (EKF position, pre-arm checks) by the deadline;
    the message says what was missing and what the autopilot said (its pre-arm texts)."""


class VehicleConfigError(VehicleError, ValueError):
    pass


@runtime_checkable
class Vehicle(Protocol):
    """A connected autopilot. All commands raise :class:`VehicleError` subclasses."""

    @property
    def info(self) -> VehicleInfo | None:
        """The autopilot once its HEARTBEAT has been seen."""
        ...

    @property
    def latest(self) -> Telemetry:
        """The newest telemetry (NaN fields and ``link_ok`` False until known)."""
        ...

    def snapshot(self) -> VehicleTelemetry:
        """The newest telemetry with mode, landed state and raw position."""
        ...

    @property
    def counters(self) -> LinkCounters: ...

    async def wait_connected(self, timeout_s: float) -> VehicleInfo:
        """Wait for the autopilot's HEARTBEAT (and first telemetry); ConnectTimeout if none."""
        ...

    async def arm(self) -> None:
        """Arm (ArduPilot: switches to GUIDED first); returns once the HEARTBEAT shows it."""
        ...

    async def disarm(self) -> None: ...

    async def take_off(self, altitude_m: float) -> None:
        """Arm if needed and take off to ``altitude_m`` above the take-off point.

        Returns once the take-off is accepted; watch telemetry for the altitude.
        """
        ...

    async def get_param(self, name: str) -> float:
        """The autopilot's parameter ``name`` (a float), within the command deadline."""
        ...

    def set_link_timeout(self, seconds: float) -> None:
        """Silence (the autopilot's seconds) after which the link counts as lost."""
        ...

    async def land(self, centring: bool = False) -> None:
        """Switch to the autopilot's land mode (confirmed). Until it shows, zero velocity
        streams; ``centring``: the caller's setpoints (``set_velocity``) stream instead, so
        that the vehicle keeps over the pad while a lossy link carries the command."""
        ...

    async def hold(self) -> None:
        """Stop streaming and hold position (PX4 AUTO.LOITER, ArduPilot BRAKE; confirmed)."""
        ...

    async def start_velocity_control(self) -> None:
        """Start the setpoint stream (zero velocity unless set) and switch to OFFBOARD
        (PX4, after ~1 s of stream) or GUIDED (ArduPilot); returns once confirmed."""
        ...

    def set_velocity(self, setpoint: Setpoint) -> None:
        """Non-blocking: the stream owner sends this from its next tick on.

        Non-finite fields become 0. If not called again for ``setpoint_timeout_s`` the
        stream sends zero velocity (SETPOINT_STALE), after ``stale_hold_after_s`` it holds.
        """
        ...

    def stop_streaming(self) -> None:
        """Stop sending setpoints (the autopilot's own failsafe takes over)."""
        ...

    @property
    def streaming(self) -> bool: ...

    async def send_landing_target(self, target: LandingTargetBody) -> None:
        """One LANDING_TARGET in the autopilot's frame (send at 10+ Hz while landing)."""
        ...

    def telemetry(self) -> AsyncIterator[VehicleTelemetry]:
        """Every telemetry update (LOCAL_POSITION_NED rate) and link changes, newest first:
        a slow reader skips updates, it never sees a backlog."""
        ...

    def events(self) -> AsyncIterator[VehicleEvent]:
        """Every event from the moment of the call (a bounded queue; the oldest are dropped)."""
        ...


class VehicleLink(Vehicle, Protocol):
    """A :class:`Vehicle` not yet open: what ``open_vehicle`` returns (``async with``)."""

    async def __aenter__(self) -> Self: ...

    async def __aexit__(
        self, et: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None: ...
