"""The minimal parameter protocol: a table of named values and its PARAM_VALUE encoding.

Each personality serves the handful of parameters the SITL actually uses, under the real
firmware's names, types and defaults (:class:`ParamSpec`). Integer parameters travel in
PARAM_VALUE's float field the firmware's way: PX4 copies the int32's bytes into the float
("bytewise", MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE), ArduPilot converts the value
("C cast", MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST).

Two kinds of parameter: the ones the SITL flies with (their ranges are the SITL's own
limits: a set outside the range, non-finite, or for an unknown name is refused; the reply
to a refused set is the PARAM_VALUE of the unchanged value, what clients check, and a reason
the caller reports in STATUSTEXT) and the ones it only serves (``clamp``: stored as the
real firmware stores them, measured: ArduPilot clamps an integer to its type's range, 300
in an INT8 becomes 127; PX4 takes any int32). An integer set from a float is truncated
toward zero (ArduPilot: 12.7 becomes 12).
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from gcs.mavlink.dialect import Message, mav

__all__ = ["ParamSpec", "ParamStore", "served_specs"]

_INT_TYPES = frozenset(
    {
        mav.MAV_PARAM_TYPE_UINT8, mav.MAV_PARAM_TYPE_INT8, mav.MAV_PARAM_TYPE_UINT16,
        mav.MAV_PARAM_TYPE_INT16, mav.MAV_PARAM_TYPE_UINT32, mav.MAV_PARAM_TYPE_INT32,
    }
)  # fmt: skip


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name (at most 16 characters), MAV_PARAM_TYPE, default and range."""

    name: str
    default: float
    param_type: int = mav.MAV_PARAM_TYPE_REAL32
    minimum: float = -math.inf
    maximum: float = math.inf
    doc: str = ""
    clamp: bool = False  # served only: clamp to the range instead of refusing

    @property
    def is_int(self) -> bool:
        return self.param_type in _INT_TYPES


_TYPE_RANGE = {
    mav.MAV_PARAM_TYPE_UINT8: (0, 255), mav.MAV_PARAM_TYPE_INT8: (-128, 127),
    mav.MAV_PARAM_TYPE_UINT16: (0, 65535), mav.MAV_PARAM_TYPE_INT16: (-32768, 32767),
    mav.MAV_PARAM_TYPE_UINT32: (0, 2**32 - 1), mav.MAV_PARAM_TYPE_INT32: (-(2**31), 2**31 - 1),
}  # fmt: skip


def served_specs(table: tuple[tuple[str, float, int], ...]) -> tuple[ParamSpec, ...]:
    """Parameters only served (name, default, type): the whole range of their type."""
    specs = []
    for name, default, param_type in table:
        low, high = _TYPE_RANGE.get(param_type, (-math.inf, math.inf))
        specs.append(ParamSpec(name, default, param_type, low, high, "served", clamp=True))
    return tuple(specs)


def _int_to_float_bits(value: int) -> float:
    return float(struct.unpack("<f", struct.pack("<i", value))[0])


def _float_bits_to_int(value: float) -> int:
    return int(struct.unpack("<i", struct.pack("<f", value))[0])


class ParamStore:
    """Current values of a personality's parameters, in table order."""

    def __init__(self, specs: tuple[ParamSpec, ...], bytewise: bool) -> None:
        self.specs = specs
        self.bytewise = bytewise
        self._index = {spec.name: i for i, spec in enumerate(specs)}
        self._values = [spec.default for spec in specs]

    def __contains__(self, name: object) -> bool:
        return name in self._index

    def __len__(self) -> int:
        return len(self.specs)

    def get(self, name: str) -> float:
        return self._values[self._index[name]]

    def items(self) -> list[tuple[str, float]]:
        return [(spec.name, value) for spec, value in zip(self.specs, self._values, strict=True)]

    def set(self, name: str, value: float) -> str | None:
        """Set a value; return the reason it was refused, or None."""
        if name not in self._index:
            return f"Param {name[:16]} not found"
        spec = self.specs[self._index[name]]
        if not math.isfinite(value):
            return f"Param {name} refused: not finite"
        if spec.is_int:
            value = float(math.trunc(value))
        if spec.clamp:
            value = min(max(value, spec.minimum), spec.maximum)
        if not spec.minimum <= value <= spec.maximum:
            return f"Param {name} refused: out of range"
        self._values[self._index[name]] = value
        return None

    def decode_set(self, msg: Message) -> tuple[str, float]:
        """(name, value) a PARAM_SET asks for, undoing the personality's int encoding."""
        name = str(msg.param_id)
        value = float(msg.param_value)
        spec = self.specs[self._index[name]] if name in self._index else None
        int_on_wire = msg.param_type in _INT_TYPES or (spec is not None and spec.is_int)
        if self.bytewise and int_on_wire and msg.param_type != mav.MAV_PARAM_TYPE_REAL32:
            value = float(_float_bits_to_int(value))
        return name, value

    def spec(self, name: str) -> ParamSpec | None:
        index = self._index.get(name)
        return None if index is None else self.specs[index]

    def index_of(self, name: str) -> int | None:
        return self._index.get(name)

    def value_message(self, index: int) -> Message:
        """The PARAM_VALUE for the parameter at ``index``."""
        spec, value = self.specs[index], self._values[index]
        wire = value
        if spec.is_int and self.bytewise:
            wire = _int_to_float_bits(int(value))
        return mav.MAVLink_param_value_message(
            spec.name.encode("ascii"), wire, spec.param_type, len(self.specs), index
        )
