"""A small kinematic flight harness for testing ``control.autonomy`` on its own.

Not the simulator (``sim/closedloop`` is): a point vehicle whose body velocity follows the
setpoint with a first-order lag, a steady wind disturbance the velocity loop rejects with
its own lag, level attitude, and pinhole views of the pad computed from
``control.geometry``'s camera descriptions (the inverse of ``pad_offset_level``), with
optional pixel noise and dropped frames, and optionally a velocity estimate that wanders
off the truth (the autopilot's loop holds its estimate at the setpoint, so the vehicle flies
the setpoint minus the estimate's error, as PX4 SIH's does). Enough to check the mission
logic end to end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from control.autonomy import Autonomy
from control.geometry import DOWN_GEOMETRY, FORWARD_GEOMETRY, CameraGeometry
from control.signals import CameraName, Decision, Observation, Phase, Telemetry, VehicleRequest

PAD_SIZE_M = 0.5
BOX_HEIGHT_M = 0.3
BOX_HALF_M = 0.25


def project(
    geom: CameraGeometry, rel_f: float, rel_r: float, cam_height: float
) -> tuple[float, float] | None:
    """(u, v) of a point (rel_f, rel_r) ahead/right of the camera, cam_height below it."""
    t = math.radians(geom.tilt_down_deg)
    ct, st = math.cos(t), math.sin(t)
    xc = rel_r
    yc = -st * rel_f + ct * cam_height
    zc = ct * rel_f + st * cam_height
    if zc <= 1e-6:
        return None
    u, v = xc / zc / geom.tan_half_u, yc / zc / geom.tan_half_v
    if abs(u) > 1.0 or abs(v) > 1.0:
        return None
    return u, v


@dataclass
class World:
    pad_north_m: float = 5.0
    pad_east_m: float = 0.0
    north_m: float = 0.0
    east_m: float = 0.0
    alt_floor_m: float = 0.0  # above the floor
    yaw_rad: float = 0.0
    vf: float = 0.0
    vr: float = 0.0
    vd: float = 0.0
    in_air: bool = False
    landing: bool = False
    wind_n_m_s: float = 0.0
    wind_e_m_s: float = 0.0
    tau_s: float = 0.5
    noise_px: float = 0.0
    drop_fraction: float = 0.0
    # the velocity estimate's error (body axes): a Gauss-Markov process per axis with this
    # standard deviation and correlation time (PX4 SIH's: about 0.2 m/s per axis, 2 s)
    v_error_m_s: float = 0.0
    v_error_correlation_s: float = 2.0
    v_error_seed: int = 0
    _v_err: tuple[float, float] = (0.0, 0.0)
    _v_rng: np.random.Generator | None = None
    history: list[tuple[float, float, float]] = field(default_factory=list)

    def over_box(self) -> bool:
        return (
            abs(self.north_m - self.pad_north_m) <= BOX_HALF_M
            and abs(self.east_m - self.pad_east_m) <= BOX_HALF_M
        )

    def altitude(self) -> float:
        return self.alt_floor_m - (BOX_HEIGHT_M if self.over_box() else 0.0)

    def _step_v_error(self, dt: float) -> tuple[float, float]:
        if self.v_error_m_s <= 0.0:
            return 0.0, 0.0
        if self._v_rng is None:
            self._v_rng = np.random.default_rng(self.v_error_seed)
        a = math.exp(-dt / self.v_error_correlation_s)
        kick = self.v_error_m_s * math.sqrt(1.0 - a * a)
        f, r = self._v_err
        self._v_err = a * f + kick * self._v_rng.normal(), a * r + kick * self._v_rng.normal()
        return self._v_err

    def telemetry(self, now: float) -> Telemetry:
        return Telemetry(
            now, self.altitude(), self.north_m, self.east_m, self.yaw_rad,
            self.vf, self.vr, self.vd, True, self.in_air,
        )  # fmt: skip

    def observe(
        self, camera: CameraName, now: float, rng: np.random.Generator
    ) -> Observation | None:
        if rng.random() < self.drop_fraction:
            return None
        geom = DOWN_GEOMETRY if camera == CameraName.DOWN else FORWARD_GEOMETRY
        dn, de = self.pad_north_m - self.north_m, self.pad_east_m - self.east_m
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        f, r = c * dn + s * de, -s * dn + c * de
        pf, pr, pd = geom.position_body_m
        height = self.alt_floor_m - BOX_HEIGHT_M - pd
        if height <= 0.05:
            return None  # the camera is not above the pad's face
        uv = project(geom, f - pf, r - pr, height)
        if uv is None:
            return None
        u, v = uv
        if self.noise_px:
            u += rng.normal(0.0, self.noise_px / 160.0)
            v += rng.normal(0.0, self.noise_px / 120.0)
        slant_sq = height**2 + (f - pf) ** 2 + (r - pr) ** 2
        sin_dep = height / math.sqrt(slant_sq) if camera == CameraName.FORWARD else 1.0
        area = PAD_SIZE_M**2 * sin_dep / slant_sq / (4 * geom.tan_half_u * geom.tan_half_v)
        return Observation(camera, u, v, area, 0.9, now)

    def advance(self, decision: Decision, dt: float) -> None:
        if decision.request == VehicleRequest.LAND:
            self.landing = True
        sp = decision.setpoint
        k = 1.0 - math.exp(-dt / self.tau_s)
        if self.landing:
            self.vf += (0.0 - self.vf) * k
            self.vr += (0.0 - self.vr) * k
            self.vd = 0.3
        else:
            self.vf += (sp.forward_m_s - self.vf) * k
            self.vr += (sp.right_m_s - self.vr) * k
            self.vd += (sp.down_m_s - self.vd) * k
        self.yaw_rad += sp.yaw_rate_rad_s * dt
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        # an autopilot's LAND holds its stopping point against the wind (as the SITL's do)
        wind_n, wind_e = (0.0, 0.0) if self.landing else (self.wind_n_m_s, self.wind_e_m_s)
        ef, er = self._step_v_error(dt)  # vf, vr are the estimate; the truth is off by it
        tf, tr = self.vf - ef, self.vr - er
        self.north_m += (c * tf - s * tr + wind_n) * dt
        self.east_m += (s * tf + c * tr + wind_e) * dt
        self.alt_floor_m -= self.vd * dt
        ground = BOX_HEIGHT_M if self.over_box() else 0.0
        if self.alt_floor_m <= ground:
            self.alt_floor_m = ground
            if self.in_air and self.vd > 0.0:
                self.in_air = False
                self.vf = self.vr = self.vd = 0.0
        elif self.alt_floor_m > ground + 0.05:
            self.in_air = True


def fly(
    autonomy: Autonomy,
    world: World,
    seconds: float,
    rng: np.random.Generator,
    rate_hz: float = 30.0,
) -> list[Decision]:
    """Run the loop until LANDED (or ``seconds``); returns the decisions."""
    dt = 1.0 / rate_hz
    decisions: list[Decision] = []
    autonomy.start(0.0)
    camera = CameraName.FORWARD
    for k in range(int(seconds * rate_hz)):
        now = k * dt
        obs = world.observe(camera, now, rng)
        d = autonomy.step(obs, world.telemetry(now), None, now)
        decisions.append(d)
        camera = d.camera
        world.advance(d, dt)
        world.history.append((world.north_m, world.east_m, world.alt_floor_m))
        if d.phase == Phase.LANDED:
            break
    return decisions
