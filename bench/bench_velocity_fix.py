"""How well the downward camera corrects the autopilot's velocity estimate over the pad.

Run: ``.venv/bin/python bench/bench_velocity_fix.py FLIGHTS... [--tau 0.15,0.25]
[--bias-tau 0.2,0.8] [--shrink 0,1] [--prior 0,0.15] [--pad-height 0.3]``

``FLIGHTS``: flight folders (or folders holding them, as ``helipad evaluate --out DIR``
writes) with ``decisions.jsonl`` and a ground-truth ``scene-truth.jsonl`` (a firmware
flight) or ``sitl-truth.jsonl`` (the bundled SITL). Each flight's logged downward
detections and telemetry are replayed, in order, through the filter the autonomy uses
(:class:`control.history.OffsetRate`, for every pair of ``--tau`` and ``--bias-tau``), with
the pad offsets placed exactly as the autonomy places them (the telemetry of the frame's
capture time, the height above the pad's face in ALIGN, DESCEND and LAND: ``--pad-height``
is taken off the logged altitude there unless the flight's altitude is a rangefinder's
that sees the pad, by its telemetry's ``ranged`` and its ``config.toml``'s
``autonomy.rangefinder_sees_pad``, as the autonomy does). At every DESCEND and LAND tick
where the default filter has a correction, the velocity (the estimate plus the filter's
correction, the estimate alone where it has none) is compared with the simulator's true
velocity at the telemetry's time. The first row is the estimate alone: the baseline.

A second table takes the touchdown's blind descent under the camera (LAND, the pad too
close to see, no fresh correction): the autopilot holds its estimate at the setpoint, so a
zero setpoint flies the estimate's error; less the correction last measured (up to
``MissionConfig.camera_blind_hold_s`` old) it flies what is left of the error.

Replaying is open loop (the setpoints flown stay the logged ones), so the numbers say how
close each filter is to the truth on the same inputs, not how a flight with it would end.
"""

from __future__ import annotations

import argparse
import bisect
import json
import math
import sys
from collections.abc import Callable, Iterator
from dataclasses import replace
from functools import cache, partial
from pathlib import Path
from typing import Any

from control.autonomy import AutonomyConfig
from control.geometry import pad_offset_level
from control.guidance import GuidanceConfig
from control.history import OffsetRate
from control.mission import MissionConfig
from control.signals import CameraName
from gcs.flightlog.reader import rangefinder_sees_pad

_FACE_PHASES = ("align", "descend", "land")  # heights over the pad's face
_SCORED = ("descend", "land")
_ON_GROUND_M = 0.05  # the blind descent's ticks: above this
_TRUTH_FILES = ("scene-truth.jsonl", "sitl-truth.jsonl")

Velocity = tuple[float, float]
Combine = Callable[[OffsetRate, dict[str, Any], float], Velocity | None]


def flight_dirs(paths: list[Path]) -> Iterator[Path]:
    for path in paths:
        if (path / "decisions.jsonl").is_file():
            yield path
        else:
            yield from sorted(p.parent for p in path.glob("**/decisions.jsonl"))


