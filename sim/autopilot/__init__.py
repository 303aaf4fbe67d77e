"""The MAVLink autopilot personality of the bundled SITL: a pure state machine.

Start with :class:`Autopilot` (``step(now_s, messages) -> messages``) or, for bytes,
:class:`AutopilotLink` (``feed`` / ``feed_datagram``, then ``step(now_s) -> frames``).
Two personalities, :class:`Px4` and :class:`ArduPilot`, differ in what
:class:`~sim.autopilot.firmware.Firmware` describes: HEARTBEAT identity and ``custom_mode``,
mode numbers, arming and take-off rules, parameters, failsafes and wording.

Module map::

    dialect     pymavlink's ardupilotmega module (the codec's message classes)
    codec       bytes <-> messages, robust to garbage; sequence numbers
    config      AutopilotConfig (ids, origin, rates, thresholds)
    firmware    the Firmware interface; px4, ardupilot implement it
    modes       ModeSpec and Behaviour; HEARTBEAT base_mode
    params      parameter table and PARAM_VALUE encoding
    firmware_params  the parameters only served, as the real firmwares list them
    missions    the mission protocol: mission, fence, rally lists; upload refusals
    sequencer   flying a mission: pure transitions over its items
    mission_flight  the mission mode (AUTO, AUTO.MISSION) on the state machine
    flight      the state machine: arming, modes, take-off, land detection, auto-disarm
    behaviours  the vehicle command each tick; take-off and return progress
    failsafe    PX4 offboard loss, ArduPilot GUIDED timeout
    setpoints   SET_POSITION_TARGET_LOCAL_NED decoding and validation
    inputs      MANUAL_CONTROL sticks, LANDING_TARGET
    guidance    velocity commands toward a point; holds
    commands    COMMAND_LONG / COMMAND_INT and their ACKs
    handlers    every other incoming message; addressing rules
    telemetry   the streamed messages, from one Snapshot
    streams     per-message intervals (SET_MESSAGE_INTERVAL)
    geo         NED <-> latitude / longitude, Euler -> quaternion
    autopilot   Autopilot: the step
    link        AutopilotLink: bytes in, bytes out
"""

from gcs.mavlink.codec import Codec, CodecStats
from gcs.mavlink.dialect import Message, mav
from sim.autopilot.ardupilot import ArduPilot
from sim.autopilot.autopilot import Autopilot, AutopilotStats, AutopilotTruth, firmware_for
from sim.autopilot.config import DEFAULT_STREAM_RATES_HZ, AutopilotConfig
from sim.autopilot.errors import AutopilotConfigError, AutopilotError
from sim.autopilot.firmware import Firmware, Personality
from sim.autopilot.flight import AutopilotEvent
from sim.autopilot.inputs import LandingTarget
from sim.autopilot.link import AutopilotLink
from sim.autopilot.modes import Behaviour, ModeSpec
from sim.autopilot.params import ParamSpec, ParamStore
from sim.autopilot.px4 import Px4, px4_custom_mode

__all__ = [
    "DEFAULT_STREAM_RATES_HZ",
    "ArduPilot",
    "Autopilot",
    "AutopilotConfig",
    "AutopilotConfigError",
    "AutopilotError",
    "AutopilotEvent",
    "AutopilotLink",
    "AutopilotStats",
    "AutopilotTruth",
    "Behaviour",
    "Codec",
    "CodecStats",
    "Firmware",
    "LandingTarget",
    "Message",
    "ModeSpec",
    "ParamSpec",
    "ParamStore",
    "Personality",
    "Px4",
    "firmware_for",
    "mav",
    "px4_custom_mode",
]
