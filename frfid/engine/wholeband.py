"""Stage 6: the whole-band fit — screened, robust, with its covariance — and :class:`Fitted`, what every later
stage (parameters, diagnostics, checks, extensions) reads."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from frfid.engine.fit import MODELS, FitResult, LineStats, Model
from frfid.engine.hac import empirical_covariance
from frfid.engine.lines import Lines
from frfid.engine.noisemodel import NoiseChoice
from frfid.engine.options import Options
from frfid.engine.prepare import Problem
from frfid.engine.quantiles import t_ppf
from frfid.engine.scan import Scan
from frfid.engine.screen import MIN_LINES
from frfid.engine.screened import Screened, screened_fit
from frfid.errors import InputError


@dataclass
class Fitted:
    """A run after its whole-band fit: the inputs of every stage after it.

    Attributes
    ----------
    problem, noise, scan, lines, options
        The earlier stages' outputs and the run's options (the fractional model already turned into its
        hysteretic band fit, :meth:`frfid.engine.options.Options.for_fit`).
    model
        The parameter model fitted.
    screened
        The screened fit (:func:`frfid.engine.screened.screened_fit`).
    fit
        Its final fit, with the covariance the options ask for.
    reason
        Per aligned line, why it was left out (``""``: used; :data:`frfid.engine.result.REASONS`).
    cand
        Over ``lines.ok``: the lines the user's band, exclusions and singularity left.
    used
        Per aligned line: used in the fit (robust factor > 0).
    warnings
        The screening's warnings.
    """

    problem: Problem
    noise: NoiseChoice
    scan: Scan
    lines: Lines
    options: Options
    model: Model
    screened: Screened
    fit: FitResult
    reason: np.ndarray
    cand: np.ndarray
    used: np.ndarray
    warnings: list[str] = field(default_factory=list)

    @property
    def ok(self) -> np.ndarray:
        """Indices of the non-singular lines (rows of the per-line fit arrays)."""
        return self.lines.ok

    @property
    def stats(self) -> LineStats:
        """The final fit's line statistics (entries where linearisation fails weighted 0)."""
        return self.screened.stats

    @property
    def n_used(self) -> int:
        return int(self.used.sum())

    @property
    def s_bar(self) -> float:
        """The fit's noise scale, real and imaginary parts pooled (``Result.noise_scale``)."""
        return float(np.sqrt(0.5 * (self.fit.s_re**2 + self.fit.s_im**2)))

    @property
    def s_frf(self) -> float:
        """The noise scale the FRFs themselves show (second differences; 0 when unavailable)."""
        return float(np.sqrt(self.screened.s2_frf))

    @property
    def dof_t(self) -> float:
        """Degrees of freedom of the intervals: the effective lines less the parameters."""
        n_par = (len(self.model.re_names) + len(self.model.im_names)) * len(self.problem.connections)
        return max(self.fit.n_eff - n_par, 1.0)

    @property
    def tq(self) -> float:
        """Student-t quantile of the intervals at the run's confidence on :attr:`dof_t`."""
        return float(t_ppf(0.5 + self.options.confidence / 2.0, self.dof_t))


SAME_RTOL = 1e-9
"""Connected and free states whose inverses agree to this (relative to the connected state's) on every line used
hold the same measurement there."""


def refuse_identical(problem: Problem, sc: Scan, used: np.ndarray) -> None:
    """An :class:`InputError` when ``Zc`` is zero to :data:`SAME_RTOL` on every line used: the free state repeats
    the connected one there (it may differ at 0 Hz, at singular lines or outside the band), and a fit would
    report k = d = 0 with a zero-width interval."""
    if sc.zc is None or not problem.identity.two_states:
        return
    z, a = np.abs(sc.z[used]), np.abs(sc.zc[used])
    if a.size and np.all(z <= SAME_RTOL * np.maximum(a.max(axis=0, keepdims=True), np.finfo(float).tiny)):
        raise InputError(f"holds the same FRFs as the connected state ({problem.source}) on every line used (they "
                         "differ only at lines the fit leaves out: 0 Hz, singular lines, outside --band): the free "
                         "state must be measured without the connections", problem.fr.source)


def fit_whole_band(problem: Problem, noise: NoiseChoice, sc: Scan, lines: Lines, reason: np.ndarray,
                   options: Options) -> Fitted:
    """The screened robust fit of the candidate lines (``reason == ""``) and its covariance.

    Lines the screening finds sensitive and the robust step's outliers get their reason codes.

    Raises
    ------
    InputError
        Fewer than :data:`frfid.engine.screen.MIN_LINES` usable lines.
    """
    mdl = MODELS[options.model]
    ok = lines.ok
    cand = reason[ok] == ""
    warnings: list[str] = []
    scr = screened_fit(lines, mdl, cand, options.robust, warnings)
    fit = scr.fit
    if options.covariance == "empirical":
        fit = empirical_covariance(scr.stats, problem.patterns.B, mdl, fit, ok)
    if scr.active.sum() < MIN_LINES:
        raise InputError(f"only {int(scr.active.sum())} usable line(s) left after excluding sensitive lines: too "
                         "few for an estimate", problem.source)
    reason = reason.copy()
    sub = reason[ok]
    sub[scr.sens] = "sensitive"
    sub[fit.outlier & scr.active] = "outlier"
    reason[ok] = sub
    used = np.zeros(reason.size, bool)
    used[ok] = fit.h > 0
    if used.sum() < MIN_LINES:
        raise InputError(f"only {int(used.sum())} usable line(s): too few for an estimate", problem.source)
    refuse_identical(problem, sc, used)
    return Fitted(problem, noise, sc, lines, options, mdl, scr, fit, reason, cand, used, warnings)
