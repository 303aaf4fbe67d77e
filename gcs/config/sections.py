"""The daemon's configuration: one frozen dataclass per component, composed into
:class:`ServiceConfig`.

Every field has a ``help`` text (it becomes the comment in ``helipad config init``) and is
checked in ``__post_init__``; a bad value raises :class:`ConfigError` naming the key, the
value and what is allowed. Optional values (a path, a URL) are ``None`` when unset; in
TOML and environment variables they are written as the empty string ``""``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from functools import partial
from pathlib import Path
from typing import Any, Literal

from control.signals import Mode
from gcs.config.errors import ConfigError
from gcs.urls import UrlError, check_video, http_like, listen_address, mavlink_endpoint

__all__ = [
    "SECTIONS",
    "AutonomySection",
    "EnvelopeSection",
    "FailsafeSection",
    "LinkSection",
    "LoggingSection",
    "MarkerSection",
    "MqttSection",
    "PilotSection",
    "ServiceConfig",
    "VideoSection",
    "WebSection",
]

Backend = Literal["pymavlink", "mavsdk"]
# what vision.camera.read_calibration reads (OpenCV FileStorage: YAML, JSON or XML)
CALIBRATION_SUFFIXES = (".yaml", ".yml", ".json", ".xml")
TOUCHDOWNS = ("autopilot", "camera", "auto")  # autonomy.touchdown
SafeAction = Literal["hold", "land"]


def _help(text: str, **extra: Any) -> dict[str, Any]:
    return {"help": text, **extra}


def _range(section: str, obj: object, name: str, lo: float, hi: float, unit: str = "") -> None:
    value = getattr(obj, name)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(
            f"[{section}] {name} must be a number, got {value!r}", f"{section}.{name}"
        )
    if not (math.isfinite(value) and lo <= value <= hi):
        raise ConfigError(
            f"[{section}] {name} = {value!r} is out of range: use {lo:g}..{hi:g}{unit}",
            f"{section}.{name}",
        )


def _url(section: str, name: str, check: Callable[[], object]) -> None:
    """A URL checked when the config is loaded: one clear line, before anything opens."""
    try:
        check()
    except UrlError as err:
        raise ConfigError(f"[{section}] {name}: {err}", f"{section}.{name}") from None


def _choice(section: str, obj: object, name: str, allowed: tuple[str, ...]) -> None:
    value = getattr(obj, name)
    if value not in allowed:
        raise ConfigError(
            f"[{section}] {name} = {value!r} is not allowed: use one of {', '.join(allowed)}",
            f"{section}.{name}",
        )


@dataclass(frozen=True)
class LinkSection:
    """The MAVLink link to the autopilot."""

    connect: str = field(
        default="udpin:0.0.0.0:14540",
        metadata=_help(
            "where the autopilot is: udpin:HOST:PORT, udpout:HOST:PORT, "
            "tcp:HOST:PORT or serial:/dev/ttyACM0:57600"
        ),
    )
    backend: Backend = field(default="pymavlink", metadata=_help("pymavlink or mavsdk"))
    sysid: int = field(default=1, metadata=_help("our MAVLink system id (1..255)"))
    compid: int = field(
        default=191, metadata=_help("our component id (191 = MAV_COMP_ID_ONBOARD_COMPUTER)")
    )
    target_sysid: int = field(
        default=0, metadata=_help("the autopilot's system id (0 = the first one heard)")
    )
    setpoint_rate_hz: float = field(default=20.0, metadata=_help("velocity setpoint stream, Hz"))
    heartbeat_rate_hz: float = field(
        default=2.0,
        metadata=_help("our HEARTBEAT rate, Hz (2: ArduPilot's 5 s GCS failsafe needs ten lost)"),
    )
    command_timeout_s: float = field(default=1.0, metadata=_help("wait for COMMAND_ACK, s"))
    command_retries: int = field(default=3, metadata=_help("resends of an unanswered command"))
    connect_timeout_s: float = field(
        default=20.0, metadata=_help("give up when no autopilot is heard for this long, s")
    )
    precision_landing: bool = field(
        default=False,
        metadata=_help(
            "send LANDING_TARGET and let the autopilot's precision landing (PX4 "
            "AUTO.PRECLAND, ArduPilot LAND with PLND_ENABLED) fly the last of the descent"
        ),
    )
    precision_landing_from_m: float = field(
        default=1.0,
        metadata=_help("with precision_landing: hand the landing over at this height, m"),
    )

    def __post_init__(self) -> None:
        if not self.connect.strip():
            raise ConfigError(
                "[link] connect is empty: give e.g. udpin:0.0.0.0:14540", "link.connect"
            )
        _url("link", "connect", lambda: mavlink_endpoint(self.connect))
        _choice("link", self, "backend", ("pymavlink", "mavsdk"))
        _range("link", self, "sysid", 1, 255)
        _range("link", self, "compid", 1, 255)
        _range("link", self, "target_sysid", 0, 255)
        _range("link", self, "setpoint_rate_hz", 2, 100, " Hz (PX4 needs >= 2 Hz)")
        _range("link", self, "heartbeat_rate_hz", 0.2, 10, " Hz")
        _range("link", self, "command_timeout_s", 0.05, 30, " s")
        _range("link", self, "command_retries", 0, 20)
        _range("link", self, "connect_timeout_s", 0.5, 600, " s")
        _range("link", self, "precision_landing_from_m", 0.3, 10, " m")


@dataclass(frozen=True)
class VideoSection:
    """Camera streams (see ``gcs.video.open_frame_source`` for the URL forms)."""

    forward: str | None = field(
        default="http://127.0.0.1:8554/forward.mjpg",
        metadata=_help('forward camera: URL, file or device index ("" = none)'),
    )
    down: str | None = field(
        default="http://127.0.0.1:8554/downward.mjpg",
        metadata=_help('downward camera: URL, file or device index ("" = none)'),
    )
    reconnect_initial_s: float = field(default=0.1, metadata=_help("first reconnect delay, s"))
    reconnect_max_s: float = field(default=5.0, metadata=_help("longest reconnect delay, s"))
    open_timeout_s: float = field(default=5.0, metadata=_help("give up opening a stream after, s"))
    read_timeout_s: float = field(
        default=2.0, metadata=_help("a silent stream is dropped after, s")
    )
    forward_calibration: Path | None = field(
        default=None,
        metadata=_help(
            'forward camera calibration file from helipad calibrate ("" = the SITL camera)'
        ),
    )
    down_calibration: Path | None = field(
        default=None,
        metadata=_help(
            'downward camera calibration file from helipad calibrate ("" = the SITL camera)'
        ),
    )

    def __post_init__(self) -> None:
        if self.forward is None and self.down is None:
            raise ConfigError("[video] give at least one camera: forward or down", "video.forward")
        for name, spec in (("forward", self.forward), ("down", self.down)):
            if spec:
                _url("video", name, partial(check_video, spec))
        for name in ("forward_calibration", "down_calibration"):
            _calibration_path(self, name)
        _range("video", self, "reconnect_initial_s", 0.01, 60, " s")
        _range("video", self, "reconnect_max_s", self.reconnect_initial_s, 600, " s")
        _range("video", self, "open_timeout_s", 0.1, 120, " s")
        _range("video", self, "read_timeout_s", 0.1, 120, " s")


def _calibration_path(video: VideoSection, name: str) -> None:
    """Expand ``~``; the file itself is read when the daemon starts (``perception_from_config``)."""
    value = getattr(video, name)
    if value is None:
        return
    path = Path(value).expanduser()
    if not str(value).strip() or path.suffix.lower() not in CALIBRATION_SUFFIXES:
        raise ConfigError(
            f"[video] {name} = {str(value)!r}: give a calibration file ending in "
            f"{', '.join(CALIBRATION_SUFFIXES)} (write one: helipad calibrate --board chessboard "
            'IMAGES --out camera.yaml), or "" for the SITL camera',
            f"video.{name}",
        )
    object.__setattr__(video, name, path)


@dataclass(frozen=True)
class MarkerSection:
    """The helipad marker the cameras look for (print it: helipad marker --size-m S)."""

    pad_size_m: float = field(
        default=0.5, metadata=_help("side of the printed pad art, m (helipad marker --size-m)")
    )
    wall_height_m: float = field(
        default=0.3,
        metadata=_help(
            "height of the box walls under the pad, m (a flat pad ignores it; helipad "
            "marker prints walls this high)"
        ),
    )

    def __post_init__(self) -> None:
        _range("marker", self, "pad_size_m", 0.05, 10, " m")
        _range("marker", self, "wall_height_m", 0.005, 10, " m")
        pad, wall = self.pad_size_m, self.wall_height_m
        if not 0.1 * pad - 1e-9 <= wall <= pad + 1e-9:
            raise ConfigError(
                f"[marker] wall_height_m = {wall!r} does not fit a {pad:g} m pad: use "
                f"{0.1 * pad:g}..{pad:g} m (the default box's proportion gives "
                f"{pad * _DEFAULT_WALL_PER_PAD:g} m; helipad marker prints walls this high)",
                "marker.wall_height_m",
            )


# the default box's walls per metre of pad (the SITL's box: 0.3 m under a 0.5 m pad)
_DEFAULT_WALL_PER_PAD = MarkerSection().wall_height_m / MarkerSection().pad_size_m


@dataclass(frozen=True)
class AutonomySection:
    """What flies and how."""

    mode: Mode = field(default=Mode.AUTONOMOUS, metadata=_help("autonomous, assistive or manual"))
    grid: int = field(default=5, metadata=_help("image grid N x N: 5 or 10"))
    actions: int = field(default=4, metadata=_help("policy actions: 4 or 8 (with diagonals)"))
    policy: Path | None = field(
        default=None, metadata=_help('GPFMORL policy file ("" = the bundled policy)')
    )
    learn_in_flight: bool = field(default=False, metadata=_help("keep learning while flying"))
    takeoff_altitude_m: float = field(default=1.5, metadata=_help("take-off height, m"))
    rangefinder_sees_pad: bool = field(
        default=True,
        metadata=_help(
            "false: the downward rangefinder measures past the pad to the floor (a firmware "
            "SITL, whose physics has no landing box), so over the pad the box's height is "
            "taken off, as without a rangefinder"
        ),
    )
    touchdown: str = field(
        default="auto",
        metadata=_help(
            "the last of the descent: autopilot (its LAND from the touchdown height), camera "
            "(velocity setpoints to the ground, centring under the downward camera; the "
            "autopilot's land detector ends it) or auto (the camera, on either autopilot)"
        ),
    )

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "mode", Mode(self.mode))
        except ValueError:
            _choice("autonomy", self, "mode", tuple(m.value for m in Mode))
        _choice_int("autonomy", self, "grid", (5, 10))
        _choice_int("autonomy", self, "actions", (4, 8))
        if self.policy is not None:
            object.__setattr__(self, "policy", Path(self.policy).expanduser())
        _range("autonomy", self, "takeoff_altitude_m", 0.5, 50, " m")
        _choice("autonomy", self, "touchdown", TOUCHDOWNS)


def _choice_int(section: str, obj: object, name: str, allowed: tuple[int, ...]) -> None:
    value = getattr(obj, name)
    if isinstance(value, bool) or value not in allowed:
        raise ConfigError(
            f"[{section}] {name} = {value!r} is not allowed: use one of "
            f"{', '.join(map(str, allowed))}",
            f"{section}.{name}",
        )


@dataclass(frozen=True)
class EnvelopeSection:
    """Limits the arbiter clamps every setpoint to."""

    max_speed_m_s: float = field(default=1.0, metadata=_help("horizontal speed limit, m/s"))
    max_climb_m_s: float = field(default=0.7, metadata=_help("climb rate limit, m/s"))
    max_descent_m_s: float = field(default=0.5, metadata=_help("descent rate limit, m/s"))
    max_yaw_rate_rad_s: float = field(default=0.8, metadata=_help("yaw rate limit, rad/s"))
    min_altitude_m: float = field(
        default=0.3, metadata=_help("floor above ground, m (except the final landing)")
    )
    max_altitude_m: float = field(default=10.0, metadata=_help("ceiling above ground, m"))
    geofence_radius_m: float = field(
        default=20.0, metadata=_help("hold when farther than this from take-off, m")
    )

    def __post_init__(self) -> None:
        _range("envelope", self, "max_speed_m_s", 0.05, 20, " m/s")
        _range("envelope", self, "max_climb_m_s", 0.05, 10, " m/s")
        _range("envelope", self, "max_descent_m_s", 0.05, 5, " m/s")
        _range("envelope", self, "max_yaw_rate_rad_s", 0.05, 6.3, " rad/s")
        _range("envelope", self, "min_altitude_m", 0, 100, " m")
        _range("envelope", self, "max_altitude_m", self.min_altitude_m + 0.5, 500, " m")
        _range("envelope", self, "geofence_radius_m", 1, 10_000, " m")


@dataclass(frozen=True)
class FailsafeSection:
    """What the daemon's watchdog does when its inputs go stale."""

    no_frame_zero_s: float = field(
        default=0.5, metadata=_help("no new frame: zero velocity after, s")
    )
    no_frame_climb_s: float = field(
        default=2.0, metadata=_help("no new frame: climb and hold after, s")
    )
    safe_altitude_m: float = field(default=3.0, metadata=_help("height of that climb, m"))
    link_loss_s: float = field(
        default=3.0,
        metadata=_help(
            "longest silence of the autopilot before the link counts as lost, s (the "
            "daemon uses half the autopilot's own COM_OF_LOSS_T / GUID_TIMEOUT when shorter)"
        ),
    )
    on_signal: SafeAction = field(
        default="land", metadata=_help("SIGINT/SIGTERM in flight: hold or land")
    )
    signal_deadline_s: float = field(
        default=5.0, metadata=_help("bound on that action before exit, s")
    )
    low_battery_fraction: float = field(
        default=0.2, metadata=_help("land below this battery fraction (0 = off)")
    )

    def __post_init__(self) -> None:
        _range("failsafe", self, "no_frame_zero_s", 0.05, 10, " s")
        _range("failsafe", self, "no_frame_climb_s", self.no_frame_zero_s, 60, " s")
        _range("failsafe", self, "safe_altitude_m", 0.5, 100, " m")
        _range("failsafe", self, "link_loss_s", 0.5, 60, " s")
        _choice("failsafe", self, "on_signal", ("hold", "land"))
        _range("failsafe", self, "signal_deadline_s", 0.5, 60, " s")
        _range("failsafe", self, "low_battery_fraction", 0, 0.9)


