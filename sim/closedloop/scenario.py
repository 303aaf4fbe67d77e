"""The default closed-loop scenario, frozen, and the flights drawn from it.

One :class:`ScenarioConfig` describes a family of flights; :func:`draw_flight` turns it and a
seed into one :class:`FlightSetup` (start pose, wind), always the same for the same seed:

- the landing box (0.5 m square, 0.3 m high, the helipad on top) stands at the origin;
- the drone rests on the floor ``start_distance_m`` (3-8 m) from the box's centre, at a
  uniformly random bearing from it and a uniformly random heading;
- a steady wind of ``wind_speed_m_s`` (1 m/s) from a uniformly random direction, plus
  Gauss-Markov gusts (sigma ``gust_sigma_m_s`` 0.4 m/s per horizontal axis, correlation
  time ``gust_correlation_s`` 2 s);
- camera realism: sensor noise, motion blur and slow exposure (light) changes on;
- latency: each frame reaches the autonomy 60-120 ms after its exposure, and each decision
  reaches the autopilot 20 ms later.

The world's floor texture is drawn once from ``world_seed`` (the same floor for every
flight); everything else that varies comes from the flight's seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from sim.render import (
    ExposureConfig,
    MotionBlurConfig,
    NoiseConfig,
    RealismConfig,
    WorldConfig,
)
from sim.vehicle import VehicleModelConfig, WindConfig

__all__ = [
    "DEFAULT_SCENARIO",
    "FlightSetup",
    "ScenarioConfig",
    "ScenarioError",
    "default_realism",
    "draw_flight",
]


class ScenarioError(ValueError):
    """A closed-loop scenario or episode setting that cannot work, with how to fix it."""


def default_realism() -> RealismConfig:
    """Noise, blur and light changes on; no distortion, reflections or frame drops."""
    return RealismConfig(
        motion_blur=MotionBlurConfig(), noise=NoiseConfig(), exposure=ExposureConfig()
    )


@dataclass(frozen=True)
class ScenarioConfig:
    """A family of closed-loop flights (defaults: the default scenario)."""

    start_distance_m: tuple[float, float] = (3.0, 8.0)
    start_height_m: float = 0.0  # 0 = resting on the floor
    wind_speed_m_s: float = 1.0
    gust_sigma_m_s: float = 0.4
    gust_correlation_s: float = 2.0
    realism: RealismConfig = field(default_factory=default_realism)
    world: WorldConfig = field(default_factory=WorldConfig)
    world_seed: int = 0
    camera_rate_hz: float = 30.0
    physics_rate_hz: float = 200.0
    max_flight_s: float = 120.0
    geofence_radius_m: float = 15.0  # a breach ends the flight (measured from the box)
    # Exposure to decision: each frame reaches the autonomy this long after it was
    # captured, drawn uniformly per frame (a companion computer's camera pipeline); frames
    # keep their order. Decision to autopilot: every setpoint and request takes the link's
    # delay. Both are simulated time.
    frame_latency_s: tuple[float, float] = (0.06, 0.12)
    link_latency_s: float = 0.02

    def __post_init__(self) -> None:
        lo, hi = self.start_distance_m
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo <= hi):
            raise ScenarioError(
                f"start_distance_m must be a (low, high) range with 0 <= low <= high, got "
                f"{self.start_distance_m}"
            )
        _non_negative(self, "start_height_m", "wind_speed_m_s", "gust_sigma_m_s")
        _positive(self, "gust_correlation_s", "camera_rate_hz", "max_flight_s")
        _positive(self, "geofence_radius_m")
        lat_lo, lat_hi = self.frame_latency_s
        if not (math.isfinite(lat_lo) and math.isfinite(lat_hi) and 0.0 <= lat_lo <= lat_hi):
            raise ScenarioError(
                f"frame_latency_s must be a (low, high) range of seconds with 0 <= low <= "
                f"high, got {self.frame_latency_s}"
            )
        _non_negative(self, "link_latency_s")
        if not self.physics_rate_hz >= self.camera_rate_hz:
            raise ScenarioError(
                f"physics_rate_hz ({self.physics_rate_hz}) must be at least camera_rate_hz "
                f"({self.camera_rate_hz})"
            )
        if self.world.box is None:
            raise ScenarioError("the scenario needs the landing box: give WorldConfig a box")
        if hi >= self.geofence_radius_m:
            raise ScenarioError(
                f"start_distance_m ({hi} m) must stay inside geofence_radius_m "
                f"({self.geofence_radius_m} m)"
            )

    def with_wind(self, wind_speed_m_s: float, gust_sigma_m_s: float) -> ScenarioConfig:
        return replace(self, wind_speed_m_s=wind_speed_m_s, gust_sigma_m_s=gust_sigma_m_s)

    @property
    def pad_center_ne_m(self) -> tuple[float, float]:
        box = self.world.box
        assert box is not None
        return box.center_north_m, box.center_east_m

    @property
    def pad_half_size_m(self) -> tuple[float, float]:
        """Half the box top's extent (north, east): a touchdown inside is on the pad."""
        box = self.world.box
        assert box is not None
        quarter = round(self.world.box_yaw_rad / (math.pi / 2))
        sn, se = box.size_north_m, box.size_east_m
        return (0.5 * se, 0.5 * sn) if quarter % 2 else (0.5 * sn, 0.5 * se)


@dataclass(frozen=True)
class FlightSetup:
    """One flight of a scenario: where it starts and the wind it flies in."""

    seed: int
    start_north_m: float
    start_east_m: float
    start_yaw_rad: float
    start_height_m: float
    wind_from_rad: float  # where the steady wind comes from, 0 = north, clockwise
    vehicle: VehicleModelConfig

    @property
    def start_distance_m(self) -> float:
        return math.hypot(self.start_north_m, self.start_east_m)


def draw_flight(config: ScenarioConfig, seed: int) -> FlightSetup:
    """The flight ``seed`` of ``config`` (its own generator: seeds are independent)."""
    rng = np.random.default_rng([seed, 0x5CE7])
    lo, hi = config.start_distance_m
    distance = float(rng.uniform(lo, hi))
    bearing, heading, wind_from = (float(a) for a in rng.uniform(-math.pi, math.pi, 3))
    pn, pe = config.pad_center_ne_m
    north, east = pn + distance * math.cos(bearing), pe + distance * math.sin(bearing)
    speed = config.wind_speed_m_s
    wind = WindConfig(
        steady_north_m_s=-speed * math.cos(wind_from),
        steady_east_m_s=-speed * math.sin(wind_from),
        gust_model="gauss_markov" if config.gust_sigma_m_s > 0.0 else "none",
        gust_sigma_m_s=config.gust_sigma_m_s,
        gust_correlation_s=config.gust_correlation_s,
    )
    vehicle = VehicleModelConfig(
        rate_hz=config.physics_rate_hz, wind=wind, ground=config.world.ground_config()
    )
    return FlightSetup(seed, north, east, heading, config.start_height_m, wind_from, vehicle)


def _non_negative(config: object, *names: str) -> None:
    for name in names:
        value = getattr(config, name)
        if not (math.isfinite(value) and value >= 0.0):
            raise ScenarioError(f"{name} must be a finite number >= 0, got {value}")


def _positive(config: object, *names: str) -> None:
    for name in names:
        value = getattr(config, name)
        if not (math.isfinite(value) and value > 0.0):
            raise ScenarioError(f"{name} must be a finite number > 0, got {value}")


DEFAULT_SCENARIO = ScenarioConfig()