@cache  # every filter replays the same flights: each file is read and parsed once
def _jsonl(path: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


@cache
def _guidance(folder: Path, pad_height_m: float) -> GuidanceConfig:
    """The guidance the flight's heights were judged with: its ``config.toml``'s
    ``autonomy.rangefinder_sees_pad`` and the box's height."""
    config = folder / "config.toml"
    sees_pad = rangefinder_sees_pad(config.read_text() if config.is_file() else None)
    return replace(GuidanceConfig(), pad_height_m=pad_height_m, rangefinder_sees_pad=sees_pad)


class Truth:
    """The simulator's true horizontal velocity (NED) at a time of its clock."""

    def __init__(self, folder: Path) -> None:
        path = next((folder / n for n in _TRUTH_FILES if (folder / n).is_file()), None)
        if path is None:
            raise SystemExit(f"{folder}: no {' or '.join(_TRUTH_FILES)} beside the decisions")
        self.poses = [r for r in _jsonl(path) if r.get("kind") == "pose"]
        self.times = [p["t"] for p in self.poses]
        if len(self.poses) < 2:
            raise SystemExit(f"{path}: fewer than two pose records")

    def velocity_ne(self, t: float) -> Velocity:
        i = min(max(bisect.bisect_left(self.times, t), 1), len(self.times) - 1)
        a, b = self.poses[i - 1], self.poses[i]
        span = b["t"] - a["t"]
        w = min(max((t - a["t"]) / span, 0.0), 1.0) if span > 0 else 0.0
        va, vb = a["vel_ned_m_s"], b["vel_ned_m_s"]
        return va[0] + w * (vb[0] - va[0]), va[1] + w * (vb[1] - va[1])


def ticks(
    folder: Path, pad_height_m: float, *rates: OffsetRate
) -> Iterator[tuple[str, dict[str, Any], float, Velocity]]:
    """Each tick of one flight, after its downward frame (if new) went into every one of
    ``rates``: the phase, the telemetry, the tick's time and the true velocity (forward,
    right)."""
    geometry = AutonomyConfig().geometry(CameraName.DOWN)
    truth = Truth(folder)
    guidance = _guidance(folder, pad_height_m)
    history: list[tuple[float, float, dict[str, Any]]] = []  # tick time, height, telemetry
    last_frame: float | None = None
    for row in _jsonl(folder / "decisions.jsonl"):
        tel, now, phase = row["telemetry"], row["t_s"], row["phase"]
        height = tel["altitude_m"]
        if phase in _FACE_PHASES:  # as the autonomy judges it (Autonomy._height_over_pad)
            height = guidance.face_height_m(height, tel.get("ranged", True) is not False)
        history.append((now, height, tel))
        obs = row.get("observation")
        if obs and obs["camera"] == CameraName.DOWN.value and obs["stamp_s"] != last_frame:
            last_frame = obs["stamp_s"]
            _, height, then = next(
                (h for h in reversed(history) if h[0] <= obs["stamp_s"] + 1e-9), history[0]
            )
            offset = pad_offset_level(
                geometry, obs["u"], obs["v"], height, then["roll_rad"], then["pitch_rad"]
            )
            if offset is not None:
                estimate = (then["v_forward_m_s"], then["v_right_m_s"])
                for rate in rates:
                    rate.update(offset[0], offset[1], then["yaw_rad"], obs["stamp_s"], estimate)
        yaw = tel["yaw_rad"]
        vn, ve = truth.velocity_ne(tel["stamp_s"])
        yield (
            phase,
            tel,
            now,
            (vn * math.cos(yaw) + ve * math.sin(yaw), -vn * math.sin(yaw) + ve * math.cos(yaw)),
        )


def replay(folder: Path, pad_height_m: float, make: Callable[[], OffsetRate],
           combine: Combine) -> list[float]:  # fmt: skip
    """The velocity's error (m/s) at each scored tick of one flight: every DESCEND and LAND
    tick where the default filter has a correction, so that every row is scored on the
    same ticks (a filter without a correction there is the estimate alone, as it flies)."""
    rate, default = make(), OffsetRate()
    errors: list[float] = []
    for phase, tel, now, (vf, vr) in ticks(folder, pad_height_m, rate, default):
        if phase not in _SCORED or default.correction(now) is None:
            continue
        v = combine(rate, tel, now) or (tel["v_forward_m_s"], tel["v_right_m_s"])
        errors.append(math.hypot(v[0] - vf, v[1] - vr))
    return errors


def blind_drift(
    folder: Path, pad_height_m: float, hold_s: float
) -> tuple[list[float], list[float]]:
    """The touchdown's blind descent (LAND, the pad out of view, no fresh correction, a
    correction at most ``hold_s`` old): the speed over the ground a zero setpoint flies
    (the estimate's error, as the autopilot holds its estimate at the setpoint) and the
    speed that setpoint less the held correction flies."""
    rate = OffsetRate()
    zero: list[float] = []
    held: list[float] = []
    for phase, tel, now, (vf, vr) in ticks(folder, pad_height_m, rate):
        fix = rate.held(now, hold_s)
        if phase != "land" or rate.correction(now) is not None or fix is None:
            continue
        if not tel["altitude_m"] > _ON_GROUND_M:
            continue
        ef, er = vf - tel["v_forward_m_s"], vr - tel["v_right_m_s"]
        zero.append(math.hypot(ef, er))
        held.append(math.hypot(ef - fix[0], er - fix[1]))
    return zero, held


def corrected(rate: OffsetRate, tel: dict[str, Any], now: float) -> Velocity | None:
    fix = rate.correction(now)
    if fix is None:
        return None
    return tel["v_forward_m_s"] + fix[0], tel["v_right_m_s"] + fix[1]


def estimate_only(rate: OffsetRate, tel: dict[str, Any], now: float) -> Velocity | None:
    """The estimate alone."""
    return tel["v_forward_m_s"], tel["v_right_m_s"]


def summary(errors: list[float]) -> str:
    if not errors:
        return "no scored ticks"
    e = sorted(errors)
    n = len(e)
    rms = math.sqrt(sum(x * x for x in e) / n)
    return f"ticks {n}, RMS {rms:.3f}, p50 {e[n // 2]:.3f}, p95 {e[min(int(0.95 * n), n - 1)]:.3f}"


def _floats(text: str, zero: bool = False) -> list[float]:
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"not a comma-separated list of numbers: {text!r}"
        ) from None
    if not values or not all(math.isfinite(v) and (v > 0 or (zero and v == 0)) for v in values):
        what = "non-negative" if zero else "positive"
        raise argparse.ArgumentTypeError(f"need {what} numbers, got {text!r}")
    return values


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("flights", type=Path, nargs="+")
    p.add_argument("--tau", type=_floats, default=[OffsetRate().tau_s])
    p.add_argument("--bias-tau", type=_floats, default=[OffsetRate().bias_tau_s])
    p.add_argument("--shrink", type=partial(_floats, zero=True), default=[OffsetRate().shrink])
    p.add_argument(
        "--prior",
        type=partial(_floats, zero=True),
        default=[OffsetRate().prior_spread_m_s],
        help="the spread (m/s) assumed for a fresh start's first corrections",
    )
    p.add_argument("--pad-height", type=float, default=GuidanceConfig().pad_height_m,
                   help="the box's height, taken off the logged altitude over the pad "
                        "unless it is a rangefinder's that sees the pad")  # fmt: skip
    args = p.parse_args(argv)
    folders = list(flight_dirs(args.flights))
    if not folders:
        print("no flight folders (with decisions.jsonl) under the paths given", file=sys.stderr)
        return 2
    print(f"{len(folders)} flights; scored: DESCEND and LAND ticks with a correction")

    def row(name: str, make: Callable[[], OffsetRate], combine: Combine) -> None:
        errors = [x for f in folders for x in replay(f, args.pad_height, make, combine)]
        print(f"{name:<40} {summary(errors)}")

    row("estimate alone", OffsetRate, estimate_only)
    for tau in args.tau:
        for bias in args.bias_tau:
            for shrink in args.shrink:
                for prior in args.prior if shrink > 0 else args.prior[:1]:
                    make = partial(OffsetRate, tau, bias, shrink=shrink, prior_spread_m_s=prior)
                    name = f"tau {tau:g}, bias {bias:g}, shrink {shrink:g}"
                    row(name + (f", prior {prior:g}" if shrink > 0 else ""), make, corrected)
    hold = MissionConfig().camera_blind_hold_s
    pairs = [blind_drift(f, args.pad_height, hold) for f in folders]
    print(f"blind touchdown descent (the default filter, a correction up to {hold:g} s old):")
    print(f"{'  a zero setpoint flies':<28} {summary([x for z, _ in pairs for x in z])}")
    print(f"{'  less the held correction':<28} {summary([x for _, h in pairs for x in h])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