@dataclass(frozen=True)
class LoggingSection:
    """Flight logs (one folder per flight under ``root``)."""

    root: Path = field(
        default=Path("~/.local/share/helipad/flights"), metadata=_help("flight log folder")
    )
    tlog: bool = field(default=True, metadata=_help("record all MAVLink traffic (mavlink.tlog)"))
    flush_interval_s: float = field(default=0.5, metadata=_help("flush and fsync every, s"))
    level: str = field(default="info", metadata=_help("log level: debug, info, warning, error"))

    def __post_init__(self) -> None:
        object.__setattr__(self, "root", Path(self.root).expanduser())
        if not str(self.root).strip():
            raise ConfigError("[logging] root is empty: give a folder", "logging.root")
        _range("logging", self, "flush_interval_s", 0.05, 1.0, " s (a crash loses at most 1 s)")
        _choice("logging", self, "level", ("debug", "info", "warning", "error"))


@dataclass(frozen=True)
class MqttSection:
    """The optional MQTT bridge (off unless ``url`` is set)."""

    url: str | None = field(
        default=None, metadata=_help('broker, mqtt://HOST:1883 or mqtts://… ("" = off)')
    )
    vehicle_id: str = field(default="helipad-1", metadata=_help("topic name of this vehicle"))
    topic_prefix: str = field(default="helipad", metadata=_help("first topic level"))
    telemetry_rate_hz: float = field(default=5.0, metadata=_help("telemetry publish rate, Hz"))
    status_rate_hz: float = field(default=1.0, metadata=_help("status publish rate, Hz"))
    accept_commands: bool = field(default=False, metadata=_help("obey commands sent over MQTT"))

    def __post_init__(self) -> None:
        if self.url is not None:
            url = self.url
            example = 'mqtt://HOST:1883, mqtts:// for TLS ("" = off)'
            _url("mqtt", "url", lambda: http_like(url, ("mqtt", "mqtts"), example))
        for name in ("vehicle_id", "topic_prefix"):
            value = getattr(self, name)
            if not value or any(c in value for c in "/+# "):
                raise ConfigError(
                    f"[mqtt] {name} = {value!r}: use a non-empty name without / + # or spaces",
                    f"mqtt.{name}",
                )
        _range("mqtt", self, "telemetry_rate_hz", 0.1, 100, " Hz")
        _range("mqtt", self, "status_rate_hz", 0.1, 100, " Hz")


