"""The SHA-256 digests of a run's input files, computed in a background thread while the run reads and computes.

A report names each input by its digest (traceability). Hashing is a pass over every byte of the file, also of
the channels a run does not read: on an 80 MB universal file of 200 channels of which a run reads 12, it took as
long as reading those 12 (0.09 s of 0.2 s). :mod:`hashlib` lets other threads run while it hashes a block, so
on a machine with a second core the digests cost nothing of the run's time; on one core, what they cost before.
"""

from __future__ import annotations

import hashlib
import os
import stat
import threading
from collections.abc import Sequence

BLOCK = 1 << 20
"""Bytes hashed at a time (1 MiB): between blocks the thread sees a cancelled run."""


def _regular(path: str | os.PathLike[str]) -> bool:
    """A regular file (not ``-``, a pipe, ``/dev/stdin`` or a device: those can be read only once)."""
    if os.fspath(path) == "-":
        return False
    try:
        return stat.S_ISREG(os.stat(path).st_mode)
    except (OSError, ValueError):
        return False


class Digests:
    """SHA-256 hex digests of regular files, started at once in one background thread.

    Only regular files are hashed here: a stream (``-``, ``/dev/stdin``, a pipe) is read once, by the reader,
    and :meth:`get` hashes the bytes it read. Use as a context manager: leaving the block stops the thread (a run that
    fails does not wait for the digests of files it will not report).

    Examples
    --------
    >>> with Digests(["conn.uff", "free.uff"]) as d:      # doctest: +SKIP
    ...     data = read("conn.uff")
    ...     d.get("conn.uff")
    """

    def __init__(self, paths: Sequence[str | os.PathLike[str]]) -> None:
        self._paths = [os.fspath(p) for p in dict.fromkeys(paths) if _regular(p)]
        self._done: dict[str, str | None] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="frfid-digests", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        for path in self._paths:
            h = hashlib.sha256()
            try:
                with open(path, "rb") as fh:
                    for block in iter(lambda fh=fh: fh.read(BLOCK), b""):
                        if self._stop.is_set():
                            return
                        h.update(block)
            except OSError:  # the reader reports the file; its digest is then asked for again, in the caller
                self._done[path] = None
                continue
            self._done[path] = h.hexdigest()

    def get(self, path: str | os.PathLike[str]) -> str:
        """The digest of ``path`` (waits for the thread; a stream or an unreadable file is hashed here)."""
        from frfid.report import sha256

        key = os.fspath(path)
        if key in self._paths:
            self._thread.join()
            digest = self._done.get(key)
            if digest is not None:
                return digest
        return sha256(path)

    def close(self) -> None:
        """Stop hashing (what is not finished is not needed)."""
        self._stop.set()

    def __enter__(self) -> Digests:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
