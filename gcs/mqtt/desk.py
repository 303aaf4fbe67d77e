"""The one command layer, whatever carried the command: check, deduplicate, execute, reply,
audit.

A transport (the MQTT bridge, the web console) hands :meth:`CommandDesk.handle` the
command's name and its JSON payload (the wire format of :mod:`gcs.mqtt.commands`) with the
:class:`CommandPolicy` it grants this sender; the desk decodes it, answers a repeated id with
the first reply, calls the target (``Autonomy.command``'s signature) or the pilot sink, and
tells the ``audit`` callback every reply once -- so a command means the same, is answered the
same and is recorded the same, whichever way it came.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

from control.signals import PilotInput

from .commands import (
    CommandError,
    CommandReply,
    CommandRequest,
    CommandTarget,
    Policy,
    RecentRequests,
    ReplyCode,
    decode_command,
    request_id_of,
)
from .config import ALL_COMMANDS

__all__ = ["Audit", "CommandDesk", "CommandPolicy", "PilotSink"]

log = logging.getLogger("gcs.commands")

PilotSink = Callable[[PilotInput], None]
# (transport, reply): called once per executed or refused command (not for a repeat)
Audit = Callable[[str, CommandReply], None]


@dataclass(frozen=True)
class CommandPolicy:
    """What one sender may do: the commands allowed, the HMAC secret (None: unsigned), the
    longest ttl and the clock skew tolerated (``MqttConfig`` has the same fields)."""

    allowed_commands: frozenset[str] = ALL_COMMANDS
    command_secret: str | None = None
    max_ttl_s: float = 30.0
    max_clock_skew_s: float = 2.0


class CommandDesk:
    """Executes commands for every transport (call on the event loop's thread)."""

    def __init__(
        self,
        target: CommandTarget,
        *,
        pilot_sink: PilotSink | None = None,
        clock: Callable[[], float] = time.monotonic,
        wall_clock: Callable[[], float] = time.time,
        audit: Audit | None = None,
    ) -> None:
        """``clock`` gives the ``now_s`` passed to the target and stamped on pilot input
        (the daemon's tick clock); ``wall_clock`` (Unix time) checks expiry."""
        self.target = target
        self.pilot_sink = pilot_sink
        self.audit = audit
        self._clock = clock
        self.wall = wall_clock
        self._recent = RecentRequests()

    def handle(
        self,
        name: str,
        payload: bytes,
        policy: Policy,
        *,
        transport: str,
        retained: bool = False,
    ) -> CommandReply:
        """Check one command and execute it if valid; the reply to send."""
        now_wall = self.wall()
        try:
            if retained:
                raise CommandError(ReplyCode.MALFORMED, "retained commands are refused")
            request = decode_command(name, payload, config=policy, now_wall_s=now_wall)
        except CommandError as err:
            reply = CommandReply(err.request_id, name, err.code, err.message)
        else:
            cached = self._recent.get(name, request.request_id, now_wall)
            if cached is not None:
                return cached  # a repeat (QoS 1 redelivery or replay): same answer, no effect
            reply = self._execute(request)
            self._recent.remember(request, reply, policy.max_clock_skew_s)
        self._record(transport, reply)
        return reply

    def refuse(self, name: str, payload: bytes, message: str, *, transport: str) -> CommandReply:
        """A sender the transport did not authorise (no effect), answered and audited."""
        reply = CommandReply(request_id_of(payload), name, ReplyCode.UNAUTHORISED, message)
        self._record(transport, reply)
        return reply

    def _record(self, transport: str, reply: CommandReply) -> None:
        if not reply.ok:
            log.info("%s command %s refused: %s %s", transport, reply.command,
                     reply.code.value, reply.message)  # fmt: skip
        if self.audit is not None and not (reply.ok and reply.command == "pilot"):
            self.audit(transport, reply)  # a stick stream's samples are not each recorded

    def _execute(self, request: CommandRequest) -> CommandReply:
        name, rid, now_s = request.name, request.request_id, self._clock()
        try:
            if name == "pilot":
                return self._pilot(request, now_s)
            outcome = self.target.command(name, request.args, now_s)
        except Exception as exc:  # a failing target must not kill the transport
            log.exception("command %s failed in the target", name)
            return CommandReply(rid, name, ReplyCode.FAILED, f"{type(exc).__name__}: {exc}")
        code = ReplyCode.OK if outcome.ok else ReplyCode.REJECTED
        return CommandReply(rid, name, code, outcome.message)

    def _pilot(self, request: CommandRequest, now_s: float) -> CommandReply:
        if self.pilot_sink is None:
            msg = "this vehicle takes no remote pilot input"
            return CommandReply(request.request_id, "pilot", ReplyCode.REJECTED, msg)
        a = request.args
        self.pilot_sink(
            PilotInput(
                forward=_f(a.get("forward")),
                right=_f(a.get("right")),
                up=_f(a.get("up")),
                yaw=_f(a.get("yaw")),
                stamp_s=now_s,
                source="mqtt",
                resume_autonomy=a.get("resume_autonomy") is True,
            )
        )
        return CommandReply(request.request_id, "pilot", ReplyCode.OK, "")


def _f(value: object) -> float:
    return float(value) if isinstance(value, int | float) and math.isfinite(value) else 0.0
