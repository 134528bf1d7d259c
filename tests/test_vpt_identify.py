"""Virtual points inside `frfid identify`: measured channels + geometry → joint K, C with the channels' noise
propagated; the systematic-residual indicator quiet on a rigid interface and loud on geometry errors."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from frfid.cli import main
from frfid.pipeline import IdentifyOptions, identify_files
from frfid.simulate3d import bushing_bench
from frfid.vpt import transform

ROOT = Path(__file__).resolve().parents[1]
S = ROOT / "sample_data"
TRUTH_K = {"100X+:200X+": 2e5, "100Y+:200Y+": 3e5, "100Z+:200Z+": 5e5, "100RX+:200RX+": 300.0,
           "100RY+:200RY+": 400.0, "100RZ+:200RZ+": 250.0, "100X+/100RY+:200X+/200RY+": 2e3}
"""sample_data/README.md's bushing truth (N/m, N·m/rad, N/rad)."""


def test_identify_with_geometry_inline_recovers_the_bushing() -> None:
    """The sample bushing from its channel files and geometry in one run: the virtual-point joint's K entries
    against the truth, the noise propagated (variance model), and the consistency in the report."""
    opts = IdentifyOptions(joint=("100:200",), joint_matrix="full", geometry=(str(S / "bushing_channels.csv"),))
    run = identify_files(S / "bushing_conn.uff", [S / "bushing_free_a.uff", S / "bushing_free_b.uff"], opts)
    r = run.result
    assert r.noise_model == "variance"
    for name, k in TRUTH_K.items():
        est = r[name]["stiffness"]
        # the blocks are flexible (README: noise-free k_ry 397.5, k_x,ry 1989, others within 0.3 %)
        assert abs(est.value - k) < max(3 * est.std_error, 0.01 * abs(k)), (name, est, k)
    vp = run.report["virtual_points"]
    assert len(vp["states"]) == 3 and vp["channel_noise"] == "floor"
    assert {s["source"].split("/")[-1] for s in vp["states"]} == {"bushing_conn.uff", "bushing_free_a.uff",
                                                                  "bushing_free_b.uff"}
    assert run.report["settings"]["geometry"] == [str(S / "bushing_channels.csv")]


def test_identify_cli_with_geometry_and_the_vpt_command(tmp_path: Path) -> None:
    """`frfid identify … --geometry` gives the same K as `frfid vpt` on each state then `identify` on the results
    (one transformation, two routes), and `frfid vpt` is a command."""
    files = [str(S / f) for f in ("bushing_conn.uff", "bushing_free_a.uff", "bushing_free_b.uff")]
    geo = str(S / "bushing_channels.csv")
    inline = CliRunner().invoke(main, ["identify", *files, "--geometry", geo, "--joint", "100:200", "-q", "-o", "-"])
    assert inline.exit_code in (0, 1), inline.output
    outs = []
    for f in files:
        out = str(tmp_path / (Path(f).stem + "_vp.h5"))
        r = CliRunner().invoke(main, ["vpt", f, "-g", geo, "-o", out, "--noise", "floor"])
        assert r.exit_code == 0, r.output
        outs.append(out)
    two = CliRunner().invoke(main, ["identify", *outs, "--joint", "100:200", "-q", "-o", "-"])
    assert two.exit_code in (0, 1), two.output
    a, b = json.loads(inline.stdout), json.loads(two.stdout)
    ka = {c["name"]: c["stiffness"]["value"] for c in a["connections"]}
    kb = {c["name"]: c["stiffness"]["value"] for c in b["connections"]}
    assert ka.keys() == kb.keys()
    for name in ka:  # the HDF5 files keep the propagated noise variances: the same fit
        assert ka[name] == pytest.approx(kb[name], rel=1e-9), name
    assert a["noise"]["model"] == b["noise"]["model"] == "variance"


