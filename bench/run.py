"""frfid benchmarks (``make bench``): ratios measured side by side in one run on this machine.

Every comparison times both sides here and now, so the ratios hold on any machine; absolute times are printed
for reference only. Nothing here is asserted: benchmarks inform, tests assert.
"""

from __future__ import annotations

import argparse
import compileall
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

if not any(os.environ.get(v) for v in ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS",
                                       "MKL_NUM_THREADS")):
    # BLAS on one thread, as the frfid CLI runs it (frfid/cli.py::single_threaded_blas): the in-process rows then
    # time the engine as `frfid identify` runs it. The baselines' numpy calls (batched inverses of small matrices,
    # per-line pinv) do not use BLAS threads either way. Set OPENBLAS_NUM_THREADS to time another set-up.
    for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[_var] = "1"

import numpy as np  # after the thread count: OpenBLAS reads it when numpy loads

if TYPE_CHECKING:
    from frfid.frf import FRFData

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
FRFID = [PY, "-m", "frfid"]


def wall(cmd: list[str], repeat: int = 3, **kw: object) -> float:
    """Best wall time of ``repeat`` runs of a command, seconds."""
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, **kw)  # type: ignore[call-overload]
        best = min(best, time.perf_counter() - t)
    return best


def wall_pair(cmd_a: list[str], cmd_b: list[str], repeat: int = 5) -> tuple[float, float]:
    """Median wall times of two commands run alternately ``repeat`` times each, seconds. On a shared machine the
    speed drifts over tens of seconds and comes in bursts: alternating puts the drift on both alike, and the
    median is not moved by a burst the way the best of a few runs is (measured: the best-of-9 ratio of the bands
    row ranged 0.98–1.36 over three sets on an idle VM, the median of the paired ratios of 20 runs 1.15)."""
    ta, tb = [], []
    for _ in range(repeat):
        ta.append(wall(cmd_a, repeat=1))
        tb.append(wall(cmd_b, repeat=1))
    return statistics.median(ta), statistics.median(tb)


def beam_pair(n_dofs: int, n_lines: int, noise: float = 0.01, seed: int = 1):
    """Connected/free FRFData of a free-free steel bar on grounded springs, measured at ``n_dofs`` Z DOFs."""
    from frfid.simulate import Structure, add_noise, steel_bar, to_frfdata

    n_el = max(2 * n_dofs, 12)
    beam = steel_bar(n_elements=n_el)
    nodes = np.linspace(1, n_el + 1, n_dofs).round().astype(int)
    dofs = [f"{n}Z+" for n in nodes]
    s = Structure([beam])
    for i, d in enumerate(dofs):
        s.ground(d, 2e5 * (1 + i % 3), 40.0)
    f = np.linspace(5.0, 1000.0, n_lines)
    rng = np.random.default_rng(seed)
    out = []
    for state, st in (("conn", s), ("free", s.without_connections())):
        H = add_noise(st.receptance(f, dofs), noise, rng)
        out.append(to_frfdata(f, H, dofs, source=state))
    return out


def bench_end_to_end(tmp: Path, rows: list) -> None:
    from frfid.io import write

    conn, free = beam_pair(6, 6400)
    pc, pf = tmp / "conn.uff", tmp / "free.uff"
    write(conn, pc)
    write(free, pf)
    t_frfid, t_base = wall_pair([*FRFID, "identify", str(pc), str(pf), "-q"],
                                [PY, str(ROOT / "bench" / "baseline_script.py"), str(pc), str(pf)])
    rows.append(("end to end, 6 DOF x 6400 lines ASCII UFF58: frfid identify / pyuff+numpy script (the floor)",
                 t_frfid, t_base, "<= 1.05"))


