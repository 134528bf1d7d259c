"""Units of FRF files and their conversion to SI (m, rad, N, N·m, s; frequency in Hz): one table for every reader.

Every unit frfid recognises is a row of :data:`TABLE`: a symbol, its kind (length, angle, force, moment, time,
frequency, mass, acceleration, …) as powers of the base kinds, and its factor to SI. Labels are parsed against
that table only (:func:`parse_unit`), so every reader (UFF, HDF5, MATLAB) converts the same way:

- **symbols are case-sensitive**: ``MN`` is a meganewton, ``mN`` a millinewton, ``g`` standard gravity (an
  acceleration; a gram is never a response unit). A label in another case is accepted only when one unit of the
  table matches it case-folded (``LBF``, ``KHZ``, ``G``); when several do (``mn``: mN or MN; ``MHZ``: mHz or
  MHz) the label is refused with what it could mean (:class:`AmbiguousUnitError`), never guessed;
- **compound units** are products and quotients of table symbols with powers: ``m/s^2``, ``m/s2``, ``m/s²``,
  ``mm/s/N``, ``(m/s^2)/N``, ``(1/N)*(m/s²)``, ``N·m``, ``N*m``, ``N-m``, ``Nm``, ``lbf·in``, ``rad/(N·m)``;
- **FRF units** (:func:`parse_frf_unit`) are a response (length or angle, over time to the power 0, 1 or 2;
  or ``g``) over an excitation (force or moment): ``m/N``, ``g/lbf``, ``in/s/lbf``, ``rad/N``, ``m/(N·m)``,
  ``rad/(N·m)``. :data:`DOF_RESPONSE_KIND` / :data:`DOF_EXCITATION_KIND` key a DOF's kind (translation,
  rotation) to the kinds its response and excitation must have;
- **abscissa units** (:func:`frequency_factor`): Hz, kHz, MHz, 1/s, cps, rad/s, RPM and CPM (rev or cycles per
  minute, 1/60 Hz); anything else is refused, never read as Hz.

:class:`Units` records what one file's FRFs were stored in (translational response over force; the whole
file's scale). Anything not recognised is reported as unknown, never guessed.
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Callable
from dataclasses import dataclass

G0 = 9.80665
"""Standard gravity, m/s^2."""
LBF = 4.4482216152605
"""One pound-force in newtons."""
INCH = 0.0254
"""One inch in metres."""

BASE_KINDS: tuple[str, ...] = ("length", "angle", "force", "time", "mass")
"""The base kinds a unit's dimensions are counted in (a moment is force × length, an acceleration length /
time², a frequency 1 / time)."""

Dims = tuple[int, int, int, int, int]

KIND_DIMS: dict[str, Dims] = {
    "dimensionless": (0, 0, 0, 0, 0),
    "length": (1, 0, 0, 0, 0),
    "angle": (0, 1, 0, 0, 0),
    "force": (0, 0, 1, 0, 0),
    "moment": (1, 0, 1, 0, 0),
    "time": (0, 0, 0, 1, 0),
    "mass": (0, 0, 0, 0, 1),
    "frequency": (0, 0, 0, -1, 0),
    "angular frequency": (0, 1, 0, -1, 0),
    "velocity": (1, 0, 0, -1, 0),
    "acceleration": (1, 0, 0, -2, 0),
    "angular velocity": (0, 1, 0, -1, 0),
    "angular acceleration": (0, 1, 0, -2, 0),
}
"""Kind names of the dimensions readers meet (angular velocity and angular frequency share dimensions; the
first name listed for a set of dimensions is the one :attr:`Measure.kind` gives — see :func:`kind_of`)."""

DOF_RESPONSE_KIND: dict[str, str] = {"translation": "length", "rotation": "angle"}
"""A DOF's kind → the kind of its response unit (before any time derivative)."""
DOF_EXCITATION_KIND: dict[str, str] = {"translation": "force", "rotation": "moment"}
"""A DOF's kind → the kind of the excitation applied at it."""
QUANTITY_TIME_POWER: dict[str, int] = {"receptance": 0, "mobility": 1, "accelerance": 2}
"""How many times the response of each FRF quantity is differentiated in time."""
TIME_SUFFIX: dict[int, str] = {0: "", 1: "/s", 2: "/s^2"}
"""How a response unit is written differentiated in time that many times (``m``, ``m/s``, ``m/s^2``)."""


