"""Declarative lab checks (``frfid check``): a TOML file of datasets, identify options and expectations.

Example::

    [defaults]            # any identify option
    band = [5.0, 1500.0]

    [[dataset]]
    name = "bolt-A"
    connected = "a/conn.uff"
    free = ["a/free.uff"]          # a string or a list
    pair = ["21Z+:101Z+"]
    max_rel_ci = 0.05
    calibration = {shared = 0.01, free = 0.002}   # or one number (same sensors in both states)
    [dataset.expect]
    "11Z+.k" = [9.5e5, 1.05e6]     # [CONN.]PARAM = [lo, hi], report units
    "d" = [0.0, 100.0]
    "21Z+:101Z+.k" = { range = [950, 1050], unit = "kN/m" }   # or [950, 1050, "kN/m"]

Paths are relative to the check file. Unknown keys, missing files and malformed ranges are errors naming the key
and its line.
"""

from __future__ import annotations

import functools
import math
import re
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from frfid.checks import DECISION_RULES, Expectation, make_expectation
from frfid.engine.options import COVARIANCES, NOISE_MODELS, parse_force_noise, parse_window
from frfid.errors import InputError
from frfid.meta import check_pair, merged
from frfid.pipeline import MODELS, IdentifyOptions

OPTION_KEYS = {"ground", "pair", "band", "exclude", "model", "confidence", "averages", "quantity", "units",
               "h5_frf", "h5_freq", "h5_dofs", "common_lines", "robust", "bootstrap", "noise", "covariance",
               "max_rel_ci", "calibration", "type_b", "bands", "joint", "joint_matrix", "decision_rule",
               "force_noise", "window", "meta"}
DATASET_KEYS = OPTION_KEYS | {"name", "connected", "free", "expect", "master_curve"}
MASTER_KEYS = {"file", "connection", "range", "tolerance", "tolerance_db", "eta_tolerance", "max_rel_ci", "unit"}


@dataclass(frozen=True)
class CheckDataset:
    """One dataset of a check file, with its resolved paths and options."""

    name: str
    connected: str
    free: tuple[str, ...]
    options: IdentifyOptions
    line: int
    problem: str | None = None
    """Why the dataset cannot run (a missing file), reported as that dataset's error; the others still run."""


@functools.lru_cache(maxsize=2)
def _lines(text: str) -> tuple[str, ...]:
    """TOML lines: split at ``\n`` only (as TOML counts them; a form feed is not a line break).

    Notes
    -----
    Cached (a str keeps its hash): every key's line lookup used to split the whole file again, so loading was
    quadratic in the datasets (2,000 datasets 15 s, 10,000 about 5 minutes; issue 23).
    """
    return tuple(text.split("\n"))


def _line_of(text: str, key: str, after: int = 0) -> int:
    """1-based line of ``key = ...`` at or after line ``after``, at the start of a line or inside an inline table
    (best effort; ``after`` if not found)."""
    pat = re.compile(rf'(?:^|[{{,])\s*(?:"{re.escape(key)}"|{re.escape(key)})\s*=')
    lines = _lines(text)
    for i in range(max(after - 1, 0), len(lines)):
        if pat.search(lines[i]):
            return i + 1
    return after


def _dataset_lines(text: str, count: int) -> list[int]:
    """The first line of each dataset: its ``[[dataset]]`` header, or for datasets written as inline tables
    (``dataset = [{...}, {...}]``) the line where each table opens."""
    lines = _lines(text)
    headers = [i + 1 for i, ln in enumerate(lines) if re.match(r"^\s*\[\[\s*dataset\s*\]\]", ln)]
    if headers:
        return headers
    start = next((i for i, ln in enumerate(lines) if re.match(r"^\s*dataset\s*=", ln)), None)
    if start is None:
        return []
    opens, depth, quote = [], 0, ""
    for i in range(start, len(lines)):
        for ch in lines[i]:
            if quote:
                quote = "" if ch == quote else quote
            elif ch in "\"'":
                quote = ch
            elif ch == "#":
                break
            elif ch == "{":
                depth += 1
                if depth == 1:
                    opens.append(i + 1)
            elif ch == "}":
                depth -= 1
        quote = ""  # inline tables are on one line; a string never runs past the end of it (basic strings)
    return opens[:count] or [start + 1] * count


