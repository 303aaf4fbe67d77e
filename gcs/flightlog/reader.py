"""Reading a flight folder back: ``read_flight(path) -> FlightFolder``.

A crash or power cut can leave the last line of a JSON-lines file torn (or followed by
NUL bytes the file system had allocated); that line is skipped and counted in
``FlightFolder.torn_lines``. A bad line anywhere else, a folder that is not a flight log, or a
record of an unknown schema version raises :class:`FlightLogError` naming the file and
line.
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gcs.flightlog.records import DECISION_SCHEMA, EVENT_SCHEMA, SUMMARY_SCHEMA
from gcs.flightlog.writer import CONFIG, DECISIONS, EVENTS, SUMMARY, TLOG

__all__ = ["FlightFolder", "FlightLogError", "rangefinder_sees_pad", "read_flight", "read_jsonl"]


class FlightLogError(ValueError):
    """Not a readable flight log (missing, corrupt, unknown schema)."""


@dataclass(frozen=True)
class FlightFolder:
    """Everything a flight folder holds (the tlog is left to pymavlink: ``tlog_path``)."""

    path: Path
    decisions: list[dict[str, Any]]
    events: list[dict[str, Any]]
    summary: dict[str, Any] | None
    config_text: str | None
    tlog_path: Path | None
    torn_lines: int = 0
    notes: list[str] = field(default_factory=list)


def rangefinder_sees_pad(config_text: str | None) -> bool:
    """A flight's ``autonomy.rangefinder_sees_pad`` from its ``config.toml`` text (true when
    it does not say, as the config's default)."""
    if not config_text:
        return True
    try:
        autonomy = tomllib.loads(config_text).get("autonomy", {})
    except tomllib.TOMLDecodeError:
        return True
    return autonomy.get("rangefinder_sees_pad", True) is not False


def read_jsonl(path: Path, schema: str) -> tuple[list[dict[str, Any]], int]:
    """The records of a JSON-lines file and how many torn trailing lines were skipped."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise FlightLogError(f"cannot read {path}: {exc.strerror or exc}") from None
    lines = data.rstrip(b"\x00").split(b"\n")
    while lines and not lines[-1].strip():
        lines.pop()
    records: list[dict[str, Any]] = []
    torn = 0
    family = schema.split("/")[0]
    for number, raw in enumerate(lines, start=1):
        if not raw.strip():
            continue
        try:
            record = json.loads(raw)
            if not isinstance(record, dict):
                raise ValueError("not a JSON object")
        except (ValueError, UnicodeDecodeError) as exc:
            if number == len(lines):
                torn += 1
                continue
            raise FlightLogError(f"{path}:{number}: corrupt record ({exc})") from None
        got = record.get("schema")
        if got != schema:
            hint = " (written by a newer helipad?)" if str(got).startswith(family) else ""
            raise FlightLogError(f"{path}:{number}: schema {got!r}, expected {schema!r}{hint}")
        records.append(record)
    return records, torn


def _summary(path: Path) -> dict[str, Any] | None:
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise FlightLogError(f"{path}: corrupt summary ({exc})") from None
    if not isinstance(data, dict) or data.get("schema") != SUMMARY_SCHEMA:
        raise FlightLogError(f"{path}: not a {SUMMARY_SCHEMA} summary")
    return data


def read_flight(path: Path) -> FlightFolder:
    """Read a flight folder written by :class:`~gcs.flightlog.writer.FlightLog`."""
    path = Path(path).expanduser()
    if not path.is_dir():
        raise FlightLogError(
            f"{path} is not a folder (give a flight folder, e.g. FLIGHTS/2025…Z-ab12cd)"
        )
    decisions_path, events_path = path / DECISIONS, path / EVENTS
    if not decisions_path.exists() and not events_path.exists():
        raise FlightLogError(f"{path} is not a flight log: no {DECISIONS} or {EVENTS}")
    decisions, torn_d = (
        read_jsonl(decisions_path, DECISION_SCHEMA) if decisions_path.exists() else ([], 0)
    )
    events, torn_e = read_jsonl(events_path, EVENT_SCHEMA) if events_path.exists() else ([], 0)
    summary = _summary(path / SUMMARY)
    notes = []
    if summary is not None and not summary.get("complete", False):
        notes.append(
            "the flight log was not closed (crash or power cut): read up to the last flush"
        )
    config = path / CONFIG
    tlog = path / TLOG
    return FlightFolder(
        path=path,
        decisions=decisions,
        events=events,
        summary=summary,
        config_text=config.read_text(encoding="utf-8") if config.exists() else None,
        tlog_path=tlog if tlog.exists() else None,
        torn_lines=torn_d + torn_e,
        notes=notes,
    )
