"""The fleet page (``helipad console --mqtt URL``): every vehicle on a broker, its status,
phase, authority, failsafes and alerts, and a link to its own console. It needs no daemon
on the same machine: it reads only what the vehicles' bridges publish."""

from __future__ import annotations

from types import TracebackType
from typing import Self

from aiohttp import web

from gcs.mqtt import FleetWatcher
from gcs.urls import Listen

from .server import serve, static_dir

__all__ = ["FleetConsole"]


class FleetConsole:
    """``async with`` binds the page and ``/api/v1/fleet``; the watcher runs elsewhere."""

    def __init__(self, watcher: FleetWatcher, listen: Listen, shutdown_s: float = 1.0) -> None:
        self.watcher, self.listen, self.shutdown_s = watcher, listen, shutdown_s
        self.app = web.Application()
        self.app.router.add_get("/", self._page)
        self.app.router.add_get("/api/v1/fleet", self._fleet)
        self.app.router.add_static("/static/", static_dir(), append_version=False)
        self._runner: web.AppRunner | None = None

    @property
    def url(self) -> str:
        return self.listen.url()

    async def __aenter__(self) -> Self:
        self._runner = await serve(self.app, self.listen, self.shutdown_s)
        return self

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._runner is not None:
            await self._runner.cleanup()
            self._runner = None

    async def _page(self, request: web.Request) -> web.StreamResponse:
        return web.FileResponse(static_dir() / "fleet.html", headers={"Cache-Control": "no-store"})

    async def _fleet(self, request: web.Request) -> web.Response:
        w = self.watcher
        return web.json_response({
            "broker": w.broker.redacted(),
            "connected": w.connected,
            "last_error": w.last_error,
            "vehicles": w.fleet(),
        })  # fmt: skip
