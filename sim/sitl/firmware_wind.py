"""The scenario's wind flown by ArduCopter's own simulator, set through its parameters.

ArduCopter's SITL has a steady wind (``SIM_WIND_SPD``, and ``SIM_WIND_DIR``: where it
blows from) and a ``SIM_WIND_TURB`` that is no gust: in its source (``SIM_Aircraft.cpp``,
``update_wind``) every physics step (1200 Hz) draws a fresh random direction for a speed
low-passed over about 50 steps (40 ms), which averages out long before a multirotor
answers. And by default its wind fades towards the ground (``SIM_WIND_T`` 0, a square
law up to ``SIM_WIND_T_ALT`` 60 m: speed × √(height / 60 m), a fifth of it at 3 m). A
flight booted with the scenario's 1 m/s and "turbulence 0.4" thus flew in about 0.2 m/s of
steady air and no gusts.

So the scenario's wind is flown as the bundled SITL flies it: full strength at every height
(``SIM_WIND_T`` 1), no ``SIM_WIND_TURB``, and the gusts of the bundled wind model
(:mod:`sim.vehicle.wind`: steady + Gauss–Markov or Dryden gusts + cross-wind lanes at
the vehicle's position) stepped on the firmware's clock and set as ``SIM_WIND_SPD`` /
``SIM_WIND_DIR`` every :data:`WIND_UPDATE_S` (the firmware low-passes each change over
about 20 physics steps). The horizontal wind only: ``SIM_WIND_DIR_Z`` is left at 0, so a
vertical gust is not flown.

Pure: the caller passes the firmware's time and the vehicle's position and sends what
:meth:`WindParams.due` returns.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from sim.vehicle.wind import WindConfig, WindModel

__all__ = ["BOOT_PARAMS", "WIND_UPDATE_S", "WindParams", "WindUpdate", "wind_from"]

WIND_UPDATE_S = 0.2  # of the firmware's clock; the gusts' correlation is seconds
# the boot parameters that make the firmware's wind what the updates set: no fading
# towards the ground, no per-step turbulence
BOOT_PARAMS: dict[str, float] = {"SIM_WIND_T": 1.0, "SIM_WIND_TURB": 0.0}
_MAX_STEPS = 50  # a gap longer than this many updates (a stall) restarts from the newest
_EPS_S = 1e-6  # the firmware's clock is in milliseconds; the schedule's sums are floats
_STREAM = 0x57494E44  # the gusts' own random stream beside the scene's cameras


class WindUpdate(NamedTuple):
    """One update: the parameters to set and the air velocity they say (NED, m/s)."""

    speed_m_s: float  # SIM_WIND_SPD
    from_deg: float  # SIM_WIND_DIR, unwrapped next to the one before (no sweep through 0)
    air_ned_m_s: tuple[float, float, float]


def wind_from(north_m_s: float, east_m_s: float) -> tuple[float, float]:
    """(speed, the direction it blows from in degrees, 0–360) of a horizontal air velocity."""
    return math.hypot(north_m_s, east_m_s), math.degrees(math.atan2(-east_m_s, -north_m_s)) % 360


class WindParams:
    """The bundled wind model stepped every :data:`WIND_UPDATE_S` of the firmware's time."""

    def __init__(self, config: WindConfig, seed: int, interval_s: float = WIND_UPDATE_S) -> None:
        self.model = WindModel(config, interval_s)
        self.interval_s = interval_s
        self._rng = np.random.default_rng([seed, _STREAM]) if self.model.noise_per_step else None
        state = self.model.initial_state(self._rng)
        self._gust, self._lanes = list(state.gust), list(state.lanes)
        self._next_s: float | None = None
        self._from_deg: float | None = None
        self.updates = 0

    def _noise(self) -> list[float]:
        """One step's normals (none for a wind without gusts or lanes)."""
        if self._rng is None:
            return []
        noise: list[float] = self._rng.standard_normal(self.model.noise_per_step).tolist()
        return noise

    def due(self, time_s: float, north_m: float, east_m: float) -> WindUpdate | None:
        """The update whose time has come at ``time_s`` (the vehicle at north, east), else
        None. The first sample and a clock that went back (a restart) start afresh."""
        dt = self.interval_s
        if self._next_s is None or time_s < self._next_s - 2.0 * dt:
            self._next_s = time_s
        elif time_s < self._next_s - _EPS_S:
            return None
        else:  # the steps since the last update (the states' rate need not divide dt)
            steps = int((time_s - self._next_s + _EPS_S) // dt) + 1
            for _ in range(min(steps, _MAX_STEPS)):
                self.model.advance(self._gust, self._lanes, self._noise(), 0)
            self._next_s = self._next_s + (steps - 1) * dt if steps <= _MAX_STEPS else time_s
        self._next_s += dt
        air = self.model.air_velocity(north_m, east_m, self._gust, self._lanes)
        speed, from_deg = wind_from(air[0], air[1])
        if self._from_deg is not None:  # nearest turn to the last: the firmware's low-pass
            from_deg = self._from_deg + (from_deg - self._from_deg + 180.0) % 360.0 - 180.0
        self._from_deg = from_deg
        self.updates += 1
        return WindUpdate(speed, from_deg, air)
