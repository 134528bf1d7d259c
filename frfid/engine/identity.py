"""Which identity turns the two states' FRFs into connection dynamic stiffness, line by line.

The standard one is ``Zc = H_conn⁻¹ − H_free⁻¹`` over the connections' DOFs (docs/method.md, "The identity"). The
in-situ estimator (:mod:`frfid.engine.insitu`) and the joints' coupling check (:mod:`frfid.engine.joints`) supply
their own by subclassing :class:`Identity`; everything else of :func:`frfid.engine.identify` (weights, screening,
the fit, intervals, diagnostics) is shared.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from frfid.engine.connections import Connection, Patterns, build_patterns
from frfid.engine.stiffness import EXACT, Inverse, LineQuantities, invert, line_quantities


class Identity:
    """The standard identity ``Zc = H_conn⁻¹ − H_free⁻¹`` over the connections' DOFs (docs/method.md §2).

    A subclass changes which DOFs and entries are used and how the per-line quantities are formed, and keeps
    everything else of :func:`frfid.engine.identify` (weights, screening, the fit, intervals, diagnostics).
    """

    two_states: bool = True
    """The per-line quantities are the difference of two measured states' inverses (the set-up checks of a pair of
    states — swapped, a scale factor between them, the same measurement twice — apply)."""

    def dof_sets(self, conn_dofs: list, check_dofs: list) -> tuple[list, list]:
        """The estimation and check DOF sets, from the connection DOFs and every complete DOF."""
        return conn_dofs, check_dofs

    def patterns(self, conns: Sequence[Connection], dofs: Sequence) -> Patterns:
        """The connections' patterns over a DOF set (the entries used and the untouched ones checked)."""
        return build_patterns(conns, dofs)

    def lines(self, Hc: np.ndarray, Hf: np.ndarray, Uc: np.ndarray, Uf: np.ndarray, patterns: Patterns,
              check: Patterns, est: np.ndarray, inverse: Inverse = EXACT) -> LineQuantities:
        """Per-line quantities of one chunk (:func:`frfid.engine.stiffness.line_quantities`)."""
        return line_quantities(Hc, Hf, Uc, Uf, patterns, check, est, inverse)


    def bias(self, Hc: np.ndarray, Hf: np.ndarray, bc: np.ndarray, bf: np.ndarray, patterns: Patterns,
             est: np.ndarray) -> np.ndarray:
        """First-order change of the touched entries when the (symmetrised) FRF matrices ``Hc``, ``Hf`` over the
        check DOFs change by ``bc``, ``bf``: ``δ(H⁻¹) = −H⁻¹ δH H⁻¹`` in each state, complex ``(n, T)``."""
        ix = np.ix_(est, est)
        tk, tl = patterns.touched[:, 0], patterns.touched[:, 1]
        out = np.zeros((Hc.shape[0], tk.size), complex)
        for H, b, sign in ((Hc, bc, -1.0), (Hf, bf, 1.0)):
            Z, bad, _ = invert(H[:, ix[0], ix[1]])
            dZ = -np.matmul(np.matmul(Z, b[:, ix[0], ix[1]]), Z)
            d = sign * dZ[:, tk, tl]
            d[bad] = 0.0
            out += d
        return out


STANDARD = Identity()
