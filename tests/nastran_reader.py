"""pyNastran's BDF reader for the export tests (a test oracle: pyNastran is in the ``dev`` extra, never runtime).

pyNastran 1.4.1 (the newest release on PyPI) declares ``numpy<2`` and calls ``np.in1d``, which numpy 2.4
removed; frfid's test environment runs numpy 2.x. ``np.in1d(a, b)`` is ``np.isin(a, b).ravel()`` (numpy's own
deprecation note), so the alias below restores it for pyNastran's reader; nothing of frfid uses it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

if not hasattr(np, "in1d"):  # numpy >= 2.4
    def _in1d(a: Any, b: Any, assume_unique: bool = False, invert: bool = False) -> np.ndarray:
        return np.isin(np.ravel(a), b, assume_unique=assume_unique, invert=invert)

    setattr(np, "in1d", _in1d)  # noqa: B010  (the name numpy removed, for pyNastran alone)

from pyNastran.bdf.bdf import BDF  # after the alias it needs


def read_bdf(path: str | Path) -> BDF:
    """A deck read by pyNastran without cross-referencing (the GRIDs are the FE model's, not in the deck)."""
    model = BDF(debug=None, log=None)
    model.read_bdf(str(path), xref=False, punch=True, validate=True)
    return model


def dmig_matrix(model: BDF, name: str) -> dict[tuple[tuple[int, int], tuple[int, int]], float]:
    """A symmetric DMIG as ``{(row, col): value}`` over (grid, component), both triangles filled."""
    m = model.dmig[name]
    out: dict[tuple[tuple[int, int], tuple[int, int]], float] = {}
    for gj, gi, v in zip(m.GCj, m.GCi, m.Real, strict=True):
        col, row = (int(gj[0]), int(gj[1])), (int(gi[0]), int(gi[1]))
        assert (row, col) not in out, f"{name}: term {row}-{col} given twice"
        out[(row, col)] = float(v)
        out[(col, row)] = float(v)
    return out
