"""What the vehicle reported a moment ago: frames reach a tick late (a camera pipeline takes
60-120 ms), so a frame must be placed with the attitude, height and position the vehicle
had when it was captured, not with the newest telemetry. And how the pad moved under the
vehicle from frame to frame (:class:`OffsetRate`): the vehicle's velocity over the pad, as
the camera sees it. Pure: times are arguments."""

from __future__ import annotations

import math
from collections import deque

from control.signals import Telemetry

__all__ = ["OffsetRate", "TelemetryHistory"]

_JUMP_M_S = 3.0  # faster than the vehicle flies near the pad: a jump of the offset, not motion


class TelemetryHistory:
    """The telemetry of the last ``ticks`` ticks, by tick time (2 s at 30 Hz by default)."""

    def __init__(self, ticks: int = 64) -> None:
        if ticks < 1:
            raise ValueError(f"ticks must be >= 1, got {ticks}")
        self._ticks: deque[tuple[float, Telemetry]] = deque(maxlen=ticks)

    def push(self, now_s: float, telemetry: Telemetry) -> None:
        self._ticks.append((now_s, telemetry))

    def at(self, stamp_s: float, latest: Telemetry) -> Telemetry:
        """The telemetry of the last tick at or before ``stamp_s`` (a frame's capture
        time); the oldest kept when all are later; ``latest`` when none is kept."""
        best = latest
        for at, telemetry in reversed(self._ticks):
            best = telemetry
            if at <= stamp_s + 1e-9:
                break
        return best


