"""Child processes that must not outlive the service that started them.

Both the bundled SITL (``gcs.simflight``) and the real firmware SITLs (``gcs.firmware``)
run as children; a parent killed from outside (SIGKILL, a crashed test run) must not leave
an autopilot flying on its own, holding its ports for the next run.
"""

from __future__ import annotations

import ctypes
import signal

__all__ = ["die_with_parent"]


def die_with_parent() -> None:
    """In the child, before exec: SIGTERM when the parent dies (Linux ``PR_SET_PDEATHSIG``),
    so a ``helipad fly`` killed from outside leaves no SITL behind. The signal follows the
    thread that forked, so start children from a thread that lives as long as they do."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGTERM, 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass  # not Linux: the parent's own cleanup still stops it