def _noisy(data, eps: float, rng: np.random.Generator):
    n = eps * np.abs(data.values) * (rng.standard_normal(data.values.shape)
                                     + 1j * rng.standard_normal(data.values.shape)) / math.sqrt(2)
    return replace(data, values=data.values + n, variance=(eps * np.abs(data.values)) ** 2, notices=[])


@pytest.fixture(scope="module")
def measured_rigid():
    b = bushing_bench()
    return b, b.measure(np.linspace(5.0, 800.0, 160), ["free_a"])["free_a"]


def test_systematic_residual_is_noise_on_a_rigid_interface(measured_rigid) -> None:
    """Rigid block, exact geometry, 1 % noise, 20 noise draws: the indicator's z behaves as a standard normal
    (its standard error is right) and never reaches the limit."""
    b, m = measured_rigid
    rng = np.random.default_rng(5)
    zs = []
    for _ in range(20):
        r = transform(_noisy(m, 0.01, rng), b.geometry())
        zs += [s.systematic_z for s in (*r.consistency.sensors.values(), *r.consistency.impacts.values())]
        assert all(s.rigid for s in (*r.consistency.sensors.values(), *r.consistency.impacts.values()))
    z = np.array(zs)
    assert abs(z.mean()) < 0.6 and 0.6 < z.std() < 1.5, (z.mean(), z.std())


def test_geometry_errors_are_systematic_and_mark_the_joint(measured_rigid) -> None:
    """Sensors off by up to ±1 mm and ±2° (the same error a lab makes in both states): the residual is systematic
    and the side is not rigid; a quarter of that error (±0.25 mm, ±0.5°) is still seen at 1 % noise."""
    b, _ = measured_rigid
    f = np.linspace(5.0, 800.0, 160)
    rng = np.random.default_rng(6)
    for pos, ang in ((1e-3, 2.0), (2.5e-4, 0.5)):
        bad = b.perturbed(seed=3, position=pos, orientation=ang)
        r = transform(_noisy(bad.measure(f, ["free_a"])["free_a"], 0.01, rng), b.geometry())
        side = r.consistency.sensors[100]
        assert not side.rigid and side.systematic > 0.05, (pos, side.systematic, side.systematic_z)
        assert r.consistency.impacts[100].rigid  # the impacts' geometry is right


def test_regularised_inverse_is_compared_with_the_exact_one() -> None:
    """`--inverse`: exact by default; a truncated SVD that drops nothing changes nothing (shift ≈ 0); one that
    drops the joint's rotational singular values moves the estimates, and the report says by how much."""
    from frfid.engine.stiffness import Inverse

    with pytest.raises(ValueError, match="tsvd:REL"):
        Inverse.parse("tsvd:2")
    files = [S / f for f in ("bushing_conn.uff", "bushing_free_a.uff", "bushing_free_b.uff")]
    geo = (str(S / "bushing_channels.csv"),)
    base = IdentifyOptions(joint=("100:200",), geometry=geo)
    exact = identify_files(files[0], files[1:], base).result
    tiny = identify_files(files[0], files[1:], replace(base, inverse="tsvd:1e-14")).result
    assert tiny.diagnostics["inverse"]["largest_shift_in_standard_errors"] < 1e-6
    assert tiny["100X+:200X+"]["stiffness"].value == pytest.approx(exact["100X+:200X+"]["stiffness"].value,
                                                                   rel=1e-9)
    strong = identify_files(files[0], files[1:], replace(base, inverse="tsvd:1e-3")).result
    d = strong.diagnostics["inverse"]
    assert d["method"] == "tsvd:1e-3" and d["largest_shift_in_standard_errors"] > 3
    assert any("regularised inverse" in w for w in strong.warnings)
    row = d["versus_exact"]["100X+:200X+"]["stiffness"]
    assert row["value_exact"] == pytest.approx(exact["100X+:200X+"]["stiffness"].value, rel=1e-12)