def response_unit(base: str, quantity: str) -> str:
    """The response unit of ``quantity`` built on a length or angle unit: ``response_unit("in", "mobility")``
    is ``"in/s"``, ``response_unit("rad", "accelerance")`` is ``"rad/s^2"``."""
    return base + TIME_SUFFIX[QUANTITY_TIME_POWER[quantity]]


SI_RESPONSE: dict[str, str] = {q: response_unit("m", q) for q in QUANTITY_TIME_POWER}
"""SI response unit of each quantity (``m``, ``m/s``, ``m/s^2``)."""
FREQUENCY_UNITS_KNOWN = "Hz, kHz, MHz, 1/s, rad/s, RPM, CPM"
"""The abscissa units :func:`frequency_factor` knows, as the readers' messages list them."""


@dataclass(frozen=True)
class UnitDef:
    """One row of the unit table."""

    symbol: str
    kind: str
    si: float
    """SI units per one of this unit (metres per inch: 0.0254)."""


def _rows() -> list[UnitDef]:
    rows: list[UnitDef] = []

    def add(kind: str, si: float, *symbols: str) -> None:
        rows.extend(UnitDef(s, kind, si) for s in symbols)

    micro = ("u", "µ", "μ")
    # length
    add("length", 1.0, "m")
    add("length", 1e-2, "cm")
    add("length", 1e-3, "mm")
    for p in micro:
        add("length", 1e-6, p + "m")
    add("length", 1e-6, "micron")
    add("length", 1e-9, "nm")
    add("length", INCH, "in", "inch")
    add("length", 0.3048, "ft")
    add("length", 2.54e-5, "mil")
    # angle
    add("angle", 1.0, "rad")
    add("angle", 1e-3, "mrad")
    for p in micro:
        add("angle", 1e-6, p + "rad")
    add("angle", math.pi / 180.0, "deg", "°")
    add("angle", 2.0 * math.pi, "rev")
    # force
    add("force", 1.0, "N")
    add("force", 1e3, "kN")
    add("force", 1e6, "MN")
    add("force", 1e-3, "mN")
    for p in micro:
        add("force", 1e-6, p + "N")
    add("force", LBF, "lbf", "lb", "lbs")
    add("force", 1e3 * LBF, "kip", "kipf")
    add("force", LBF / 16.0, "ozf")
    add("force", G0, "kgf")
    add("force", 1e-5, "dyn")
    # time
    add("time", 1.0, "s", "sec")
    add("time", 1e-3, "ms")
    add("time", 60.0, "min")
    # frequency (cycles per time) and angular frequency
    add("frequency", 1.0, "Hz", "cps", "hertz")
    add("frequency", 1e3, "kHz")
    add("frequency", 1e6, "MHz")
    add("frequency", 1e-3, "mHz")
    add("frequency", 1.0 / 60.0, "CPM", "cpm")
    add("angular frequency", 2.0 * math.pi / 60.0, "RPM", "rpm")
    add("angular frequency", 2.0 * math.pi, "rps")
    add("dimensionless", 1.0, "cycle", "cycles", "cyc")  # cycles/s, cycles/min
    # mass
    add("mass", 1.0, "kg")
    add("mass", 0.45359237, "lbm")
    # acceleration: g is standard gravity (never the gram here: a response unit)
    add("acceleration", G0, "g", "gn", "g0")
    return rows


