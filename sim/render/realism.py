"""Optional camera realism: one config per effect; leaving one out (``None``) turns it off.

All effects are cheap: motion blur is a sum of a few shifted copies, noise comes from a
pre-generated bank read at a random offset, exposure and gamma are one lookup table,
reflections one pre-rendered blob, lens distortion one precomputed remap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sim.render.errors import RenderConfigError, require_positive, require_unit_interval

__all__ = [
    "MILD_BARREL",
    "DistortionConfig",
    "ExposureConfig",
    "MotionBlurConfig",
    "NoiseConfig",
    "RealismConfig",
    "ReflectionConfig",
    "TimingConfig",
]

# k1, k2, p1, p2, k3 of a mild barrel lens, for cameras whose model has no distortion.
MILD_BARREL = (-0.08, 0.015, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class MotionBlurConfig:
    """Blur along the image motion (from the vehicle's velocity and rates) during exposure."""

    exposure_s: float = 0.012
    max_taps: int = 12  # shifted copies summed, at most
    min_length_px: float = 0.75  # shorter streaks are not drawn

    def __post_init__(self) -> None:
        require_positive(self, "exposure_s")
        if not 2 <= self.max_taps <= 64:
            raise RenderConfigError(
                f"MotionBlurConfig.max_taps must be in [2, 64], got {self.max_taps}"
            )
        if not self.min_length_px >= 0.0:
            raise RenderConfigError("MotionBlurConfig.min_length_px must be >= 0")


@dataclass(frozen=True)
class NoiseConfig:
    """Additive Gaussian sensor noise, read from a pre-generated bank at a random offset."""

    std_grey: float = 3.0
    bank_scale: int = 2  # the bank is this many frames wide and tall

    def __post_init__(self) -> None:
        require_positive(self, "std_grey")
        if not 2 <= self.bank_scale <= 4:
            raise RenderConfigError(
                f"NoiseConfig.bank_scale must be in [2, 4], got {self.bank_scale}"
            )


@dataclass(frozen=True)
class ExposureConfig:
    """Auto-exposure drift: gain and gamma swing slowly, plus a little gain jitter per frame."""

    gain_amplitude: float = 0.25  # relative swing of the gain
    gamma_amplitude: float = 0.12  # swing of the gamma exponent around 1
    period_s: float = 9.0
    jitter: float = 0.02  # per-frame relative gain noise (standard deviation)

    def __post_init__(self) -> None:
        require_unit_interval(self, "gain_amplitude", "jitter")
        if not 0.0 <= self.gamma_amplitude <= 0.5:
            raise RenderConfigError("ExposureConfig.gamma_amplitude must be in [0, 0.5]")
        require_positive(self, "period_s")


@dataclass(frozen=True)
class ReflectionConfig:
    """Specular highlights: the lamp of the world mirrored by the floor and the glossy pad."""

    peak_grey: float = 110.0
    radius_px: float = 22.0
    pad_gloss: float = 1.4  # the pad's highlight is this much stronger than the floor's

    def __post_init__(self) -> None:
        require_positive(self, "peak_grey", "radius_px", "pad_gloss")
        if self.peak_grey > 255.0 or self.radius_px > 200.0:
            raise RenderConfigError("ReflectionConfig: peak_grey <= 255 and radius_px <= 200")


@dataclass(frozen=True)
class DistortionConfig:
    """Lens distortion, applied with a precomputed remap.

    ``dist_coeffs=None`` uses the camera model's own coefficients, or :data:`MILD_BARREL`
    when the model has none. The scene is rendered on a canvas large enough for the
    undistorted view, at most ``max_canvas_scale`` times the image on each side.
    """

    dist_coeffs: tuple[float, ...] | None = None
    max_canvas_scale: float = 1.6

    def __post_init__(self) -> None:
        if self.dist_coeffs is not None and (
            len(self.dist_coeffs) not in (4, 5, 8, 12, 14)
            or not all(math.isfinite(c) for c in self.dist_coeffs)
        ):
            raise RenderConfigError(
                "DistortionConfig.dist_coeffs must be 4, 5, 8, 12 or 14 finite OpenCV "
                f"coefficients (k1, k2, p1, p2[, k3...]), got {self.dist_coeffs}"
            )
        if not 1.0 <= self.max_canvas_scale <= 3.0:
            raise RenderConfigError("DistortionConfig.max_canvas_scale must be in [1, 3]")


@dataclass(frozen=True)
class TimingConfig:
    """Frame delivery: a fixed latency, dropped frames and late ones (drawn per frame)."""

    latency_s: float = 0.0
    drop_probability: float = 0.0
    late_probability: float = 0.0
    late_delay_s: tuple[float, float] = (0.03, 0.12)  # extra delay of a late frame: uniform

    def __post_init__(self) -> None:
        require_unit_interval(self, "drop_probability", "late_probability")
        lo, hi = self.late_delay_s
        if not (math.isfinite(self.latency_s) and self.latency_s >= 0.0 and 0.0 <= lo <= hi):
            raise RenderConfigError(
                "TimingConfig: latency_s must be >= 0 and late_delay_s a (low, high) range "
                f"with 0 <= low <= high, got {self.latency_s}, {self.late_delay_s}"
            )


@dataclass(frozen=True)
class RealismConfig:
    """Which effects are on (each ``None`` = off) and how strong."""

    motion_blur: MotionBlurConfig | None = None
    noise: NoiseConfig | None = None
    exposure: ExposureConfig | None = None
    reflections: ReflectionConfig | None = None
    distortion: DistortionConfig | None = None
    timing: TimingConfig | None = None

    def __post_init__(self) -> None:
        for name, kind in (
            ("motion_blur", MotionBlurConfig),
            ("noise", NoiseConfig),
            ("exposure", ExposureConfig),
            ("reflections", ReflectionConfig),
            ("distortion", DistortionConfig),
            ("timing", TimingConfig),
        ):
            value = getattr(self, name)
            if value is not None and not isinstance(value, kind):
                raise RenderConfigError(f"RealismConfig.{name} must be a {kind.__name__} or None")

    @classmethod
    def everything(cls) -> RealismConfig:
        """Every effect on at its defaults; 2 % of frames dropped and 5 % late."""
        return cls(
            MotionBlurConfig(),
            NoiseConfig(),
            ExposureConfig(),
            ReflectionConfig(),
            DistortionConfig(),
            TimingConfig(drop_probability=0.02, late_probability=0.05),
        )
