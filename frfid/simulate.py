"""Simulated test data with a known truth: FE beams on springs and dampers, and the source paper's modal series.

Used by the tests, the validation runs and ``make sample-data``. Any consistent unit system works (SI, or
inch–lbf–s for the paper's example); :func:`to_frfdata` converts to frfid's SI data model.

Example
-------
>>> beam = Beam.tube(length=75.0, od=2.0, id=1.75, E=30e6, rho=5.2827e-4, n_elements=20)  # in, lbf, s
>>> s = Structure([beam])
>>> s.ground("1Z+", k=1000.0)
>>> H = s.receptance(np.linspace(1, 600, 500), ["1Z+", "11Z+"])   # in/lbf, shape (500, 2, 2)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Union

import numpy as np

from frfid.dof import DOF, parse_dof
from frfid.dofunits import factor_matrix, uniform
from frfid.frf import FRFData
from frfid.units import SI_RESPONSE, Units, make_units


@dataclass
class Beam:
    """Euler–Bernoulli beam in one plane: transverse displacement ``Z`` and rotation ``RY`` at each node.

    Parameters
    ----------
    length
        Beam length.
    EI
        Bending stiffness (Young's modulus times second moment of area).
    rho_a
        Mass per unit length.
    n_elements
        Number of equal elements; nodes are numbered ``first_node`` … ``first_node + n_elements``.
    first_node
        Number of the node at the beam's start.
    rayleigh
        ``(alpha, beta)``: damping matrix ``alpha M + beta K`` of the bare beam.
    """

    length: float
    EI: float
    rho_a: float
    n_elements: int = 20
    first_node: int = 1
    rayleigh: tuple[float, float] = (0.0, 0.0)

    @classmethod
    def tube(cls, length: float, od: float, id: float, E: float, rho: float, **kw: object) -> Beam:
        """A circular tube of outer / inner diameters ``od`` / ``id``, modulus ``E`` and density ``rho``."""
        area = np.pi / 4 * (od**2 - id**2)
        inertia = np.pi / 64 * (od**4 - id**4)
        return cls(length, E * inertia, rho * area, **kw)  # type: ignore[arg-type]

    @property
    def nodes(self) -> list[int]:
        return list(range(self.first_node, self.first_node + self.n_elements + 1))

    @property
    def dofs(self) -> list[DOF]:
        return [DOF(n, d) for n in self.nodes for d in ("Z", "RY")]

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Stiffness, mass and damping matrices ``(K, M, D)`` over :attr:`dofs`."""
        le = self.length / self.n_elements
        k = self.EI / le**3 * np.array([[12, 6 * le, -12, 6 * le], [6 * le, 4 * le**2, -6 * le, 2 * le**2],
                                        [-12, -6 * le, 12, -6 * le], [6 * le, 2 * le**2, -6 * le, 4 * le**2]])
        m = self.rho_a * le / 420 * np.array([[156, 22 * le, 54, -13 * le],
                                              [22 * le, 4 * le**2, 13 * le, -3 * le**2],
                                              [54, 13 * le, 156, -22 * le],
                                              [-13 * le, -3 * le**2, -22 * le, 4 * le**2]])
        n = 2 * (self.n_elements + 1)
        K = np.zeros((n, n))
        M = np.zeros((n, n))
        for e in range(self.n_elements):
            s = slice(2 * e, 2 * e + 4)
            K[s, s] += k
            M[s, s] += m
        a, b = self.rayleigh
        return K, M, a * M + b * K


def steel_bar(first_node: int = 1, length: float = 1.0, n_elements: int = 20, width: float = 0.04,
              height: float = 0.01) -> Beam:
    """A rectangular steel bar (E = 210 GPa, 7850 kg/m³), bending about its thin side, light Rayleigh damping.

    Parameters
    ----------
    first_node
        Number of the node at the bar's start.
    length, width, height
        Bar length and cross-section, m (default a 1 m, 40 × 10 mm bar).
    n_elements
        Number of beam elements.
    """
    return Beam(length, 210e9 * width * height**3 / 12, 7850 * width * height, n_elements=n_elements,
                first_node=first_node, rayleigh=(0.5, 2e-6))


StiffnessLaw = Union[Callable[[np.ndarray], np.ndarray], np.ndarray]  # noqa: UP007
"""A frequency-dependent complex stiffness: ``k(ω)`` (ω in rad/s, N/m complex) or an array with one value per
frequency line of the grid :meth:`Structure.receptance` is called with."""


def fractional_zener(k0: float, k_inf: float, tau: float, alpha: float) -> Callable[[np.ndarray], np.ndarray]:
    """The fractional-derivative Zener law ``k(ω) = (k0 + k∞ (iωτ)^α) / (1 + (iωτ)^α)``.

    Parameters
    ----------
    k0, k_inf
        Static and high-frequency stiffness, N/m (``k_inf > k0`` for a material that stiffens).
    tau
        Relaxation time, s.
    alpha
        Fractional order, ``0 < alpha ≤ 1`` (1: the classical standard linear solid).

    Returns
    -------
    ``k(omega)``: complex N/m at angular frequencies ``omega`` (rad/s).
    """

    def law(omega: np.ndarray) -> np.ndarray:
        x = (1j * np.asarray(omega, dtype=float) * tau) ** alpha
        return (k0 + k_inf * x) / (1.0 + x)

    return law


def kelvin_voigt(k: float, d: float) -> Callable[[np.ndarray], np.ndarray]:
    """A constant spring–damper as a stiffness law: ``k(ω) = k + iωd`` (N/m, N s/m)."""
    return lambda omega: k + 1j * np.asarray(omega, dtype=float) * d


@dataclass
class Structure:
    """One or more beams (substructures) with grounded and pair connections of known stiffness and damping.

    A connection's stiffness may be a constant ``k`` (with damping ``d`` and mass ``m``), or frequency-dependent:
    a :data:`StiffnessLaw` (callable ``k(ω)`` or per-line array) added to the dynamic stiffness at each line
    (:attr:`dynamic`); :meth:`matrices` holds the constant parts only.
    """

    beams: Sequence[Beam]
    grounded: list[tuple[DOF, float, float, float]] = field(default_factory=list)
    pairs: list[tuple[DOF, DOF, float, float, float]] = field(default_factory=list)
    dynamic: list[tuple[tuple[DOF, ...], StiffnessLaw]] = field(default_factory=list)

    @property
    def dofs(self) -> list[DOF]:
        out = [d for b in self.beams for d in b.dofs]
        if len(set(out)) != len(out):
            raise ValueError("beams share node numbers; give each a distinct first_node")
        return out

    def ground(self, dof: str | DOF, k: float | StiffnessLaw, d: float = 0.0, m: float = 0.0) -> Structure:
        """Add a spring ``k``, damper ``d`` (and mass ``m``) from ``dof`` to ground.

        ``k`` may be a :data:`StiffnessLaw` (e.g. :func:`fractional_zener`): complex N/m per line, added to
        ``d`` and ``m``'s terms.
        """
        if callable(k) or np.ndim(k) > 0:
            self.dynamic.append(((parse_dof(dof),), k))  # type: ignore[arg-type]
            k = 0.0
        self.grounded.append((parse_dof(dof), float(k), d, m))  # type: ignore[arg-type]
        return self

    def pair(self, a: str | DOF, b: str | DOF, k: float | StiffnessLaw, d: float = 0.0,
             m: float = 0.0) -> Structure:
        """Add a spring–damper between two DOFs (``m`` adds k − ω²m dynamic stiffness between them).

        ``k`` may be a :data:`StiffnessLaw`, as for :meth:`ground`.
        """
        if callable(k) or np.ndim(k) > 0:
            self.dynamic.append(((parse_dof(a), parse_dof(b)), k))  # type: ignore[arg-type]
            k = 0.0
        self.pairs.append((parse_dof(a), parse_dof(b), float(k), d, m))  # type: ignore[arg-type]
        return self

    def without_connections(self) -> Structure:
        """The same beams with no connections (the 'free' state)."""
        return Structure(self.beams)

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Assembled ``(K, M, D)`` over :attr:`dofs`, connections included."""
        blocks = [b.matrices() for b in self.beams]
        n = sum(blk[0].shape[0] for blk in blocks)
        K, M, D = (np.zeros((n, n)) for _ in range(3))
        o = 0
        for k, m, d in blocks:
            s = slice(o, o + k.shape[0])
            K[s, s], M[s, s], D[s, s] = k, m, d
            o += k.shape[0]
        index = {d: i for i, d in enumerate(self.dofs)}
        for dof, k, d, m in self.grounded:
            i = index[dof]
            K[i, i] += k
            D[i, i] += d
            M[i, i] += m
        for a, b, k, d, m in self.pairs:
            i, j = index[a], index[b]
            for mat, val in ((K, k), (D, d), (M, m)):
                mat[i, i] += val
                mat[j, j] += val
                mat[i, j] -= val
                mat[j, i] -= val
        return K, M, D

    def receptance(self, frequency_hz: np.ndarray, dofs: Sequence[str | DOF], chunk: int = 2048) -> np.ndarray:
        """Receptance matrix over ``dofs`` at each frequency (Hz), shape ``(n_lines, m, m)``."""
        K, M, D = self.matrices()
        index = {d: i for i, d in enumerate(self.dofs)}
        sel = [index[parse_dof(d)] for d in dofs]
        w = 2 * np.pi * np.asarray(frequency_hz, dtype=float)
        rhs = np.zeros((K.shape[0], len(sel)))
        rhs[sel, np.arange(len(sel))] = 1.0
        out = np.empty((w.size, len(sel), len(sel)), dtype=complex)
        laws = []
        for dofs_e, law in self.dynamic:
            kw = np.asarray(law(w) if callable(law) else law, dtype=complex).reshape(-1)
            if kw.size != w.size:
                raise ValueError(f"stiffness array has {kw.size} values for {w.size} frequency lines")
            laws.append(([index[d] for d in dofs_e], kw))
        for start in range(0, w.size, chunk):
            ww = w[start:start + chunk, None, None]
            Z = K[None] + 1j * ww * D[None] - ww**2 * M[None]
            for ix, kw in laws:
                kk = kw[start:start + chunk]
                if len(ix) == 1:
                    Z[:, ix[0], ix[0]] += kk
                else:
                    i, j = ix
                    Z[:, i, i] += kk
                    Z[:, j, j] += kk
                    Z[:, i, j] -= kk
                    Z[:, j, i] -= kk
            X = np.linalg.solve(Z, np.broadcast_to(rhs, (ww.shape[0], *rhs.shape)))
            out[start:start + chunk] = X[:, sel, :]
        return out


# ---------------------------------------------------------------------- the source paper's example
PAPER_K = 1000.0
"""The paper's connection stiffness, lbf/in."""

_PAPER_CONN = [(0.0, 1e-5), (6.342734, 257.7124), (11.51112, 638.2883), (10.57203, 1505.402), (9.988351, 2884.47),
               (9.628159, 4725.742), (9.292601, 7015.026), (8.921628, 9743.036), (8.492523, 12901.36),
               (7.99677, 16480.76), (7.434394, 20469.23)]
_PAPER_FREE = [(3.980242, 1e-5), (9.20543, 1e-5), (9.964013, 536.2135), (9.851579, 1470.308), (9.694061, 2867.631),
               (9.482751, 4716.072), (9.210876, 7008.923), (8.871694, 9738.974), (8.460328, 12898.58),
               (7.975309, 16478.82), (7.419817, 20467.88)]


def paper_modal_series(omega: np.ndarray, state: str, resonance_error: tuple[int, float] | None = None) -> np.ndarray:
    """The paper's eq. (15) point receptance, in/lbf, at angular frequencies ``omega`` (rad/s).

    Parameters
    ----------
    omega
        Angular frequencies, rad/s.
    state
        ``"connected"`` (k = 1000 lbf/in) or ``"free"``.
    resonance_error
        ``(mode, fraction)``: shift the natural frequency of the ``mode``-th non-rigid mode (1-based) by a
        fraction, as in the paper's Fig. 5 (e.g. ``(1, 0.01)``).
    """
    terms = _PAPER_CONN if state == "connected" else _PAPER_FREE
    rigid = 1 if state == "connected" else 2
    w = np.asarray(omega, dtype=float)
    h = np.zeros(w.shape)
    for i, (phi, wn) in enumerate(terms):
        if resonance_error is not None and i - rigid + 1 == resonance_error[0]:
            wn = wn * (1.0 + resonance_error[1])
        h += phi**2 / (wn**2 - w**2)
    return h


def paper_beam(k: float = PAPER_K, n_elements: int = 24) -> Structure:
    """The paper's steel tube (OD 2.00 in, ID 1.75 in, 75 in, E = 30e6 psi) on a grounded spring at node 1.

    Units inch, lbf, s. A light Rayleigh damping keeps resonances finite.
    """
    beam = Beam.tube(75.0, 2.0, 1.75, 30e6, 5.2827e-4, n_elements=n_elements, rayleigh=(0.0, 2e-6))
    return Structure([beam]).ground("1Z+", k)


# ---------------------------------------------------------------------- noise and data model
def add_noise(H: np.ndarray, level: float, rng: np.random.Generator, kind: str = "complex") -> np.ndarray:
    """Contaminate FRFs with relative noise.

    Parameters
    ----------
    H
        FRFs (any shape).
    level
        ``"complex"``: std of ``|δH| / |H|`` (circular complex Gaussian);
        ``"magnitude"``: the paper's uniform magnitude error, ``H (1 + α)``, ``|α| ≤ level``.
    """
    if kind == "magnitude":
        return H * (1.0 + rng.uniform(-level, level, H.shape))
    if kind == "complex":
        n = (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)) / np.sqrt(2.0)
        return H * (1.0 + level * n)
    raise ValueError(f"unknown noise kind {kind!r}")


