"""``FlightLog``: one folder per flight, written so that a crash loses at most a second.

    with FlightLog(root, config_toml=to_toml(cfg)) as log:       # or ``async with``
        log.write_mavlink(packet_bytes)                           # every packet, both ways
        log.write_decision(decision_record(decision, obs, tel, t_s))
        log.write_event("failsafe", t_s, "no frame for 0.5 s", name="no_frame_zero")
        log.update_summary(landed=True, touchdown_error_m=0.12)

The folder is ``<root>/<UTC YYYYmmddTHHMMSSZ>-<6 hex id>/`` and holds ``mavlink.tlog``
(the standard telemetry log: per packet an 8-byte big-endian microseconds-since-epoch
stamp and the raw MAVLink bytes — pymavlink, ``mavlogdump.py`` and MAVExplorer read it),
``decisions.jsonl``, ``events.jsonl``, ``config.toml`` and ``summary.json`` (see
:mod:`gcs.flightlog.records`).

The ``write_*`` methods only append to in-memory buffers (safe from any thread, never
block on the disk). A background thread writes the buffers out, flushes and ``fsync``\\ s
every ``flush_interval_s`` (≤ 1 s), so a crash or power cut loses at most that much.
``close`` (or leaving the ``with``) writes everything, fsyncs and writes the final
``summary.json`` atomically. A disk error is logged and counted, never raised into the
flight; ``closed_ok`` tells afterwards.
"""

from __future__ import annotations

import asyncio
import contextlib
import datetime as dt
import json
import logging
import os
import secrets
import shutil
import struct
import threading
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from types import TracebackType
from typing import IO, Any, Self

from gcs.flightlog.records import SUMMARY_SCHEMA, event_record, jsonable

__all__ = ["CONFIG", "DECISIONS", "EVENTS", "SUMMARY", "TLOG", "FlightLog", "flight_dir_name"]

_log = logging.getLogger(__name__)
TLOG, DECISIONS, EVENTS = "mavlink.tlog", "decisions.jsonl", "events.jsonl"
CONFIG, SUMMARY = "config.toml", "summary.json"
_STAMP = struct.Struct(">Q")


def flight_dir_name(start_unix_s: float, flight_id: str) -> str:
    """``20250101T120000Z-ab12cd``: sortable by time, unique by id."""
    when = dt.datetime.fromtimestamp(start_unix_s, tz=dt.UTC)
    return f"{when:%Y%m%dT%H%M%SZ}-{flight_id}"


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.partial")
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