TABLE: tuple[UnitDef, ...] = tuple(_rows())
"""Every unit frfid recognises."""
_BY_SYMBOL: dict[str, UnitDef] = {u.symbol: u for u in TABLE}
_BY_FOLDED: dict[str, list[UnitDef]] = {}
for _u in TABLE:
    _BY_FOLDED.setdefault(_u.symbol.casefold(), []).append(_u)


def _table_of(kind: str) -> dict[str, float]:
    return {u.symbol: u.si for u in TABLE if u.kind == kind}


LENGTH_TO_M: dict[str, float] = _table_of("length")
"""Length symbols (case-sensitive) → metres."""
FORCE_TO_N: dict[str, float] = _table_of("force")
"""Force symbols (case-sensitive) → newtons."""


class AmbiguousUnitError(ValueError):
    """A unit label that several units of the table match (in another case); the message says which."""


@dataclass(frozen=True)
class Measure:
    """A parsed unit expression: its factor to SI and its dimensions over :data:`BASE_KINDS`."""

    si: float
    dims: Dims
    symbols: tuple[tuple[str, int], ...] = ()
    """The table symbols it was built from, with their powers (``in/s^2`` → ``(("in", 1), ("s", -2))``)."""

    @property
    def kind(self) -> str | None:
        """The kind name of its dimensions (None for a combination no reader needs)."""
        return kind_of(self.dims)

    def symbol_of(self, kind: str) -> str | None:
        """The one table symbol of ``kind`` it holds to the first power (``in`` in ``in/s^2``), else None."""
        found = [s for s, p in self.symbols if p == 1 and _BY_SYMBOL[s].kind == kind]
        return found[0] if len(found) == 1 else None


def kind_of(dims: Dims) -> str | None:
    for name, d in KIND_DIMS.items():
        if d == dims:
            return name
    return None


def _dims(kind: str) -> Dims:
    return KIND_DIMS[kind]


def _lookup(symbol: str, label: str) -> Measure | None:
    """A symbol by exact match (a table row, or a force and a length written together: ``Nm``, ``lbfin``), else
    by case-folded match when only one reading fits (``LBF``, ``KHZ``; ``mn`` and ``NM`` are ambiguous)."""
    if symbol in _BY_SYMBOL:
        return _row_measure(_BY_SYMBOL[symbol])
    products = _products(symbol, lambda a, b: a == b)
    if products:
        return products[0][1]
    folded = [(u.symbol, _row_measure(u)) for u in _BY_FOLDED.get(symbol.casefold(), [])]
    folded += _products(symbol, lambda a, b: a.casefold() == b.casefold())
    if len({(m.dims, m.si) for _, m in folded}) > 1:
        meanings = " or ".join(f"{text} ({_describe(m)})" for text, m in folded)
        raise AmbiguousUnitError(f"unit {label!r}: {symbol!r} could be {meanings} (unit symbols are "
                                 "case-sensitive): write it as one of these")
    return folded[0][1] if folded else None


def _row_measure(u: UnitDef) -> Measure:
    return Measure(u.si, _dims(u.kind), ((u.symbol, 1),))


def _products(name: str, same: Callable[[str, str], bool]) -> list[tuple[str, Measure]]:
    """Readings of ``name`` as a force and a length written without a separator (``Nm``, ``kNm``, ``inlbf``)."""
    out = []
    for cut in range(1, len(name)):
        for a in TABLE:
            if a.kind not in ("force", "length") or not same(a.symbol, name[:cut]):
                continue
            for b in TABLE:
                if {a.kind, b.kind} == {"force", "length"} and same(b.symbol, name[cut:]):
                    out.append((f"{a.symbol}·{b.symbol}",
                                Measure(a.si * b.si, _dims("moment"), ((a.symbol, 1), (b.symbol, 1)))))
    return out


_PREFIX_NAMES = {"k": "kilo", "M": "mega", "m": "milli", "u": "micro", "µ": "micro", "μ": "micro", "c": "centi",
                 "n": "nano", "G": "giga"}


