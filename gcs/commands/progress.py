"""Progress of long work on a terminal: a rich bar with elapsed time and ETA on stderr.

Nothing is drawn with ``--json`` or when stderr is not a terminal (a pipe, a log file,
CI), so scripts read exactly what they asked for.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

__all__ = ["Advance", "progress_bar"]

# advance(steps, description=None, status=None): ``steps`` more done; a new description or
# status text shown beside the bar
Advance = Callable[..., None]


@contextmanager
def progress_bar(total: int, description: str, *, quiet: bool = False) -> Iterator[Advance]:
    """A bar over ``total`` steps, yielding its ``advance`` callback."""
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    console = Console(stderr=True)
    columns = (
        TextColumn("{task.description:<10}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("eta"),
        TimeRemainingColumn(),
        TextColumn("{task.fields[status]}"),
    )
    with Progress(*columns, console=console, disable=quiet or not console.is_terminal) as bar:
        task = bar.add_task(description, total=total, status="")

        def advance(
            steps: int = 1, description: str | None = None, status: str | None = None
        ) -> None:
            if status is None:
                bar.update(task, advance=steps, description=description)
            else:
                bar.update(task, advance=steps, description=description, status=status)

        yield advance