def load(path: str | Path) -> list[CheckDataset]:
    """Parse and validate a check file.

    Raises
    ------
    InputError
        Naming the file, the key and its line for anything malformed.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")  # a byte-order mark (Windows editors) is not part of the TOML
    except FileNotFoundError:
        raise InputError("check file not found", p) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read check file: {exc}", p) from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not valid TOML: {exc}", p) from None
    unknown = set(doc) - {"defaults", "dataset"}
    if unknown:
        key = sorted(unknown)[0]
        raise InputError(f"line {_line_of(text, key) or '?'}: unknown key {key!r} (expected [defaults] and "
                         "[[dataset]] tables)", p)
    defaults = doc.get("defaults", {})
    if not isinstance(defaults, dict):
        raise InputError("'defaults' must be a table", p)
    dline = next((i + 1 for i, ln in enumerate(_lines(text)) if re.match(r"^\s*\[\s*defaults\s*\]", ln)), 1)
    for key in defaults:
        if key not in OPTION_KEYS:
            raise InputError(f"line {_line_of(text, key, dline)}: unknown key {key!r} in [defaults] "
                             f"(known: {', '.join(sorted(OPTION_KEYS))})", p)
    datasets = doc.get("dataset", [])
    if not isinstance(datasets, list) or not datasets:
        raise InputError("no [[dataset]] entries", p)
    starts = _dataset_lines(text, len(datasets))
    base = _options(defaults, IdentifyOptions(), text, dline, p, "[defaults]")
    out = []
    names: set[str] = set()
    for i, ds in enumerate(datasets):
        line = starts[i] if i < len(starts) else (starts[-1] if starts else 1)
        for key in ds:
            if key not in DATASET_KEYS:
                raise InputError(f"line {_line_of(text, key, line)}: unknown key {key!r} in dataset {i + 1} "
                                 f"(known: {', '.join(sorted(DATASET_KEYS))})", p)
        where = f"dataset {i + 1}"
        name = ds.get("name", f"dataset-{i + 1}")
        if not isinstance(name, str) or not name:
            raise InputError(f"line {_line_of(text, 'name', line)}: 'name' must be a non-empty string", p)
        if name in names:
            raise InputError(f"line {_line_of(text, 'name', line)}: dataset name {name!r} is used twice", p)
        names.add(name)
        where = f"dataset {name!r}"
        if "connected" not in ds or "free" not in ds:
            missing = "connected" if "connected" not in ds else "free"
            raise InputError(f"line {line}: {where} has no {missing!r} key", p)
        problems: list[str] = []
        connected = _path(ds["connected"], p, text, "connected", line, where, problems)
        free_raw = ds["free"] if isinstance(ds["free"], list) else [ds["free"]]
        if not free_raw:
            raise InputError(f"line {_line_of(text, 'free', line)}: {where}: 'free' is empty", p)
        free = tuple(_path(f, p, text, "free", line, where, problems) for f in free_raw)
        opts = _options({k: v for k, v in ds.items() if k in OPTION_KEYS}, base, text, line, p, where)
        expect = ds.get("expect", {})
        if not isinstance(expect, dict):
            raise InputError(f"line {_line_of(text, 'expect', line)}: {where}: 'expect' must be a table", p)
        exps = []
        lines = _lines(text)
        stop = starts[i + 1] - 1 if i + 1 < len(starts) else len(lines)
        eline = next((j + 1 for j in range(line - 1, stop) if re.match(r"^\s*\[\s*dataset\.expect\s*\]", lines[j])),
                     line)
        for key, rng in expect.items():
            kline = _line_of(text, key, eline)
            exps.append(_expectation(key, rng, p, kline, where))
        opts = replace(opts, expect=tuple(exps))
        if "master_curve" in ds:
            curves = _master_curves(ds["master_curve"], p, text, line, where, problems)
            opts = replace(opts, master_curves=curves, bands=opts.bands or "third-octave")
        out.append(CheckDataset(name, connected, free, opts, line, problems[0] if problems else None))
    return out


def _master_curves(value: Any, p: Path, text: str, line: int, where: str, problems: list[str]) -> tuple[Any, ...]:
    """``master_curve = {file = ..., tolerance = 0.1, range = [20, 800], connection = "3Z+"}`` (or a list of them,
    or ``[[dataset.master_curve]]`` tables)."""
    from frfid.master import load_curve

    tables = value if isinstance(value, list) else [value]
    kline = _line_of(text, "file", line) or _line_of(text, "master_curve", line)
    out = []
    for t in tables:
        if not isinstance(t, dict):
            raise InputError(f"line {kline}: {where}: 'master_curve' must be a table with file and tolerance", p)
        for key in t:
            if key not in MASTER_KEYS:
                raise InputError(f"line {_line_of(text, key, line)}: unknown key {key!r} in {where}'s master_curve "
                                 f"(known: {', '.join(sorted(MASTER_KEYS))})", p)
        if "file" not in t:
            raise InputError(f"line {kline}: {where}: master_curve has no 'file'", p)
        settings: dict[str, Any] = {}
        for key in ("tolerance", "tolerance_db", "eta_tolerance", "max_rel_ci"):
            if key in t:
                v = t[key]
                if not isinstance(v, int | float) or isinstance(v, bool) or not v > 0:
                    raise InputError(f"line {_line_of(text, key, line)}: {where}: master_curve {key} must be a "
                                     f"number > 0, got {v!r}", p)
                settings[key] = float(v)
        if "range" in t:
            settings["f_range"] = _band(t["range"], "range", p, _line_of(text, "range", line), where)
        if "connection" in t:
            if not isinstance(t["connection"], str):
                raise InputError(f"line {_line_of(text, 'connection', line)}: {where}: master_curve connection "
                                 "must be a connection name", p)
            settings["connection"] = t["connection"]
        if "unit" in t:
            from frfid.checks import unit_measure

            try:
                if not isinstance(t["unit"], str):
                    raise ValueError(f"master_curve unit must be a unit name such as \"kN/m\", got {t['unit']!r}")
                unit_measure(t["unit"], "unit")
            except ValueError as exc:
                raise InputError(f"line {_line_of(text, 'unit', line)}: {where}: {exc}", p) from None
            settings["unit"] = t["unit"]
        path = _path(t["file"], p, text, "file", line, where, problems)
        if problems:
            continue
        out.append(load_curve(path, **settings))
    return tuple(out)


def _path(value: Any, check_file: Path, text: str, key: str, line: int, where: str, problems: list[str]) -> str:
    """Resolve a data path against the check file's folder; a missing file is recorded in ``problems``."""
    kline = _line_of(text, key, line)
    if not isinstance(value, str) or not value:
        raise InputError(f"line {kline}: {where}: {key!r} must be a path string", check_file)
    full = check_file.parent / value
    if not full.is_file():
        problems.append(f"{check_file}: line {kline}: {where}: {key} file {value!r} not found (paths are relative "
                        "to the check file)")
    return str(full)


