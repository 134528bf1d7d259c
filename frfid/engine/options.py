"""The engine's options: one frozen dataclass, each option spelled once with its unit and default.

:func:`frfid.engine.identify` takes an :class:`Options` (or the same names as keywords);
:class:`frfid.pipeline.IdentifyOptions` extends it with the file-level options; the CLI's flags are checked
against both (tests/test_options.py).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from frfid.engine.bandspec import parse_bands
from frfid.engine.fit import MODELS
from frfid.engine.stiffness import Inverse
from frfid.errors import InputError
from frfid.windows import parse_window

FRACTIONAL = "fractional"
"""The fractional Zener model's name (``model=``, ``--model``)."""
MODEL_NAMES = (*MODELS, FRACTIONAL)
"""Every parameter model a run can fit: ``kd``, ``kdm``, ``hysteretic`` (:data:`frfid.engine.fit.MODELS`) and the
fractional Zener model."""
NOISE_MODELS = ("auto", "variance", "repeats", "coherence", "floor", "relative")
COVARIANCES = ("empirical", "model")
TERMS = ("calibration", "calibration_connected", "calibration_free", "type_b")
"""Declarable relative standard uncertainties (fractions, e.g. 0.01 for 1 %); :mod:`frfid.engine.budget`."""


@dataclass(frozen=True)
class Options:
    """How one identification is run. Frequencies in Hz; uncertainties relative (fractions).

    Attributes
    ----------
    model
        ``"kd"``: k + jωd; ``"kdm"``: k − ω²m + jωd; ``"hysteretic"``: k(1 + jη); ``"fractional"``: the
        fractional Zener model (:mod:`frfid.engine.fractional`), fitted on the per-band fit of ``bands``
        (third-octaves when not given). Default ``"kd"``.
    band
        ``(fmin, fmax)`` Hz: use only these lines; None (default): all lines.
    exclude
        Bands ``(lo, hi)`` Hz to leave out (hum, known bad regions); default none.
    confidence
        Level of the confidence intervals, in (0, 1); default 0.95.
    averages
        Number of averages behind the FRFs (coherence noise model); overrides the files. Default None: as the
        files say (10 when they do not).
    noise
        ``"auto"`` (default: the variances the data carry when both states do — a virtual-point transformation
        propagates them —, else repeats when both states hold repeated records, else coherence when both states
        carry it, else ``"floor"``), ``"variance"``, ``"repeats"`` (the scatter of repeated records),
        ``"coherence"``, ``"floor"`` (relative noise plus an additive floor per entry, both estimated from the
        FRFs' line-to-line roughness: how H1 estimates behave; :mod:`frfid.engine.noisefloor`) or ``"relative"``
        (∝ |H|).
    robust
        Huber-reweighted fit and rejection of outlier lines (default True).
    bootstrap
        Number of block-bootstrap replicates over lines (default 0: none), reported in ``diagnostics``.
    seed
        Seed of the bootstrap (default 0).
    common_lines
        Use only the lines both states share; otherwise (default) their grids must match.
    extra_dofs
        Also form the matrices over every other DOF complete in both states (Ren & Beards' over-determination).
        Off by default: with this estimator the extra DOFs raised the scatter 1.5–3× in Monte Carlo
        (tests/engine_cases.py). The topology check of untouched entries uses them either way.
    calibration
        Relative standard uncertainty of the sensors' calibration shared by both states (default 0: none).
    calibration_connected, calibration_free
        A further, independent calibration uncertainty of one state only (default 0).
    type_b
        Any other declared relative standard uncertainty, on every parameter (default 0). The declared terms
        are combined with the statistical one into a total interval (:mod:`frfid.engine.budget`).
    bands
        Also estimate every connection per band: ``"third-octave"``, ``"octave"``, a comma list of band edges
        in Hz, a file of edges, or the parsed ``(kind, edges)`` of :func:`frfid.engine.bands.parse_bands`;
        None (default): no band estimates.
    covariance
        ``"empirical"`` (default: intervals from the fit's own residuals, :mod:`frfid.engine.hac`) or
        ``"model"`` (the noise model's sandwich with one noise scale and an AR(1) inflation).
    inverse
        ``"exact"`` (default) or a regularised inverse of the states, ``"tsvd:REL"`` (singular values below
        ``REL`` times the largest dropped) or ``"tikhonov:REL"`` — a diagnostic for ill-conditioned matrices: the
        run also fits with the exact inverse and reports how far the estimates moved
        (``diagnostics.inverse``), a bias the intervals do not include.
    force_noise
        The force channel's noise-to-signal power ratio ``S_nn / S_ff`` (0.001: noise 30 dB below the force),
        declared: every FRF is corrected for the H1 bias it causes (× (1 + ratio)). None (default): estimated
        from the coherence where the files carry it (:mod:`frfid.engine.h1bias`); 0: no correction.
    window
        The analysis window behind the FRFs where the files do not say: ``"hann"``, ``"flattop"``, ``"rect"``
        (or ``"none"``: no window, or a leakage-free excitation), ``"exponential:τ"`` (τ in s); None (default):
        as the files say, unknown otherwise (:mod:`frfid.engine.leakage`).
    """

    model: str = "kd"
    band: tuple[float, float] | None = None
    exclude: tuple[tuple[float, float], ...] = ()
    confidence: float = 0.95
    averages: int | None = None
    noise: str = "auto"
    robust: bool = True
    bootstrap: int = 0
    seed: int = 0
    common_lines: bool = False
    extra_dofs: bool = False
    calibration: float = 0.0
    calibration_connected: float = 0.0
    calibration_free: float = 0.0
    type_b: float = 0.0
    bands: str | tuple[str, tuple[float, ...]] | None = None
    covariance: str = "empirical"
    inverse: str = "exact"
    force_noise: float | None = None
    window: str | None = None

    @classmethod
    def build(cls, options: Options | None = None, **overrides: Any) -> Options:
        """``options`` (default: the defaults) with ``overrides`` by field name; ``uncertainty={term: u}`` sets
        the declared terms (:data:`TERMS`) at once. An unknown name is a :class:`TypeError`, as for a function."""
        base = options if options is not None else cls()
        if "uncertainty" in overrides:
            overrides.update(declared_terms(overrides.pop("uncertainty")))
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise TypeError(f"unknown engine option(s): {', '.join(unknown)} (known: {', '.join(sorted(names))})")
        if "exclude" in overrides:
            overrides["exclude"] = tuple(tuple(b) for b in overrides["exclude"])
        return replace(base, **overrides) if overrides else base

    def engine(self) -> Options:
        """The engine's own options (a subclass's extra fields dropped)."""
        return Options(**{f.name: getattr(self, f.name) for f in fields(Options)})

    @property
    def uncertainty(self) -> dict[str, float]:
        """The declared type-B terms that are non-zero, ``{term: relative standard uncertainty}``."""
        return {t: float(getattr(self, t)) for t in TERMS if getattr(self, t)}

    def check(self) -> None:
        """Refuse options no run can use (:class:`InputError` naming the option)."""
        if self.model not in MODELS and self.model != FRACTIONAL:
            raise InputError(f"unknown model {self.model!r} (expected one of {', '.join(MODELS)}, fractional)")
        if self.noise not in NOISE_MODELS:
            raise InputError(f"unknown noise model {self.noise!r} (expected {', '.join(NOISE_MODELS)})")
        if not 0.0 < self.confidence < 1.0:
            raise InputError(f"confidence must lie between 0 and 1, got {self.confidence:g}")
        if self.bootstrap < 0:
            raise InputError(f"bootstrap must be 0 (off) or a number of replicates, got {self.bootstrap}")
        for name, b in [("band", self.band)] * (self.band is not None) + [("exclude band", e) for e in self.exclude]:
            lo, hi = (float(v) for v in b)  # type: ignore[union-attr]
            if not (np.isfinite(lo) and np.isfinite(hi)) or lo >= hi:
                raise InputError(f"{name} {lo:g}–{hi:g} Hz is empty: give a lower and a higher frequency")
        declared_terms(self.uncertainty)
        if self.force_noise is not None and not (math.isfinite(float(self.force_noise)) and
                                                 0.0 <= float(self.force_noise) < 1.0):
            raise InputError(f"force noise must be a power ratio in [0, 1) (0.001 for noise 30 dB below the force), "
                             f"got {self.force_noise:g}")
        if self.window is not None:
            parse_window(self.window)
        if self.covariance not in COVARIANCES:
            raise ValueError(f"unknown covariance {self.covariance!r} (model or empirical)")
        try:
            Inverse.parse(self.inverse)
        except ValueError as exc:
            raise InputError(str(exc)) from None

    def band_spec(self) -> tuple[str, tuple[float, ...]] | None:
        """``bands`` parsed (:func:`frfid.engine.bandspec.parse_bands`), or None."""
        if self.bands is None or isinstance(self.bands, tuple):
            return self.bands
        return parse_bands(self.bands)

    def for_fit(self) -> Options:
        """The options of the linear fit: the fractional model is fitted on the per-band fit of a hysteretic run
        (third-octave bands unless ``bands`` says otherwise)."""
        if self.model != FRACTIONAL:
            return self
        return replace(self, model="hysteretic", bands=self.bands if self.bands is not None else ("third-octave", ()))


