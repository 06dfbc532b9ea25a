"""Ctrl-C while NGSolve runs an external program (the C++ compiler of the energy).

NGSolve compiles a coefficient function with ``system("ngscxx ...")``, and ``system``
ignores SIGINT in the calling process while the command runs: Ctrl-C on a terminal (SIGINT
to the whole process group) kills only the compiler, NGSolve reports "problem calling
compiler", and the interrupt itself is lost.  :func:`watch_interrupts` runs a small sentinel
process in the same process group while such a call runs; it receives the same SIGINT and
exits with :data:`_SENTINEL_STATUS`, from which the caller learns that the user pressed
Ctrl-C and raises :class:`KeyboardInterrupt` (exit 130, nothing written) instead of
carrying on.  A SIGINT sent to growshell's process alone while the compiler runs is
discarded by ``system`` and cannot be seen.
"""

from __future__ import annotations

import contextlib
import signal
import subprocess
from collections.abc import Iterator

__all__ = ["watch_interrupts", "InterruptWatch"]

#: Exit status of the sentinel when it received SIGINT.
_SENTINEL_STATUS = 42
_SENTINEL = f"trap 'exit {_SENTINEL_STATUS}' INT; echo ready; read _"  # ends when its stdin closes


class InterruptWatch:
    """Whether SIGINT reached the process group while the watch ran (:attr:`interrupted`)."""

    def __init__(self, process: subprocess.Popen | None):
        self._process = process
        self.interrupted = False

    def _stop(self) -> None:
        if self._process is None:
            return
        if self._process.stdin is not None and not self._process.stdin.closed:
            self._process.stdin.close()
        try:
            status = self._process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self._process.kill()
            status = self._process.wait()
        self.interrupted = status in (_SENTINEL_STATUS, -signal.SIGINT)


@contextlib.contextmanager
def watch_interrupts() -> Iterator[InterruptWatch]:
    """Watch for Ctrl-C during the ``with`` body; raise :class:`KeyboardInterrupt` after it
    when SIGINT reached the process group, whatever the body returned or raised.

    Without a POSIX shell the watch sees nothing (the body runs as it would).
    """
    try:
        process = subprocess.Popen(["sh", "-c", _SENTINEL], stdin=subprocess.PIPE,
                                   stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        process.stdout.readline()  # its trap is set
        process.stdout.close()
    except OSError:
        process = None
    watch = InterruptWatch(process)
    try:
        yield watch
    except Exception:
        watch._stop()
        if watch.interrupted:
            raise KeyboardInterrupt from None
        raise
    finally:
        watch._stop()
    if watch.interrupted:
        raise KeyboardInterrupt
