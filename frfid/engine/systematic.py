"""Estimated systematic (type-B) terms as the budget takes them: a profile of the change of ``Zc`` over the lines.

Kept apart from :mod:`frfid.engine.budget` so that the stages that form such terms (:mod:`frfid.engine.h1bias`,
:mod:`frfid.engine.leakage`, the scan) need nothing of the fit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Systematic:
    """A systematic term frfid estimates itself (type B).

    Attributes
    ----------
    name
        The term's name in the budget (``h1_bias_connected``, ``leakage``, …); terms of the same name are
        independent parts of it (one per force channel, say) and add in quadrature.
    dz
        Change of the touched entries of ``Zc`` on every line of the fit (``Lines.ok``) per standard uncertainty
        of the term, complex ``(n, T)``: one profile, fully correlated over the lines.
    """

    name: str
    dz: np.ndarray


def state_changes(z: np.ndarray, z_conn: np.ndarray, scale_conn: np.ndarray | float = 1.0,
                  scale_free: np.ndarray | float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """The change of the touched entries of ``Zc`` when the connected state's FRFs scale by ``1 + a`` and when
    the free state's scale by ``1 + b`` (``a``, ``b`` per line, ``(n,)``, or one number): ``δZc = −a H_c⁻¹``
    and ``+b H_f⁻¹`` (``H_f⁻¹ = H_c⁻¹ − Zc``), to first order."""
    a = np.asarray(scale_conn, dtype=float)
    b = np.asarray(scale_free, dtype=float)
    a = a[:, None] if a.ndim else a
    b = b[:, None] if b.ndim else b
    return -a * z_conn, b * (z_conn - z)