def _describe(m: Measure) -> str:
    if len(m.symbols) > 1:
        return f"{m.kind}, {m.si:g} SI"
    u = _BY_SYMBOL[m.symbols[0][0]]
    if u.kind == "acceleration":
        return "standard gravity"
    base = {"force": "newton", "frequency": "hertz", "length": "metre", "angle": "radian", "time": "second"}
    if len(u.symbol) > 1 and u.symbol[0] in _PREFIX_NAMES and u.kind in base and u.si != 1.0:
        return _PREFIX_NAMES[u.symbol[0]] + base[u.kind]
    return f"{u.kind}, {u.si:g} SI"


_TOKEN = re.compile(r"(?P<name>[A-Za-zµμ°]+)|(?P<num>\d+(?:\.\d+)?)|(?P<op>\*\*|[*·⋅×./()^-])|(?P<sup>[²³¹])")
_SPACES_AROUND_OPS = re.compile(r"\s*(\*\*|[*·⋅×./()^-])\s*")


class _Parser:
    """Recursive descent over ``expr := term (('*'|'·'|'.'|'-'|'/') term)*``, ``term := atom [power]``; a blank
    between two names is a product (``N m``)."""

    def __init__(self, label: str) -> None:
        self.label = label
        text = _SPACES_AROUND_OPS.sub(r"\1", " ".join(label.split()))
        text = text.replace(" ", "·")
        self.tokens: list[tuple[str, str]] = []
        pos = 0
        while pos < len(text):
            m = _TOKEN.match(text, pos)
            if not m:
                raise _NoParse
            kind = m.lastgroup or ""
            self.tokens.append((kind, m.group(kind)))
            pos = m.end()
        self.i = 0

    def peek(self) -> tuple[str, str] | None:
        return self.tokens[self.i] if self.i < len(self.tokens) else None

    def take(self) -> tuple[str, str]:
        tok = self.peek()
        if tok is None:
            raise _NoParse
        self.i += 1
        return tok

    def parse(self) -> Measure:
        m = self.expr()
        if self.peek() is not None:
            raise _NoParse
        return m

    def expr(self) -> Measure:
        m = self.term()
        while (tok := self.peek()) is not None and tok[0] == "op" and tok[1] in "*·⋅×.-/":
            self.take()
            other = self.term()
            m = _combine(m, other, -1 if tok == ("op", "/") else 1)
        return m

    def term(self) -> Measure:
        m = self.atom()
        power = self.power()
        return _combine(Measure(1.0, (0, 0, 0, 0, 0)), m, power) if power != 1 else m

    def power(self) -> int:
        tok = self.peek()
        if tok is None:
            return 1
        if tok[0] == "sup":
            self.take()
            return {"¹": 1, "²": 2, "³": 3}[tok[1]]
        if tok in (("op", "^"), ("op", "**")):
            self.take()
            sign = 1
            if self.peek() == ("op", "-"):
                self.take()
                sign = -1
            kind, value = self.take()
            if kind != "num" or "." in value:
                raise _NoParse
            return sign * int(value)
        if tok[0] == "num" and "." not in tok[1] and self.i > 0 and self.tokens[self.i - 1][0] == "name":
            self.take()  # m/s2
            return int(tok[1])
        return 1

    def atom(self) -> Measure:
        kind, value = self.take()
        if kind == "op" and value == "(":
            m = self.expr()
            if self.take() != ("op", ")"):
                raise _NoParse
            return m
        if kind == "num":
            if value != "1":
                raise _NoParse
            return Measure(1.0, (0, 0, 0, 0, 0))
        if kind == "name":
            return _symbol_measure(value, self.label)
        raise _NoParse


class _NoParse(Exception):
    pass


def _combine(a: Measure, b: Measure, power: int) -> Measure:
    dims = tuple(x + power * y for x, y in zip(a.dims, b.dims, strict=True))
    return Measure(a.si * b.si ** power, dims, a.symbols + tuple((s, p * power) for s, p in b.symbols))  # type: ignore[arg-type]


def _symbol_measure(name: str, label: str) -> Measure:
    m = _lookup(name, label)
    if m is None:
        raise _NoParse
    return m