def noise_with_coherence(H: np.ndarray, level: float, floor: float, averages: int,
                         rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Measurement-like noise and the coherence that goes with it.

    The noise std is ``sqrt(level² |H|² + floor²)`` (relative part plus a noise floor that dominates near
    antiresonances). The coherence is the one an H1 estimate from ``averages`` averages reports alongside the
    *noisy* FRF ``Ĥ``: ``γ² = |Ĥ|² / (|Ĥ|² + n_avg σ²)``, so that Bendat & Piersol's
    ``(1 − γ²) / (γ² n_avg) |Ĥ|²`` gives back ``σ²`` (from measured data, ``(1 − γ̂²)/γ̂² |Ĥ|²`` estimates the
    noise-to-input spectral ratio whatever ``|H|``; computing ``γ²`` from the exact ``H`` instead would make
    floor-dominated lines look far noisier than they are).

    The relative part is what noise on the force channel gives an H1 estimate: a random error of relative variance
    ``ε / n_avg`` with ``ε = n_avg level²`` the force noise-to-signal power ratio, which H1 never has without its
    bias — the estimate is low by ``1 + ε`` (:mod:`frfid.engine.h1bias`). The returned FRF carries that bias, as an
    analyser's would.
    """
    var = level**2 * np.abs(H) ** 2 + floor**2
    n = (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)) * np.sqrt(var / 2.0)
    Hn = H / (1.0 + averages * level**2) + n
    p = np.abs(Hn) ** 2
    coh = p / np.maximum(p + averages * var, 1e-300)
    return Hn, coh


def to_frfdata(frequency_hz: np.ndarray, H: np.ndarray, dofs: Sequence[str | DOF], *, quantity: str = "receptance",
               units: Units | None = None, coherence: np.ndarray | None = None, source: str = "<simulated>",
               averages: int | None = None, window: str | None = "rect") -> FRFData:
    """Wrap a simulated receptance matrix (in ``units``, default SI) as :class:`FRFData` of a quantity.

    ``H`` is receptance in file units; it is converted to SI and to ``quantity`` (mobility jωH, accelerance
    −ω²H); ``units`` names the file units for that quantity (e.g. ``make_units("in", "lbf", "receptance")``).
    Entries at rotational DOFs are in the units' angle (rad) per force, length per moment (force × length), or
    angle per moment, and convert per entry (:mod:`frfid.dofunits`). ``window``: the analysis window behind
    the FRFs (``FRFData.window``); simulated transfer functions have none (``"rect"``: nothing smoothed them),
    an estimate from simulated frames has its own (:mod:`frfid.shaker`), None leaves it unknown.
    """
    units = units or make_units(SI_RESPONSE[quantity], "N", quantity)
    w = 2 * np.pi * np.asarray(frequency_hz, dtype=float)[:, None, None]
    factor = {"receptance": 1.0, "mobility": 1j * w, "accelerance": -(w**2)}[quantity]
    dofs = tuple(parse_dof(d) for d in dofs)
    to_si: float | np.ndarray = units.to_si
    if not uniform(units, dofs, dofs):  # rotational DOFs: radians, and moments in force x length
        to_si, problems = factor_matrix(units, dofs, dofs, quantity)
        if problems:
            raise ValueError(f"units of rotational entries not known: {', '.join(problems)}")
    return FRFData(np.asarray(frequency_hz, float), H * factor * to_si, dofs, dofs, quantity, units,
                   coherence, source, "memory", [], averages, window=window)
