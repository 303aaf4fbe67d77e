"""Commands over MQTT, sans I/O: decode and check a ``cmd/{name}`` payload, encode replies.

Wire format (UTF-8 JSON, topic ``{root}/{vehicle}/cmd/{name}``, QoS 1, never retained)::

    {"id": "c0ffee", "timestamp_s": 1718000000.25, "ttl_s": 2.0, "args": {"mode": "manual"}}

``id`` is a client-chosen string (1-128 chars, unique per command); ``timestamp_s`` is the
sender's Unix time; the command expires ``ttl_s`` seconds after it (clamped to the
bridge's ``max_ttl_s``). ``args`` is optional (default ``{}``):

- ``takeoff``: optional ``altitude_m`` (0 < h <= 100)
- ``land``, ``hold``, ``resume``, ``abort``: none
- ``set_mode``: ``mode`` = ``"autonomous"`` | ``"assistive"`` | ``"manual"``
- ``pilot``: ``forward``, ``right``, ``up``, ``yaw`` in [-1, 1] (missing = 0) and optional
  ``resume_autonomy`` (bool) -- one sample of a remote stick stream

When the bridge has a ``command_secret`` every command must be *signed*: the payload is
``{"signed": "<the JSON text above>", "auth": "<hex HMAC-SHA256>"}`` where the HMAC is over
``"{name}\\n{signed}"`` (UTF-8) with the secret as key; :func:`encode_command` does it. A
command with a bad or missing signature, or whose name is not in the bridge's allow-list,
is *unauthorised*. A repeated ``id`` within its ttl is answered with the first reply and
has no second effect (QoS 1 may deliver twice; a captured message cannot be replayed).

The reply, on ``cmd/{name}/reply`` (QoS 1): ``{"id", "command", "ok", "code", "message",
"timestamp_s"}`` with ``code`` one of :class:`ReplyCode`.
"""

from __future__ import annotations

import contextlib
import hashlib
import hmac
import json
import math
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Protocol

from control.signals import Mode

from .config import ALL_COMMANDS

__all__ = [
    "CommandError",
    "CommandOutcome",
    "CommandReply",
    "CommandRequest",
    "CommandTarget",
    "RecentRequests",
    "ReplyCode",
    "decode_command",
    "encode_command",
    "request_id_of",
    "sign_command",
]

_MAX_ID_LEN = 128
_STICKS = ("forward", "right", "up", "yaw")
_ALLOWED_ARGS: dict[str, frozenset[str]] = {
    "takeoff": frozenset({"altitude_m"}),
    "land": frozenset(),
    "hold": frozenset(),
    "resume": frozenset(),
    "abort": frozenset(),
    "set_mode": frozenset({"mode"}),
    "pilot": frozenset({*_STICKS, "resume_autonomy"}),
}


class ReplyCode(StrEnum):
    OK = "ok"  # the target accepted the command
    REJECTED = "rejected"  # well-formed, but the target (arbiter) said no
    MALFORMED = "malformed"  # not JSON, missing/invalid fields or arguments
    UNKNOWN = "unknown_command"
    EXPIRED = "expired"  # timestamp_s + ttl_s is in the past
    UNAUTHORISED = "unauthorised"  # not allowed on this bridge, or a bad signature
    FAILED = "failed"  # the target raised; nothing is known to have changed


class CommandOutcome(Protocol):
    """What a target returns (``control.autonomy.CommandResult`` has this shape)."""

    @property
    def ok(self) -> bool: ...

    @property
    def message(self) -> str: ...


class Policy(Protocol):
    """Who may send what (``MqttConfig`` and ``desk.CommandPolicy`` have these fields)."""

    @property
    def allowed_commands(self) -> frozenset[str]: ...

    @property
    def command_secret(self) -> str | None: ...

    @property
    def max_ttl_s(self) -> float: ...

    @property
    def max_clock_skew_s(self) -> float: ...


class CommandTarget(Protocol):
    """Who executes valid commands: the same signature as ``Autonomy.command``.

    Called on the event loop of the bridge; must not block (the autonomy's ``command`` is a
    pure, fast state change that the next tick's arbiter acts on).
    """

    def command(self, name: str, args: Mapping[str, object], now_s: float) -> CommandOutcome: ...