def _expectation(key: str, rng: Any, p: Path, line: int, where: str) -> Expectation:
    """``[lo, hi]``, ``[lo, hi, "unit"]`` or ``{ range = [lo, hi], unit = "kN/m" }``."""
    unit = None
    if isinstance(rng, dict):
        extra = set(rng) - {"range", "unit"}
        if extra or "range" not in rng:
            raise InputError(f"line {line}: {where}: expectation {key!r} as a table takes range = [lo, hi] and "
                             f"optionally unit = \"kN/m\", got {rng!r}", p)
        unit, rng = rng.get("unit"), rng["range"]
    elif isinstance(rng, list) and len(rng) == 3 and isinstance(rng[2], str):
        unit, rng = rng[2], rng[:2]
    if (not isinstance(rng, list) or len(rng) != 2
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in rng)
            or (unit is not None and not isinstance(unit, str))):
        raise InputError(f"line {line}: {where}: expectation {key!r} must be [lo, hi] numbers (optionally with a "
                         f"unit: [lo, hi, \"kN/m\"]), got {rng!r}", p)
    try:
        return make_expectation(key, float(rng[0]), float(rng[1]), unit)
    except ValueError as exc:
        raise InputError(f"line {line}: {where}: {exc}", p) from None


def _band(value: Any, key: str, p: Path, line: int, where: str) -> tuple[float, float]:
    if (not isinstance(value, list) or len(value) != 2
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
            or not 0 <= value[0] < value[1] < math.inf):
        raise InputError(f"line {line}: {where}: {key!r} must be [fmin, fmax] in Hz with 0 <= fmin < fmax, "
                         f"got {value!r}", p)
    return float(value[0]), float(value[1])