def parse_unit(label: str) -> Measure | None:
    """A unit expression parsed against :data:`TABLE`, or None when it is not recognised. A label wrapped in
    brackets (``[Hz]``, ``(m/s^2)``) is read without them.

    Raises
    ------
    AmbiguousUnitError
        When a symbol matches several units only case-insensitively (``mn``: mN or MN).
    """
    text = str(label).strip()
    while len(text) > 1 and text[0] + text[-1] in ("[]", "()") and _balanced(text[1:-1].replace("[", "(")
                                                                            .replace("]", ")")):
        text = text[1:-1].strip()
    if not text:
        return None
    return _parse_cached(text)


@functools.lru_cache(maxsize=4096)
def _parse_cached(text: str) -> Measure | None:
    """:func:`parse_unit` without the bracket handling; labels repeat in every record of a file."""
    try:
        return _Parser(text).parse()
    except _NoParse:
        return None


def _strip_parens(text: str) -> str:
    text = text.strip()
    while text.startswith("(") and text.endswith(")") and _balanced(text[1:-1]):
        text = text[1:-1].strip()
    return text


def _balanced(text: str) -> bool:
    depth = 0
    for ch in text:
        depth += (ch == "(") - (ch == ")")
        if depth < 0:
            return False
    return depth == 0


def _top_level_slashes(text: str) -> list[int]:
    depth, out = 0, []
    for i, ch in enumerate(text):
        depth += (ch == "(") - (ch == ")")
        if ch == "/" and depth == 0:
            out.append(i)
    return out


def _is_excitation(m: Measure | None) -> bool:
    return m is not None and m.kind in ("force", "moment")


def _is_response(m: Measure | None) -> bool:
    if m is None:
        return False
    length, angle, force, time, mass = m.dims
    return force == 0 and mass == 0 and -2 <= time <= 0 and (length, angle) in ((1, 0), (0, 1))


def split_frf_unit(label: str) -> tuple[str, str] | None:
    """Split a combined FRF unit label into response and excitation labels.

    ``"(m/s^2)/N"`` → ``("m/s^2", "N")``, ``"in/lbf"`` → ``("in", "lbf")``, ``"g/N"``, ``"mm/s/N"``,
    ``"(1/N)*(m/s²)"`` → ``("m/s²", "N")``, ``"rad/(N·m)"`` → ``("rad", "N·m")``. Returns None when the label
    is not a response over a force or moment of the table.

    Raises
    ------
    AmbiguousUnitError
        When a symbol in it is ambiguous.
    """
    s = _strip_parens(str(label))
    m = re.fullmatch(r"\(?1/([^()*/]+)\)?\s*[*·]\s*(.+)", s) or re.fullmatch(r"(.+?)\s*[*·]\s*\(?1/([^()*/]+)\)?", s)
    if m:
        exc, resp = (m.group(1), m.group(2)) if s.startswith(("1/", "(1/")) else (m.group(2), m.group(1))
        resp = _strip_parens(resp)
        if _is_excitation(parse_unit(exc)) and _is_response(parse_unit(resp)):
            return resp, exc.strip()
        return None
    for cut in reversed(_top_level_slashes(s)):
        left, right = _strip_parens(s[:cut]), _strip_parens(s[cut + 1:])
        if left and _is_excitation(parse_unit(right)) and _is_response(parse_unit(left)):
            return left, right
    return None


@dataclass(frozen=True)
class FRFUnit:
    """An FRF unit: a response (kind length or angle, differentiated ``time_power`` times) over an excitation
    (kind force or moment), and the factor taking values in it to SI (m or rad, per N or N·m)."""

    response: str
    excitation: str
    response_kind: str
    excitation_kind: str
    time_power: int
    to_si: float

    @property
    def quantity(self) -> str:
        return {0: "receptance", 1: "mobility", 2: "accelerance"}[self.time_power]

    @property
    def dof_kinds(self) -> tuple[str, str]:
        """(response DOF kind, excitation DOF kind): ``translation`` or ``rotation``."""
        inv_r = {v: k for k, v in DOF_RESPONSE_KIND.items()}
        inv_e = {v: k for k, v in DOF_EXCITATION_KIND.items()}
        return inv_r[self.response_kind], inv_e[self.excitation_kind]


