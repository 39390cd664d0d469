"""SIGTERM and SIGHUP stop the ``ppp-pin`` command the way Ctrl-C does, and leave nothing behind.

:func:`handled` turns SIGINT into :class:`KeyboardInterrupt` (as Python does) and SIGTERM and
SIGHUP into :class:`Terminated`, a BaseException as well, so the same ``finally`` blocks run: a
save in progress removes its staging folder (:mod:`ppp_pin._files`) and a report terminates
its worker processes; a second signal is ignored while they run (SIGKILL still ends it). The
command then exits with 128 + the signal's number (130 for SIGINT, 143 for SIGTERM, 129 for
SIGHUP), the shell's convention.

Worker processes (:func:`init_worker`) ignore SIGINT (a Ctrl-C at the terminal reaches the
whole process group; the parent decides), die at once on SIGTERM (the default action: a
Python handler would run only in the main thread, which may be blocked writing its result to
a parent that no longer reads, while the signal went to a library's thread), and ask Linux to
send them SIGTERM when their parent dies, even by SIGKILL, so that no worker outlives the
command. A terminated worker's staging folder, and a publication it left half done, are
removed and rolled back by the parent (:func:`ppp_pin._files.remove_stale`) or, if the parent
died too, by the next writer into the folder.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
from collections.abc import Iterator
from types import FrameType

__all__ = ["Terminated", "exit_status", "handled", "init_worker", "interrupt_blocked"]

_HANDLED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


class Terminated(BaseException):
    """SIGTERM or SIGHUP arrived; ``signum`` says which."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum

    def __str__(self) -> str:
        return signal.Signals(self.signum).name


def exit_status(signum: int) -> int:
    """The shell's exit status of a command stopped by signal ``signum``: 128 + signum."""
    return 128 + int(signum)


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    for other in _HANDLED:  # a second signal must not interrupt the clean-up of the first
        signal.signal(other, signal.SIG_IGN)
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Terminated(signum)


@contextlib.contextmanager
def handled() -> Iterator[None]:
    """Within the block, SIGTERM and SIGHUP raise :class:`Terminated` and SIGINT
    :class:`KeyboardInterrupt`; any further signal is then ignored, so that the clean-up of
    the first runs whole (main thread only; elsewhere the block changes nothing). The previous
    handlers are restored on exit."""
    try:
        previous = {signum: signal.signal(signum, _raise_terminated) for signum in _HANDLED}
    except ValueError:  # not the main thread: signals are the main thread's business
        yield
        return
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


@contextlib.contextmanager
def interrupt_blocked() -> Iterator[None]:
    """Block SIGINT in this thread while worker processes are started ("spawn": fork, then
    exec of a new interpreter): a worker inherits the blocked mask, so a Ctrl-C at the terminal
    (which reaches the whole process group) during its start-up, before :func:`init_worker`
    ignores SIGINT, is no KeyboardInterrupt traceback in the worker. A Ctrl-C meanwhile is
    delivered here on exit."""
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def init_worker(parent: int) -> None:
    """Set up a worker process of ``parent`` (a ``multiprocessing`` initializer)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # the parent's handler came with the fork
    signal.signal(signal.SIGHUP, signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    if os.getppid() != parent:  # the parent died before the request above was made
        os.kill(os.getpid(), signal.SIGTERM)
