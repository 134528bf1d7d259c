"""What both FRF writers (:mod:`frfid.io.hdf5`, :mod:`frfid.io.uff.write`) share: the factors that take SI
values back to file units, and the one way a written file is committed (:mod:`frfid.atomic`)."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from frfid.atomic import cannot_write, write_with
from frfid.dofunits import si_factors
from frfid.errors import InputError
from frfid.frf import FRFData
from frfid.units import Units


def file_factors(data: FRFData, units: Units, path: str | os.PathLike[str]) -> float | np.ndarray:
    """The factor(s) file → SI of ``data`` declared in ``units`` (:func:`frfid.dofunits.si_factors`); a file value
    is the SI value divided by its factor.

    Raises
    ------
    InputError
        When an entry at a rotational DOF has units that cannot be resolved (nothing is written).
    """
    factors, problems = si_factors(units, data.responses, data.references, data.quantity)
    if problems:
        raise InputError(f"cannot write entries in {', '.join(problems)}: the units of the rotational DOFs are not "
                         "known", path)
    return factors


def commit(path: str | os.PathLike[str], writer: Callable[[Path], None]) -> None:
    """Write a file through ``writer(tmp_path)`` and move it into place (:func:`frfid.atomic.write_with`).

    Notes
    -----
    :func:`~frfid.atomic.write_all` already turns an ``OSError`` of staging, writing or renaming (disk full,
    past ``ulimit -f``, permission) into an :class:`InputError` naming the file; the one it lets through is a
    ``BrokenPipeError`` from stdout, which the command layer ends quietly (exit 141). The writers have always
    turned that one into an :class:`InputError` as well, and still do: ``frfid convert x.uff - --to uff58 | true``
    says ``-: cannot write: Broken pipe`` (exit 2), where ``frfid identify ... -o - | true`` exits 141.
    """
    try:
        write_with(path, writer)
    except OSError as exc:
        raise cannot_write(exc, path) from None
