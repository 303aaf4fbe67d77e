"""``helipad report [FLIGHT_DIR]``: plots and a short summary of one flight's log.

helipad report [FLIGHT_DIR] [--out DIR] [--json]

Writes ``deviation.png`` (per tick and per transition; blank before the pad is first seen),
``top_view.png`` (the pad to scale, a zoom on the touchdown, wind, seed and flight id),
``altitude_velocity.png`` (height above the surface below and above the take-off point),
``phases.png`` (phases, failsafes and camera switches against time),
``report.json`` (the numbers) and ``report.txt`` into ``DIR`` (default
``FLIGHT_DIR/report``), all at once, and prints the summary (``--json``: the numbers as
JSON). Without ``FLIGHT_DIR``: the newest flight under the config's ``[logging] root``
(where ``helipad run`` and ``helipad fly`` write them). A missing or corrupt log is a
one-line error with exit status 2.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gcs.commands import help_of
from gcs.commands.config import add_config_argument, config_path, effective_config
from gcs.errors import UsageError
from gcs.output import staged_output

if TYPE_CHECKING:
    from gcs.flightlog import FlightStats

__all__ = ["REPORT_SCHEMA", "ReportResult", "format_summary", "register", "write_report"]

REPORT_SCHEMA = "helipad.report/1"


@dataclass(frozen=True)
class ReportResult:
    out_dir: Path
    stats: FlightStats
    files: tuple[Path, ...]
    notes: tuple[str, ...]

    def as_dict(self) -> dict[str, Any]:
        return {
            "schema": REPORT_SCHEMA,
            **self.stats.as_dict(),
            "report_dir": str(self.out_dir),
            "files": [p.name for p in self.files],
            "notes": list(self.notes),
        }


def register(sub: Any) -> None:
    p = sub.add_parser(
        "report",
        help=help_of("report"),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "flight_dir",
        metavar="FLIGHT_DIR",
        nargs="?",
        default=None,
        help="a flight folder (default: the newest under [logging] root)",
    )
    p.add_argument("--out", default=None, metavar="DIR", help="default FLIGHT_DIR/report")
    p.add_argument("--json", action="store_true", help="print the numbers as JSON")
    add_config_argument(p)  # its [logging] root holds the flights
    p.set_defaults(handler=_report)


def newest_flight(root: Path) -> Path:
    """The newest flight folder under ``root`` (folder names start with their UTC start
    time, so the greatest name is the newest); UsageError when there is none."""
    root = root.expanduser()
    flights = sorted(p for p in root.glob("*/summary.json") if p.parent.is_dir())
    if not flights:
        raise UsageError(f"no flight logs under {root}; fly one (helipad fly) or give a FLIGHT_DIR")
    return flights[-1].parent


def _fmt(value: float | None, unit: str, digits: int = 2) -> str:
    return "unknown" if value is None else f"{value:.{digits}f} {unit}"


def _ended(s: Any) -> str:
    """Where the vehicle was at the last tick: height, and distance from the pad."""
    if s.end_altitude_m is None and s.end_from_pad_m is None:
        return "unknown"
    parts = []
    if s.end_altitude_m is not None:
        parts.append("on the ground" if s.landed else f"{s.end_altitude_m:.2f} m up")
    if s.end_from_pad_m is not None:
        parts.append(f"{s.end_from_pad_m:.2f} m from the pad centre")
    return ", ".join(parts)


def format_summary(result: ReportResult) -> str:
    """The short text summary ``helipad report`` prints."""
    s = result.stats
    landed = "yes" if s.landed else "no"
    if s.landed_on_pad is not None and (s.landed or s.landed_on_pad):
        landed += " (on the pad)" if s.landed_on_pad else " (off the pad)"
    lines = [
        f"flight time      {s.flight_s:.1f} s ({s.ticks} ticks, final phase {s.final_phase})",
    ]
    if s.stopped_by is not None:
        lines.append(f"stopped          by {s.stopped_by}")
    lines += [
        f"landed           {landed}",
        f"touchdown error  {_fmt(s.touchdown_error_m, 'm', 3)}"
        + ("" if s.touchdown_error_m is not None or s.landed else " (no touchdown)"),
        f"ended            {_ended(s)}",
        f"max altitude     {_fmt(s.max_altitude_m, 'm')}",
        f"deviation        {s.transitions} transitions, first reach "
        f"{'never' if s.first_reach is None else s.first_reach}, reached {s.reached}, "
        f"lost {s.lost}, flat ridges {s.flat_ridges}",
        f"failsafes        {len(s.failsafes)}"
        + (f" ({', '.join(s.failsafes)})" if s.failsafes else ""),
    ]
    lines += [f"note             {n}" for n in result.notes]
    lines.append(f"report           {result.out_dir}")
    return "\n".join(lines)


def write_report(flight_dir: Path, out: Path | None = None) -> ReportResult:
    """Read the flight, write plots and numbers into ``out``; UsageError if unreadable."""
    from gcs.flightlog import FlightLogError, flight_stats, read_flight
    from gcs.plots.flight import write_flight_plots

    try:
        flight = read_flight(flight_dir)
    except FlightLogError as exc:
        raise UsageError(str(exc)) from None
    stats = flight_stats(flight)
    notes = list(flight.notes)
    if flight.torn_lines:
        notes.append(f"skipped {flight.torn_lines} torn last line(s)")
    out_dir = (out or flight.path / "report").expanduser()
    with staged_output(out_dir) as stage:
        files = write_flight_plots(flight, stage)
        result = ReportResult(out_dir, stats, tuple(out_dir / p.name for p in files), tuple(notes))
        (stage / "report.json").write_text(json.dumps(result.as_dict(), indent=2) + "\n")
        (stage / "report.txt").write_text(format_summary(result) + "\n")
    return ReportResult(
        out_dir,
        stats,
        (*result.files, out_dir / "report.json", out_dir / "report.txt"),
        result.notes,
    )


def _report(args: argparse.Namespace) -> int:
    if args.flight_dir is None:
        flight_dir = newest_flight(effective_config(config_path(args.config), {}).logging.root)
    else:
        flight_dir = Path(args.flight_dir)
    result = write_report(flight_dir, Path(args.out) if args.out else None)
    if args.json:
        print(json.dumps(result.as_dict(), indent=2))
    else:
        print(format_summary(result))
    return 0
