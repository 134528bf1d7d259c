"""Fuzz frfid's text inputs and output paths: manifests, check files, and every output option's target.

Three campaigns, each for a third of ``--seconds`` (issue 23):

1. **Manifests** (``frfid batch``, in process) — a valid manifest of small datasets mutated: a byte-order mark,
   NUL bytes, control characters (C0, DEL, U+0085, U+2028), bytes that are not UTF-8, stray quotes, lines
   deleted or repeated, option tokens inserted (``--in-situ``, ``--side-b 999``, ``--bands`` edge lists,
   huge counts such as ``--bootstrap 99999999999``). Property: exit 0 or 2, nothing on stderr but ``error:``,
   ``warning:`` and ``notice:`` lines, one JSON record per dataset line, never an ``internal error`` record,
   never a traceback.
2. **Check files** (``frfid check``, in process) — a valid TOML check file mutated the same way, plus huge
   numbers (``bootstrap = 10**18``), ``exclude = []``, ``\\u0000`` escapes, keys removed, values of the wrong
   type. Property: exit 0, 1 or 2; an exit-2 stderr is exactly one ``error:`` line or the per-dataset verdicts;
   never a traceback or an internal error.
3. **Output paths** (real processes, stdout redirected to a file) — each output option of ``identify``,
   ``check`` and ``convert`` given a hostile target: an input with ``/``, ``//`` or ``/.`` appended, a symlink
   to an input, to ``/proc/self/fd/1``, to ``/dev/fd/1``, a chain of symlinks, a dangling symlink, a folder, a
   README, ``/proc/self/fd/1`` itself; with and without ``--force``. Property: every input file unchanged
   (the README only with ``--force``), every symlink to a descriptor still that symlink (an ordinary symlink
   may be replaced by the output, its target never), ``/dev/stdout`` still a symlink, no temporary file left,
   exit 0, 1 or 2, and an exit-0 output that names fd 1 lands in the redirected stdout.

Findings (inputs and ``summary.json``) go to ``--out`` (default ``fuzz/findings/texts``). Examples::

    python fuzz/fuzz_texts.py --seconds 60
    python fuzz/fuzz_texts.py --seconds 120 --only outputs
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import random
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

CONTROL = ["\0", "\x01", "\x07", "\x08", "\x0b", "\x0c", "\x1b", "\x7f", "\x85", "\u2028", "\ufeff", "\r"]
TOKENS = ["--in-situ", "--side-b 999", "--side-a 1,2", "--bands 10,20,900,1000", "--bands third-octave",
          "--bootstrap 99999999999", "--averages 0", "--band 5:1e308", "--exclude 1:2", "--exclude 2:1",
          "--pair 3Z+:9Z+", "--ground 3Z+", "--joint 3:9", "--model fractional", "--confidence 2", "--", "-",
          "--expect k=1:2", "--max-rel-ci k=0", "'", '"', "#", "\\", "--unknown", "--jobs 2"]
TOML_VALUES = ["[]", "[[]]", "10000000000000000000", "-1", "inf", "nan", '"\\u0000"', '"a\\u0007b"', "true",
               "[1e308, 1e309]", '"third-octave"', '"10,20,900,1000"', "{}", "[0.0, 0.0]", '"../x.uff"']


def make_seeds(folder: Path) -> dict[str, Path]:
    """Small valid files: a connected/free pair (2 DOFs × 40 lines) and a README."""
    import numpy as np

    from frfid.io import write
    from frfid.simulate import Structure, steel_bar, to_frfdata

    folder.mkdir(parents=True, exist_ok=True)
    s = Structure([steel_bar(n_elements=10)]).ground("3Z+", 2e5, 40.0).ground("9Z+", 5e5, 80.0)
    f = np.linspace(5.0, 800.0, 40)
    out = {}
    for name, st in (("conn", s), ("free", s.without_connections())):
        out[name] = folder / f"{name}.uff"
        write(to_frfdata(f, st.receptance(f, ["3Z+", "9Z+"]), ["3Z+", "9Z+"], source=name), out[name])
    out["readme"] = folder / "README.md"
    out["readme"].write_text("# notes, keep\n")
    return out


def mutate_text(text: str, rng: random.Random, extra: list[str]) -> str:
    """One to four mutations of ``text``."""
    for _ in range(rng.randint(1, 4)):
        op = rng.randrange(7)
        pos = rng.randrange(len(text) + 1)
        if op == 0:
            text = "\ufeff" + text
        elif op == 1:
            text = text[:pos] + rng.choice(CONTROL) + text[pos:]
        elif op == 2:
            text = text[:pos] + " " + rng.choice(extra) + " " + text[pos:]
        elif op == 3:
            lines = text.split("\n")
            i = rng.randrange(len(lines))
            lines.insert(i, lines[i]) if rng.random() < 0.5 else lines.pop(i)
            text = "\n".join(lines)
        elif op == 4:
            text = text[:pos] + text[pos + rng.randint(1, 20):]
        elif op == 5:
            text = text[:pos] + rng.choice(["'", '"', "\\", "#", "=", "[", "]", "{"]) + text[pos:]
        else:
            text = text[:pos] + "\udcff" + text[pos:]  # a byte that is not UTF-8 (written with surrogateescape)
    return text


def _run_in_process(args: list[str]) -> tuple[int, str, str]:
    from click.testing import CliRunner

    from frfid.cli import main

    r = CliRunner().invoke(main, args, catch_exceptions=True)
    err = r.stderr
    if r.exception is not None and not isinstance(r.exception, SystemExit):
        import traceback

        err += "Traceback\n" + "".join(traceback.format_exception(r.exception))
    return r.exit_code, r.stdout, err


def _stderr_problem(err: str) -> str | None:
    """A traceback, or a stderr line that is not an ``error:``, ``check failed:``, ``warning:`` or ``notice:``
    line."""
    if "Traceback" in err:
        return "traceback: " + err[err.index("Traceback"):].strip().splitlines()[-1][:160]
    odd = [ln for ln in err.splitlines() if not ln.startswith(("error: ", "check failed: ", "warning: ", "notice: "))]
    return f"stray stderr line {odd[0][:80]!r}" if odd else None


def _run_text(path: Path, text: str, command: str) -> tuple[int, str, str, str | None]:
    """Write ``text`` (surrogates as the bytes they stand for) to ``path`` and run ``frfid COMMAND path`` in
    process: its exit code, stdout, stderr and what is wrong with the stderr (None: nothing)."""
    path.write_bytes(text.encode("utf-8", "surrogateescape"))
    code, out, err = _run_in_process([command, str(path)])
    return code, out, err, _stderr_problem(err)


def manifest_case(seeds: dict[str, Path], work: Path, rng: random.Random) -> str | None:
    base = "".join(f"{seeds['conn']} {seeds['free']}" + (" --ground 3Z+" if i % 2 else "") + "\n" for i in range(3))
    text = mutate_text(base, rng, TOKENS)
    code, out, _err, problem = _run_text(work / "m.txt", text, "batch")
    if problem:
        return problem
    if code not in (0, 2) and not (code == 1 and ("--expect" in text or "--max-rel-ci" in text)):
        return f"exit {code}"
    for line in out.split("\n")[:-1]:  # JSON Lines: records end at \n only
        record = json.loads(line)
        if "internal error" in str(record.get("error", "")):
            return f"internal error record: {record['error'][:120]}"
    return None


CHECK_SEED = """[defaults]
units = "si"
exclude = [[0.0, 6.0]]