@dataclass(frozen=True)
class WebSection:
    """The optional operator console and its API (off unless ``listen`` is set)."""

    listen: str | None = field(
        default=None, metadata=_help('serve the console on [HOST:]PORT, host 127.0.0.1 ("" = off)')
    )
    token: str | None = field(
        default=None,
        metadata=_help(
            'commander token, 16+ characters ("" = a new random one each run, printed at start)'
        ),
    )
    camera_fps: float = field(default=10.0, metadata=_help("camera frames sent per second"))
    standby_fps: float = field(
        default=5.0,
        metadata=_help("frames per second of the camera on standby (at most camera_fps)"),
    )
    telemetry_hz: float = field(default=20.0, metadata=_help("telemetry sent per second"))

    def __post_init__(self) -> None:
        if self.listen is not None:
            listen = self.listen
            _url("web", "listen", lambda: listen_address(listen))
        if self.token is not None and (len(self.token) < 16 or not self.token.isprintable()):
            raise ConfigError(
                '[web] token must be 16 or more printable characters (or "" for a random one)',
                "web.token",
            )
        _range("web", self, "camera_fps", 1, 60, " frames/s")
        _range("web", self, "standby_fps", 1, 60, " frames/s")
        _range("web", self, "telemetry_hz", 1, 50, " Hz")


