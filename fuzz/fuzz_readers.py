"""Fuzz frfid's readers: every mutated file must give a valid FRFData or an InputError, nothing else.

Two campaigns, each for half of ``--seconds``:

1. **UFF58 / 58b, in process** — coverage-guided with atheris (libFuzzer) when it is installed, otherwise a
   plain random-mutation loop (truncation, byte flips, deleted / repeated lines, numbers swapped for text,
   header fields changed). A failure is any exception other than InputError, or an FRFData that breaks the
   data model's promises.
2. **HDF5 / MATLAB v7.3, raw byte flips, in subprocesses** — random byte flips can make the HDF5 C library hang
   or crash, so each case is read by a worker process with a timeout; a hang or a crash is recorded, the worker
   restarted and the campaign goes on.
3. **HDF5 / MATLAB v7.3 reaching outside the file, in subprocesses** (a share of the HDF5 time) — an object of
   a seed replaced, or a new one added anywhere, by an external link, external raw storage or a virtual dataset
   pointing at a valid file, a damaged one, a FIFO, a key file or nothing; soft-link cycles beside them. Every
   such case must be refused (``input-error``): reading one (``ok``, i.e. data from a file nobody named), a hang
   or a crash is a finding.

Findings (the inputs, and ``summary.json`` with the counts) go to ``--out`` (default ``fuzz/findings``).

Examples::

    python fuzz/fuzz_readers.py --seconds 60
    python fuzz/fuzz_readers.py --seconds 600 --engine random --only hdf5
    make fuzz FUZZ_SECONDS=300
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import random
import selectors
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TIMEOUT = 10.0
"""Seconds a worker may take for one HDF5 case before it counts as a hang."""


# ---------------------------------------------------------------------- seeds
def make_seeds(folder: Path) -> dict[str, Path]:
    """Small valid files of every format, with coherence, averages and non-SI units."""
    import h5py
    import numpy as np

    from frfid.frf import FRFData
    from frfid.io import write
    from frfid.simulate import Structure, steel_bar
    from frfid.units import make_units

    beam = steel_bar(n_elements=10)
    s = Structure([beam]).ground("3Z+", 2e5, 40.0).ground("9Z+", 5e5, 80.0)
    f = np.linspace(5.0, 800.0, 12)
    dofs = ["3Z+", "9Z+"]
    units = make_units("in", "lbf", "receptance")
    H = s.receptance(f, dofs)
    data = FRFData(f, H, dofs, dofs, units=units, coherence=np.full(H.shape, 0.95), averages=8)
    folder.mkdir(parents=True, exist_ok=True)
    seeds = {"ascii": folder / "seed.uff", "binary": folder / "seed_b.uff", "frfid-h5": folder / "seed.h5",
             "generic-h5": folder / "generic.h5", "mat": folder / "seed.mat"}
    write(data, seeds["ascii"])
    write(data, seeds["binary"], format="uff58b")
    write(data, seeds["frfid-h5"])
    with h5py.File(seeds["generic-h5"], "w") as fh:
        ds = fh.create_dataset("frf", data=H / units.to_si)
        ds.attrs["quantity"] = "receptance"
        ds.attrs["units"] = "in/lbf"
        fh["freq"] = f
        fh.create_dataset("dofs", data=dofs, dtype=h5py.string_dtype())
    from tests.matfiles import write_mat73

    write_mat73(seeds["mat"], {"H": H / units.to_si, "f": f, "dofs": dofs, "quantity": "receptance",
                               "units": "in/lbf"})
    return seeds


# ---------------------------------------------------------------------- the property
def check(path: str) -> str:
    """Read ``path``; return ``"ok"`` or ``"input-error"``; raise AssertionError (or whatever read raised)."""
    import numpy as np

    from frfid.errors import InputError
    from frfid.io import read

    try:
        data = read(path)
    except InputError as exc:
        assert "\n" not in str(exc), f"multi-line message: {exc!r}"
        return "input-error"
    f, v = data.frequency, data.values
    assert f.ndim == 1 and f.size and np.all(np.isfinite(f)) and f[0] >= 0 and np.all(np.diff(f) > 0), "frequency"
    assert v.shape == (f.size, len(data.responses), len(data.references)), "shape"
    nan = np.isnan(v)
    assert np.array_equal(nan.any(axis=0), nan.all(axis=0)) and not nan.all(), "NaN beyond unmeasured pairs"
    assert np.all(np.isfinite(v[~nan])), "non-finite FRF values"
    if data.coherence is not None:
        c = data.coherence
        assert c.shape == v.shape and np.all(np.isnan(c) | ((c >= 0) & (c <= 1))), "coherence"
    return "ok"


# ---------------------------------------------------------------------- campaign 1: UFF in process
TOKENS = [b"abc", b"nan", b"inf", b"-inf", b"1e999", b"1D+03", b"-1", b"", b"0", b"1e-320", b"9999999999", b"--",
          b"1.2.3", b"1e+300", b"b", b"58", b"    -1", b"\xff\xfe", b"\x00"]


def mutate_uff(raw: bytes, rng: random.Random) -> bytes:
    kind = rng.randrange(8)
    if kind == 0:
        return raw[:rng.randrange(len(raw))]
    if kind == 1:
        b = bytearray(raw)
        for _ in range(rng.randrange(1, 5)):
            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
        return bytes(b)
    if kind == 2:
        i = rng.randrange(len(raw) + 1)
        return raw[:i] + rng.randbytes(rng.randrange(1, 12)) + raw[i:]
    lines = raw.split(b"\n")
    i = rng.randrange(len(lines))
    if kind == 3:
        del lines[i]
    elif kind == 4:
        lines.insert(i, lines[rng.randrange(len(lines))])
    elif kind == 5:
        lines[i] = lines[i][:rng.randrange(len(lines[i]) + 1)]
    elif kind == 6:
        tokens = lines[i].split()
        if tokens:
            lines[i] = lines[i].replace(rng.choice(tokens), rng.choice(TOKENS), 1)
    else:
        starts = [k for k, ln in enumerate(lines) if ln.strip()[:2] in (b"58", b"16")]
        if starts:
            k = rng.choice(starts) - 1 + rng.randrange(13)
            if k < len(lines):
                line = bytearray(lines[k].ljust(80))
                width = rng.choice([1, 2, 4, 5, 6, 10, 12, 13])
                at = rng.randrange(80 - width + 1)
                line[at:at + width] = rng.choice(TOKENS).rjust(width)[:width]
                lines[k] = bytes(line)
    return b"\n".join(lines)


def uff_random(seeds: list[Path], seconds: float, out: Path, seed: int) -> dict:
    rng = random.Random(seed)
    raws = [p.read_bytes() for p in seeds]
    stats: collections.Counter[str] = collections.Counter()
    failures: dict[str, str] = {}
    case = out / "current.uff"
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        data = raws[rng.randrange(len(raws))]
        for _ in range(rng.choice([1, 1, 1, 2, 3])):
            data = mutate_uff(data, rng)
        case.write_bytes(data)
        try:
            stats[check(str(case))] += 1
        except Exception as exc:
            stats["failure"] += 1
            key = f"{type(exc).__name__}: {str(exc)[:120]}"
            if key not in failures:
                name = f"uff-failure-{len(failures) + 1}.uff"
                shutil.copy(case, out / name)
                failures[key] = name
    case.unlink(missing_ok=True)
    return {"engine": "random", "cases": sum(stats.values()), "outcomes": dict(stats),
            "failures": [{"error": k, "input": v} for k, v in failures.items()]}


def uff_atheris(seeds: list[Path], seconds: float, out: Path) -> dict:
    """Run the atheris child for ``seconds`` and collect libFuzzer's counts."""
    corpus = out / "uff-corpus"
    corpus.mkdir(exist_ok=True)
    for p in seeds:
        shutil.copy(p, corpus / p.name)
    cmd = [sys.executable, __file__, "--atheris-child", f"-max_total_time={int(max(1, seconds))}", "-timeout=20",
           "-rss_limit_mb=4096", f"-artifact_prefix={out}/uff-", "-print_final_stats=1", str(corpus)]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    log = r.stdout + r.stderr
    (out / "atheris.log").write_text(log)
    runs = [int(line.split(":")[-1]) for line in log.splitlines() if "stat::number_of_executed_units" in line]
    artifacts = sorted(p.name for p in out.glob("uff-crash-*")) + sorted(p.name for p in out.glob("uff-timeout-*"))
    return {"engine": "atheris", "cases": runs[-1] if runs else None, "exit_code": r.returncode,
            "failures": [{"input": a} for a in artifacts], "log": "atheris.log"}


