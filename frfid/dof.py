"""Degrees of freedom: a node number and a direction, named like ``101Z+`` or ``7RX+``.

Parsing accepts ``101Z+``, ``101Z``, ``101+Z``, ``101-RX``, ``101RX-``, ``101:Z+`` and ``101.3`` style UFF
codes (1 X, 2 Y, 3 Z, 4 RX, 5 RY, 6 RZ, negative for the negative axis, 0 scalar). Data held by frfid always uses
positive directions; a measured negative direction is folded in by the readers (see :func:`DOF.positive`).
"""

from __future__ import annotations

import re
from typing import NamedTuple

DIRECTIONS: tuple[str, ...] = ("", "X", "Y", "Z", "RX", "RY", "RZ")
"""Direction names by UFF code magnitude (0 is a scalar DOF)."""

_NAME = re.compile(
    r"^\s*(?P<node>\d+)\s*[:.]?\s*(?:(?P<pre>[+-])\s*)?(?P<dir>RX|RY|RZ|X|Y|Z|S)?\s*(?P<post>[+-])?\s*$",
    re.IGNORECASE,
)


class DOF(NamedTuple):
    """A degree of freedom.

    Attributes
    ----------
    node
        Node (point) number.
    direction
        ``"X"``, ``"Y"``, ``"Z"``, ``"RX"``, ``"RY"``, ``"RZ"``, or ``""`` for a scalar DOF.
    sign
        +1 or -1: the measurement axis points along the positive or negative direction.
    """

    node: int
    direction: str
    sign: int = 1

    @property
    def name(self) -> str:
        """The engineer's name, e.g. ``101Z+`` (``101S`` for a scalar DOF)."""
        if not self.direction:
            return f"{self.node}S"
        return f"{self.node}{self.direction}{'+' if self.sign > 0 else '-'}"

    @property
    def kind(self) -> str:
        """``"translation"`` (X, Y, Z), ``"rotation"`` (RX, RY, RZ) or ``"scalar"``: the key into
        :data:`frfid.units.DOF_RESPONSE_KIND` / :data:`~frfid.units.DOF_EXCITATION_KIND` (length or angle
        response, force or moment excitation)."""
        if not self.direction:
            return "scalar"
        return "rotation" if self.direction.startswith("R") else "translation"

    @property
    def code(self) -> int:
        """The UFF direction code (signed)."""
        return self.sign * DIRECTIONS.index(self.direction)

    def positive(self) -> DOF:
        """The same DOF along the positive direction."""
        return DOF(self.node, self.direction, 1)

    def __str__(self) -> str:
        return self.name

    @classmethod
    def from_uff(cls, node: int, code: int) -> DOF:
        """Build from a UFF node number and signed direction code (-6 … 6)."""
        code = int(code)
        if not -6 <= code <= 6:
            raise ValueError(f"direction code {code} is not in -6..6")
        return cls(int(node), DIRECTIONS[abs(code)], -1 if code < 0 else 1)


def parse_dof(text: str | DOF) -> DOF:
    """Parse a DOF name such as ``101Z+``, ``101Z``, ``101+Z``, ``101RX-`` or ``101.-3``.

    Raises
    ------
    ValueError
        If the text is not a DOF name.
    """
    if isinstance(text, DOF):
        return text
    s = str(text).strip()
    m = re.fullmatch(r"\s*(\d+)\s*[.:]\s*([+-]?\d)\s*", s)
    if m:
        return DOF.from_uff(int(m.group(1)), int(m.group(2)))
    m = _NAME.match(s)
    if not m or (m.group("pre") and m.group("post")):
        raise ValueError(f"{text!r} is not a DOF name (expected e.g. 101Z+, 101Z, 101+Z or 7RX-)")
    direction = (m.group("dir") or "").upper()
    if direction == "S":
        direction = ""
    sign_char = m.group("pre") or m.group("post") or "+"
    return DOF(int(m.group("node")), direction, -1 if sign_char == "-" else 1)


def dof_names(dofs: tuple[DOF, ...] | list[DOF]) -> list[str]:
    """Names of a sequence of DOFs."""
    return [d.name for d in dofs]