def parse_frf_unit(response: str, excitation: str) -> FRFUnit | None:
    """An FRF unit from its response and excitation labels (None when either is not recognised or not of the
    right kind).

    Raises
    ------
    AmbiguousUnitError
        When a label is ambiguous.
    """
    r, e = parse_unit(response), parse_unit(excitation)
    if not _is_response(r) or not _is_excitation(e):
        return None
    assert r is not None and e is not None
    kind = "length" if r.dims[0] == 1 else "angle"
    return FRFUnit(response.strip(), excitation.strip(), kind, e.kind or "", -r.dims[3], r.si / e.si)


def frequency_factor(label: str) -> float | None:
    """Hz per one unit of an abscissa label: Hz, kHz, MHz, 1/s, cps, rad/s, RPM, CPM …; None when the label is
    not a frequency (or angular frequency) of the table.

    Raises
    ------
    AmbiguousUnitError
        When a label is ambiguous (``MHZ``: mHz or MHz).
    """
    m = parse_unit(label)
    if m is None:
        return None
    if m.dims == KIND_DIMS["frequency"]:
        return m.si
    if m.dims == KIND_DIMS["angular frequency"]:
        return m.si / (2.0 * math.pi)
    return None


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
    angle
        Angle unit of rotational responses (``rad`` unless the file says otherwise).
    moment
        Moment unit of excitations at rotational DOFs; ``""`` means the force unit times the length unit.
        Entries at rotational DOFs convert per entry (:mod:`frfid.dofunits`); ``to_si`` is the factor of
        translational entries.
    """

    response: str = "m"
    force: str = "N"
    length: str | None = "m"
    to_si: float = 1.0
    known: bool = True
    angle: str = "rad"
    moment: str = ""

    @property
    def stiffness(self) -> str:
        """Name of the stiffness unit in file units, e.g. ``lbf/in`` (SI ``N/m`` if no length is known)."""
        if self._file_scale():
            return f"{self.force}/{self.length}"
        return "N/m"

    @property
    def damping(self) -> str:
        """Name of the viscous damping unit in file units, e.g. ``lbf s/in``."""
        if self._file_scale():
            return f"{self.force} s/{self.length}"
        return "N s/m"

    @property
    def stiffness_to_si(self) -> float:
        """Factor taking a stiffness in :attr:`stiffness` units to N/m."""
        scale = self._file_scale()
        return scale[0] / scale[1] if scale else 1.0

    def _file_scale(self) -> tuple[float, float] | None:
        """(newtons per force unit, metres per length unit), when both are known."""
        if not (self.known and self.length and self.force != "unknown"):
            return None
        ff, lf = force_factor(self.force), length_factor(self.length)
        return (ff, lf) if ff is not None and lf is not None else None

    def as_dict(self) -> dict[str, object]:
        return {"response": self.response, "force": self.force, "length": self.length,
                "to_si": self.to_si, "known": self.known}


SI_RECEPTANCE = Units("m", "N", "m", 1.0, True)


def _of_kind(unit: str, kind: str) -> float | None:
    m = parse_unit(unit)
    return m.si if m is not None and m.kind == kind else None


def length_factor(unit: str) -> float | None:
    """Metres per ``unit``, or None if it is not a length of the table."""
    return _of_kind(unit, "length")


def force_factor(unit: str) -> float | None:
    """Newtons per ``unit``, or None if it is not a force of the table.

    Raises
    ------
    AmbiguousUnitError
        When the label is ambiguous (``mn``).
    """
    return _of_kind(unit, "force")


def parse_response_unit(unit: str, quantity: str) -> tuple[float, str | None] | None:
    """Factor to SI and implied length unit of a translational response unit for a quantity.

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
    m = parse_unit(unit)
    if m is None or not _is_response(m) or m.dims[0] != 1 or -m.dims[3] != QUANTITY_TIME_POWER[quantity]:
        return None
    return m.si, m.symbol_of("length")


