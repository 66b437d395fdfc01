"""A process that ends with another: a swarm's children die with their launcher.

``swarmband swarm`` starts its agents from a multiprocessing fork server, so an agent's parent
is the fork server, not the launcher, and Linux's ``PR_SET_PDEATHSIG`` (a signal when the
*parent* dies) does not see the launcher go. Each child therefore watches the launcher itself:
:func:`die_with` opens a pidfd on the launcher's pid (``os.pidfd_open``, Linux 5.3+), which
becomes readable the moment that process ends, however it ends (SIGKILL included), and a daemon
thread blocked on it SIGKILLs its own process at once. Once every agent is gone, the fork
server and multiprocessing's resource tracker end by themselves: their only other clients were
the agents, and the end of the last client closes their pipes.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import select
import signal
import threading
import time

#: Seconds between two looks at the watched process where there is no pidfd (not Linux).
POLL = 0.1


def _die() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def _exists(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - someone else's process holds the pid now
        return False
    return True


def _watch(pid: int, fd: int | None) -> None:
    if fd is not None:
        select.select([fd], [], [])  # readable once the process has ended
    else:
        while _exists(pid):
            time.sleep(POLL)
    _die()


def die_with(pid: int) -> None:
    """SIGKILL this process as soon as process ``pid`` ends (at once if it has ended).

    Also asks Linux to SIGKILL it when its parent dies (``PR_SET_PDEATHSIG``), so that it dies
    with whichever of the two goes first.
    """
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    fd: int | None = None
    try:
        fd = os.pidfd_open(pid)
    except ProcessLookupError:
        _die()
    except (AttributeError, OSError):  # no pidfd on this system: look every POLL seconds
        fd = None
    threading.Thread(target=_watch, args=(pid, fd), name="lifeline", daemon=True).start()


__all__ = ["die_with"]