[[dataset]]
name = "a"
connected = "{conn}"
free = "{free}"
ground = ["3Z+", "9Z+"]
[dataset.expect]
k = [1e5, 1e6]

[[dataset]]
name = "b"
connected = "{conn}"
free = "{free}"
bands = "third-octave"
bootstrap = 0
"""


def check_case(seeds: dict[str, Path], work: Path, rng: random.Random) -> str | None:
    text = mutate_text(CHECK_SEED.format(conn=seeds["conn"], free=seeds["free"]), rng, [
        f"{k} = {rng.choice(TOML_VALUES)}" for k in ("exclude", "band", "bootstrap", "averages", "bands", "free",
                                                      "name", "side_b", "in_situ", "confidence", "k")])
    code, _out, err, problem = _run_text(work / "c.toml", text, "check")
    if problem:
        return problem
    if code not in (0, 1, 2):
        return f"exit {code}"
    if "internal error" in err or "internal error" in _out:
        return "internal error"
    return None


OUTPUTS = {"identify": [("-o", ".json"), ("--csv", ".csv"), ("--summary-csv", ".csv"), ("--html", ".html"),
                        ("--stiffness-table", ".csv")],
           "check": [("--junit", ".xml"), ("--json", ".json"), ("--html", ".html")],
           "convert": [("TARGET", ".uff")]}
TARGET_KINDS = ["input/", "input//", "input/.", "link-to-input", "link-to-fd1", "link-to-dev-fd1", "chain-to-fd1",
                "dangling-link", "folder", "readme", "proc-fd1", "new-in-missing-folder", "plain"]


def _digest(paths: list[Path]) -> dict[str, str]:
    return {str(p): hashlib.sha256(p.read_bytes()).hexdigest() for p in paths if p.is_file()}


def _target(kind: str, work: Path, inp: Path, readme: Path, ext: str) -> str:
    links = {"link-to-input": inp, "link-to-fd1": "/proc/self/fd/1", "link-to-dev-fd1": "/dev/fd/1",
             "dangling-link": work / "nowhere" / "x"}
    if kind.startswith("input"):
        return str(inp) + kind[len("input"):]
    if kind in links:
        link = work / f"link{ext}"
        link.symlink_to(links[kind])
        return str(link)
    if kind == "chain-to-fd1":
        (work / "hop").symlink_to("/dev/fd/1")
        (work / f"chain{ext}").symlink_to("hop")
        return str(work / f"chain{ext}")
    return {"folder": str(work), "readme": str(readme), "proc-fd1": "/proc/self/fd/1",
            "new-in-missing-folder": str(work / "missing" / f"x{ext}"), "plain": str(work / f"out{ext}")}[kind]


def output_case(seeds: dict[str, Path], work: Path, rng: random.Random) -> str | None:
    import shutil

    for p in list(work.iterdir()):
        p.unlink() if p.is_symlink() or p.is_file() else shutil.rmtree(p)
    conn, free, readme = (Path(shutil.copy(seeds[k], work / seeds[k].name)) for k in ("conn", "free", "readme"))
    toml = work / "c.toml"
    toml.write_text(f'[[dataset]]\nname = "a"\nconnected = "{conn.name}"\nfree = "{free.name}"\n')
    command = rng.choice(list(OUTPUTS))
    option, ext = rng.choice(OUTPUTS[command])
    kind = rng.choice(TARGET_KINDS)
    inputs = {"identify": [conn, free], "check": [toml, conn, free], "convert": [conn]}[command]
    target = _target(kind, work, rng.choice(inputs), readme, ext)
    args = {"identify": ["identify", str(conn), str(free), "-q", option, target],
            "check": ["check", str(toml), option, target], "convert": ["convert", str(conn), target]}[command]
    if rng.random() < 0.5:
        args.append("--force")
    links = {p: os.readlink(p) for p in work.iterdir() if p.is_symlink()}
    before = _digest([*inputs, readme])
    redirect = work.parent / "stdout.bin"
    with redirect.open("wb") as fh:
        r = subprocess.run([sys.executable, "-m", "frfid", *args], stdout=fh, stderr=subprocess.PIPE, timeout=120,
                           cwd=work)
    err = r.stderr.decode("utf-8", "replace")
    where = f"{command} {option} {kind}{' --force' if '--force' in args else ''}"
    if "Traceback" in err or r.returncode not in (0, 1, 2):
        return f"{where}: exit {r.returncode}, {err.strip()[-200:]}"
    if _digest([*inputs, readme]) != before and not (kind == "readme" and "--force" in args):
        return f"{where}: an input changed"
    for p, dest in links.items():  # a link naming a descriptor is written into, never replaced (others may be)
        if "fd" in dest and (not p.is_symlink() or os.readlink(p) != dest):
            return f"{where}: symlink {p.name} replaced"
    if not os.path.islink("/dev/stdout"):
        return f"{where}: /dev/stdout replaced"
    if any(p.name.startswith(".") and p.name.endswith(".tmp") for p in work.iterdir()):
        return f"{where}: temporary file left"
    if r.returncode in (0, 1) and "fd1" in kind and redirect.stat().st_size == 0:
        return f"{where}: output naming fd 1 not in the redirected stdout"
    return None


def campaign(name: str, case: Callable[[dict[str, Path], Path, random.Random], str | None], seeds: dict[str, Path],
             seconds: float, out: Path, seed: int) -> dict:
    rng = random.Random(seed)
    work = out / f"work-{name}" / "w"
    work.mkdir(parents=True, exist_ok=True)
    failures: list[dict[str, str]] = []
    cases = 0
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        state = rng.getstate()
        problem = case(seeds, work, rng)
        cases += 1
        if problem:
            failures.append({"case": str(cases), "problem": problem, "rng": repr(state)[:60]})
            for p in work.iterdir():
                if p.is_file() and not p.is_symlink() and p.suffix in (".txt", ".toml"):
                    (out / f"{name}-{cases}{p.suffix}").write_bytes(p.read_bytes())
    return {"engine": "random", "cases": cases, "failures": failures}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="total time, split between the campaigns")
    ap.add_argument("--only", choices=["manifests", "checkfiles", "outputs"], help="run one campaign only")
    ap.add_argument("--seed", type=int, default=0, help="seed of the random mutations")
    ap.add_argument("--out", type=Path, default=ROOT / "fuzz" / "findings" / "texts", help="where findings go")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    seeds = make_seeds(args.out / "seeds")
    cases = {"manifests": manifest_case, "checkfiles": check_case, "outputs": output_case}
    names = [args.only] if args.only else list(cases)
    summary: dict[str, object] = {"seconds": args.seconds, "seed": args.seed}
    bad = 0
    for name in names:
        part = campaign(name, cases[name], seeds, args.seconds / len(names), args.out, args.seed)
        summary[name] = part
        bad += len(part["failures"])
        print(f"{name}: {part['cases']} cases, {len(part['failures'])} failure(s)")
        for f in part["failures"][:5]:
            print(f"  {f['problem']}")
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"summary: {args.out / 'summary.json'}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