@dataclass(frozen=True)
class CommandRequest:
    name: str
    request_id: str
    timestamp_s: float
    ttl_s: float
    args: Mapping[str, object] = field(default_factory=dict)

    @property
    def expires_s(self) -> float:
        return self.timestamp_s + self.ttl_s


class CommandError(Exception):
    """A command refused before it reached the target (it changed nothing)."""

    def __init__(self, code: ReplyCode, message: str, request_id: str | None = None) -> None:
        super().__init__(message)
        self.code = code
        self.message = message
        self.request_id = request_id


@dataclass(frozen=True)
class CommandReply:
    request_id: str | None
    command: str
    code: ReplyCode
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.code is ReplyCode.OK

    def to_json(self, now_wall_s: float) -> bytes:
        body = {
            "id": self.request_id,
            "command": self.command,
            "ok": self.ok,
            "code": self.code.value,
            "message": self.message,
            "timestamp_s": round(now_wall_s, 6),
        }
        return json.dumps(body, separators=(",", ":")).encode()


def sign_command(secret: str, name: str, signed_text: str) -> str:
    """The hex HMAC-SHA256 of ``"{name}\\n{signed_text}"`` under ``secret``."""
    msg = f"{name}\n{signed_text}".encode()
    return hmac.new(secret.encode(), msg, hashlib.sha256).hexdigest()


def encode_command(
    name: str,
    args: Mapping[str, object] | None = None,
    *,
    request_id: str,
    timestamp_s: float,
    ttl_s: float = 2.0,
    secret: str | None = None,
) -> bytes:
    """A command payload as a client sends it (signed when ``secret`` is given)."""
    body = {"id": request_id, "timestamp_s": timestamp_s, "ttl_s": ttl_s, "args": dict(args or {})}
    text = json.dumps(body, separators=(",", ":"), allow_nan=False)
    if secret is None:
        return text.encode()
    envelope = {"signed": text, "auth": sign_command(secret, name, text)}
    return json.dumps(envelope, separators=(",", ":")).encode()


def _json_object(data: bytes | str, what: str) -> dict[str, object]:
    try:
        value = json.loads(data)
    except (ValueError, UnicodeDecodeError) as exc:
        raise CommandError(ReplyCode.MALFORMED, f"{what} is not JSON: {exc}") from None
    if not isinstance(value, dict):
        raise CommandError(ReplyCode.MALFORMED, f"{what} must be a JSON object")
    return value


def _unwrap(name: str, payload: bytes, secret: str | None) -> dict[str, object]:
    outer = _json_object(payload, "the payload")
    if secret is None:
        return outer
    signed, auth = outer.get("signed"), outer.get("auth")
    outer_id = outer.get("id")
    rid = outer_id if isinstance(outer_id, str) else None  # an unsigned command's id
    if isinstance(signed, str):
        try:
            inner_id = json.loads(signed).get("id")
            rid = inner_id if isinstance(inner_id, str) else None
        except (ValueError, AttributeError):
            rid = None
    if not (isinstance(signed, str) and isinstance(auth, str)):
        raise CommandError(ReplyCode.UNAUTHORISED, "this vehicle takes signed commands only", rid)
    if not hmac.compare_digest(sign_command(secret, name, signed), auth.lower()):
        raise CommandError(ReplyCode.UNAUTHORISED, "bad command signature", rid)
    return _json_object(signed, "the signed command")


def _finite(value: object) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    number = float(value)
    return number if math.isfinite(number) else None


