"""Every output of every command goes through here: targets checked before any work, then one commit point.

Rules (``docs/bad-input.md``, "Outputs, signals, pipes"):

- A target is checked before any work is done (:func:`check_targets`): not empty, not a folder, not an input
  of the same run, not named twice, ``-`` (stdout) at most once, its folder exists and takes a new file.
- An existing regular file is replaced only if it is empty or holds what frfid writes in that place (a JSON
  report, a CSV table, JUnit XML, a plot, an FRF file for ``convert``); anything else (a README, a script, a
  key file) is refused, saying what it holds, unless the user gives ``--force``.
- Output is written to a temporary file first; only when every output of the run is complete are they moved
  into place (:func:`write_all`), so a failing or interrupted run leaves no partial file and no temporary
  file, and never clobbers an existing one.
- ``-`` is stdout; a device node, FIFO or socket (``-o /dev/null``, ``-o /dev/stdout``, a named pipe) is
  written *into*, never renamed over (renaming over ``/dev/null`` as root would destroy the device).
- A path that names one of this process's file descriptors — ``/dev/stdout``, ``/dev/fd/N``,
  ``/proc/self/fd/N``, or a symlink to one — is written into that descriptor, whatever it is open on (a
  regular file when stdout is redirected to one): renaming over it would replace the link (as root, the real
  ``/dev/stdout``) and leave the redirect target empty (:func:`descriptor`).
- A name ending in ``/`` (or ``/.``) names a folder, never a file, and is refused: ``x.uff/`` must not be
  written as ``x.uff`` past the checks a file name gets.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import stat
import sys
import tempfile
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from frfid.errors import InputError
from frfid.filekind import HEAD_BYTES, describe, frf_format

STDOUT = "-"
KINDS = ("json", "csv", "xml", "plot", "frf", "html", "bdf")
"""What an output holds, so that an existing target can be recognised as a previous output of the same kind."""


@dataclass(frozen=True)
class Target:
    """An output target: ``path`` (``"-"`` for stdout), what it will hold (one of :data:`KINDS`) and the option
    that named it (for messages)."""

    path: str
    kind: str
    option: str


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def is_special(path: str | os.PathLike[str]) -> bool:
    """True for an existing device node, FIFO or socket, or a path naming an open file descriptor (written into,
    never replaced)."""
    if descriptor(path) is not None:
        return True
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    return not (stat.S_ISREG(mode) or stat.S_ISDIR(mode))


_FD_LINK = re.compile(r"/proc/(\d+)(?:/task/\d+)?/fd/(\d+)")
MAX_HOPS = 40
"""Symlinks followed by :func:`descriptor` (Linux's own limit for one path)."""


def descriptor(path: str | os.PathLike[str]) -> tuple[int, int] | None:
    """``(pid, fd)`` when ``path`` names a file descriptor through ``/proc/PID/fd/N`` (also as ``/proc/self``,
    ``/dev/fd/N``, ``/dev/stdout``, or a chain of symlinks to one), else None.

    Notes
    -----
    The chain is followed one link at a time, each step's folder resolved: :func:`os.path.realpath` would go
    through the descriptor link to the file it is open on and hide that the path is a descriptor.
    """
    if os.fspath(path) == STDOUT:
        return None
    hop = os.path.abspath(os.fspath(path))
    for _ in range(MAX_HOPS):
        folder, name = os.path.split(hop)
        match = _FD_LINK.fullmatch(os.path.join(os.path.realpath(folder), name))
        if match:
            return int(match.group(1)), int(match.group(2))
        try:
            link = os.readlink(hop)
        except OSError:  # not a symlink (or not there)
            return None
        hop = os.path.normpath(os.path.join(os.path.realpath(folder), link))
    return None


def _own_descriptor(path: str | os.PathLike[str]) -> int | None:
    """The descriptor of this process that ``path`` names, if it names one."""
    fd = descriptor(path)
    return fd[1] if fd is not None and fd[0] == os.getpid() else None


def _folder_name(path: str) -> bool:
    """True when ``path`` ends in a separator or in ``.``/``..``: it can only name a folder."""
    seps = (os.sep, os.altsep) if os.altsep else (os.sep,)
    return path.endswith(seps) or os.path.basename(path) in (".", "..")


# ---------------------------------------------------------------------------------------------------- checks
def check_targets(targets: Sequence[Target], inputs: Sequence[str | os.PathLike[str]] = (), *,
                  force: bool = False) -> None:
    """Refuse targets that could not or must not be written, before any work is done.

    Raises
    ------
    InputError
        Naming the target and why (nothing is written).
    """
    seen: dict[str, str] = {}
    stdout_by: str | None = None
    ids: dict[tuple[int, int], str | os.PathLike[str]] | None = None  # the inputs' (device, inode), once
    for t in targets:
        path = t.path
        if path == "":
            raise InputError(f"{t.option} was given an empty file name (use {t.option} PATH, or '-' for stdout)")
        if path == STDOUT:
            if stdout_by:
                raise InputError(f"'-' (stdout) is given to both {stdout_by} and {t.option}: at most one output "
                                 "can go to stdout")
            stdout_by = t.option
            continue
        if _folder_name(path):
            raise InputError("ends with a path separator (or /. or /..), so it names a folder: give a file name for "
                             "the output", path)
        fd = _own_descriptor(path)
        if fd == 1:
            if stdout_by:
                raise InputError(f"names stdout, which {stdout_by} is given too: at most one output can go to "
                                 "stdout", path)
            stdout_by = t.option
        real = os.path.realpath(path)
        if real in seen:
            raise InputError(f"given as two outputs (also as {seen[real]})", path)
        seen[real] = path
        if os.path.isdir(path):
            raise InputError("is a folder: give a file name for the output", path)
        same = _identity(path)
        if same is not None:
            ids = _identities(inputs) if ids is None else ids
            if same in ids:
                raise InputError(f"is an input file ({os.fspath(ids[same])}) of this run: refusing to overwrite "
                                 "it with output", path)
        if is_special(path):
            continue  # written into in place (a device or a pipe): no rename, no probe of /dev
        parent = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(parent):
            raise InputError("output folder does not exist", path)
        if os.path.lexists(path) and not force:
            what = foreign(path, t.kind)
            if what:
                raise InputError(f"exists and {what}, not a previous frfid output: refusing to replace it "
                                 "(choose another name, or give --force to replace it)", path)
        try:
            fd, probe = tempfile.mkstemp(prefix=".frfid-probe.", dir=parent)
        except OSError as exc:
            raise InputError(f"cannot write to the output folder: {exc.strerror}", path) from None
        os.close(fd)
        os.unlink(probe)


def _identity(path: str | os.PathLike[str]) -> tuple[int, int] | None:
    """``(device, inode)`` of an existing file (through symlinks), else None."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    return st.st_dev, st.st_ino


def _identities(inputs: Sequence[str | os.PathLike[str]]) -> dict[tuple[int, int], str | os.PathLike[str]]:
    """The inputs by ``(device, inode)`` (one stat each, however many targets; a check file lists thousands)."""
    out: dict[tuple[int, int], str | os.PathLike[str]] = {}
    for inp in inputs:
        key = _identity(inp)
        if key is not None:
            out.setdefault(key, inp)
    return out


def foreign(path: str | os.PathLike[str], kind: str) -> str | None:
    """None if the existing file at ``path`` may be replaced by an output of ``kind`` (it is empty or holds
    that kind of output); otherwise what it holds, for the message."""
    try:
        size = os.path.getsize(path)
        with open(path, "rb") as fh:
            head = fh.read(4096)
    except OSError as exc:
        return f"cannot be read ({exc.strerror})"
    if size == 0:
        return None
    looks = {
        "json": head.lstrip().startswith(b"{") and (b'"schema": "frfid.' in head or b'"schema":"frfid.' in head),
        "csv": _csv_header(head),
        "xml": head.lstrip().startswith(b"<?xml") and b"<testsuites" in head,
        "plot": head.startswith((b"\x89PNG", b"%PDF")) or (head.lstrip().startswith((b"<?xml", b"<svg"))
                                                         and b"<svg" in head),
        "frf": frf_format(head[:HEAD_BYTES]) is not None,
        "html": (head.lstrip().lower().startswith(b"<!doctype html")
                 and b'<meta name="generator" content="frfid">' in head),
        "bdf": head.startswith(b"$ frfid export: Nastran bulk data"),  # frfid.export.nastran's first line
    }
    if looks.get(kind, False):
        return None
    return f"holds {describe(head, size)}"


def _csv_header(head: bytes) -> bool:
    """A first line of comma-separated column names (``frequency [Hz],connection,...``: each starts with a letter)."""
    import re

    first = head.split(b"\n", 1)[0].rstrip(b"\r")
    return bool(re.fullmatch(rb'[A-Za-z_][^,"\n]*(,[A-Za-z_][^,"\n]*)+', first))




# ---------------------------------------------------------------------------------------------------- writing
def _stage(target: Path) -> Path:
    """A new temporary file for ``target``: beside it (so the final rename is atomic), or in the temporary
    folder when the target is stdout or a special file (its folder, e.g. /dev, need not be writable)."""
    special = str(target) == STDOUT or is_special(target)
    folder = tempfile.gettempdir() if special else (target.parent or Path("."))
    name = "stdout" if str(target) == STDOUT else target.name
    fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=folder)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the file the mode open() would
    return Path(tmp)


def _commit(tmp: Path, target: Path) -> None:
    """Move a complete temporary file into place: copy into stdout, a descriptor or a special file, rename
    otherwise."""
    fd = 1 if str(target) == STDOUT else _own_descriptor(target)
    if fd in (1, 2):
        stream = sys.stdout if fd == 1 else sys.stderr
        stream.flush()
        with tmp.open("rb") as src:
            shutil.copyfileobj(src, stream.buffer)
        stream.buffer.flush()
        tmp.unlink()
    elif fd is not None:
        with tmp.open("rb") as src, open(os.dup(fd), "wb", closefd=True) as dst:
            shutil.copyfileobj(src, dst)
        tmp.unlink()
    elif is_special(target):
        with tmp.open("rb") as src, target.open("wb") as dst:
            shutil.copyfileobj(src, dst)
        tmp.unlink()
    else:
        os.replace(tmp, target)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path for ``path``; on success it replaces ``path``, on error it is removed."""
    target = Path(path)
    tmp = _stage(target)
    try:
        yield tmp
        _commit(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


def text_writer(text: str) -> Callable[[Path], None]:
    """A writer for :func:`write_all` that puts ``text`` into the staged file (UTF-8, ``\\n`` line ends)."""
    return lambda tmp: tmp.write_text(text, encoding="utf-8", newline="\n")


def write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8, ``\\n`` newlines) to ``path`` atomically."""
    write_all([(path, text_writer(text))])


def write_with(path: str | os.PathLike[str], writer: Callable[[Path], None]) -> None:
    """Call ``writer(tmp_path)`` and move the result to ``path`` atomically."""
    write_all([(path, writer)])


def cannot_write(exc: OSError, path: str | os.PathLike[str]) -> InputError:
    """The error for an output that could not be written (disk full, permission, a closed pipe), naming it."""
    return InputError(f"cannot write: {exc.strerror or exc}", path)


def write_all(writers: Sequence[tuple[str | os.PathLike[str], Callable[[Path], None]]]) -> None:
    """Write several files as one step: every ``writer(tmp_path)`` runs first, then all are moved into place.

    If any writer fails or the run is interrupted (Ctrl-C, SIGTERM: see :mod:`frfid.signals`), every temporary
    file is removed and no target is touched; an :class:`OSError` (disk full, permission) becomes an
    :class:`~frfid.errors.InputError` naming the target.
    """
    staged: list[tuple[Path, Path]] = []
    try:
        for path, writer in writers:
            target = Path(path)
            try:
                tmp_path = _stage(target)
            except OSError as exc:
                raise cannot_write(exc, path) from None
            staged.append((tmp_path, target))
            try:
                writer(tmp_path)
            except OSError as exc:
                raise cannot_write(exc, path) from None
        # stdout and special files first: writing into them can fail half-way (a full device, a closed pipe),
        # a rename cannot; so a failure there leaves the regular targets untouched
        staged.sort(key=lambda st: not (str(st[1]) == STDOUT or is_special(st[1])))
        for tmp_path, target in staged:
            try:
                _commit(tmp_path, target)
            except BrokenPipeError:
                raise
            except OSError as exc:
                raise cannot_write(exc, target) from None
    except BaseException:
        for tmp_path, _ in staged:
            with contextlib.suppress(FileNotFoundError):
                tmp_path.unlink()
        raise
