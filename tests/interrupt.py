"""A command in a fresh interpreter, interrupted as a terminal's Ctrl-C would interrupt it."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Callable

import psutil


def interrupt_when(
    cmd: list[str], ready: Callable[[], bool], env: dict[str, str], timeout: float = 180.0,
    sig: int = signal.SIGINT,
) -> tuple[int, str, set[int]]:
    """Start ``cmd`` in a session of its own, wait (at most ``timeout`` seconds) until
    ``ready()``, then send ``sig`` to its whole process group (SIGINT: as Ctrl-C at a
    terminal does).

    Returns:
        (its exit code, its stderr, the processes seen under it while it ran).
    """
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, start_new_session=True)  # fmt: skip
    seen: set[int] = set()
    try:
        deadline = time.monotonic() + timeout
        while not ready():
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "not ready in time"
            try:
                seen |= {c.pid for c in psutil.Process(proc.pid).children(recursive=True)}
            except psutil.Error:
                pass
            time.sleep(0.05)
        os.killpg(proc.pid, sig)
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
    return proc.returncode, stderr, seen
