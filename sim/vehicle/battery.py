"""A simple LiPo battery that drains with the motors' effort.

Electrical power is ``avionics_power_w`` plus, in flight,
``hover_power_w * (motor thrust / weight) ** 1.5`` (momentum theory: power grows with thrust
to the 3/2), or ``idle_power_w`` while landed with the motors armed. Motor thrust is the
thrust *out of* ground effect (at a given power the rotors deliver more near the floor), so
hovering in ground effect costs less. The open-circuit voltage falls linearly from
``full_voltage_v`` to ``empty_voltage_v`` with the charge used, and sags by the current
times ``internal_resistance_ohm``. An empty battery stays at 0 % and keeps its empty
voltage; what the vehicle then does is the autopilot's failsafe, not modelled here.
Defaults: the AR.Drone 2.0's 3S 1000 mAh pack, about 12 minutes of hover.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from sim.vehicle._checks import require_non_negative, require_positive
from sim.vehicle.errors import VehicleModelConfigError

__all__ = ["Battery", "BatteryConfig", "BatteryState"]


@dataclass(frozen=True)
class BatteryConfig:
    """Capacity, voltage curve and power draw."""

    capacity_mah: float = 1000.0
    full_voltage_v: float = 12.6
    empty_voltage_v: float = 9.9
    internal_resistance_ohm: float = 0.08
    hover_power_w: float = 50.0
    idle_power_w: float = 4.0
    avionics_power_w: float = 3.0

    def __post_init__(self) -> None:
        require_positive(self, "capacity_mah", "empty_voltage_v", "hover_power_w")
        require_non_negative(self, "internal_resistance_ohm", "idle_power_w", "avionics_power_w")
        if not (math.isfinite(self.full_voltage_v) and self.full_voltage_v > self.empty_voltage_v):
            raise VehicleModelConfigError(
                f"full_voltage_v ({self.full_voltage_v}) must exceed empty_voltage_v "
                f"({self.empty_voltage_v}); a 3S LiPo is 12.6 V full, about 9.9 V empty"
            )


class BatteryState(NamedTuple):
    """Charge left (1 full, 0 empty), terminal voltage and current of the last step."""

    remaining_fraction: float = 1.0
    voltage_v: float = 12.6
    current_a: float = 0.0


class Battery:
    """A :class:`BatteryConfig` compiled for one step size."""

    def __init__(self, config: BatteryConfig, dt_s: float, weight_n: float) -> None:
        self.config = config
        # fraction of the charge one ampere drains in one step
        self._fraction_per_a = dt_s / 3600.0 / (config.capacity_mah / 1000.0)
        self._span_v = config.full_voltage_v - config.empty_voltage_v
        self._hover_per_n15 = config.hover_power_w / (weight_n * math.sqrt(weight_n))

    def power_w(self, motor_thrust_n: float, motors_on: bool, airborne: bool) -> float:
        """Electrical power drawn at a motor thrust."""
        c = self.config
        if not motors_on:
            return c.avionics_power_w
        if not airborne:
            return c.avionics_power_w + c.idle_power_w
        return c.avionics_power_w + self._hover_per_n15 * motor_thrust_n * math.sqrt(motor_thrust_n)

    def open_circuit_v(self, remaining: float) -> float:
        return self.config.empty_voltage_v + self._span_v * remaining

    def drain(
        self, remaining: float, motor_thrust_n: float, motors_on: bool, airborne: bool
    ) -> tuple[float, float]:
        """(charge left, power in W) after one step at a motor thrust."""
        power = self.power_w(motor_thrust_n, motors_on, airborne)
        v_oc = self.config.empty_voltage_v + self._span_v * remaining
        remaining -= power / v_oc * self._fraction_per_a
        return (remaining if remaining > 0.0 else 0.0), power

    def state(self, remaining: float, power_w: float) -> BatteryState:
        """Terminal voltage and current at a charge and power."""
        v_oc = self.open_circuit_v(remaining)
        current = power_w / v_oc
        return BatteryState(
            remaining_fraction=remaining,
            voltage_v=v_oc - current * self.config.internal_resistance_ohm,
            current_a=current,
        )