class FlightLog:
    """One flight's log folder; see the module docstring."""

    def __init__(
        self,
        root: Path,
        *,
        config_toml: str | None = None,
        start_unix_s: float | None = None,
        flight_id: str | None = None,
        flush_interval_s: float = 0.5,
        tlog: bool = True,
        unix_clock: Callable[[], float] = time.time,
    ) -> None:
        if not 0.0 < flush_interval_s <= 1.0:
            raise ValueError(f"flush_interval_s must be in (0, 1] s, got {flush_interval_s}")
        self._clock = unix_clock
        self.start_unix_s = unix_clock() if start_unix_s is None else start_unix_s
        self.flight_id = flight_id or secrets.token_hex(3)
        self.path = Path(root).expanduser() / flight_dir_name(self.start_unix_s, self.flight_id)
        self._interval = flush_interval_s
        self._config = config_toml
        self._tlog_on = tlog
        self._lock = threading.Lock()  # the buffers and counters
        self._io_lock = threading.Lock()  # one flush at a time, in order
        self._buffers: dict[str, list[bytes]] = {TLOG: [], DECISIONS: [], EVENTS: []}
        self._files: dict[str, IO[bytes]] = {}
        self._counts = {"mavlink_packets": 0, "decisions": 0, "events": 0}
        self._summary: dict[str, Any] = {}
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._opened = self._closed = False
        self.write_errors = 0
        self.closed_ok = False
        # a start that failed before anything flew (no autopilot): close removes the folder,
        # and the log root too when this log created it and it is left empty
        self.discard = False
        self._root = Path(root).expanduser()
        self._root_existed = self._root.exists()

    # -- lifetime ------------------------------------------------------------------------
    def open(self) -> Self:
        """Create the folder and files and start the flusher (raises ``OSError``)."""
        if self._opened:
            return self
        self.path.mkdir(parents=True, exist_ok=False)
        names = (TLOG, DECISIONS, EVENTS) if self._tlog_on else (DECISIONS, EVENTS)
        for name in names:
            self._files[name] = open(self.path / name, "ab")  # noqa: SIM115 (closed in close)
        if self._config is not None:
            _write_atomic(self.path / CONFIG, self._config)
        _write_atomic(self.path / SUMMARY, self._summary_text(complete=False))
        _fsync_dir(self.path)  # the new names survive a power cut too
        _fsync_dir(self.path.parent)
        self._opened = True
        self._thread = threading.Thread(target=self._run, name="flightlog", daemon=True)
        self._thread.start()
        return self

    def close(self, summary: Mapping[str, object] | None = None) -> None:
        """Write everything, fsync, write the final ``summary.json``; idempotent."""
        if summary:
            self.update_summary(**summary)
        if not self._opened or self._closed:
            return
        self._closed = True
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        ok = self._flush_now()
        for f in self._files.values():
            try:
                f.close()
            except OSError as exc:
                ok = self._error("close", exc)
        if self.discard:
            self._remove()
            return
        try:
            _write_atomic(self.path / SUMMARY, self._summary_text(complete=True))
        except OSError as exc:
            ok = self._error("summary", exc)
        self.closed_ok = ok and self.write_errors == 0

    def _remove(self) -> None:
        shutil.rmtree(self.path, ignore_errors=True)
        if not self._root_existed:
            with contextlib.suppress(OSError):  # not empty: another flight's
                self._root.rmdir()

    def __enter__(self) -> Self:
        return self.open()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc is not None:
            self.update_summary(error=f"{type(exc).__name__}: {exc}")
        self.close()

    async def __aenter__(self) -> Self:
        return await asyncio.to_thread(self.open)

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc is not None:
            self.update_summary(error=f"{type(exc).__name__}: {exc}")
        await asyncio.shield(asyncio.to_thread(self.close))

    # -- writing -------------------------------------------------------------------------
    def write_mavlink(self, packet: bytes, unix_s: float | None = None) -> None:
        """Append one raw MAVLink packet (as sent or received) to ``mavlink.tlog``."""
        if not self._tlog_on:
            return
        stamp = self._clock() if unix_s is None else unix_s
        record = _STAMP.pack(max(0, round(stamp * 1e6))) + bytes(packet)
        with self._lock:
            self._buffers[TLOG].append(record)
            self._counts["mavlink_packets"] += 1

    def write_decision(self, record: Mapping[str, object]) -> None:
        """Append one ``helipad.decision/1`` record (see ``decision_record``)."""
        line = _json_line(record)
        with self._lock:
            self._buffers[DECISIONS].append(line)
            self._counts["decisions"] += 1

    def write_event(self, kind: str, t_s: float, message: str = "", **fields: object) -> None:
        """Append one ``helipad.event/1`` record."""
        line = _json_line(event_record(kind, t_s, message, **fields))
        with self._lock:
            self._buffers[EVENTS].append(line)
            self._counts["events"] += 1

    def update_summary(self, **fields: object) -> None:
        """Merge fields into the final ``summary.json`` (``landed``, ``touchdown_error_m``, …)."""
        with self._lock:
            self._summary.update({k: jsonable(v) for k, v in fields.items()})

    def flush(self) -> bool:
        """Write, flush and fsync now (blocking); False if a disk error occurred."""
        return self._flush_now()

    @property
    def counts(self) -> dict[str, int]:
        with self._lock:
            return dict(self._counts)

    # -- the flusher ---------------------------------------------------------------------
    def _run(self) -> None:
        while not self._stop.wait(self._interval):
            self._flush_now()

    def _flush_now(self) -> bool:
        with self._io_lock:
            return self._write_pending()

    def _write_pending(self) -> bool:
        with self._lock:
            pending = {name: chunks for name, chunks in self._buffers.items() if chunks}
            for name in pending:
                self._buffers[name] = []
        ok = True
        for name, chunks in pending.items():
            f = self._files.get(name)
            if f is None:
                continue
            try:
                f.write(b"".join(chunks))
                f.flush()
                os.fsync(f.fileno())
            except (OSError, ValueError) as exc:
                ok = self._error(name, exc)
        return ok

    def _error(self, what: str, exc: BaseException) -> bool:
        self.write_errors += 1
        _log.error("flight log %s: writing %s failed: %s", self.path, what, exc)
        return False

    def _summary_text(self, *, complete: bool) -> str:
        now = self._clock()
        with self._lock:
            data: dict[str, Any] = {
                "schema": SUMMARY_SCHEMA,
                "flight_id": self.flight_id,
                "started_utc": _utc(self.start_unix_s),
                "ended_utc": _utc(now) if complete else None,
                "complete": complete,
                **self._counts,
                "write_errors": self.write_errors,
            }
            data.update(self._summary)
        return json.dumps(data, indent=2, allow_nan=False) + "\n"


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _utc(unix_s: float) -> str:
    return dt.datetime.fromtimestamp(unix_s, tz=dt.UTC).isoformat(timespec="milliseconds")


def _json_line(record: Mapping[str, object]) -> bytes:
    text = json.dumps(jsonable(record), separators=(",", ":"), allow_nan=False)
    return text.encode("utf-8") + b"\n"
