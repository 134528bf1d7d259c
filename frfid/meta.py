"""Test metadata: the user's ``--meta key=value`` pairs and what the input files say, for every output.

A report carries the user's metadata in its ``meta`` section (key → text, in the order given) and each input
file's own (UFF header and ID lines, HDF5 root attributes) in ``inputs.connected.meta`` / ``inputs.free[].meta``.
:func:`trace_items` flattens both, with the frfid version and the input hashes, into the one list of
``(name, value)`` pairs the summary CSV, JUnit properties and the HTML header show.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from typing import Any

KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")
"""A metadata key: a letter or underscore, then letters, digits, ``_``, ``.``, ``-`` (a CSV column, an XML
attribute value and a TOML bare key alike)."""

MAX_KEY, MAX_VALUE = 64, 500
"""Longest key and value accepted, characters."""


def parse_meta(texts: Iterable[str]) -> tuple[tuple[str, str], ...]:
    """``KEY=VALUE`` texts to ``(key, value)`` pairs; a key given again takes the later value, in place.

    Raises
    ------
    ValueError
        Saying which text is wrong and why (no ``=``, an empty or malformed key, a value too long or with a
        line break).
    """
    out: dict[str, str] = {}
    for text in texts:
        key, sep, value = text.partition("=")
        key = key.strip()
        if not sep:
            raise ValueError(f"--meta {text!r}: expected KEY=VALUE (e.g. serial=SN-0042)")
        check_pair(key, value, f"--meta {text!r}")
        out[key] = value.strip()
    return tuple(out.items())


def check_pair(key: str, value: str, where: str) -> None:
    """Raise ValueError (naming ``where``) for a key or value :func:`parse_meta` would refuse."""
    if not KEY.match(key) or len(key) > MAX_KEY:
        raise ValueError(f"{where}: the key must start with a letter or '_' and hold only letters, digits, "
                         f"'_', '.' and '-' (at most {MAX_KEY} characters)")
    if len(value) > MAX_VALUE or "\n" in value or "\r" in value:
        raise ValueError(f"{where}: the value must be one line of at most {MAX_VALUE} characters")


def merged(base: Iterable[tuple[str, str]], more: Iterable[tuple[str, str]]) -> tuple[tuple[str, str], ...]:
    """``base`` with ``more`` on top (a key in both takes ``more``'s value): a manifest line's or a check file
    dataset's metadata over the command line's or ``[defaults]``'."""
    out = dict(base)
    out.update(more)
    return tuple(out.items())


def trace_items(report: Mapping[str, Any]) -> list[tuple[str, str]]:
    """Everything that traces a report to its test, as ``(name, value)`` text pairs in a fixed order.

    ``meta.KEY`` (the user's), ``frfid.version``, ``input.connected.sha256``, ``input.free1.sha256`` …, then
    ``file.connected.KEY`` / ``file.free1.KEY`` for what each file says (``uff.description``, ``h5.serial``…).
    """
    items = [(f"meta.{k}", str(v)) for k, v in (report.get("meta") or {}).items()]
    items.append(("frfid.version", str(report.get("frfid_version", ""))))
    inputs = report.get("inputs") or {}
    files = [("connected", inputs.get("connected") or {})]
    files += [(f"free{i + 1}", d or {}) for i, d in enumerate(inputs.get("free") or [])]
    for name, d in files:
        if d.get("sha256"):
            items.append((f"input.{name}.sha256", str(d["sha256"])))
    for name, d in files:
        items += [(f"file.{name}.{k}", str(v)) for k, v in (d.get("meta") or {}).items()]
    return items
