"""What a file holds, from its first bytes: the magic numbers frfid knows, in one place.

Two modules ask: the input side (:func:`frfid.io.sniff` names the format of a file to read, and words the error
when it is none) and the output commit point (:mod:`frfid.atomic` replaces an existing target only if it holds
what frfid writes there; for ``convert`` that is an FRF file, and a file of any other kind is described in the
refusal). Both sit above this module, which imports nothing of frfid, so neither imports the other.

Notes
-----
Only the first :data:`HEAD_BYTES` bytes decide the format: MATLAB's v5 header is 128 bytes (version and endian
indicator at bytes 124–127) and a v7.3 file's HDF5 superblock follows its 512-byte header. A universal file may
start with blank lines before its first ``-1``; a head that is blank throughout names no format.
"""

from __future__ import annotations

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
"""The 8 bytes that open an HDF5 superblock (at byte 0, or 512, 1024, … behind a user block)."""
MATLAB73_HEADER = b"MATLAB 7.3 MAT-file"
MATLAB5_HEADER = b"MATLAB 5.0 MAT-file"
HEAD_BYTES = 1024
"""Bytes of a file :func:`frf_format` needs (more are ignored)."""
FRF_FORMATS = ("hdf5", "matlab", "matlab5", "uff")
"""What :func:`frf_format` names: HDF5, MATLAB v7.3 (HDF5 behind a header), MATLAB v5 / v7, UFF 58 / 58b."""

_DESCRIPTIONS = ((b"\x89PNG", "a PNG image"), (b"%PDF", "a PDF document"), (b"\x89HDF", "an HDF5 file"),
                 (b"MATLAB", "a MATLAB file"), (b"PK\x03\x04", "a zip archive"), (b"\x7fELF", "a program"),
                 (b"#!", "a script"), (b"-----BEGIN", "a key or certificate"))


def frf_format(head: bytes) -> str | None:
    """The FRF file format the first bytes of a file show (one of :data:`FRF_FORMATS`), or None.

    Parameters
    ----------
    head
        The file's first bytes (at least :data:`HEAD_BYTES` when the file has them).

    Returns
    -------
    str or None
        ``"hdf5"``, ``"matlab"`` (v7.3), ``"matlab5"`` (v5 / v7) or ``"uff"`` (first non-blank characters
        ``-1``); None for an empty or blank head, a MATLAB file of another version (:func:`is_matlab`) and
        anything else.
    """
    if head.startswith(HDF5_SIGNATURE):
        return "hdf5"
    if head.startswith(MATLAB73_HEADER) or head[512:520] == HDF5_SIGNATURE:
        return "matlab"
    if head.startswith(MATLAB5_HEADER) or (is_matlab(head) and head[126:128] in (b"IM", b"MI")):
        return "matlab5"
    if starts_like_uff(head):
        return "uff"
    return None


def starts_like_uff(head: bytes) -> bool:
    """True when the first non-blank characters are ``-1`` (a universal file's opening delimiter line)."""
    return head.lstrip(b" \t\r\n").startswith(b"-1")


def is_matlab(head: bytes) -> bool:
    """True when the bytes open a MATLAB .mat file of any version (its text header starts ``MATLAB``)."""
    return head.startswith(b"MATLAB")


def describe(head: bytes, size: int) -> str:
    """A few words on what a file holds, from its first bytes and its size in bytes (for messages)."""
    what = next((name for magic, name in _DESCRIPTIONS if head.startswith(magic)), None)
    if what is None:
        try:
            head.decode("utf-8")
            what = "text"
        except UnicodeDecodeError as exc:
            what = "text" if exc.start > len(head) - 4 else "binary data"
        if what == "text" and head.lstrip().startswith(b"{"):
            what = "JSON that is not an frfid report"
    return f"{what} ({size} bytes)"