@dataclass(frozen=True)
class PilotSection:
    """The human pilot's inputs (joystick, MANUAL_CONTROL)."""

    joystick: bool = field(default=False, metadata=_help("read a local joystick (pygame)"))
    joystick_index: int = field(default=0, metadata=_help("which joystick"))
    axes: tuple[int, ...] = field(
        default=(4, 3, 1, 0), metadata=_help("joystick axis for forward, right, up, yaw")
    )
    invert: tuple[bool, ...] = field(
        default=(True, False, True, False), metadata=_help("invert forward, right, up, yaw")
    )
    resume_button: int = field(default=0, metadata=_help("button that gives control back"))
    dead_zone: float = field(default=0.05, metadata=_help("stick dead zone, 0..0.5"))
    expo: float = field(default=0.3, metadata=_help("stick expo, 0 (linear) .. 1"))
    override_threshold: float = field(
        default=0.2, metadata=_help("stick deflection that takes over from the autonomy, 0..1")
    )
    manual_control: bool = field(default=True, metadata=_help("accept MAVLink MANUAL_CONTROL"))

    def __post_init__(self) -> None:
        object.__setattr__(self, "axes", tuple(self.axes))
        object.__setattr__(self, "invert", tuple(self.invert))
        if len(self.axes) != 4 or not all(isinstance(a, int) and 0 <= a < 32 for a in self.axes):
            raise ConfigError(
                f"[pilot] axes = {list(self.axes)}: give 4 axis numbers 0..31 "
                "(forward, right, up, yaw)",
                "pilot.axes",
            )
        if len(self.invert) != 4 or not all(isinstance(b, bool) for b in self.invert):
            raise ConfigError(
                f"[pilot] invert = {list(self.invert)}: give 4 booleans (forward, right, up, yaw)",
                "pilot.invert",
            )
        _range("pilot", self, "joystick_index", 0, 31)
        _range("pilot", self, "resume_button", 0, 63)
        _range("pilot", self, "dead_zone", 0, 0.5)
        _range("pilot", self, "expo", 0, 1)
        _range("pilot", self, "override_threshold", max(0.01, self.dead_zone), 1)


