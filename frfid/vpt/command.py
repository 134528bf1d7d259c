"""``frfid vpt``: measured channel FRFs plus geometry → virtual-point FRFs (UFF or HDF5) and their consistency.

A thin layer over :func:`run_vpt` (which a notebook can call the same way); the lead registers it in
``frfid/cli.py`` with ``main.add_command(vpt_command)``. Only click is imported at module level.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import click

from frfid.errors import InputError


def parse_vp(text: str, length_unit: str | None = None) -> Any:
    """``NODE:X,Y,Z`` with optional ``:r=RADIUS`` and ``:nodes=LIST`` (``101-103,111``) → a VirtualPoint."""
    import numpy as np

    from frfid.io.geometry_table import _members
    from frfid.units import length_factor
    from frfid.vpt.geometry import VirtualPoint

    parts = [p.strip() for p in text.split(":")]
    if len(parts) < 2 or not parts[0].isdigit():
        raise InputError(f"--vp {text}: expected NODE:X,Y,Z[:r=RADIUS][:nodes=LIST], e.g. 100:0,0,0:r=0.05")
    f = 1.0
    if length_unit:
        lf = length_factor(length_unit)
        if lf is None:
            raise InputError(f"--length-unit {length_unit!r} not recognised")
        f = lf
    try:
        pos = np.array([float(v) for v in parts[1].split(",")]) * f
    except ValueError:
        raise InputError(f"--vp {text}: position {parts[1]!r} is not three numbers X,Y,Z") from None
    if pos.shape != (3,) or not np.isfinite(pos).all():
        raise InputError(f"--vp {text}: position {parts[1]!r} is not three numbers X,Y,Z")
    radius, members = None, None
    for extra in parts[2:]:
        m = re.fullmatch(r"(r|radius|nodes)=(.+)", extra)
        if not m:
            raise InputError(f"--vp {text}: {extra!r} is neither r=RADIUS nor nodes=LIST")
        if m.group(1) == "nodes":
            members = _members(m.group(2), f"--vp {text}", None)
        else:
            try:
                radius = float(m.group(2)) * f
            except ValueError:
                raise InputError(f"--vp {text}: radius {m.group(2)!r} is not a number") from None
            if not radius > 0:
                raise InputError(f"--vp {text}: radius must be positive")
    return VirtualPoint(int(parts[0]), pos, radius, "", members)


@dataclass
class VPTRun:
    """What :func:`run_vpt` did for one measured file."""

    source: str
    result: Any

    def to_dict(self) -> dict[str, Any]:
        r = self.result
        return {"source": self.source, "dofs": [d.name for d in r.data.responses],
                "references": [d.name for d in r.data.references], "transformation": r.summary(),
                "consistency": r.consistency.to_dict() if r.consistency is not None else None}


def run_vpt(measured: Sequence[str | os.PathLike[str]], geometry: Sequence[str | os.PathLike[str]], *,
            vps: Sequence[str] = (), length_unit: str | None = None, require_all: bool = False,
            noise: str | None = None, averages: int | None = None, quantity: str | None = None) -> list[VPTRun]:
    """Read measured FRF files and geometry, transform each to its virtual points.

    Parameters
    ----------
    measured
        FRF files (sensor channels × impacts), one state each.
    geometry
        Geometry files (UFF, HDF5, CSV, TOML), merged; may be the measured files themselves (UFF with 2411).
    vps
        ``--vp`` texts; default the geometry's virtual points.
    length_unit
        Unit of UFF coordinates without a dataset 164 and of ``vps`` positions.
    require_all
        Refuse a virtual point whose channels cannot determine all 6 DOFs.
    noise, averages
        Noise model of the measured FRFs (``coherence``, ``floor``, ``relative:LEVEL``), propagated to the VP
        FRFs' variance; the number of averages for the coherence model.
    quantity
        Quantity of the measured files when they do not say.
    """
    from frfid.io import read
    from frfid.io.geometry import read_geometry
    from frfid.vpt.noise import measured_variance, parse_noise
    from frfid.vpt.transformation import transform

    geo = read_geometry(*geometry, length_unit=length_unit)
    points = [parse_vp(t, length_unit) for t in vps] or None
    model, level = parse_noise(noise)
    out = []
    for path in measured:
        data = read(path, quantity=quantity)
        var = None if model is None else measured_variance(data, model, level, averages)
        result = transform(data, geo, points, require_all=require_all, variance=var)
        out.append(VPTRun(os.fspath(path), result))
    return out


def summary_text(runs: Sequence[VPTRun]) -> str:
    """The plain-text summary printed by ``frfid vpt``."""
    import numpy as np

    lines = []
    for run in runs:
        r = run.result
        lines.append(f"{run.source}: {len(r.data.responses)} × {len(r.data.references)} virtual-point FRFs, "
                     f"{r.data.n_lines} lines")
        c = r.consistency
        for side in (*r.sensors, *r.impacts):
            sc = (c.sensors if side.kind == "sensor" else c.impacts)[side.vp.node]
            lines.append(f"  VP {side.vp.node} {side.kind}s: {len(side.channels)} channels → "
                         f"{' '.join(side.directions)}; condition {side.rank.condition:.3g}; consistency median "
                         f"{np.nanmedian(sc.overall):.6f}, min {np.nanmin(sc.overall):.6f}")
            for f in sc.findings:
                lines.append(f"    ! {f.detail}")
        for node, cond in c.cond_vp.items():
            lines.append(f"  VP {node}: cond(H_vp) median {np.nanmedian(cond):.3g}, max {np.nanmax(cond):.3g} "
                         f"(rotations scaled by {c.length[node] * 1e3:.3g} mm)")
        lines += [f"  note: {n}" for n in r.notices]
    return "\n".join(lines)


def _outputs(measured: Sequence[str], outputs: Sequence[str]) -> list[tuple[int, str]]:
    if not outputs:
        return []
    if len(measured) == 1:
        return [(0, o) for o in outputs]
    if len(outputs) != len(measured):
        raise InputError(f"{len(measured)} measured files and {len(outputs)} -o outputs: give one output per "
                         "measured file (or one measured file and any number of outputs)")
    return list(enumerate(outputs))


@click.command("vpt")
@click.argument("measured", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--geometry", "-g", "geometry", multiple=True, type=click.Path(dir_okay=False),
              help="Geometry file: UFF (2411/15 nodes, 2420/18 systems), HDF5 (/geometry), CSV or TOML channel "
                   "table; repeatable (merged). Default: the measured files themselves.")
@click.option("--vp", "vps", multiple=True, metavar="NODE:X,Y,Z[:r=R][:nodes=LIST]",
              help="A virtual point (position in m, or --length-unit); repeatable. Default: the geometry's.")
@click.option("-o", "--output", "outputs", multiple=True, type=click.Path(dir_okay=False),
              help="Write the virtual-point FRFs (.uff/.unv UFF58, .h5/.hdf5 HDF5); repeatable.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, allow_dash=True),
              help="Write transformation and consistency as JSON ('-': stdout, no summary).")
@click.option("--noise", default=None, metavar="MODEL",
              help="Noise of the measured FRFs to propagate: coherence, floor, relative:LEVEL or none.")
@click.option("--averages", type=click.IntRange(min=1), help="Averages behind the FRFs (coherence noise model).")
@click.option("--require-all", is_flag=True, help="Refuse a virtual point whose channels miss a direction.")
@click.option("--length-unit", default=None, metavar="UNIT",
              help="Unit of UFF coordinates without a dataset 164, and of --vp positions (default m).")
@click.option("--force", is_flag=True, help="Replace an existing target even if it does not look like an frfid "
                                            "output.")
def vpt_command(measured: tuple[str, ...], geometry: tuple[str, ...], vps: tuple[str, ...],
                outputs: tuple[str, ...], json_path: str | None, noise: str | None, averages: int | None,
                require_all: bool, length_unit: str | None, force: bool) -> None:
    """Transform measured sensor-channel FRFs to virtual points (6 DOFs X … RZ each) and report consistency.

    MEASURED are FRF files of sensor channels × impacts (one state each). The geometry gives each channel's
    position and direction and the virtual points with their channels (by node list or radius).

    \b
    Example:
      frfid vpt sample_data/bushing_free_a.uff -g sample_data/bushing_channels.csv -o free_a_vp.uff
      frfid vpt conn.uff -g conn.uff --vp 100:0,0,0:r=0.05 --vp 200:0,0,0.2:r=0.05 -o conn_vp.h5
    """
    import json

    from frfid import atomic
    from frfid.atomic import Target, check_targets
    from frfid.io import write

    pairs = _outputs(measured, outputs)
    targets = [Target(p, "frf", "-o") for _, p in pairs]
    if json_path:
        targets.append(Target(json_path, "json", "--json"))
    check_targets(targets, (*measured, *(geometry or ())), force=force)
    runs = run_vpt(measured, geometry or measured, vps=vps, length_unit=length_unit, require_all=require_all,
                   noise=noise, averages=averages)
    writers: list[tuple[str, Any]] = []
    for k, path in pairs:
        fmt = {".uff": "uff58", ".unv": "uff58", ".h5": "hdf5", ".hdf5": "hdf5"}.get(os.path.splitext(path)[1].lower())
        if fmt is None:
            raise InputError("cannot tell the output format from the extension (use .uff, .unv, .h5 or .hdf5)", path)
        data = runs[k].result.data
        writers.append((path, lambda tmp, d=data, f=fmt: write(d, tmp, format=f)))
    if json_path:
        doc = {"runs": [r.to_dict() for r in runs]}
        writers.append((json_path, atomic.text_writer(json.dumps(doc, indent=2, allow_nan=False) + "\n")))
    atomic.write_all(writers)
    if json_path != "-":
        click.echo(summary_text(runs))
