"""From the service config to the parts: vehicle config, autonomy, policy, eyes.

The daemon's TOML config (``gcs.config``) speaks the operator's language; the pure parts
have their own frozen configs. This module is the one place that translates.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from control.arbiter import EnvelopeConfig as ControlEnvelope
from control.autonomy import Autonomy, AutonomyConfig
from control.drone_policy import DronePolicy
from control.grid import GridConfig
from control.policy_file import PolicyFileError
from gcs.config import ServiceConfig
from gcs.errors import UsageError
from gcs.vehicle import VehicleConfig

__all__ = [
    "autonomy_config",
    "build_autonomy",
    "camera_touchdown",
    "load_policy",
    "vehicle_config",
]


def vehicle_config(cfg: ServiceConfig, speed: float = 1.0) -> VehicleConfig:
    """``speed``: the daemon's clock scale (a SITL at ``--speed K``); the link's setpoint
    watchdog counts the autopilot's seconds like the daemon's own failsafes (it follows the
    autopilot's measured clock rate itself), and our HEARTBEAT rate is per simulated second
    (ArduPilot's GCS failsafe counts it so); link loss is timed on the autopilot's own
    clock (``speed`` is its prior rate)."""
    link, fs = cfg.link, cfg.failsafe
    return VehicleConfig(
        url=link.connect,
        backend=link.backend,
        system_id=link.sysid,
        component_id=link.compid,
        heartbeat_hz=link.heartbeat_rate_hz * speed,  # per simulated second, as the
        # autopilot's GCS failsafe counts it (FS_GCS_TIMEOUT)
        setpoint_rate_hz=link.setpoint_rate_hz,
        setpoint_timeout_s=fs.no_frame_zero_s,
        link_timeout_s=fs.link_loss_s,
        clock_speed=speed,
        command_retry_s=link.command_timeout_s,
        command_timeout_s=link.command_timeout_s * (link.command_retries + 1),
        safe_action=fs.on_signal,
        safe_exit_timeout_s=fs.signal_deadline_s,
        precision_landing=link.precision_landing,
    )


def camera_touchdown(cfg: ServiceConfig) -> bool:
    """Whether the autonomy flies the touchdown itself (``autonomy.touchdown``: ``camera``,
    and ``auto`` on either autopilot: PX4's LAND holds a wandering position estimate, and
    ArduPilot's holds its spot but drifts in gusts with the camera no longer heard; see
    docs/daemon.md). Never with the autopilot's precision landing, which is a LAND of its
    own."""
    if cfg.link.precision_landing:
        return False
    return cfg.autonomy.touchdown in ("camera", "auto")


def autonomy_config(cfg: ServiceConfig, grid_n: int | None = None) -> AutonomyConfig:
    """The autonomy's settings from the service's."""
    base = AutonomyConfig()
    env = cfg.envelope
    envelope = replace(
        base.arbiter.envelope,
        max_horizontal_m_s=env.max_speed_m_s,
        max_climb_m_s=env.max_climb_m_s,
        max_descent_m_s=env.max_descent_m_s,
        max_yaw_rate_rad_s=env.max_yaw_rate_rad_s,
        altitude_floor_m=min(env.min_altitude_m, ControlEnvelope().altitude_floor_m),
        altitude_ceiling_m=env.max_altitude_m,
        geofence_radius_m=env.geofence_radius_m,
    )
    arbiter = replace(
        base.arbiter,
        envelope=envelope,
        initial_mode=cfg.autonomy.mode,
        takeover_threshold=cfg.pilot.override_threshold,
    )
    mission = replace(base.mission, search_altitude_m=cfg.autonomy.takeoff_altitude_m)
    if cfg.link.precision_landing:  # the autopilot's precision landing descends the rest
        mission = replace(mission, touchdown_height_m=cfg.link.precision_landing_from_m)
    mission = replace(mission, camera_touchdown=camera_touchdown(cfg))
    guidance = replace(base.guidance, rangefinder_sees_pad=cfg.autonomy.rangefinder_sees_pad)
    grid = replace(base.grid, n=grid_n if grid_n is not None else cfg.autonomy.grid)
    return replace(
        base,
        arbiter=arbiter,
        mission=mission,
        guidance=guidance,
        grid=grid,
        learn_online=cfg.autonomy.learn_in_flight,
    )


def load_policy(path: Path | None) -> DronePolicy:
    """The configured policy file, or the one shipped with the package."""
    if path is None:
        from control.policies import default_policy_path

        path = default_policy_path()
    target = path
    try:
        policy, _meta = DronePolicy.load(target)
        return policy
    except PolicyFileError as err:
        raise UsageError(f"policy {err}") from err  # the error names the file


def build_autonomy(cfg: ServiceConfig, seed: int = 0) -> Autonomy:
    policy = load_policy(cfg.autonomy.policy)
    grid: GridConfig = policy.config.grid
    config = autonomy_config(cfg, grid_n=grid.n)
    config = replace(config, grid=grid)
    return Autonomy(config, policy=policy, rng=np.random.default_rng(seed))