def atheris_child(argv: list[str]) -> None:
    import atheris

    with atheris.instrument_imports():
        import frfid.io  # imported under instrumentation, for coverage feedback
        import frfid.io.uff  # noqa: F401
    case = Path(tempfile.mkdtemp(prefix="frfid-atheris-")) / "case.uff"

    def one(data: bytes) -> None:
        case.write_bytes(data)
        check(str(case))

    atheris.Setup([sys.argv[0], *argv], one)
    atheris.Fuzz()


# ---------------------------------------------------------------------- campaign 2: HDF5 byte flips in workers
WORKER = r"""
import sys
sys.path.insert(0, sys.argv[1])
sys.path.insert(0, sys.argv[2])
from fuzz_readers import check
for line in sys.stdin:
    index, path = line.split(maxsplit=1)
    try:
        kind = check(path.strip())
    except Exception as exc:
        kind = "failure " + type(exc).__name__ + ": " + str(exc)[:120].replace("\n", " ")
    print(index, kind, flush=True)
"""


class Worker:
    """A reader process fed one case at a time, with a deadline per case."""

    def __init__(self) -> None:
        self.proc = subprocess.Popen([sys.executable, "-c", WORKER, str(ROOT), str(Path(__file__).parent)],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        self.buffer = b""

    def ask(self, index: int, path: Path, timeout: float) -> str:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(f"{index} {path}\n".encode())
        self.proc.stdin.flush()
        end = time.monotonic() + timeout
        fd = self.proc.stdout.fileno()
        while b"\n" not in self.buffer:
            left = end - time.monotonic()
            sel = selectors.DefaultSelector()
            sel.register(fd, selectors.EVENT_READ)
            if left <= 0 or not sel.select(left):
                return "hang"
            chunk = os.read(fd, 65536)
            if not chunk:
                return f"crash (exit {self.proc.wait()})"
            self.buffer += chunk
        line, self.buffer = self.buffer.split(b"\n", 1)
        return line.decode().split(" ", 1)[1]

    def close(self) -> None:
        self.proc.kill()
        self.proc.wait()


def hdf5_flips(seeds: list[Path], seconds: float, out: Path, seed: int) -> dict:
    rng = random.Random(seed)
    raws = [(p.suffix, p.read_bytes()) for p in seeds]
    stats: collections.Counter[str] = collections.Counter()
    findings: list[dict[str, str]] = []
    worker = Worker()
    end = time.monotonic() + seconds
    n = 0
    try:
        while time.monotonic() < end:
            suffix, raw = raws[rng.randrange(len(raws))]
            b = bytearray(raw)
            for _ in range(rng.randrange(1, 4)):
                b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
            case = out / f"current{suffix}"
            case.write_bytes(b)
            n += 1
            outcome = worker.ask(n, case, TIMEOUT)
            key = outcome.split(" ", 1)[0]  # ok, input-error, hang, crash or failure
            stats[key] += 1
            if key not in ("ok", "input-error"):
                name = f"hdf5-{key}-{n}{suffix}"
                shutil.copy(case, out / name)
                findings.append({"outcome": outcome, "input": name})
                if key in ("hang", "crash"):
                    worker.close()
                    worker = Worker()
    finally:
        worker.close()
        for p in out.glob("current.*"):
            p.unlink()
    return {"engine": "byte flips in subprocesses", "cases": n, "outcomes": dict(stats), "failures": findings}


# ---------------------------------------------------------------------- campaign 3: HDF5 reaching outside the file
REACH_KINDS = ("external link", "external storage", "virtual dataset", "external link elsewhere")


def reach_targets(folder: Path, seeds: list[Path]) -> dict[str, str]:
    """Files an outside reference may point at: valid HDF5, damaged HDF5, a FIFO, a key file, nothing."""
    folder.mkdir(parents=True, exist_ok=True)
    valid = folder / "valid.h5"
    shutil.copy(seeds[0], valid)
    damaged = folder / "damaged.h5"
    damaged.write_bytes(seeds[0].read_bytes()[:700])
    key = folder / "secret.key"
    key.write_bytes(random.Random(1).randbytes(4096))
    fifo = folder / "fifo"
    if not fifo.exists() and hasattr(os, "mkfifo"):
        os.mkfifo(fifo)
    return {"valid": str(valid), "damaged": str(damaged), "key": str(key), "fifo": str(fifo),
            "missing": str(folder / "missing.h5")}


def mutate_reach(seed: Path, case: Path, rng: random.Random, targets: dict[str, str]) -> str:
    """Copy ``seed`` to ``case`` and make one object reach outside it; returns what was done."""
    import h5py
    import numpy as np

    shutil.copy(seed, case)
    kind = rng.choice(REACH_KINDS)
    target_name = rng.choice(sorted(targets))
    target = targets[target_name]
    with h5py.File(case, "r+") as f:
        datasets: list[str] = []
        groups: list[str] = ["/"]
        f.visititems(lambda n, o: (datasets if isinstance(o, h5py.Dataset) else groups).append("/" + n))
        name = rng.choice(datasets)
        old = f[name]
        shape, dtype = old.shape, old.dtype
        fixed = dtype.kind in "fiuc" or (dtype.names is not None and all(dtype[n].kind in "fiu" for n in dtype.names))
        if kind == "external storage" and fixed and shape:
            del f[name]
            nbytes = int(np.prod(shape)) * dtype.itemsize
            f.create_dataset(name, shape=shape, dtype=dtype, external=[(target, rng.choice([0, 16]), nbytes)])
        elif kind == "virtual dataset" and fixed and shape:
            del f[name]
            layout = h5py.VirtualLayout(shape=shape, dtype=dtype)
            layout[...] = h5py.VirtualSource(target, rng.choice([name, "/frf", "/nope"]), shape=shape)
            f.create_virtual_dataset(name, layout)
        elif kind == "external link elsewhere":
            group = f[rng.choice(groups)]
            group[f"link{rng.randrange(100)}"] = h5py.ExternalLink(target, rng.choice(["/", name, "/nope"]))
            if rng.random() < 0.5:
                group[f"cycle{rng.randrange(100)}"] = h5py.SoftLink(group.name)
        else:
            kind = "external link"
            del f[name]
            f[name] = h5py.ExternalLink(target, rng.choice([name, "/frf", "/", "/nope"]))
    return f"{kind} at {name} to {target_name}"


def hdf5_reach(seeds: list[Path], seconds: float, out: Path, seed: int, max_cases: int | None = None) -> dict:
    """Campaign 3: every case must be refused; ``ok`` (read), a hang or a crash is a finding."""
    rng = random.Random(seed)
    targets = reach_targets(out / "reach-targets", seeds)
    stats: collections.Counter[str] = collections.Counter()
    findings: list[dict[str, str]] = []
    worker = Worker()
    end = time.monotonic() + seconds
    n = 0
    try:
        while time.monotonic() < end and (max_cases is None or n < max_cases):
            source = seeds[rng.randrange(len(seeds))]
            case = out / f"current-reach{source.suffix}"
            what = mutate_reach(source, case, rng, targets)
            n += 1
            outcome = worker.ask(n, case, TIMEOUT)
            key = outcome.split(" ", 1)[0]
            stats[key] += 1
            if key != "input-error":
                name = f"reach-{key}-{n}{source.suffix}"
                shutil.copy(case, out / name)
                findings.append({"outcome": outcome, "mutation": what, "input": name})
                if key in ("hang", "crash"):
                    worker.close()
                    worker = Worker()
    finally:
        worker.close()
        for p in out.glob("current-reach.*"):
            p.unlink()
    return {"engine": "outside references in subprocesses", "cases": n, "outcomes": dict(stats),
            "failures": findings}


# ---------------------------------------------------------------------- main
def main() -> int:
    if len(sys.argv) > 1 and sys.argv[1] == "--atheris-child":
        atheris_child(sys.argv[2:])
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="total time, split between the campaigns")
    ap.add_argument("--engine", choices=["auto", "atheris", "random"], default="auto",
                    help="UFF campaign: atheris if installed (auto), or the plain random-mutation loop")
    ap.add_argument("--only", choices=["uff", "hdf5"], help="run one campaign only (it gets all the time)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the random mutations")
    ap.add_argument("--out", type=Path, default=ROOT / "fuzz" / "findings", help="where findings go")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    seeds = make_seeds(args.out / "seeds")
    engine = args.engine
    if engine == "auto":
        try:
            import atheris  # noqa: F401 - only whether it is installed
            engine = "atheris"
        except ImportError:
            engine = "random"
            print("atheris is not installed: using the plain random-mutation loop for UFF", file=sys.stderr)
    share = {"uff": 1.0, "hdf5": 0.0}.get(args.only or "", 0.5)
    summary: dict[str, object] = {"seconds": args.seconds, "seed": args.seed}
    uff_seeds = [seeds["ascii"], seeds["binary"]]
    h5_seeds = [seeds["frfid-h5"], seeds["generic-h5"], seeds["mat"]]
    if share > 0:
        t = args.seconds * share
        summary["uff"] = uff_atheris(uff_seeds, t, args.out) if engine == "atheris" else \
            uff_random(uff_seeds, t, args.out, args.seed)
    if share < 1:
        t = args.seconds * (1 - share)
        summary["hdf5"] = hdf5_flips(h5_seeds, 0.75 * t, args.out, args.seed)
        summary["hdf5-reach"] = hdf5_reach(h5_seeds, 0.25 * t, args.out, args.seed)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    bad = 0
    for name in ("uff", "hdf5", "hdf5-reach"):
        part = summary.get(name)
        if isinstance(part, dict):
            failures = part.get("failures") or []
            bad += len(failures)
            print(f"{name}: {part['engine']}: {part['cases']} cases, {len(failures)} failure(s)"
                  + (f" — {part['outcomes']}" if "outcomes" in part else ""))
    print(f"summary: {args.out / 'summary.json'}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
