"""The bundled quadcopter's vehicle model: pure dynamics, wind, ground and battery.

Start with :class:`VehicleModel` (``initial_state``, ``step``, ``advance``) and the commands
in :mod:`sim.vehicle.command`; frame conventions are in :mod:`sim.vehicle.frames`.
"""

from sim.vehicle.airframe import Airframe, AirframeConfig, ground_effect_factor
from sim.vehicle.battery import Battery, BatteryConfig, BatteryState
from sim.vehicle.command import Hold, Idle, PositionNed, VehicleCommand, VelocityBody, VelocityNed
from sim.vehicle.errors import VehicleCommandError, VehicleModelConfigError, VehicleModelError
from sim.vehicle.frames import GRAVITY_M_S2, heading_to_ned, ned_to_heading, wrap_angle_rad
from sim.vehicle.ground import Ground, GroundConfig, LandingBoxConfig, Surface, Touchdown
from sim.vehicle.model import LoopState, VehicleModel, VehicleModelConfig, VehicleState
from sim.vehicle.velocity_loop import VelocityLoop, VelocityLoopConfig
from sim.vehicle.wind import CrossWindLane, GustModel, WindConfig, WindModel, WindState

__all__ = [
    "GRAVITY_M_S2",
    "Airframe",
    "AirframeConfig",
    "Battery",
    "BatteryConfig",
    "BatteryState",
    "CrossWindLane",
    "Ground",
    "GroundConfig",
    "GustModel",
    "Hold",
    "Idle",
    "LandingBoxConfig",
    "LoopState",
    "PositionNed",
    "Surface",
    "Touchdown",
    "VehicleCommand",
    "VehicleCommandError",
    "VehicleModel",
    "VehicleModelConfig",
    "VehicleModelConfigError",
    "VehicleModelError",
    "VehicleState",
    "VelocityBody",
    "VelocityLoop",
    "VelocityLoopConfig",
    "VelocityNed",
    "WindConfig",
    "WindModel",
    "WindState",
    "ground_effect_factor",
    "heading_to_ned",
    "ned_to_heading",
    "wrap_angle_rad",
]