@functools.lru_cache(maxsize=512)
def make_units(response: str, force: str, quantity: str) -> Units:
    """Build :class:`Units` from response and force unit names; unknown names give ``known=False``.

    Cached (the result is immutable): a reader asks once per record, thousands of times for the same names.

    Raises
    ------
    AmbiguousUnitError
        When a name is ambiguous (``mn``, ``MHZ``): the reader says what it could mean.
    """
    parsed = parse_response_unit(response, quantity)
    fac = force_factor(force)
    if parsed is None or fac is None:
        return Units(response or "unknown", force or "unknown", None, 1.0, False)
    rfac, length = parsed
    return Units(response, force, length, rfac / fac, True)


# ---------------------------------------------------------------------------------------------------- FE unit systems
@dataclass(frozen=True)
class UnitSystem:
    """A consistent units system of an FE or multibody model (the one a Nastran deck is written in).

    Attributes
    ----------
    name
        As the user names it (``SI``, ``mm-t-s``, ``in-lbf-s``).
    length, force
        Table symbols of its length and force units; angles are in rad and times in s in every system.
    mass
        Name of its (derived) mass unit, force·s²/length (``kg``, ``t``, ``lbf·s²/in``), for the header only.
    """

    name: str
    length: str
    force: str
    mass: str

    def factor(self, dims: Dims) -> float:
        """Multiply an SI value of dimensions ``dims`` (over :data:`BASE_KINDS`) by this to get it in this
        system; a mass dimension counts as force·s²/length."""
        length, _angle, force, _time, mass = dims
        length, force = length - mass, force + mass  # kg = N·s²/m
        return 1.0 / (_BY_SYMBOL[self.length].si ** length * _BY_SYMBOL[self.force].si ** force)

    def label(self, dims: Dims) -> str:
        """The unit of dimensions ``dims`` in this system, written ``N/mm``, ``N·mm/rad``, ``lbf·s/in``,
        ``N/rad``, ``1`` (a mass: :attr:`mass`)."""
        if dims == KIND_DIMS["mass"]:
            return self.mass
        length, angle, force, time, mass = dims
        length, force, time = length - mass, force + mass, time + 2 * mass
        top = [(self.force, force), (self.length, length), ("s", time), ("rad", angle)]
        num = [s if p == 1 else f"{s}^{p}" for s, p in top if p > 0]
        den = [s if p == -1 else f"{s}^{-p}" for s, p in top if p < 0]
        text = "·".join(num) or "1"
        return text + ("/" + "/".join(den) if den else "")


UNIT_SYSTEMS: dict[str, UnitSystem] = {
    "SI": UnitSystem("SI", "m", "N", "kg"),
    "mm-t-s": UnitSystem("mm-t-s", "mm", "N", "t"),
    "in-lbf-s": UnitSystem("in-lbf-s", "in", "lbf", "lbf·s²/in"),
}
"""The units systems an export can be written in: stiffness N/m, N/mm or lbf/in (1 lbf/in = 175.126835 N/m);
rotational stiffness N·m/rad, N·mm/rad or lbf·in/rad; damping N·s/m, N·s/mm or lbf·s/in."""


def unit_system(name: str) -> UnitSystem:
    """The units system named ``name`` (case-insensitive: ``si``, ``MM-T-S``).

    Raises
    ------
    ValueError
        For a name not in :data:`UNIT_SYSTEMS` (the message lists them).
    """
    for key, system in UNIT_SYSTEMS.items():
        if key.casefold() == str(name).strip().casefold():
            return system
    raise ValueError(f"unknown units system {name!r} (expected {', '.join(UNIT_SYSTEMS)})")
