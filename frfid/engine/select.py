"""Stage 4: which lines may take part — the user's band and exclusions, and the singular lines."""

from __future__ import annotations

import numpy as np

from frfid.engine.inputs import names
from frfid.engine.options import Options
from frfid.engine.prepare import Problem
from frfid.errors import InputError


def select_lines(problem: Problem, singular: np.ndarray, options: Options) -> np.ndarray:
    """Per line, why it is left out (``"band"``, ``"exclude"``, ``"singular"``) or ``""`` (a candidate).

    The fit later adds ``"sensitive"`` and ``"outlier"`` (:data:`frfid.engine.result.REASONS`).

    Raises
    ------
    InputError
        The band, the exclusions or singular matrices leave no line.
    """
    freq, source = problem.frequency, problem.source
    reason = np.full(freq.size, "", dtype=object)
    if options.band is not None:
        lo, hi = float(options.band[0]), float(options.band[1])
        reason[(freq < lo) | (freq > hi)] = "band"
        if (reason == "").sum() == 0:
            raise InputError(f"band {lo:g}–{hi:g} Hz leaves no frequency line (the data cover "
                             f"{freq[0]:g}–{freq[-1]:g} Hz)", source)
    for lo, hi in options.exclude:
        reason[(reason == "") & (freq >= float(lo)) & (freq <= float(hi))] = "exclude"
    if (reason == "").sum() == 0:
        raise InputError("the band and exclude options leave no frequency line", source)
    reason[(reason == "") & singular] = "singular"
    if (reason == "").sum() == 0:
        raise InputError(f"the FRF matrix over {names(problem.dofs)} is singular or not finite on every line used "
                         f"(with {problem.fr.source})", source)
    return reason
