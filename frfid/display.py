"""Text from files (labels, DOF names, file names) made safe to show: no raw control character or escape
sequence reaches a terminal, and a file name that is not valid UTF-8 can still be printed and written.
"""

from __future__ import annotations

import os
import re

_UNSAFE = re.compile("[\x00-\x1f\x7f-\x9f\u2028\u2029\u202a-\u202e\u2066-\u2069\udc80-\udcff]")
"""C0 and C1 control characters (ESC starts every terminal escape sequence), DEL, line/paragraph separators,
bidirectional overrides (which reorder what a terminal shows), and the lone surrogates by which Python holds the
bytes of a file name that are not UTF-8."""


def _escape(m: re.Match[str]) -> str:
    c = m.group()
    code = ord(c)
    if 0xDC80 <= code <= 0xDCFF:  # a raw byte of a non-UTF-8 file name
        return f"\\x{code - 0xDC00:02x}"
    if c == "\t":
        return "\\t"
    if c == "\n":
        return "\\n"
    if c == "\r":
        return "\\r"
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"


def printable(text: object) -> str:
    """``text`` with every unsafe character written as a Python-style escape (``\\x1b``, ``\\n``, ``\\u202e``).

    Ordinary text, including non-ASCII letters (``Öffnung``, ``µm``), is unchanged.
    """
    return _UNSAFE.sub(_escape, str(text))


def path_text(path: str | os.PathLike[str]) -> str:
    """A file name as text that encodes as UTF-8: bytes that are not UTF-8 become ``\\xNN`` (only those)."""
    text = os.fspath(path)
    if isinstance(text, bytes):
        text = os.fsdecode(text)
    return re.sub("[\udc80-\udcff]", lambda m: f"\\x{ord(m.group()) - 0xDC00:02x}", text)


def utf8_safe(json_text: str) -> str:
    """JSON text with the raw bytes of non-UTF-8 file names (held as lone surrogates) written as the four
    characters ``\\xNN`` inside their string, so that the text encodes as UTF-8."""
    return re.sub("[\udc80-\udcff]", lambda m: f"\\\\x{ord(m.group()) - 0xDC00:02x}", json_text)