CHOICES: dict[str, tuple[str, ...]] = {
    "joint_matrix": ("diagonal", "full"), "decision_rule": DECISION_RULES, "units": ("si", "file"),
    "noise": NOISE_MODELS, "covariance": COVARIANCES, "quantity": ("receptance", "mobility", "accelerance")}
"""Option keys whose value is one of a few names."""


def _options(table: dict[str, Any], base: IdentifyOptions, text: str, line: int, p: Path,
             where: str) -> IdentifyOptions:
    """Apply a TOML table of identify options on top of ``base``, validating each value."""
    from frfid.checks import parse_max_rel_ci

    changes: dict[str, Any] = {}
    for key, value in table.items():
        kline = _line_of(text, key, line)

        def bad(expected: str, key: str = key, value: Any = value, kline: int = kline) -> InputError:
            return InputError(f"line {kline}: {where}: {key!r} must be {expected}, got {value!r}", p)

        if key in CHOICES:
            if value not in CHOICES[key]:
                quoted = [f'"{c}"' for c in CHOICES[key]]
                raise bad(", ".join(quoted[:-1]) + " or " + quoted[-1])
            changes[key] = value
        elif key == "band":
            changes["band"] = _band(value, key, p, kline, where)
        elif key == "exclude":
            if not isinstance(value, list):
                raise bad("a list of [fmin, fmax] bands")
            bands = value if value and isinstance(value[0], list) else [value] if value else []
            changes["exclude"] = tuple(_band(b, key, p, kline, where) for b in bands)  # []: none (not [defaults]')
        elif key in ("ground", "pair", "joint"):
            vals = [value] if isinstance(value, str) else value
            if not isinstance(vals, list) or not all(isinstance(v, str) for v in vals):
                raise bad("a DOF string or a list of them")
            changes[key] = tuple(vals)
        elif key == "model":
            if value not in MODELS:
                raise bad(" or ".join(MODELS))
            changes[key] = value
        elif key == "confidence":
            if not isinstance(value, float) or not 0.5 <= value < 1:
                raise bad("a number between 0.5 and 1")
            changes[key] = value
        elif key in ("averages", "bootstrap"):
            if not isinstance(value, int) or isinstance(value, bool) or value < (1 if key == "averages" else 0):
                raise bad("a whole number" + (" >= 1" if key == "averages" else " >= 0"))
            changes[key] = value
        elif key in ("common_lines", "robust"):
            if not isinstance(value, bool):
                raise bad("true or false")
            changes[key] = value
        elif key in ("h5_frf", "h5_freq", "h5_dofs"):
            if not isinstance(value, str):
                raise bad("a dataset name")
            changes[key] = value
        elif key == "force_noise":  # a power ratio (0.001) or a level in dB ("-30dB")
            if isinstance(value, bool) or not isinstance(value, (int, float, str)):
                raise bad('a power ratio such as 0.001, or a level such as "-30dB"')
            try:
                changes[key] = parse_force_noise(value)
            except InputError:
                raise bad('a power ratio in [0, 1) such as 0.001, or a level such as "-30dB"') from None
        elif key == "window":
            if not isinstance(value, str):
                raise bad('a window name: "hann", "flattop", "rect", "none" or "exponential:TAU"')
            try:
                parse_window(value)
            except InputError:
                raise bad('"hann", "flattop", "rect", "none" or "exponential:TAU" (TAU in s)') from None
            changes[key] = value
        elif key == "calibration":
            # a number (same sensors in both states), or per state: {shared = .., connected = .., free = ..}
            table_ = value if isinstance(value, dict) else {"shared": value}
            names_ = {"shared": "calibration", "connected": "calibration_connected", "free": "calibration_free"}
            for k, v in table_.items():
                if k not in names_:
                    raise bad("a number, or a table with keys shared, connected, free")
                if not isinstance(v, int | float) or isinstance(v, bool) or not 0 <= v < 1:
                    raise bad("a relative standard uncertainty in [0, 1) (e.g. 0.01), or a table of them")
                changes[names_[k]] = float(v)
        elif key == "type_b":
            if not isinstance(value, int | float) or isinstance(value, bool) or not 0 <= value < 1:
                raise bad("a relative standard uncertainty in [0, 1) (e.g. 0.005)")
            changes[key] = float(value)
        elif key == "bands":
            if not isinstance(value, str) or not value:
                raise bad('"third-octave", "octave" or a comma list of band edges in Hz')
            from frfid.engine.bands import parse_bands

            try:
                if value not in ("third-octave", "octave") and (p.parent / value).is_file():
                    value = str(p.parent / value)  # a file of band edges, relative to the check file
                parse_bands(value)
            except InputError as exc:
                raise InputError(f"line {kline}: {where}: {exc}", p) from None
            changes[key] = value
        elif key == "max_rel_ci":
            items = {"": value} if not isinstance(value, dict) else value
            lims = []
            for k, v in items.items():
                if not isinstance(v, int | float) or isinstance(v, bool) or not v > 0:
                    raise bad("a number > 0, or a table of [CONN.]PARAM = number")
                try:
                    lims.append(parse_max_rel_ci(f"{k}={v}" if k else str(v)))
                except ValueError as exc:
                    raise InputError(f"line {kline}: {where}: {exc}", p) from None
            changes[key] = tuple(lims)
        elif key == "meta":
            changes[key] = merged(base.meta, _meta_table(value, bad))
    return replace(base, **changes)


def _meta_table(value: Any, bad: Callable[[str], InputError]) -> tuple[tuple[str, str], ...]:
    """A ``[dataset.meta]`` / ``[defaults.meta]`` table: keys as for ``--meta``, values text, numbers or
    booleans (kept as text: ``preload_kN = 12.5`` → ``"12.5"``)."""
    if not isinstance(value, dict):
        raise bad("a table of key = value (e.g. [dataset.meta] serial = \"SN-0042\")")
    out = []
    for k, v in value.items():
        if isinstance(v, bool):
            text = "true" if v else "false"
        elif isinstance(v, int | float | str):
            text = str(v)
        else:
            raise bad("a table whose values are text, numbers or true/false")
        try:
            check_pair(k, text, f"meta key {k!r}")
        except ValueError as exc:
            raise bad(f"a table of valid keys and one-line values ({exc})") from None
        out.append((k, text))
    return tuple(out)
