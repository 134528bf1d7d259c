"""Shared fixtures: small simulated datasets with a known truth, written as real files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from frfid.simulate import Structure, add_noise, steel_bar, to_frfdata
from frfid.units import make_units

TRUTH = {"3Z+": (2.0e5, 40.0), "9Z+": (5.0e5, 80.0)}
"""Grounded spring–dampers of the ``two_mounts`` fixture: DOF -> (k N/m, d N s/m)."""


def two_mounts(noise: float = 0.01, seed: int = 7, n_lines: int = 400):
    """Connected and free :class:`FRFData` of a bar on two grounded spring–dampers (DOFs 3Z+, 9Z+)."""
    s = Structure([steel_bar(n_elements=10)])
    for dof, (k, d) in TRUTH.items():
        s.ground(dof, k, d)
    f = np.linspace(5.0, 800.0, n_lines)
    rng = np.random.default_rng(seed)
    dofs = list(TRUTH)
    out = []
    for name, st in (("conn", s), ("free", s.without_connections())):
        H = add_noise(st.receptance(f, dofs), noise, rng) if noise else st.receptance(f, dofs)
        out.append(to_frfdata(f, H, dofs, source=name))
    return out


SLOW_TIMEOUT = 3600
"""Seconds a ``slow`` test may take before it fails as hung (the fast tests' limit is ``timeout`` in
pyproject.toml)."""


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.get_closest_marker("slow") is not None and item.get_closest_marker("timeout") is None:
            item.add_marker(pytest.mark.timeout(SLOW_TIMEOUT))


@pytest.fixture(scope="session")
def mounts_files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The two-mount case written as frfid HDF5 and UFF58 files."""
    from frfid.io import write

    d = tmp_path_factory.mktemp("mounts")
    conn, free = two_mounts()
    paths = {"conn_h5": d / "conn.h5", "free_h5": d / "free.h5", "conn_uff": d / "conn.uff",
             "free_uff": d / "free.uff"}
    write(conn, paths["conn_h5"])
    write(free, paths["free_h5"])
    write(conn, paths["conn_uff"])
    write(free, paths["free_uff"])
    return paths


@pytest.fixture(scope="session")
def inch_files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A bar on one grounded spring of 1000 lbf/in, receptance in in/lbf (UFF58)."""
    from frfid.io import write
    from frfid.simulate import paper_beam

    d = tmp_path_factory.mktemp("inch")
    s = paper_beam(n_elements=12)
    f = np.arange(1, 641) * 1.0
    units = make_units("in", "lbf", "receptance")
    paths = {}
    for name, st in (("conn", s), ("free", s.without_connections())):
        paths[name] = d / f"{name}.uff"
        write(to_frfdata(f, st.receptance(f, ["1Z+"]), ["1Z+"], units=units), paths[name])
    return paths