def declared_terms(terms: Mapping[str, float] | None) -> dict[str, float]:
    """Declared type-B terms validated (unknown names, negative or non-finite values are an :class:`InputError`);
    zero terms dropped."""
    out: dict[str, float] = {}
    for k, v in (terms or {}).items():
        if k not in TERMS:
            raise InputError(f"unknown uncertainty term {k!r} (known: {', '.join(TERMS)})")
        v = float(v)
        if not (math.isfinite(v) and 0.0 <= v < 1.0):
            raise InputError(f"uncertainty term {k} must be a relative standard uncertainty in [0, 1), got {v:g}")
        if v > 0:
            out[k] = v
    return out


def parse_force_noise(value: str | float) -> float:
    """A force noise-to-signal power ratio from ``0.001`` or ``"-30dB"`` (noise 30 dB below the force).

    Raises
    ------
    InputError
        Not a number, or not a ratio in [0, 1).
    """
    text = str(value).strip()
    try:
        if text.lower().endswith("db"):
            ratio = 10.0 ** (float(text[:-2]) / 10.0)
        else:
            ratio = float(text)
    except ValueError:
        raise InputError(f"force noise {value!r} is neither a power ratio (0.001) nor a level in dB (-30dB)") from None
    if not (math.isfinite(ratio) and 0.0 <= ratio < 1.0):
        raise InputError(f"force noise must be a power ratio in [0, 1) or a negative level in dB, got {value!r}")
    return ratio