class OffsetRate:
    """How wrong the autopilot's velocity estimate is over the pad, from the downward
    camera: the vehicle's velocity over the pad (level frame: forward, right) from how the
    pad offset changes between frames, against the estimate smoothed the same way at the
    same frames, their difference smoothed again over ``bias_tau_s``.

    The camera's velocity is relative to the pad, so it holds where the estimate wanders
    (PX4 SIH's by about 0.3 m/s for seconds at a time), but it lags (frame latency, the
    smoothing). The estimate plus this correction keeps the estimate's quickness and the
    camera's truth: the mission judges "slow" and the stopping point with it. Against an
    autopilot whose estimate is good the correction stays near zero. Offsets are in the
    body's level axes, so what was kept is turned by the heading change first. A gap of
    more than ``max_gap_s`` between frames starts afresh; :meth:`correction` is None until
    two frames close enough have come, and ``2 * max_gap_s`` after the newest.

    A correction within its own noise is shrunk towards none: by ``1 - (shrink * s / c)**2``
    (at least 0), where ``c`` is its size and ``s`` the spread of the smoothed error about
    it (root mean square over ``noise_tau_s``, starting from ``prior_spread_m_s`` after a
    fresh start, when a correction rests on a pair or two of frames). Differentiated frame
    to frame, the offsets' noise gives a correction that wanders about the truth, most
    just after a start; where the estimate is good that wander is all the correction is,
    and it went into the setpoints.

    The time constants are measured: replayed on the logs of 20 PX4 SIH and 5 ArduCopter
    SITL landings against the simulators' truth, the corrected velocity over DESCEND and
    LAND was off by an RMS 0.087 m/s on PX4 (the estimate alone: 0.263) and 0.021 m/s on
    ArduCopter (0.027) with these, against 0.132 and 0.028 with 0.25 s and 0.8 s: PX4's
    estimate error changes within half a second, so a slow bias lagged it. Shrinking
    (``shrink`` 1, prior spread 0.15 m/s), replayed alike: PX4 SIH 0.082 m/s RMS (0.078
    without), ArduCopter 0.026 (0.021), the bundled SITL, whose estimate is its truth,
    0.008 (0.022), over a 200 ms link 0.034 (0.065)."""

    def __init__(
        self,
        tau_s: float = 0.15,
        bias_tau_s: float = 0.2,
        max_gap_s: float = 0.3,
        shrink: float = 1.0,
        noise_tau_s: float = 1.0,
        prior_spread_m_s: float = 0.15,
    ) -> None:
        times = (tau_s, bias_tau_s, max_gap_s, noise_tau_s)
        if not (all(t > 0.0 for t in times) and shrink >= 0.0 and prior_spread_m_s >= 0.0):
            got = f"{', '.join(map(str, times))}, shrink {shrink}, prior {prior_spread_m_s}"
            raise ValueError(f"the times must be > 0, shrink and prior >= 0, got {got}")
        self.tau_s, self.bias_tau_s, self.max_gap_s = tau_s, bias_tau_s, max_gap_s
        self.shrink, self.noise_tau_s = shrink, noise_tau_s
        self.prior_spread_m_s = prior_spread_m_s
        self._noise = 0.0  # the mean square of the error about the smoothed error
        self._last: tuple[float, float, float, float] | None = None  # f, r, yaw, stamp
        self._seen: tuple[float, float] | None = None  # the camera's velocity, smoothed
        self._told: tuple[float, float] = (0.0, 0.0)  # the estimate, smoothed alike
        self._bias: tuple[float, float] | None = None
        self._at_s = -math.inf

    def update(
        self,
        forward_m: float,
        right_m: float,
        yaw_rad: float,
        stamp_s: float,
        estimate_m_s: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        """One frame's pad offset (metres, level frame), the heading and the capture time,
        and the autopilot's velocity estimate (forward, right) at that time."""
        est_f, est_r = estimate_m_s
        if not all(math.isfinite(x) for x in (forward_m, right_m, yaw_rad, stamp_s, est_f, est_r)):
            return
        last, self._last = self._last, (forward_m, right_m, yaw_rad, stamp_s)
        if last is None:
            return
        f0, r0, yaw0, t0 = last
        dt = stamp_s - t0
        if not 0.0 < dt <= self.max_gap_s:
            if dt > self.max_gap_s:  # too long apart: no rate across the gap
                self._seen, self._bias = None, None
            return
        turn = yaw_rad - yaw0
        c, s = math.cos(turn), math.sin(turn)

        def turned(v: tuple[float, float]) -> tuple[float, float]:  # into today's axes
            return v[0] * c + v[1] * s, -v[0] * s + v[1] * c

        f0, r0 = turned((f0, r0))
        vf, vr = -(forward_m - f0) / dt, -(right_m - r0) / dt  # the pad moves back as we go
        if math.hypot(vf, vr) > _JUMP_M_S:  # the detector jumped (another fiducial): no rate
            return
        a = dt / (self.tau_s + dt)
        if self._seen is None:
            self._seen, self._told = (vf, vr), (est_f, est_r)
        else:
            pf, pr = turned(self._seen)
            ef, er = turned(self._told)
            self._seen = (pf + a * (vf - pf), pr + a * (vr - pr))
            self._told = (ef + a * (est_f - ef), er + a * (est_r - er))
        error = (self._seen[0] - self._told[0], self._seen[1] - self._told[1])
        if self._bias is None:
            self._bias = error
            # one frame pair: its spread not known yet, so that of a rate from so few
            # frames is assumed, which the spread measured then replaces (over noise_tau_s)
            self._noise = self.prior_spread_m_s**2
        else:
            b = dt / (self.bias_tau_s + dt)
            bf, br = turned(self._bias)
            self._bias = (bf + b * (error[0] - bf), br + b * (error[1] - br))
            n = dt / (self.noise_tau_s + dt)
            sq = (error[0] - bf) ** 2 + (error[1] - br) ** 2
            self._noise += n * (sq - self._noise)
        self._at_s = stamp_s

    def _shrunk(self) -> tuple[float, float] | None:
        if self._bias is None or self.shrink <= 0.0:
            return self._bias
        m2 = self._bias[0] ** 2 + self._bias[1] ** 2
        k = max(0.0, 1.0 - self.shrink**2 * self._noise / m2) if m2 > 0.0 else 0.0
        return self._bias[0] * k, self._bias[1] * k

    def correction(self, now_s: float) -> tuple[float, float] | None:
        """What to add to the autopilot's velocity estimate (forward, right) m/s for the
        velocity over the pad; None when not known or its newest frame is older than
        ``2 * max_gap_s`` at ``now_s``."""
        return None if self._stale(now_s) else self._shrunk()

    def held(self, now_s: float, hold_s: float) -> tuple[float, float] | None:
        """The newest correction while its frame is at most ``hold_s`` old, past the
        freshness :meth:`correction` asks: with the pad out of view for a moment, the last
        measured error of the estimate is a better guess than none (PX4 SIH's turns over
        about half a second to two)."""
        if self._bias is None or not now_s - self._at_s <= hold_s:
            return None
        return self._shrunk()

    def _stale(self, now_s: float) -> bool:
        return self._seen is None or now_s - self._at_s > 2.0 * self.max_gap_s
