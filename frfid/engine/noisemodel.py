"""Stage 2: which noise model the run uses (carried variances, repeats, coherence, floor or relative), and what it
needs."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from frfid.engine.noisefloor import floor_coefficients
from frfid.engine.options import Options
from frfid.engine.prepare import Problem
from frfid.errors import InputError

DEFAULT_AVERAGES = 10
"""Number of averages assumed for the coherence noise model when neither the files nor the caller say."""


@dataclass
class NoiseChoice:
    """The noise model of a run.

    Attributes
    ----------
    name
        ``"variance"``, ``"repeats"``, ``"coherence"``, ``"floor"`` or ``"relative"``.
    floor_coefs
        Per state, the floor model's coefficients (:func:`frfid.engine.noisefloor.floor_coefficients`); None
        for the other models.
    circularity
        The floor model's out-of-phase share of the FRFs' line-to-line scatter (1 for the other models).
    averages
        Number of averages per state (``"connected"``, ``"free"``) for the coherence model, of repeated runs for
        the repeats model (1 otherwise).
    notices, warnings
        What the choice tells the user.
    """

    name: str
    floor_coefs: dict[str, tuple[np.ndarray, np.ndarray, float]] | None = None
    circularity: float = 1.0
    averages: dict[str, float] = field(default_factory=lambda: {"connected": 1.0, "free": 1.0})
    notices: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def coherence(self) -> bool:
        return self.name == "coherence"

    @property
    def variance(self) -> bool:
        """The entries' own variances, carried by the data (``FRFData.variance``)."""
        return self.name == "variance"

    @property
    def repeats(self) -> bool:
        """The scatter of repeated records (``FRFData.records``)."""
        return self.name == "repeats"

    @property
    def absolute(self) -> bool:
        """The model predicts the noise's size, not only its shape (coherence, carried variances, repeated
        records): the fit's noise scale is then ≈ 1 when the prediction is right, not a relative noise level ε."""
        return self.name in ("coherence", "variance", "repeats")


def choose_noise(problem: Problem, options: Options) -> NoiseChoice:
    """The noise model ``options.noise`` asks for, given what the files carry.

    ``auto`` takes the variances the data carry (``FRFData.variance``: a virtual-point transformation propagates
    the measured channels' noise) when both states carry them for every FRF used, else the repeats model when both
    states hold repeated records (their scatter is the most direct evidence of the noise), else the coherence
    model when both states carry coherence for every FRF used, else the floor model; the floor model falls back
    to the relative one when the FRFs change shape between neighbouring lines on too many lines for their noise
    floor to be estimated (said in a notice).

    Raises
    ------
    InputError
        ``variance`` or ``coherence`` asked for and a state lacks it for some FRF used.
    """
    conn, fr, dofs = problem.conn, problem.fr, problem.check_dofs
    var_ok = conn.has_variance(dofs) and fr.has_variance(dofs)
    if options.noise == "variance" and not var_ok:
        which = [s.source for s in (conn, fr) if not s.has_variance(dofs)]
        raise InputError(f"noise model 'variance' needs the noise variance of every FRF used (a virtual-point "
                         f"transformation gives it); {', '.join(which)} has none for some of them")
    if options.noise == "variance" or (options.noise == "auto" and var_ok):
        return NoiseChoice("variance")
    coh_ok = conn.has_coherence(dofs) and fr.has_coherence(dofs)
    runs = {"connected": conn.runs, "free": fr.runs}
    if options.noise == "repeats" and min(runs.values()) < 2:
        which = [s.source for s in (conn, fr) if s.runs < 2]
        raise InputError(f"noise model 'repeats' needs repeated records of both states; {', '.join(which)} has "
                         "none (several runs in one file, or --repeat / --repeat-free)")
    if options.noise in ("auto", "repeats") and min(runs.values()) >= 2:
        out = NoiseChoice("repeats")
        out.averages = {k: float(v) for k, v in runs.items()}
        out.notices.append(f"noise from the scatter of the repeated runs ({runs['connected']} of the connected, "
                           f"{runs['free']} of the free state): {2 * (min(runs.values()) - 1)} degrees of freedom "
                           "per line and entry")
        return out
    notices = []
    if options.noise == "auto" and max(runs.values()) >= 2:
        notices.append("repeated runs of one state only: the noise model does not use them (repeat both states)")
    if options.noise == "coherence" and not coh_ok:
        which = [s.source for s in (conn, fr) if not s.has_coherence(dofs)]
        raise InputError(f"noise model 'coherence' needs coherence for every FRF used; {', '.join(which)} "
                         "has none for some of them")
    name = "coherence" if (options.noise == "coherence" or (options.noise == "auto" and coh_ok)) else \
        ("relative" if options.noise == "relative" else "floor")
    out = NoiseChoice(name, notices=notices)
    if name == "floor":
        out.floor_coefs, out.circularity = floor_coefficients({"connected": conn, "free": fr}, dofs)
        if out.floor_coefs is None:
            out.name = "relative"
            out.notices.append("the FRFs change shape between neighbouring lines on many lines (line spacing coarse "
                               "for their resonances): their noise floor cannot be estimated, relative noise "
                               "assumed")
    if name == "coherence":
        for key, st in (("connected", conn), ("free", fr)):
            n_ = options.averages if options.averages is not None else st.averages()
            if n_ is None:
                n_ = DEFAULT_AVERAGES
                out.warnings.append(f"number of averages of {st.source} unknown: {DEFAULT_AVERAGES} assumed for the "
                                    "coherence noise model (only the reported noise scale depends on it)")
            out.averages[key] = float(n_)
    return out
