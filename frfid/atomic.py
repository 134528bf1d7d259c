"""Atomic file output: write to a temporary file beside the target, then rename over it.

A run that fails part-way leaves no partial file and never clobbers an existing one.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path``, on error it is removed."""
    target = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent or ".")
    os.close(fd)
    tmp_path = Path(tmp)
    os.chmod(tmp_path, 0o666 & ~_umask())  # mkstemp makes 0600; give the file the mode open() would
    try:
        yield tmp_path
        os.replace(tmp_path, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


def write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8, ``\\n`` newlines) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8", newline="\n")


def write_with(path: str | os.PathLike[str], writer: Callable[[Path], None]) -> None:
    """Call ``writer(tmp_path)`` and move the result to ``path`` atomically."""
    with atomic_path(path) as tmp:
        writer(tmp)


def write_all(writers: Sequence[tuple[str | os.PathLike[str], Callable[[Path], None]]]) -> None:
    """Write several files as one step: every ``writer(tmp_path)`` runs first, then all are moved into place.

    If any writer fails, every temporary file is removed and no target is touched; an :class:`OSError` (disk
    full, permission) becomes an :class:`~frfid.errors.InputError` naming the target.
    """
    from frfid.errors import InputError

    staged: list[tuple[Path, Path]] = []
    try:
        for path, writer in writers:
            target = Path(path)
            try:
                fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent or ".")
            except OSError as exc:
                raise InputError(f"cannot write: {exc.strerror or exc}", path) from None
            os.close(fd)
            tmp_path = Path(tmp)
            staged.append((tmp_path, target))
            os.chmod(tmp_path, 0o666 & ~_umask())
            try:
                writer(tmp_path)
            except OSError as exc:
                raise InputError(f"cannot write: {exc.strerror or exc}", path) from None
        for tmp_path, target in staged:
            os.replace(tmp_path, target)
    except BaseException:
        for tmp_path, _ in staged:
            with contextlib.suppress(FileNotFoundError):
                tmp_path.unlink()
        raise
