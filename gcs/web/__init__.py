"""The operator console: a page served by the daemon, its ``/api/v1`` API and a
mavlink2rest-compatible ``/mavlink`` API (see ``docs/console.md``)."""

from __future__ import annotations

from .feed import ConsoleFeed
from .mavlink_json import MessageStore
from .server import WEB_COMMANDS, WebConsole, WebOptions, new_token, openapi_document

__all__ = [
    "WEB_COMMANDS",
    "ConsoleFeed",
    "MessageStore",
    "WebConsole",
    "WebOptions",
    "new_token",
    "openapi_document",
]