def _best(fn, repeat: int = 5) -> float:
    """Best wall time of ``repeat`` calls, seconds."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench_engine(rows: list) -> None:
    from frfid.engine import identify

    conn, free = beam_pair(6, 6400)
    identify(conn, [free])
    t_engine = _best(lambda: identify(conn, [free]), 3)
    t_relative = _best(lambda: identify(conn, [free], noise="relative"), 3)
    batched = numpy_floor(conn, free)  # what a user writes with numpy: one batched inverse per state, a median
    Hc, _ = conn.matrix(conn.dofs)
    Hf, _ = free.matrix(free.dofs)

    def loop() -> None:  # how notebook examples do it: a loop over lines with pinv
        ks = []
        for i in range(Hc.shape[0]):
            z = np.linalg.pinv(Hc[i]) - np.linalg.pinv(Hf[i])
            ks.append(np.real(np.diag(z)))
        np.mean(ks, axis=0)

    t_batched, t_loop = _best(batched), _best(loop, 3)
    rows.append(("engine alone, 6 DOF x 6400 lines: frfid.identify / batched np.linalg.inv + median", t_engine,
                 t_batched, "informs"))
    rows.append(("engine alone, 6 DOF x 6400 lines: frfid.identify / per-line pinv loop", t_engine, t_loop, "< 1"))
    rows.append(("engine: default noise model (floor, estimated) / noise='relative'", t_engine, t_relative,
                 "<= 1.1"))


def bench_bands(tmp: Path, rows: list) -> None:
    """Per-band estimates against the whole-band fit, end to end, on the frequency-dependent mount sample."""
    conn, free = ROOT / "sample_data" / "mount_conn.uff", ROOT / "sample_data" / "mount_free.uff"
    t_bands, t_whole = wall_pair([*FRFID, "identify", str(conn), str(free), "--bands", "third-octave", "-q"],
                                 [*FRFID, "identify", str(conn), str(free), "-q"], repeat=15)
    rows.append(("end to end, mount sample (2 DOF x 1991 lines): --bands third-octave / whole-band fit", t_bands,
                 t_whole, "<= 1.3"))


def bench_joint(rows: list, n_lines: int = 6400) -> None:
    """A 12-DOF joint case (Z and RY at six nodes of two bars, full 2-direction joint): the standard method and
    the in-situ one over ``n_lines`` lines, each against a quarter of the lines × 4 (time linear in lines: ≈ 1)."""
    from frfid.engine import identify
    from frfid.engine.insitu import identify_in_situ
    from frfid.engine.joints import JointSpec
    from frfid.simulate import add_noise, to_frfdata
    from frfid.simulate_joint import two_beam_joint

    case = two_beam_joint()
    conns = JointSpec.parse_joint("21:101").connections(("Z", "RY"), "full")
    rng = np.random.default_rng(3)

    def states(n: int):
        f = np.arange(1, n + 1) * (400.0 / n)
        m = case.measured
        ma, mb = [d for d in m if d.node in case.side_a], [d for d in m if d.node in case.side_b]
        return [to_frfdata(f, add_noise(st.receptance(f, dofs), 0.01, rng), dofs)
                for st, dofs in ((case.assembled, m), (case.free_a, ma), (case.free_b, mb))]

    def best(fn, data, repeat: int = 3) -> float:
        out = float("inf")
        for _ in range(repeat):
            t = time.perf_counter()
            fn(data)
            out = min(out, time.perf_counter() - t)
        return out

    full, quarter = states(n_lines), states(n_lines // 4)
    for name, run in (("--joint full", lambda s: identify(s[0], s[1:], conns)),
                      ("--in-situ --joint full", lambda s: identify_in_situ(s[0], conns, side_a=case.side_a,
                                                                            side_b=case.side_b))):
        run(quarter)  # warm
        rows.append((f"12-DOF joint {name}, {n_lines} lines / 4 × {n_lines // 4} lines (linear in lines)",
                     best(run, full), 4 * best(run, quarter), "<= 1.2"))


def bench_vpt(rows: list, n_lines: int = 6400) -> None:
    """Virtual points as `frfid identify --geometry` runs them: 2 virtual points, 9 sensor channels and 9 impacts
    each (18 × 18 channels assembled), ``n_lines`` lines: the transformation of the three states (channel noise
    estimated and propagated, consistency and diagnosis) as a share of the whole inline run, transformation plus
    the identification of the diagonal 6-DOF joint on its result (target: ≤ 0.2)."""
    from frfid.engine import identify
    from frfid.engine.joints import JointSpec, resolve_joints
    from frfid.simulate import add_noise
    from frfid.simulate3d import bushing_bench
    from frfid.vpt.stage import channel_variance
    from frfid.vpt.transformation import transform

    bench = bushing_bench()
    f = np.linspace(5.0, 800.0, n_lines)
    rng = np.random.default_rng(4)
    measured = [replace(d, values=add_noise(d.values, 0.01, rng), notices=[]) for d in bench.measure(f).values()]
    geo = bench.geometry()

    def to_vp() -> list:
        return [transform(d, geo, variance=channel_variance(d, "auto", None)[1]).data for d in measured]

    t_vpt = _best(to_vp, 2)
    conn, fa, fb = to_vp()
    joints = resolve_joints([JointSpec.parse_joint("100:200")], [set(conn.dofs), set(fa.dofs) | set(fb.dofs)],
                            "diagonal")
    conns = [c for j in joints for c in j.connections]
    t_id = _best(lambda: identify(conn, [fa, fb], conns), 2)
    rows.append((f"virtual points, 2 VPs × 9 channels × 9 impacts × {n_lines} lines: transformation of 3 states / "
                 "the whole inline run (transformation + identify of the 6-DOF diagonal joint)", t_vpt,
                 t_vpt + t_id, "<= 0.2"))


def bench_startup(rows: list) -> None:
    t_np = wall([PY, "-c", "import numpy"], repeat=5)
    for args in (["--version"], ["--help"]):
        t = wall([*FRFID, *args], repeat=5)
        rows.append((f"start-up: frfid {args[0]} / python -c 'import numpy'", t, t_np, "< 1"))


def small_manifest(tmp: Path, name: str, n: int) -> Path:
    """A batch manifest listing ``n`` times one small dataset (2 DOFs x 800 lines, HDF5) written under ``tmp``."""
    from frfid.io import write

    conn, free = beam_pair(2, 800)
    pc, pf = tmp / f"{name}_conn.h5", tmp / f"{name}_free.h5"
    write(conn, pc)
    write(free, pf)
    manifest = tmp / f"{name}.txt"
    manifest.write_text("".join(f"{pc} {pf}\n" for _ in range(n)))
    return manifest


def bench_batch(tmp: Path, rows: list, n: int = 200) -> None:
    manifest = small_manifest(tmp, "small", n)
    t1, t2 = wall_pair([*FRFID, "batch", str(manifest), "--jobs", "1"], [*FRFID, "batch", str(manifest), "--jobs", "2"],
                       repeat=3)
    rows.append((f"batch of {n} small datasets: --jobs 1 / --jobs 2 (speed-up)", t1, t2, ">= 1.7"))
    # The machine's own limit: two independent --jobs 1 runs of half the manifest each, side by side.
    half = tmp / "half.txt"
    half.write_text("".join(manifest.read_text().splitlines(keepends=True)[: n // 2]))
    best = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        procs = [subprocess.Popen([*FRFID, "batch", str(half)], stdout=subprocess.DEVNULL) for _ in range(2)]
        if any(p.wait() for p in procs):
            raise RuntimeError("batch run failed")
        best = min(best, time.perf_counter() - t)
    rows.append((f"batch: --jobs 2 / two independent --jobs 1 runs of {n // 2} side by side (parallel limit)",
                 t2, best, "<= 1.1"))


STAGES = [
    ("frfid.engine.stiffness", "invert", "the two matrix inverses per line and their condition numbers (what the "
     "batched np.linalg.inv script does)"),
    ("frfid.engine.stiffness", "line_quantities", "first-order noise propagation through both inverses: every touched "
     "entry's variance and covariance, the linearity screens"),
    ("frfid.engine.noisefloor", "floor_coefficients", "the noise-floor pre-pass: a relative part and an additive floor "
     "per entry and state, from the FRFs' roughness"),
    ("frfid.engine.noisefloor", "floor_chunk", "each line's floor-model variances and leakage term"),
    ("frfid.engine.screen", "drop_nonlinear_entries", "the entry screening and its threshold ladder (refits while "
     "the estimate moves)"),
    ("frfid.engine.screen", "sensitive_lines", "the sensitive-line screen"),
    ("frfid.engine.fit", "robust_fit", "the weighted least-squares fits, Huber-reweighted, with outlier rejection"),
    ("frfid.engine.hac", "empirical_covariance", "the residual-based covariance over correlated lags: the intervals"),
    ("frfid.engine.bands", "trend_check", "the frequency-trend check (one fit per third-octave band)"),
    ("frfid.engine.judge", "setup_checks", "the checks on the fit: misfit, band consistency, untouched entries"),
    ("frfid.engine.setup_checks", "quantity_reasons", "the driving-point phase check"),
    ("frfid.engine.fit", "per_line_estimates", "the per-line k(ω), d(ω) and their standard deviations"),
]
"""(module, function, what it does): the stages of ``frfid.identify`` timed by :func:`engine_stages`."""


def engine_stages(repeat: int = 5) -> tuple[float, list[tuple[str, str, float]], float]:
    """Where ``frfid.identify``'s time goes on the engine bench case (6 DOF x 6400 lines): wall time of each of
    :data:`STAGES`, exclusive of the stages it calls, median over ``repeat`` runs.

    Returns (median total seconds, [(function, what, median seconds)], the batched np.linalg.inv + median
    script's best time). A stage function that no longer exists raises: the list names the engine's functions."""
    import importlib

    from frfid.engine import identify

    conn, free = beam_pair(6, 6400)
    stack: list[list[float]] = []
    spent: dict[str, float] = {}

    def timed(name, fn):
        def wrapper(*a, **k):
            t0 = time.perf_counter()
            stack.append([0.0])
            try:
                return fn(*a, **k)
            finally:
                dt = time.perf_counter() - t0
                inner = stack.pop()[0]
                spent[name] = spent.get(name, 0.0) + dt - inner
                if stack:
                    stack[-1][0] += dt
        return wrapper

    originals = []
    for mod, fn_name, _ in STAGES:
        fn = getattr(importlib.import_module(mod), fn_name)  # AttributeError: the engine changed; update STAGES
        w = timed(fn_name, fn)
        for name, m in list(sys.modules.items()):
            if name.startswith("frfid") and m is not None and getattr(m, fn_name, None) is fn:
                originals.append((m, fn_name, fn))
                setattr(m, fn_name, w)
    try:
        identify(conn, [free])
        totals, runs = [], []
        for _ in range(repeat):
            spent.clear()
            t0 = time.perf_counter()
            identify(conn, [free])
            totals.append(time.perf_counter() - t0)
            runs.append(dict(spent))
    finally:
        for m, fn_name, fn in originals:
            setattr(m, fn_name, fn)
    batched = numpy_floor(conn, free)

    stages = [(fn_name, what, statistics.median(r.get(fn_name, 0.0) for r in runs)) for _, fn_name, what in STAGES]
    return statistics.median(totals), stages, _best(batched)


SCALING_CHILD = r"""
import json, sys, time
import numpy as np
from frfid.frf import FRFData
from frfid.engine import identify
n_lines, m = int(sys.argv[1]), int(sys.argv[2])
rng = np.random.default_rng(0)
f = np.linspace(1.0, 1000.0, n_lines)
w = 2 * np.pi * f
A = rng.standard_normal((m, m)); K = A @ A.T + m * np.eye(m); M = np.eye(m) * 1e-6
Zf = K[None] * 1e4 - (w**2)[:, None, None] * M[None] + 1j * w[:, None, None] * 1e-3 * K[None]
kc = 1e4 * (1 + np.arange(m))
Zc = Zf + np.diag(kc)[None]
dofs = [f"{i + 1}Z+" for i in range(m)]
Hf = np.linalg.inv(Zf); Hc = np.linalg.inv(Zc); del Zf, Zc
conn = FRFData(f, Hc, dofs, dofs); free = FRFData(f, Hf, dofs, dofs); del Hc, Hf
import tracemalloc
inputs = conn.values.nbytes + free.values.nbytes
identify(conn.select_lines(np.arange(64)), [free.select_lines(np.arange(64))])  # warm: lazy imports
t = time.perf_counter(); identify(conn, [free]); t = time.perf_counter() - t
tracemalloc.start(); identify(conn, [free]); extra = tracemalloc.get_traced_memory()[1]; tracemalloc.stop()
print(json.dumps({"time": t, "inputs": inputs, "extra": extra}))
"""


def bench_scaling(lines: list[int], dofs: list[int]) -> list[tuple]:
    out = []
    for m in dofs:
        for n in lines:
            res = subprocess.run([PY, "-c", SCALING_CHILD, str(n), str(m)], check=True, capture_output=True,
                                 text=True)
            r = json.loads(res.stdout.strip().splitlines()[-1])
            out.append((m, n, r["time"], r["inputs"], r["extra"]))
    return out


def bench_scale(tmp: Path, rows: list) -> None:
    """Production sizes (issue 23): a 10⁶-line manifest read by one shard, a 10,000-dataset check file, and an
    HTML report of 24 DOFs × 8,192 lines."""
    from frfid.io import write

    conn, free = beam_pair(2, 800)
    pc, pf = tmp / "scale_conn.h5", tmp / "scale_free.h5"
    write(conn, pc)
    write(free, pf)
    line = f"{pc} {pf}\n"
    big, one = tmp / "million.txt", tmp / "one.txt"
    big.write_text("".join(line if i % 2 else line[:-1] + " --band 5:1000\n" for i in range(1_000_000)))
    one.write_text(line)
    t_big, t_one = wall_pair([*FRFID, "batch", str(big), "--shard", "1000000/1000000"], [*FRFID, "batch", str(one)],
                             repeat=3)
    rows.append(("batch, 10⁶-line manifest, --shard 1000000/1000000 (one dataset) / a 1-line manifest (time to "
                 "first dataset)", t_big, t_one, "< 4"))
    from frfid.checkfile import load

    def check_file(n: int) -> Path:
        p = tmp / f"checks_{n}.toml"
        p.write_text("[defaults]\nunits = \"file\"\n" + "".join(
            f'[[dataset]]\nname = "d{i}"\nconnected = "{pc}"\nfree = "{pf}"\nband = [5.0, 1000.0]\n'
            "[dataset.expect]\nk = [1e5, 1e6]\n" for i in range(n)))
        return p

    big_check, small_check = check_file(10_000), check_file(1_000)
    t10k = _best(lambda: load(big_check), repeat=3)
    t1k = _best(lambda: load(small_check), repeat=3)
    rows.append(("check file load: 10,000 datasets / 10 × 1,000 datasets (linear)", t10k, 10 * t1k, "<= 1.3"))
    conn, free = beam_pair(24, 8192)
    hc, hf = tmp / "html_conn.h5", tmp / "html_free.h5"
    write(conn, hc)
    write(free, hf)
    page = tmp / "report.html"
    t_html = wall([*FRFID, "identify", str(hc), str(hf), "-q", "--html", str(page)], repeat=1,
                  stderr=subprocess.DEVNULL)
    t_plain = wall([*FRFID, "identify", str(hc), str(hf), "-q"], repeat=1, stderr=subprocess.DEVNULL)
    rows.append((f"--html, 24 DOFs × 8,192 lines (page {page.stat().st_size / 1e6:.2f} MB, target <= 2 MB): "
                 "identify --html / identify", t_html, t_plain, "< 5"))


# ------------------------------------------------------------------------------------------- issue 26: big files
RSS_CHILD = r"""
import json, sys, time
kind, path = sys.argv[1], sys.argv[2]
import numpy, pyuff, h5py  # the libraries every read imports: their pages are the interpreter's, not the read's
import frfid.io, frfid.io.uff, frfid.io.hdf5, frfid.describe, frfid.quality
def status(field):
    with open("/proc/self/status") as fh:
        return next(int(l.split()[1]) * 1024 for l in fh if l.startswith(field))
with open("/proc/self/clear_refs", "w") as fh:
    fh.write("5")  # reset the resident-set high-water mark (VmHWM) to the current resident set
base = status("VmRSS:")
t = time.perf_counter()
if kind == "read":
    data = frfid.io.read(path)
    arrays = data.values.nbytes + (0 if data.coherence is None else data.coherence.nbytes)
elif kind == "header":
    frfid.describe.describe(frfid.io.read_header(path)); arrays = 0
else:  # what `frfid info --quality` does: every value parsed, the quality summary
    data = frfid.io.read(path); frfid.describe.describe(data); arrays = data.values.nbytes
t = time.perf_counter() - t
peak = status("VmHWM:")
print(json.dumps({"time": t, "base": base, "peak": peak, "arrays": arrays}))
"""


def rss_run(kind: str, path: Path) -> dict:
    """One read in a fresh interpreter: its time (s), the resident-set peak above the imported libraries (bytes)
    and the arrays it returned (bytes)."""
    res = subprocess.run([PY, "-c", RSS_CHILD, kind, str(path)], check=True, capture_output=True, text=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def tiled_uff(path: Path, n_dofs: int, n_lines: int) -> int:
    """A universal file of ``n_dofs`` x ``n_dofs`` FRFs over ``n_lines`` lines, written fast: the headers of a
    2-line file of the same pairs (frfid's own writer), each given the record 7 and data lines of one
    ``n_lines``-line FRF (the same values in every entry: enough for reading and describing, not for identifying).
    Returns the file's size in bytes."""
    from frfid.frf import FRFData
    from frfid.io import write

    f = np.linspace(1.0, 1000.0, n_lines)
    dofs = [f"{i + 1}Z+" for i in range(n_dofs)]
    rng = np.random.default_rng(0)
    one = (1e-6 * (rng.standard_normal(n_lines) + 1j * rng.standard_normal(n_lines)))[:, None, None]
    write(FRFData(f, one, dofs[:1], dofs[:1]), path.with_suffix(".one.uff"))
    big = path.with_suffix(".one.uff").read_bytes().split(b"    -1\n")
    big58 = next(p for p in big if p.startswith(b"    58"))
    big_lines = big58.split(b"\n")
    record7, data = big_lines[7], b"\n".join(big_lines[12:])
    write(FRFData(f[:2], np.full((2, n_dofs, n_dofs), 1e-6 + 0j), dofs, dofs), path.with_suffix(".head.uff"))
    parts = path.with_suffix(".head.uff").read_bytes().split(b"    -1\n")
    with path.open("wb") as out:
        for k, p in enumerate(parts):
            if p.startswith(b"    58"):
                lines = p.split(b"\n")
                p = b"\n".join([*lines[:7], record7, *lines[8:12]]) + b"\n" + data
            out.write(p + (b"    -1\n" if k < len(parts) - 1 else b""))
    for extra in (".one.uff", ".head.uff"):
        path.with_suffix(extra).unlink()
    return path.stat().st_size


def bench_info_big(tmp: Path, rows: list, size_gb: float = 1.0) -> None:
    """`frfid info` from the headers against a full parse (what `info --quality` does) on a ~1 GB ASCII UFF."""
    n_lines = int(size_gb * 1e9 / (576 * 40.5))  # 24 x 24 datasets, 40.5 bytes of text per complex value
    path = tmp / "big_info.uff"
    size = tiled_uff(path, 24, n_lines)
    heads = [rss_run("header", path) for _ in range(3)]  # a short run: the median of three, against bursts of load
    head = sorted(heads, key=lambda r: r["time"])[1]
    full = rss_run("full", path)
    rows.append((f"info from the headers / full parse + quality, 24 x 24 FRFs x {n_lines} lines ASCII UFF "
                 f"({size / 1e9:.2f} GB)", head["time"], full["time"], "<= 0.1"))
    rows.append((f"  peak memory above the interpreter: header scan {(head['peak'] - head['base']) / 1e6:.0f} MB / "
                 f"full parse {(full['peak'] - full['base']) / 1e6:.0f} MB (file {size / 1e6:.0f} MB)",
                 (head["peak"] - head["base"]) / 1e6, (full["peak"] - full["base"]) / 1e6,
                 "header scan independent of the file's size"))
    path.unlink()


def bench_memory_big(tmp: Path, rows: list, n_lines: int = 100_000) -> None:
    """Peak resident memory of a read of 24 DOFs x ``n_lines`` lines, ASCII UFF and HDF5, over the FRF arrays."""
    from frfid.io import read, write

    path = tmp / "mem.uff"
    size = tiled_uff(path, 24, n_lines)
    uff = rss_run("read", path)
    h5 = tmp / "mem.h5"
    write(read(path), h5)
    path.unlink()
    hdf = rss_run("read", h5)
    h5.unlink()
    for name, r in ((f"ASCII UFF ({size / 1e9:.2f} GB)", uff), ("HDF5", hdf)):
        extra = r["peak"] - r["base"]
        rows.append((f"read peak memory / FRF arrays ({r['arrays'] / 1e6:.0f} MB), 24 x 24 x {n_lines} lines, {name}, "
                     f"{r['time']:.1f} s", extra / 1e6, r["arrays"] / 1e6, "<= 1.5"))


def bench_selective(tmp: Path, rows: list, n_lines: int = 800) -> None:
    """identify on 12 of 200 response channels (12 references: the 12 DOFs measured both ways) with --only-dofs,
    against the same run on files holding only those 12 channels."""
    from frfid.frf import FRFData
    from frfid.io import write

    pair = beam_pair(12, n_lines)
    dofs = [d.name for d in pair[0].dofs]
    extra = [f"{500 + i}Z+" for i in range(188)]
    paths = {}
    rng = np.random.default_rng(5)
    for state, data in zip(("conn", "free"), pair, strict=True):
        more = data.values[:, rng.integers(0, 12, 188), :] * (1 + 0.1 * rng.standard_normal((1, 188, 1)))
        wide = FRFData(data.frequency, np.concatenate([data.values, more], axis=1), dofs + extra, dofs)
        paths[state] = (tmp / f"wide_{state}.uff", tmp / f"narrow_{state}.uff")
        write(wide, paths[state][0])
        write(data, paths[state][1])
    sel = ",".join(dofs)
    t_wide, t_narrow = wall_pair([*FRFID, "identify", str(paths["conn"][0]), str(paths["free"][0]), "--only-dofs", sel,
                                  "-q"],
                                 [*FRFID, "identify", str(paths["conn"][1]), str(paths["free"][1]), "-q"], repeat=3)
    mb = paths["conn"][0].stat().st_size / 1e6
    rows.append((f"identify --only-dofs (12 of 200 channels, {mb:.0f} MB a file) / identify on 12-channel files "
                 f"({n_lines} lines)", t_wide, t_narrow, "<= 1.3"))


def bench_batch_many(tmp: Path, rows: list, n: int = 1000) -> None:
    """Per-dataset overhead of `frfid batch` over ``n`` small datasets (2 DOFs x 800 lines, HDF5)."""
    manifest = small_manifest(tmp, "many", n)
    t1 = wall([*FRFID, "batch", str(manifest), "--jobs", "1"], repeat=1, stderr=subprocess.DEVNULL)
    t2 = wall([*FRFID, "batch", str(manifest), "--jobs", "2"], repeat=1, stderr=subprocess.DEVNULL)
    rows.append((f"batch of {n} small datasets: --jobs 1 / --jobs 2 ({1e3 * t1 / n:.0f} ms a dataset with one job, "
                 f"{1e3 * t2 / n:.0f} ms with two)", t1, t2, ">= 1.7"))


def numpy_floor(conn: FRFData, free: FRFData) -> Callable[[], None]:
    """The baseline script's numerics on two states' FRFs, as a call: both inverses per line (batched), their
    difference, the medians of its diagonal's stiffness and damping."""
    Hc, _ = conn.matrix(conn.dofs)
    Hf, _ = free.matrix(free.dofs)
    w = 2 * np.pi * conn.frequency

    def run() -> None:
        Zc = np.linalg.inv(Hc) - np.linalg.inv(Hf)
        np.median(Zc.real.diagonal(axis1=1, axis2=2), axis=0)
        np.median(Zc.imag.diagonal(axis1=1, axis2=2) / w[:, None], axis=0)

    return run


def _cpu(fn, repeat: int = 5) -> float:
    """Median CPU time of ``repeat`` calls, seconds (CPU, not wall: the stages of one run on a shared machine)."""
    out = []
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        out.append(time.process_time() - t0)
    return statistics.median(out)


def bench_floor(tmp: Path, rows: list) -> None:
    """The end-to-end row's gap to the floor, stage by stage (CPU time in this process): frfid's stages of
    `identify` on the 6-DOF x 6,400-line ASCII pair against the baseline script's."""
    import pyuff

    from frfid.engine import identify
    from frfid.io import read, write
    from frfid.pipeline import identify_files
    from frfid.quality import assess
    from frfid.report import sha256

    conn, free = beam_pair(6, 6400)
    pc, pf = tmp / "floor_conn.uff", tmp / "floor_free.uff"
    write(conn, pc)
    write(free, pf)
    c, f = read(pc), read(pf)
    script_numpy = numpy_floor(c, f)

    t_read = _cpu(lambda: (read(pc), read(pf)))
    t_pyuff = _cpu(lambda: (pyuff.UFF(str(pc)).read_sets(), pyuff.UFF(str(pf)).read_sets()), 3)
    rows.append(("floor stage: reading both files, frfid.io.read / pyuff read_sets (CPU)", t_read, t_pyuff, "informs"))
    t_engine = _cpu(lambda: identify(c, [f]), 3)
    rows.append(("floor stage: engine, frfid.identify / the script's inverses + median (CPU)", t_engine,
                 _cpu(script_numpy), "informs"))
    t_rest = _cpu(lambda: (assess(c), assess(f), sha256(pc), sha256(pf)))
    t_all = _cpu(lambda: identify_files(pc, [pf]), 3)
    rows.append(("floor stage: quality summaries + input hashes / identify_files whole (CPU)", t_rest, t_all,
                 "informs"))
    t_cli = wall([*FRFID, "--version"], repeat=5)
    t_imp = wall([PY, "-c", "import numpy, pyuff"], repeat=5)
    rows.append(("floor stage: start-up, frfid --version / python -c 'import numpy, pyuff' (the script's)", t_cli,
                 t_imp, "informs"))


ROWS = {
    "end-to-end": lambda tmp, rows: bench_end_to_end(tmp, rows),
    "engine": lambda tmp, rows: bench_engine(rows),
    "bands": lambda tmp, rows: bench_bands(tmp, rows),
    "joint": lambda tmp, rows: bench_joint(rows),
    "vpt": lambda tmp, rows: bench_vpt(rows),
    "startup": lambda tmp, rows: bench_startup(rows),
    "batch": lambda tmp, rows: bench_batch(tmp, rows),
    "scale": lambda tmp, rows: bench_scale(tmp, rows),
    "info-big": lambda tmp, rows: bench_info_big(tmp, rows),
    "selective": lambda tmp, rows: bench_selective(tmp, rows),
    "memory-big": lambda tmp, rows: bench_memory_big(tmp, rows),
    "batch-many": lambda tmp, rows: bench_batch_many(tmp, rows),
    "floor": lambda tmp, rows: bench_floor(tmp, rows),
}
"""Every row group of the bench, by the name ``--only`` takes."""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="smaller scaling grid")
    ap.add_argument("--only", action="append", choices=sorted(ROWS), metavar="ROW",
                    help=f"run only these row groups (repeatable; {', '.join(ROWS)}), without the scaling table")
    args = ap.parse_args()
    rows: list[tuple] = []
    # Measure frfid as installed: pip byte-compiles a package when it installs it, but an editable install under
    # PYTHONDONTWRITEBYTECODE=1 (set on some machines, this one included) would recompile frfid's source at
    # every command (~0.1 s), which no user of an installed frfid pays.
    compileall.compile_dir(str(ROOT / "frfid"), quiet=1)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for name in args.only or list(ROWS):
            ROWS[name](tmp, rows)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"numpy {np.__version__}")
    print()
    print("| comparison | A (s) | B (s) | A/B | target |")
    print("|---|---:|---:|---:|---|")
    for name, a, b, target in rows:
        ratio = a / b
        print(f"| {name} | {a:.3f} | {b:.3f} | {ratio:.2f} | {target} |")
    if args.only:
        return
    lines = [1000, 10000] if args.quick else [1000, 10000, 100000]
    dofs = [2, 6] if args.quick else [2, 6, 24]
    print()
    print("| DOFs | lines | engine time (s) | time per 1k lines (ms) | input arrays (MB) | peak memory / inputs "
          "(inputs + what identify allocates, tracemalloc) |")
    print("|---:|---:|---:|---:|---:|---:|")
    for m, n, t, inputs, extra in bench_scaling(lines, dofs):
        peak = (inputs + extra) / inputs
        print(f"| {m} | {n} | {t:.3f} | {1e3 * t / (n / 1000):.2f} | {inputs / 1e6:.1f} | {peak:.2f} |")


if __name__ == "__main__":
    main()