def _check_args(name: str, raw: object, rid: str) -> dict[str, object]:
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise CommandError(ReplyCode.MALFORMED, "args must be a JSON object", rid)
    extra = set(raw) - _ALLOWED_ARGS[name]
    if extra:
        raise CommandError(ReplyCode.MALFORMED, f"{name} takes no argument {sorted(extra)}", rid)
    args: dict[str, object] = dict(raw)
    if name == "set_mode":
        mode = raw.get("mode")
        if mode not in {m.value for m in Mode}:
            modes = ", ".join(m.value for m in Mode)
            raise CommandError(ReplyCode.MALFORMED, f"set_mode needs mode = one of {modes}", rid)
    elif name == "takeoff" and "altitude_m" in raw:
        alt = _finite(raw["altitude_m"])
        if alt is None or not 0.0 < alt <= 100.0:
            raise CommandError(ReplyCode.MALFORMED, "takeoff altitude_m must be in (0, 100]", rid)
        args["altitude_m"] = alt
    elif name == "pilot":
        for stick in _STICKS:
            value = _finite(raw.get(stick, 0.0))
            if value is None or not -1.0 <= value <= 1.0:
                raise CommandError(ReplyCode.MALFORMED, f"pilot {stick} must be in [-1, 1]", rid)
            args[stick] = value
        if not isinstance(raw.get("resume_autonomy", False), bool):
            raise CommandError(ReplyCode.MALFORMED, "pilot resume_autonomy must be a bool", rid)
    return args


def _request_id(body: Mapping[str, object]) -> str:
    rid = body.get("id")
    if not isinstance(rid, str) or not 1 <= len(rid) <= _MAX_ID_LEN:
        raise CommandError(ReplyCode.MALFORMED, f"id must be a string of 1-{_MAX_ID_LEN} chars")
    return rid


def request_id_of(payload: bytes) -> str | None:
    """The payload's request id, if it has a valid one (for a reply to a refused command)."""
    with contextlib.suppress(CommandError):
        return _request_id(_json_object(payload, "the payload"))
    return None


def decode_command(
    name: str, payload: bytes, *, config: Policy, now_wall_s: float
) -> CommandRequest:
    """Check one command end to end; raise :class:`CommandError` with the reply code."""
    if name not in ALL_COMMANDS:
        raise CommandError(ReplyCode.UNKNOWN, f"unknown command {name!r}", request_id_of(payload))
    body = _unwrap(name, payload, config.command_secret)
    rid = _request_id(body)
    if name not in config.allowed_commands:
        raise CommandError(ReplyCode.UNAUTHORISED, f"{name} is not allowed on this vehicle", rid)
    stamp, ttl = _finite(body.get("timestamp_s")), _finite(body.get("ttl_s"))
    if stamp is None or ttl is None or ttl <= 0.0:
        raise CommandError(
            ReplyCode.MALFORMED, "timestamp_s (Unix time) and ttl_s > 0 are required", rid
        )
    if stamp > now_wall_s + config.max_clock_skew_s:
        ahead = stamp - now_wall_s
        raise CommandError(ReplyCode.MALFORMED, f"timestamp_s is {ahead:.1f} s in the future", rid)
    ttl = min(ttl, config.max_ttl_s)
    if now_wall_s > stamp + ttl:
        late = now_wall_s - stamp - ttl
        raise CommandError(ReplyCode.EXPIRED, f"expired {late:.3f} s ago", rid)
    args = _check_args(name, body.get("args"), rid)
    return CommandRequest(name=name, request_id=rid, timestamp_s=stamp, ttl_s=ttl, args=args)


class RecentRequests:
    """Replies to recently executed commands, by (name, id), until the command expires."""

    def __init__(self, capacity: int = 1024) -> None:
        self._capacity = capacity
        self._entries: OrderedDict[tuple[str, str], tuple[float, CommandReply]] = OrderedDict()

    def get(self, name: str, request_id: str, now_wall_s: float) -> CommandReply | None:
        self._prune(now_wall_s)
        entry = self._entries.get((name, request_id))
        return None if entry is None else entry[1]

    def remember(self, request: CommandRequest, reply: CommandReply, skew_s: float) -> None:
        key = (request.name, request.request_id)
        self._entries[key] = (request.expires_s + skew_s, reply)
        self._entries.move_to_end(key)
        while len(self._entries) > self._capacity:
            self._entries.popitem(last=False)

    def _prune(self, now_wall_s: float) -> None:
        stale = [key for key, (until, _) in self._entries.items() if until < now_wall_s]
        for key in stale:
            del self._entries[key]

    def __len__(self) -> int:
        return len(self._entries)
