"""FlightFolder logs: one folder per flight (tlog, decisions, events, config, summary).

See :mod:`gcs.flightlog.writer` (writing, durability), :mod:`gcs.flightlog.records`
(schemas), :mod:`gcs.flightlog.reader` (reading back) and :mod:`gcs.flightlog.analysis`
(the numbers of a report).
"""

from gcs.flightlog.analysis import FlightStats, flight_stats, phase_spans
from gcs.flightlog.reader import FlightFolder, FlightLogError, read_flight, read_jsonl
from gcs.flightlog.records import (
    DECISION_SCHEMA,
    EVENT_KINDS,
    EVENT_SCHEMA,
    SUMMARY_SCHEMA,
    decision_record,
    event_record,
    jsonable,
)
from gcs.flightlog.writer import FlightLog, flight_dir_name

__all__ = [
    "DECISION_SCHEMA",
    "EVENT_KINDS",
    "EVENT_SCHEMA",
    "SUMMARY_SCHEMA",
    "FlightFolder",
    "FlightLog",
    "FlightLogError",
    "FlightStats",
    "decision_record",
    "event_record",
    "flight_dir_name",
    "flight_stats",
    "jsonable",
    "phase_spans",
    "read_flight",
    "read_jsonl",
]
