"""The async-context-manager shape shared by the SITL's sockets: ``start`` then ``close``."""

from __future__ import annotations

import asyncio
from types import TracebackType
from typing import Self

__all__ = ["AsyncResource", "finish_handlers"]


class AsyncResource:
    """``async with x:`` runs ``await x.start()`` and always ``await x.close()`` on exit."""

    async def start(self) -> None:
        raise NotImplementedError

    async def close(self) -> None:
        raise NotImplementedError

    async def __aenter__(self) -> Self:
        await self.start()
        return self

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        await self.close()


async def finish_handlers(tasks: set[asyncio.Task[None]], grace_s: float = 1.0) -> None:
    """Wait for connection handlers to end; cancel only those still running after grace."""
    pending = [t for t in tasks if not t.done()]
    if pending:
        _, still = await asyncio.wait(pending, timeout=grace_s)
        for task in still:
            task.cancel()
        if still:
            await asyncio.wait(still, timeout=grace_s)
