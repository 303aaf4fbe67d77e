"""Past flights for the console: the flight folders under the log root (``[logging] root``),
each with its summary, its report's plots and its logs to download.

A flight folder is one with a ``summary.json`` (the flight log writes it first); the
folder names begin with their UTC start time, so the greatest name is the newest. Only the
files a flight log and its report write are served, and only from inside their folder.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

__all__ = ["DOWNLOADS", "FlightArchive"]

# what a flight folder holds that the console offers (besides report/*.png)
DOWNLOADS = ("mavlink.tlog", "decisions.jsonl", "events.jsonl", "summary.json", "config.toml")
_SUMMARY_KEYS = (
    "flight_id", "started_utc", "ended_utc", "complete", "landed", "landed_on_pad",
    "touchdown_error_m", "final_phase", "flight_s", "reached", "lost", "failsafes",
    "stopped_by", "error", "taken_over", "decisions", "events", "mavlink_packets",
)  # fmt: skip
_NAME = re.compile(r"^[A-Za-z0-9_.-]{1,128}$")
_PLOT = re.compile(r"^report/[A-Za-z0-9_.-]{1,128}\.png$")


class FlightArchive:
    """The flights under ``root`` (None: the console shows none)."""

    def __init__(self, root: Path | None, limit: int = 200) -> None:
        self.root = root
        self.limit = limit

    def flights(self) -> list[dict[str, object]]:
        """Newest first: name, summary (the main fields), downloads and report plots."""
        if self.root is None or not self.root.is_dir():
            return []
        folders = sorted((p.parent for p in self.root.glob("*/summary.json")), reverse=True)
        return [self._describe(folder) for folder in folders[: self.limit]]

    def _describe(self, folder: Path) -> dict[str, object]:
        try:
            summary = json.loads((folder / "summary.json").read_text())
        except (OSError, ValueError):
            summary = {}
        if not isinstance(summary, dict):
            summary = {}
        files = [
            {"name": name, "bytes": (folder / name).stat().st_size}
            for name in DOWNLOADS
            if (folder / name).is_file()
        ]
        plots = sorted(f"report/{p.name}" for p in (folder / "report").glob("*.png"))
        return {
            "name": folder.name,
            "summary": {k: summary.get(k) for k in _SUMMARY_KEYS if k in summary},
            "files": files,
            "plots": plots,
        }

    def file(self, name: str, relative: str) -> Path | None:
        """The file to serve, or None: unknown flight, a file it does not offer, or a path
        that would leave the folder."""
        if self.root is None or not _NAME.match(name):
            return None
        if relative not in DOWNLOADS and not _PLOT.match(relative):
            return None
        folder = (self.root / name).resolve()
        path = (folder / relative).resolve()
        if folder.parent != self.root.resolve() or not path.is_relative_to(folder):
            return None
        return path if path.is_file() and (folder / "summary.json").is_file() else None