@dataclass(frozen=True)
class ServiceConfig:
    """Everything ``helipad run`` needs, one section per component."""

    link: LinkSection = field(default_factory=LinkSection)
    video: VideoSection = field(default_factory=VideoSection)
    marker: MarkerSection = field(default_factory=MarkerSection)
    autonomy: AutonomySection = field(default_factory=AutonomySection)
    envelope: EnvelopeSection = field(default_factory=EnvelopeSection)
    failsafe: FailsafeSection = field(default_factory=FailsafeSection)
    logging: LoggingSection = field(default_factory=LoggingSection)
    mqtt: MqttSection = field(default_factory=MqttSection)
    pilot: PilotSection = field(default_factory=PilotSection)
    web: WebSection = field(default_factory=WebSection)

    def __post_init__(self) -> None:
        if self.failsafe.safe_altitude_m > self.envelope.max_altitude_m:
            raise ConfigError(
                f"[failsafe] safe_altitude_m = {self.failsafe.safe_altitude_m} is above "
                f"[envelope] max_altitude_m = {self.envelope.max_altitude_m}: lower one or "
                "raise the other",
                "failsafe.safe_altitude_m",
            )


SECTIONS: dict[str, type[Any]] = {
    "link": LinkSection,
    "video": VideoSection,
    "marker": MarkerSection,
    "autonomy": AutonomySection,
    "envelope": EnvelopeSection,
    "failsafe": FailsafeSection,
    "logging": LoggingSection,
    "mqtt": MqttSection,
    "pilot": PilotSection,
    "web": WebSection,
}
assert tuple(SECTIONS) == tuple(f.name for f in fields(ServiceConfig))
