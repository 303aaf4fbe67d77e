"""Writing a command's output folder all at once: nothing partial is ever left behind.

Files are written into a hidden staging folder beside the target and moved into the target
only when the command has succeeded; on failure the staging folder is removed.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from gcs.errors import UsageError

__all__ = ["check_output_dir", "staged_output", "write_atomically"]


def check_output_dir(path: Path, flag: str = "--out", what: str = "output folder") -> Path:
    """Fail early, with a fix, if ``path`` cannot become a writable folder (nothing is
    created: a command that fails later leaves no empty folder behind)."""
    path = path.expanduser()
    if path.exists() and not path.is_dir():
        raise UsageError(f"{what} {path} exists and is not a folder; pass another {flag}")
    parent = path if path.exists() else path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(f"cannot write to {parent} (for {what} {path}); pass another {flag}")
    return path


@contextmanager
def staged_output(path: Path) -> Iterator[Path]:
    """Yield a staging folder; on success move its files into ``path``, else discard them."""
    target = check_output_dir(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    try:
        yield stage
        target.mkdir(parents=True, exist_ok=True)
        for item in sorted(stage.rglob("*")):
            dest = target / item.relative_to(stage)
            if item.is_dir():
                dest.mkdir(exist_ok=True)
            else:
                os.replace(item, dest)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def write_atomically(path: Path, write: Callable[[Path], object]) -> Path:
    """Call ``write`` on a temporary file beside ``path`` (same suffix), then move it into
    place: ``path`` is either the old file or the whole new one, never half written."""
    target = path.expanduser()
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"cannot write {target}: folder {parent} does not exist")
    if target.is_dir():
        raise UsageError(f"cannot write {target}: it is a folder; pass a file name")
    # a hidden name of our own (not mkstemp: the file gets the usual permissions)
    tmp = parent / f".{target.stem}.{os.getpid()}.partial{target.suffix}"
    try:
        write(Path(tmp))
        os.replace(tmp, target)
    except OSError as exc:
        raise UsageError(f"cannot write {target}: {exc.strerror or exc}") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return target
