"""Geodetic and attitude conversions for telemetry.

The vehicle model flies in a local NED frame (:mod:`sim.vehicle.frames`); MAVLink's global
messages want latitude, longitude and altitude AMSL. Over the few hundred metres a SITL
flight covers, a flat-earth tangent plane at the origin is exact to well under a millimetre
per hundred metres, so that is what :func:`ned_to_geodetic` uses (WGS-84 radii of curvature
at the origin latitude).
"""

from __future__ import annotations

import math
from typing import NamedTuple

__all__ = ["GeoOrigin", "euler_to_quaternion", "geodetic_to_ned", "ned_to_geodetic"]

_A = 6_378_137.0  # WGS-84 semi-major axis, m
_E2 = 6.694_379_990_14e-3  # WGS-84 first eccentricity squared


class GeoOrigin(NamedTuple):
    """Where the local NED origin is on the earth (the floor under it)."""

    lat_deg: float
    lon_deg: float
    alt_m: float  # AMSL


def _radii(origin: GeoOrigin) -> tuple[float, float]:
    """The meridian (north-south) and the east-west radius of a parallel at the origin."""
    lat0 = math.radians(origin.lat_deg)
    s = math.sin(lat0)
    w = math.sqrt(1.0 - _E2 * s * s)
    return _A * (1.0 - _E2) / (w * w * w), _A / w * math.cos(lat0)


def ned_to_geodetic(
    origin: GeoOrigin, north_m: float, east_m: float, down_m: float
) -> tuple[float, float, float]:
    """(latitude deg, longitude deg, altitude AMSL m) of a local NED point."""
    meridian, parallel = _radii(origin)
    lat = origin.lat_deg + math.degrees(north_m / meridian)
    lon = origin.lon_deg + math.degrees(east_m / parallel)
    return lat, lon, origin.alt_m - down_m


def geodetic_to_ned(
    origin: GeoOrigin, lat_deg: float, lon_deg: float, alt_amsl_m: float
) -> tuple[float, float, float]:
    """The local NED point of a latitude, longitude and AMSL altitude (the inverse of
    :func:`ned_to_geodetic`, exact on the same local tangent approximation)."""
    meridian, parallel = _radii(origin)
    north = math.radians(lat_deg - origin.lat_deg) * meridian
    east = math.radians(lon_deg - origin.lon_deg) * parallel
    return north, east, origin.alt_m - alt_amsl_m


def euler_to_quaternion(
    roll_rad: float, pitch_rad: float, yaw_rad: float
) -> tuple[float, float, float, float]:
    """(w, x, y, z) of a Z-Y-X (yaw, pitch, roll) rotation, body to NED."""
    cr, sr = math.cos(0.5 * roll_rad), math.sin(0.5 * roll_rad)
    cp, sp = math.cos(0.5 * pitch_rad), math.sin(0.5 * pitch_rad)
    cy, sy = math.cos(0.5 * yaw_rad), math.sin(0.5 * yaw_rad)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )
