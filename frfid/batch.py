"""Batch runs for shell pipelines: a manifest of datasets in, one JSON report per line out, in manifest order."""

from __future__ import annotations

import json
import shlex
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from frfid.errors import InputError

EXIT_OK, EXIT_CHECKS, EXIT_INPUT = 0, 1, 2


@dataclass(frozen=True)
class Entry:
    """One manifest line: the connected file and the free file(s), or what was wrong with the line."""

    line: int
    connected: str
    free: tuple[str, ...]
    problem: str | None = None


def parse_manifest(text: str, in_situ: bool = False) -> list[Entry]:
    """Parse manifest text: ``CONN FREE [FREE ...]`` per line, ``#`` comments and blank lines skipped.

    Fields are split like a shell would (quotes allowed for paths with spaces). A line with fewer than two
    fields is kept as an entry with a ``problem`` so that it yields an error line in order. With ``in_situ``
    each line is one assembled-state file (``ASSEMBLED``), and more fields are the problem.
    """
    entries = []
    for no, raw in enumerate(text.splitlines(), start=1):
        try:
            fields = shlex.split(raw, comments=True)
        except ValueError as exc:
            entries.append(Entry(no, raw.strip(), (), f"manifest line {no}: {exc}"))
            continue
        if not fields:
            continue
        if in_situ:
            if len(fields) != 1:
                entries.append(Entry(no, fields[0], (), f"manifest line {no}: --in-situ expects one file (the "
                                                        f"assembled state) per line, got {len(fields)} fields"))
                continue
            entries.append(Entry(no, fields[0], ()))
            continue
        if len(fields) < 2:
            entries.append(Entry(no, fields[0], (), f"manifest line {no}: expected CONN FREE [FREE ...], "
                                                    f"got one field"))
            continue
        entries.append(Entry(no, fields[0], tuple(fields[1:])))
    return entries


def parse_shard(text: str) -> tuple[int, int]:
    """Parse ``I/N`` (1 <= I <= N)."""
    try:
        i_text, n_text = text.split("/")
        i, n = int(i_text), int(n_text)
    except ValueError:
        raise ValueError(f"{text!r} is not I/N (e.g. 1/4)") from None
    if not 1 <= i <= n:
        raise ValueError(f"{text!r}: I must be between 1 and N")
    return i, n


def identify_entry(work: tuple[Entry, Any]) -> tuple[dict[str, Any], int]:
    """Identify one entry with its options; returns the report (or an error record) and its exit status.

    Never raises: an :class:`InputError` becomes ``{"inputs": ..., "error": "..."}``, and so does an unexpected
    exception (a fault in frfid, not necessarily in the input), as ``"internal error: ..."``, so that one dataset
    cannot stop a batch of hundreds.
    """
    from frfid.pipeline import identify_files

    entry, options = work
    inputs = {"connected": entry.connected, "free": list(entry.free), "line": entry.line}
    if entry.problem:
        return {"inputs": inputs, "error": entry.problem}, EXIT_INPUT
    try:
        run = identify_files(entry.connected, list(entry.free), options)
    except InputError as exc:
        return {"inputs": inputs, "error": str(exc)}, EXIT_INPUT
    except Exception as exc:  # any other fault: reported for this dataset, the batch goes on
        message = f"internal error: {type(exc).__name__}: {exc}".rstrip(": ")
        return {"inputs": inputs, "error": f"{message} (a fault in frfid; please report it with this dataset)"}, \
            EXIT_INPUT
    return run.report, EXIT_OK if run.passed else EXIT_CHECKS


def json_line(report: dict[str, Any]) -> str:
    """One report as one line of JSON (no NaN/Infinity tokens: the report holds null for those)."""
    return json.dumps(report, ensure_ascii=False, separators=(",", ":"), allow_nan=False)


def identify_entry_line(work: tuple[Entry, Any]) -> tuple[str, int]:
    """:func:`identify_entry` with the report serialised where it was made (a worker sends back one string, not
    a nested dict to unpickle, so the parent process only writes)."""
    report, status = identify_entry(work)
    return json_line(report), status


def _one_thread_per_worker() -> None:
    """Worker processes share the cores: keep BLAS to one thread each (read when numpy loads in the worker)."""
    import os

    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"


def run_entries(work: Sequence[tuple[Entry, Any]], jobs: int = 1,
                fn: Callable[[tuple[Entry, Any]], Any] = identify_entry) -> Iterator[Any]:
    """Yield ``fn((entry, options))`` — by default ``(report, status)`` — per item, in order; ``jobs > 1`` uses
    worker processes."""
    if jobs <= 1 or len(work) <= 1:
        yield from map(fn, work)
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    ctx = multiprocessing.get_context("fork") if sys.platform.startswith("linux") else None
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_one_thread_per_worker) as pool:
        # small chunks: the last ones keep every worker busy to the end (a dataset costs far more than a hand-off)
        yield from pool.map(fn, work, chunksize=max(1, len(work) // (jobs * 64)))


def run_batch(entries: Sequence[Entry], options: Any, jobs: int = 1,
              emit: Callable[[str], None] = print) -> int:
    """Run a batch, emitting one JSON line per entry; returns the exit status (2 bad input, 1 checks, 0 ok)."""
    worst_input = worst_check = False
    progress = progress_bar(len(entries), "datasets")
    try:
        work = [(e, options) for e in entries]
        for n, (line, status) in enumerate(run_entries(work, jobs, identify_entry_line), start=1):
            emit(line)
            worst_input |= status == EXIT_INPUT
            worst_check |= status == EXIT_CHECKS
            progress(n)
    finally:
        progress(-1)
    return EXIT_INPUT if worst_input else EXIT_CHECKS if worst_check else EXIT_OK


def progress_bar(total: int, what: str) -> Callable[[int], None]:
    """A progress bar on stderr when it is a terminal; a no-op otherwise. Call with -1 to close."""
    if not sys.stderr.isatty() or total < 2:
        return lambda n: None
    from rich.console import Console
    from rich.progress import Progress

    bar = Progress(console=Console(stderr=True), transient=True)
    task = bar.add_task(what, total=total)
    bar.start()

    def update(n: int) -> None:
        if n < 0:
            bar.stop()
        else:
            bar.update(task, completed=n)

    return update
