"""Signals and pipes: the exit-code conventions of a Unix tool, and worker processes that die with their parent.

- SIGINT (Ctrl-C) ends a run with exit code 130, SIGTERM with 143 and SIGHUP with 129 (128 + the signal number,
  what a shell reports for a process the signal killed). The signal becomes a Python exception, so every
  ``finally`` and ``except BaseException`` runs first: temporary output files are removed
  (:mod:`frfid.atomic`) and worker processes are stopped.
- A closed stdout (``frfid batch … | head -1``) ends the run quietly with exit code 141 (128 + SIGPIPE).
- Worker processes (``--jobs``) ignore SIGINT (the parent handles Ctrl-C and stops them), keep the default
  SIGTERM, and ask the kernel to kill them when the parent dies, however it dies (Linux ``PR_SET_PDEATHSIG``),
  so no orphan keeps a pipe open.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from typing import Any

EXIT_SIGPIPE = 128 + 13
"""Exit code when stdout was closed by the reader (``| head``)."""


class Terminated(BaseException):
    """Raised in the main process by SIGTERM or SIGHUP (a :class:`BaseException`: no ``except Exception``
    swallows it)."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        super().__init__(signal.Signals(signum).name)

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


received: list[int] = []
"""Signals this process received, in order. A signal's exception can be swallowed where Python cannot raise it
(it arrives inside a finaliser or a callback, and Python prints "Exception ignored" and goes on); the CLI looks
here when a command ends, so a run that was interrupted never ends with exit code 0."""


def _raise_terminated(signum: int, frame: Any) -> None:
    received.append(signum)
    raise Terminated(signum)


def _raise_interrupt(signum: int, frame: Any) -> None:
    received.append(signum)
    raise KeyboardInterrupt


def exit_code(signum: int) -> int:
    """The Unix exit code of a run ended by signal ``signum`` (128 + its number)."""
    return 128 + signum


def install() -> None:
    """Turn SIGTERM and SIGHUP into :class:`Terminated` in this (main) process. SIGINT already raises
    KeyboardInterrupt."""
    with contextlib.suppress(ValueError):  # not in the main thread (a host application): leave its handlers
        for sig in (signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, _raise_terminated)
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # not when started with SIGINT ignored
            signal.signal(signal.SIGINT, _raise_interrupt)


def quiet_stdout() -> None:
    """After a broken pipe: point stdout at /dev/null so that the interpreter's final flush cannot fail."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        fd = os.open(os.devnull, os.O_WRONLY)
        os.dup2(fd, sys.stdout.fileno())
        os.close(fd)


_PR_SET_PDEATHSIG = 1


def worker_init() -> None:
    """Initialiser of worker processes: default SIGTERM, SIGINT ignored, killed when the parent dies."""
    parent = os.getppid()
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent:  # the parent died before the request was in place
        os._exit(1)


def stop_workers(pool: Any) -> None:
    """Kill a ProcessPoolExecutor's worker processes now (a run that is ending must not wait for them).

    The pool's manager thread then finds its workers gone and may trip over futures that ``map`` has already
    cancelled (``InvalidStateError``, Python 3.11): its exceptions are not shown, the run is ending anyway.
    """
    import threading

    previous = threading.excepthook

    def hook(args: Any) -> None:
        if type(args.thread).__name__ != "_ExecutorManagerThread":
            previous(args)

    threading.excepthook = hook
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        with contextlib.suppress(Exception):
            proc.kill()
    with contextlib.suppress(Exception):
        pool.shutdown(wait=False, cancel_futures=True)
