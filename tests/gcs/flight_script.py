"""A synthetic flight written through the FlightLog API (``write_flight``): take-off and
search without the pad, approach on the forward camera, a loss, align and descend on the
downward camera onto a pad at the origin, landed. Shared by the report and plot tests."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

from control.signals import Authority, CameraName, Decision, Mode, Phase, Setpoint, Telemetry
from gcs.flightlog import FlightLog, decision_record

__all__ = ["BOX_M", "SCRIPT", "TICK_S", "TOUCHDOWN", "write_flight"]

# (phase, ticks, deviation per tick): search lost, approach safe/danger, align reaching goal
SCRIPT: list[tuple[Phase, list[tuple[int | None, int]]]] = [
    (Phase.TAKEOFF, [(None, 3)] * 10),
    (Phase.SEARCH, [(None, 3)] * 10),
    (Phase.APPROACH, [(17, 1), (18, 1), (22, 2), (23, 0), (23, 0), (24, 2), (23, 0)]),
    (Phase.LOST, [(None, 3)] * 3),
    (Phase.ALIGN, [(7, 1), (12, 1), (13, 0), (13, 0), (8, 1), (13, 0)]),
    (Phase.DESCEND, [(13, 0)] * 10),
    (Phase.LANDED, [(13, 0)] * 2),
]
TICK_S = 0.2
_DOWN = (Phase.ALIGN, Phase.DESCEND, Phase.LANDED)  # the phases on the downward camera
BOX_M = 0.3  # the box top above the floor, in the truth of ``write_flight(truth=True)``
TOUCHDOWN = (0.02, 0.0)  # (north, east) of the truth's touchdown: 2 cm from the centre


def _telemetry(t: float) -> Telemetry:
    progress = min(t / 10.0, 1.0)
    return Telemetry(
        stamp_s=t,
        altitude_m=1.5 * math.sin(math.pi * progress) + 0.05,
        north_m=-5.0 + 5.0 * progress,
        east_m=0.3 * math.sin(t),
        yaw_rad=0.0,
        v_forward_m_s=0.5,
        v_right_m_s=0.0,
        v_down_m_s=-0.1,
        armed=True,
        in_air=True,
    )


def write_flight(root: Path, truth: bool = False) -> Path:
    """The flight's folder under ``root``. With ``truth`` it is a simulated flight's log:
    each tick also logs its height above the take-off point (the rangefinder's height
    drops by ``BOX_M`` once the vehicle is over the box, within 0.6 m of the pad), and the
    summary has the pad's corners (0.5 m square), the touchdown, the wind and the seed."""
    t = 0.0
    with FlightLog(root, config_toml="[link]\n", flight_id="test01") as log:
        log.write_event("pad", 0.0, north_m=0.0, east_m=0.0)
        previous = None
        for phase, ticks in SCRIPT:
            if previous is not None:
                log.write_event(
                    "phase", t, f"{previous} -> {phase}", **{"from": previous, "to": phase}
                )
            previous = phase
            for cell, deviation in ticks:
                tel = _telemetry(t)
                extra = {}
                if truth:
                    over_box = math.hypot(tel.north_m, tel.east_m) < 0.6
                    extra["altitude_home_m"] = tel.altitude_m
                    tel = replace(tel, altitude_m=tel.altitude_m - BOX_M * over_box)
                camera = CameraName.DOWN if phase in _DOWN else CameraName.FORWARD
                decision = Decision(
                    Setpoint(0.5, 0.0, -0.1, 0.0),
                    phase,
                    Mode.AUTONOMOUS,
                    Authority.AUTONOMY,
                    camera,
                    cell=cell,
                    deviation=deviation,
                )
                log.write_decision(decision_record(decision, None, tel, t, **extra))
                t += TICK_S
        log.write_event("failsafe", 3.0, "no frame for 0.5 s", name="no_frame_zero")
        log.update_summary(landed=True, landed_on_pad=True, touchdown_error_m=0.08)
        if truth:
            half = 0.25
            log.update_summary(
                pad_corners_m=[[half, -half], [half, half], [-half, half], [-half, -half]],
                pad_height_m=BOX_M,
                touchdown={"north_m": TOUCHDOWN[0], "east_m": TOUCHDOWN[1]},
                wind_m_s={"north": 0.0, "east": -1.0, "gusts": 0.4},
                seed=7,
            )
    return log.path
