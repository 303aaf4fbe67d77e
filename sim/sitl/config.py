"""Everything ``helipad sitl`` can set, as one frozen config, and what it builds.

Error messages name the command-line flag (and so the config-file key: ``--drop-frames`` is
``drop_frames``), because that is what a user has to change. :class:`SitlConfigError` is a
``ValueError``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from sim.autopilot.firmware import Personality
from sim.render import RealismConfig, TimingConfig, WorldConfig
from sim.vehicle import CrossWindLane, VehicleModel, VehicleModelConfig, WindConfig
from sim.vehicle.wind import GustModel

__all__ = ["SitlConfig", "SitlConfigError"]

_DEFAULT_LINKS = ("udpout:127.0.0.1:14540", "udpout:127.0.0.1:14550")
_REALISM_DROP, _REALISM_LATE = 0.02, 0.05  # what --realism alone gives


class SitlConfigError(ValueError):
    """A SITL setting is out of range; the message names the flag and the fix."""


def _finite(value: float, flag: str, low: float = -math.inf, high: float = math.inf) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and low <= value <= high):
        bounds = "a finite number" if low == -math.inf else f"between {low:g} and {high:g}"
        if high == math.inf and low != -math.inf:
            bounds = f"a finite number >= {low:g}"
        raise SitlConfigError(f"{flag} must be {bounds}, got {value}")


@dataclass(frozen=True)
class SitlConfig:
    """Everything ``helipad sitl`` can set (see ``docs/sitl.md`` for the flags and keys)."""

    personality: Personality = "px4"
    mavlink: tuple[str, ...] = _DEFAULT_LINKS
    sysid: int = 1
    speed: float = 1.0
    seed: int = 0
    wind_north_m_s: float = 0.0
    wind_east_m_s: float = 0.0
    gust_sigma_m_s: float = 0.0
    gust_sigma_down_m_s: float = 0.0
    gust_model: GustModel = "gauss_markov"  # used when a gust sigma is above zero
    gust_correlation_s: float = 2.0
    lanes: tuple[CrossWindLane, ...] = ()
    start_north_m: float = -5.0
    start_east_m: float = 0.0
    start_yaw_rad: float = 0.0
    video: bool = True
    video_host: str = "127.0.0.1"
    video_port: int = 8554
    camera_hz: float = 30.0
    realism: bool = False
    drop_probability: float | None = None  # None: 2 % with realism, else none dropped
    late_probability: float | None = None  # None: 5 % with realism, else none late
    late_delay_s: tuple[float, float] = (0.03, 0.12)
    frame_latency_s: float = 0.0
    truth_path: Path | None = None
    duration_s: float | None = None
    params: tuple[tuple[str, float], ...] = ()  # autopilot parameters at boot
    tick_hz: float = 90.0  # 3 ticks per 30 Hz frame; the autopilot keeps its own 50 Hz loop
    world: WorldConfig = field(default_factory=WorldConfig)

    def __post_init__(self) -> None:
        if self.personality not in ("px4", "ardupilot"):
            raise SitlConfigError(
                f"--personality must be px4 or ardupilot, got {self.personality!r}"
            )
        if not self.mavlink:
            raise SitlConfigError("give at least one --mavlink URL")
        if not (math.isfinite(self.speed) and 0.01 <= self.speed <= 1000.0):
            raise SitlConfigError(f"--speed must be between 0.01 and 1000, got {self.speed}")
        if not 1 <= self.sysid <= 255:
            raise SitlConfigError(f"--sysid must be 1..255, got {self.sysid}")
        if self.seed < 0:
            raise SitlConfigError(f"--seed must be a whole number >= 0, got {self.seed}")
        if self.duration_s is not None and not self.duration_s > 0:
            raise SitlConfigError(f"--duration must be positive, got {self.duration_s}")
        self._check_wind()
        self._check_video()

    def _check_wind(self) -> None:
        for value, flag in ((self.wind_north_m_s, "wind_north_m_s"),
                            (self.wind_east_m_s, "wind_east_m_s"),
                            (self.start_north_m, "--start-north"),
                            (self.start_east_m, "--start-east"),
                            (self.start_yaw_rad, "--start-yaw")):  # fmt: skip
            _finite(value, flag)
        _finite(self.gust_sigma_m_s, "--gusts", 0.0)
        _finite(self.gust_sigma_down_m_s, "--gusts-down", 0.0)
        if self.gust_model not in ("gauss_markov", "dryden"):
            raise SitlConfigError(
                f"--gust-model must be gauss_markov or dryden, got {self.gust_model!r}"
            )
        if not (math.isfinite(self.gust_correlation_s) and self.gust_correlation_s > 0):
            raise SitlConfigError(
                f"--gust-correlation must be a positive number of seconds, "
                f"got {self.gust_correlation_s}"
            )
        if not all(isinstance(lane, CrossWindLane) for lane in self.lanes):
            raise SitlConfigError("lanes must be CrossWindLane values (use --lane KEY=VALUE,…)")

    def _check_video(self) -> None:
        if not 0 <= self.video_port <= 65535:
            raise SitlConfigError(f"--video-port must be 0..65535, got {self.video_port}")
        if not (math.isfinite(self.camera_hz) and 0 < self.camera_hz <= self.tick_hz):
            raise SitlConfigError(
                f"--camera-hz must be above 0 and at most the {self.tick_hz:g} Hz tick, "
                f"got {self.camera_hz}"
            )
        for value, flag in ((self.drop_probability, "--drop-frames"),
                            (self.late_probability, "--late-frames")):  # fmt: skip
            if value is not None:
                _finite(value, flag, 0.0, 1.0)
        _finite(self.frame_latency_s, "--frame-latency", 0.0)
        lo, hi = self.late_delay_s
        _finite(lo, "--late-delay (low end)", 0.0)
        _finite(hi, "--late-delay (high end)", 0.0)
        if lo > hi:
            raise SitlConfigError(f"--late-delay LOW,HIGH needs LOW <= HIGH, got {lo},{hi}")

    # -- what the settings build ---------------------------------------------------------

    def wind_config(self) -> WindConfig:
        gusty = self.gust_sigma_m_s > 0 or self.gust_sigma_down_m_s > 0
        return WindConfig(
            steady_north_m_s=self.wind_north_m_s,
            steady_east_m_s=self.wind_east_m_s,
            gust_model=self.gust_model if gusty else "none",
            gust_sigma_m_s=self.gust_sigma_m_s,
            gust_sigma_down_m_s=self.gust_sigma_down_m_s,
            gust_correlation_s=self.gust_correlation_s,
            lanes=self.lanes,
        )

    def vehicle_model(self) -> VehicleModel:
        ground = self.world.ground_config()
        return VehicleModel(VehicleModelConfig(wind=self.wind_config(), ground=ground))

    def timing_config(self) -> TimingConfig | None:
        """Frame delivery: latency, dropped and late frames; ``None`` if every frame is on time."""
        drop = self.drop_probability
        late = self.late_probability
        if drop is None:
            drop = _REALISM_DROP if self.realism else 0.0
        if late is None:
            late = _REALISM_LATE if self.realism else 0.0
        if drop == 0.0 and late == 0.0 and self.frame_latency_s == 0.0:
            return None
        return TimingConfig(self.frame_latency_s, drop, late, self.late_delay_s)

    def realism_config(self) -> RealismConfig:
        """Every image effect with ``realism``, none without; frame timing from its own flags."""
        base = RealismConfig.everything() if self.realism else RealismConfig()
        return RealismConfig(
            base.motion_blur, base.noise, base.exposure, base.reflections, base.distortion,
            self.timing_config(),
        )  # fmt: skip

    def summary(self) -> dict[str, Any]:
        """The settings that shape a flight, as JSON values (for the ground-truth log)."""
        timing = self.timing_config()
        return {
            "speed": self.speed, "sysid": self.sysid, "seed": self.seed,
            "wind": {"north_m_s": self.wind_north_m_s, "east_m_s": self.wind_east_m_s,
                     "gust_model": self.wind_config().gust_model,
                     "gust_sigma_m_s": self.gust_sigma_m_s,
                     "gust_sigma_down_m_s": self.gust_sigma_down_m_s,
                     "gust_correlation_s": self.gust_correlation_s,
                     "lanes": [_finite_or_none(asdict(lane)) for lane in self.lanes]},
            "start": [self.start_north_m, self.start_east_m, self.start_yaw_rad],
            "camera_hz": self.camera_hz, "realism": self.realism,
            "frames": {"drop_probability": timing.drop_probability if timing else 0.0,
                       "late_probability": timing.late_probability if timing else 0.0,
                       "late_delay_s": list(self.late_delay_s),
                       "latency_s": self.frame_latency_s},
        }  # fmt: skip


def _finite_or_none(values: dict[str, Any]) -> dict[str, Any]:
    """JSON has no infinity: an unbounded lane edge is written as null."""
    return {k: None if isinstance(v, float) and math.isinf(v) else v for k, v in values.items()}
