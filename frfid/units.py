"""Units of FRF files and their conversion to SI (m, N, s; frequency in Hz).

Only units frfid recognises are converted; anything else is reported as unknown, never guessed.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

G0 = 9.80665
"""Standard gravity, m/s^2."""

LENGTH_TO_M: dict[str, float] = {
    "m": 1.0, "mm": 1e-3, "cm": 1e-2, "um": 1e-6, "µm": 1e-6, "μm": 1e-6, "micron": 1e-6,
    "in": 0.0254, "inch": 0.0254, "ft": 0.3048, "mil": 2.54e-5,
}
FORCE_TO_N: dict[str, float] = {
    "n": 1.0, "kn": 1e3, "mn": 1e-3, "lbf": 4.4482216152605, "lb": 4.4482216152605, "kgf": G0,
    "kip": 4448.2216152605, "ozf": 0.27801385095378125,
}


@dataclass(frozen=True)
class Units:
    """The units an FRF was stored in, and the factor that took it to SI.

    Attributes
    ----------
    response
        Response unit as named in the file (e.g. ``"in"``, ``"m/s^2"``, ``"g"``), or ``"unknown"``.
    force
        Force unit as named in the file (e.g. ``"lbf"``, ``"N"``), or ``"unknown"``.
    length
        Length unit implied by the response (``"in"`` for ``in/s^2``); ``None`` when the response unit has
        no length in it (``g``) or is unknown. Used to give results in file units.
    to_si
        Factor with which file values were multiplied to get SI values (m/N, m/s/N or m/s^2/N).
    known
        False when the response or force unit was not recognised (``to_si`` is then 1).
    """

    response: str = "m"
    force: str = "N"
    length: str | None = "m"
    to_si: float = 1.0
    known: bool = True

    @property
    def stiffness(self) -> str:
        """Name of the stiffness unit in file units, e.g. ``lbf/in`` (SI ``N/m`` if no length is known)."""
        if self.known and self.length and self.force != "unknown":
            return f"{self.force}/{self.length}"
        return "N/m"

    @property
    def damping(self) -> str:
        """Name of the viscous damping unit in file units, e.g. ``lbf s/in``."""
        if self.known and self.length and self.force != "unknown":
            return f"{self.force} s/{self.length}"
        return "N s/m"

    @property
    def stiffness_to_si(self) -> float:
        """Factor taking a stiffness in :attr:`stiffness` units to N/m."""
        if self.known and self.length and self.force != "unknown":
            return FORCE_TO_N[_key(self.force)] / LENGTH_TO_M[_key(self.length)]
        return 1.0

    def as_dict(self) -> dict[str, object]:
        return {"response": self.response, "force": self.force, "length": self.length,
                "to_si": self.to_si, "known": self.known}


SI_RECEPTANCE = Units("m", "N", "m", 1.0, True)


def _key(unit: str) -> str:
    return unit.strip().lower().replace(" ", "")


def length_factor(unit: str) -> float | None:
    """Metres per ``unit``, or None if unknown."""
    return LENGTH_TO_M.get(_key(unit))


def force_factor(unit: str) -> float | None:
    """Newtons per ``unit``, or None if unknown."""
    return FORCE_TO_N.get(_key(unit))


_RESPONSE = re.compile(r"^(?P<len>[a-zµμ]+)(?:/(?P<time>s|sec)(?:\^?(?P<pow>[12])|(?P<sq>²|\*\*2))?)?$")


def parse_response_unit(unit: str, quantity: str) -> tuple[float, str | None] | None:
    """Factor to SI and implied length unit of a response unit for a quantity.

    Parameters
    ----------
    unit
        E.g. ``"in"``, ``"mm/s"``, ``"m/s^2"``, ``"m/s2"``, ``"g"``.
    quantity
        ``"receptance"``, ``"mobility"`` or ``"accelerance"``: which time power the unit must carry.

    Returns
    -------
    (factor, length) or None when the unit is not recognised or does not fit the quantity.
    """
    u = _key(unit)
    if u in ("g", "gn", "g0"):
        return (G0, None) if quantity == "accelerance" else None
    m = _RESPONSE.match(u)
    if not m or m.group("len") not in LENGTH_TO_M:
        return None
    power = 0
    if m.group("time"):
        power = 2 if (m.group("pow") == "2" or m.group("sq")) else 1
    expected = {"receptance": 0, "mobility": 1, "accelerance": 2}[quantity]
    if power != expected:
        return None
    length = m.group("len")
    return LENGTH_TO_M[length], length


def make_units(response: str, force: str, quantity: str) -> Units:
    """Build :class:`Units` from response and force unit names; unknown names give ``known=False``."""
    parsed = parse_response_unit(response, quantity)
    fac = force_factor(force)
    if parsed is None or fac is None:
        return Units(response or "unknown", force or "unknown", None, 1.0, False)
    rfac, length = parsed
    return Units(response, force, length, rfac / fac, True)
