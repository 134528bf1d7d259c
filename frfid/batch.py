"""Batch runs for shell pipelines: a manifest of datasets in, one JSON report per line out, in manifest order."""

from __future__ import annotations

import itertools
import json
import shlex
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from frfid.display import path_text, utf8_safe
from frfid.errors import InputError

EXIT_OK, EXIT_CHECKS, EXIT_INPUT = 0, 1, 2


@dataclass(frozen=True)
class Entry:
    """One manifest line: the connected file, the free file(s) and the line's own options, or what was wrong
    with the line."""

    line: int
    connected: str
    free: tuple[str, ...]
    problem: str | None = None
    options: Any = None
    """The line's :class:`~frfid.pipeline.IdentifyOptions` when it carries options of its own (None: the run's)."""


LineParser = Callable[[list[str]], tuple[list[str], Any]]
"""``fields -> (files, options or None)``; raises ValueError with the message for a bad line."""


def manifest_lines(text: str) -> list[str]:
    """Split manifest text into lines at ``\n`` and ``\r\n`` only (a form feed or U+2028 inside a line is
    part of that line, unlike :meth:`str.splitlines`)."""
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    return [ln[:-1] if ln.endswith("\r") else ln for ln in lines]


def parse_manifest(text: str, parse_line: LineParser | None = None, in_situ: bool = False) -> list[Entry]:
    """Parse manifest text: ``CONN FREE [FREE ...] [OPTIONS]`` per line, ``#`` comments and blank lines skipped.

    Fields are split like a shell would (quotes allowed for paths with spaces). ``parse_line`` separates the
    files from the line's own identify options (the CLI passes one built on the command's own option
    definitions); without it every field is a file. A bad line is kept as an entry with a ``problem`` so that
    it yields an error line in order. With ``in_situ`` each line names one assembled-state file (``ASSEMBLED
    [OPTIONS]``).
    """
    entries = []
    for no, raw in enumerate(manifest_lines(text), start=1):
        try:
            fields = shlex.split(raw, comments=True)
        except ValueError as exc:
            entries.append(Entry(no, raw.strip(), (), f"manifest line {no}: {exc}"))
            continue
        if not fields:
            continue
        options = None
        if parse_line is not None:
            try:
                files, options = parse_line(fields)
            except ValueError as exc:  # the record names the files the line gives before its options
                files = list(itertools.takewhile(lambda f: not f.startswith("-"), fields)) or fields[:1]
                entries.append(Entry(no, files[0], tuple(files[1:]), f"manifest line {no}: {exc}"))
                continue
        else:
            files = fields
        if in_situ:
            if len(files) != 1:
                entries.append(Entry(no, files[0] if files else "", (), f"manifest line {no}: --in-situ expects "
                                     f"one file (the assembled state) per line, got {len(files)}"))
                continue
            entries.append(Entry(no, files[0], (), None, options) if options is not None else Entry(no, files[0], ()))
            continue
        if len(files) < 2:
            entries.append(Entry(no, files[0] if files else "", tuple(files[1:]),
                                 f"manifest line {no}: expected CONN FREE [FREE ...] [OPTIONS], got "
                                 f"{len(files)} file(s)"))
            continue
        entries.append(Entry(no, files[0], tuple(files[1:]), options=options))
    return entries


def parse_shard(text: str) -> tuple[int, int]:
    """Parse ``I/N`` (1 <= I <= N)."""
    try:
        i_text, n_text = text.split("/")
        i, n = int(i_text), int(n_text)
    except ValueError:
        raise ValueError(f"{text!r} is not I/N (e.g. 1/4)") from None
    if i == 0 and n >= 1:
        raise ValueError(f"{text!r}: I counts from 1 to N; for a 0-based task id (SLURM_ARRAY_TASK_ID) give "
                         f"$((SLURM_ARRAY_TASK_ID+1))/{n}")
    if not 1 <= i <= n:
        raise ValueError(f"{text!r}: I must be between 1 and N")
    return i, n


def _inputs(entry: Entry) -> dict[str, Any]:
    """The ``inputs`` of an error record: the same shape as a report's (``{"path": ...}`` objects)."""
    return {"connected": {"path": path_text(entry.connected)},
            "free": [{"path": path_text(f)} for f in entry.free], "line": entry.line}


def identify_entry(work: tuple[Entry, Any]) -> tuple[dict[str, Any], int]:
    """Identify one entry with its options; returns the report (or an error record) and its exit status.

    Never raises: an :class:`InputError` becomes ``{"inputs": ..., "error": "..."}``, and so does an unexpected
    exception (a fault in frfid, not necessarily in the input), as ``"internal error: ..."``, so that one dataset
    cannot stop a batch of hundreds.
    """
    from frfid.pipeline import identify_files

    entry, options = work
    options = entry.options or options
    inputs = _inputs(entry)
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
    run.report["inputs"]["line"] = entry.line
    return run.report, EXIT_OK if run.passed else EXIT_CHECKS


def json_line(report: dict[str, Any]) -> str:
    """One report as one line of JSON (no NaN/Infinity tokens: the report holds null for those)."""
    return utf8_safe(json.dumps(report, ensure_ascii=False, separators=(",", ":"), allow_nan=False))


def identify_entry_line(work: tuple[Entry, Any]) -> tuple[str, int, list[tuple[str, str]]]:
    """:func:`identify_entry` with the report serialised where it was made, and its messages for stderr: why it
    failed (the error, or each failed check) first, then its warnings and notices (a worker sends back one string
    and a short list, not a nested dict to unpickle or parse, so the parent process only writes)."""
    from frfid.terminal import item_label, messages

    report, status = identify_entry(work)
    if status == EXIT_INPUT:
        return json_line(report), status, [("error", report["error"])]
    failed = [("check failed", f"{item_label(i)}: {i.get('verdict', 'fail').upper()} {i['message']}")
              for i in report["checks"]["items"] if not i["passed"]]
    return json_line(report), status, [*failed, *messages(report)]


def _worker_init() -> None:
    """Worker processes share the cores: keep BLAS to one thread each (read when numpy loads in the worker);
    and they die with the parent (:func:`frfid.signals.worker_init`)."""
    import os

    from frfid.signals import worker_init

    worker_init()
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
    from frfid.signals import stop_workers

    pool = ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_worker_init)
    try:
        # small chunks: the last ones keep every worker busy to the end (a dataset costs far more than a hand-off)
        yield from pool.map(fn, work, chunksize=max(1, len(work) // (jobs * 64)))
    except BaseException:  # Ctrl-C, SIGTERM, a closed stdout, the consumer gone: the workers go now, too
        stop_workers(pool)
        raise
    pool.shutdown()


def run_batch(entries: Sequence[Entry], options: Any, jobs: int = 1,
              emit: Callable[[str], None] = print) -> int:
    """Run a batch, emitting one JSON line per entry; returns the exit status (2 bad input, 1 checks, 0 ok)."""
    from frfid.terminal import MessageSink

    worst_input = worst_check = False
    progress = progress_bar(len(entries), "datasets")
    sink = MessageSink()  # warnings and notices on stderr, each distinct one once for the whole batch
    try:
        work = [(e, options) for e in entries]
        for n, (line, status, msgs) in enumerate(run_entries(work, jobs, identify_entry_line), start=1):
            emit(line)
            sink.emit_messages(msgs, f"manifest line {entries[n - 1].line}")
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
