"""Batch runs for shell pipelines: a manifest of datasets in, one JSON report per line out, in manifest order."""

from __future__ import annotations

import contextlib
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
    it yields an error line in order. With ``in_situ`` (the run's, or the line's own ``--in-situ``) each line
    names one assembled-state file (``ASSEMBLED [OPTIONS]``). A byte-order mark at the start is not part of
    the first path.
    """
    return list(manifest_shard(text, parse_line, in_situ)[0])


def manifest_shard(text: str, parse_line: LineParser | None = None, in_situ: bool = False,
                   shard: tuple[int, int] = (1, 1)) -> tuple[Sequence[Entry], int]:
    """:func:`parse_manifest` for datasets ``I, I+N, I+2N, …`` only (``shard = (I, N)``), as a sequence that
    parses each line when it is first asked for; also returns how many datasets the whole manifest lists.

    Notes
    -----
    Only the shard's lines are split and parsed, each when the batch reaches it: a line is a dataset unless it
    is blank or a comment, which its first character tells. A line whose fields hold no option (none starts
    with ``-``) skips the option parser, which costs 0.7 ms a line (click builds a context for it). Before, a
    10⁶-line manifest was parsed whole before its first dataset, in every shard: 12 minutes.
    """
    index, count = shard
    picked: list[tuple[int, str]] = []
    total = 0
    lines = manifest_lines(text[1:] if text.startswith("\ufeff") else text)
    for no, raw in enumerate(lines, start=1):
        lead = raw.lstrip(_SHELL_SPACE)
        if not lead or lead.startswith("#"):
            continue  # what shlex would split into no field
        total += 1
        if (total - index) % count == 0 and total >= index:
            picked.append((no, raw))
    return _Entries(picked, parse_line, in_situ), total


class _Entries(Sequence[Entry]):
    """Manifest lines parsed into :class:`Entry` when first asked for (the last few kept)."""

    def __init__(self, lines: list[tuple[int, str]], parse_line: LineParser | None, in_situ: bool) -> None:
        self._lines, self._parse, self._in_situ = lines, parse_line, in_situ
        self._kept: dict[int, Entry] = {}

    def __len__(self) -> int:
        return len(self._lines)

    def __getitem__(self, i: Any) -> Any:
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        i = range(len(self))[i]  # negative indices, IndexError
        if i not in self._kept:
            if len(self._kept) >= 4096:
                self._kept.pop(next(iter(self._kept)))
            self._kept[i] = _entry(*self._lines[i], self._parse, self._in_situ)
        return self._kept[i]


_SHELL_SPACE = " \t\r\n"
"""What :func:`shlex.split` takes as white space (no other character)."""


def _entry(no: int, raw: str, parse_line: LineParser | None, in_situ: bool) -> Entry:
    """One manifest line (not blank, not a comment) as an :class:`Entry`."""
    try:
        fields = shlex.split(raw, comments=True)
    except ValueError as exc:
        return Entry(no, raw.strip(), (), f"manifest line {no}: {exc}")
    if not fields:  # cannot happen for a line that is neither blank nor a comment, but never an IndexError
        return Entry(no, raw.strip(), (), f"manifest line {no}: no file named")
    nul = next((k for k, f in enumerate(fields, start=1) if "\0" in f), None)
    if nul is not None:
        return Entry(no, fields[0], (), f"manifest line {no}: field {nul} holds a NUL byte (\\0), which no file "
                     "name or option can hold")
    options = None
    files = fields
    if parse_line is not None and any(f.startswith("-") for f in fields):
        try:
            files, options = parse_line(fields)
        except ValueError as exc:  # the record names the files the line gives before its options
            files = list(itertools.takewhile(lambda f: not f.startswith("-"), fields)) or fields[:1]
            return Entry(no, files[0], tuple(files[1:]), f"manifest line {no}: {exc}")
    if options is not None and getattr(options, "in_situ", False):
        in_situ = True
    if in_situ:
        if len(files) != 1:
            return Entry(no, files[0] if files else "", (), f"manifest line {no}: --in-situ expects one file (the "
                         f"assembled state) per line, got {len(files)}")
        return Entry(no, files[0], (), None, options)
    if len(files) < 2:
        return Entry(no, files[0] if files else "", tuple(files[1:]),
                     f"manifest line {no}: expected CONN FREE [FREE ...] [OPTIONS], got {len(files)} file(s)")
    return Entry(no, files[0], tuple(files[1:]), options=options)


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
    """One report as one line of JSON (no NaN/Infinity tokens: the report holds null for those).

    U+0085, U+2028 and U+2029 (from a file or path name) are escaped: JSON allows them raw inside strings, but
    tools that split text into lines at them (Python's ``str.splitlines``, JavaScript before ES2019) would cut
    the record in two.
    """
    text = json.dumps(report, ensure_ascii=False, separators=(",", ":"), allow_nan=False)
    return utf8_safe(text.translate(_LINE_BREAKS))


_LINE_BREAKS = {0x85: "\\u0085", 0x2028: "\\u2028", 0x2029: "\\u2029"}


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


def lost_record(item: tuple[Entry, Any], cause: str) -> tuple[dict[str, Any], int]:
    """:func:`identify_entry`'s result for a dataset whose worker process died (see :func:`run_entries`)."""
    return {"inputs": _inputs(item[0]), "error": cause}, EXIT_INPUT


def lost_line(item: tuple[Entry, Any], cause: str) -> tuple[str, int, list[tuple[str, str]]]:
    """:func:`identify_entry_line`'s result for a dataset whose worker process died."""
    record, status = lost_record(item, cause)
    return json_line(record), status, []


def run_entries(work: Sequence[tuple[Entry, Any]], jobs: int = 1,
                fn: Callable[[tuple[Entry, Any]], Any] = identify_entry,
                lost: Callable[[tuple[Entry, Any], str], Any] = lost_record) -> Iterator[Any]:
    """Yield ``fn((entry, options))`` — by default ``(report, status)`` — per item, in order; ``jobs > 1`` uses
    worker processes.

    A worker that dies (SIGKILL from the out-of-memory killer, a crash in a C library) breaks the whole process
    pool and every dataset not yet returned with it. Those datasets are run again, each alone in a fresh
    process; one whose process dies again is ``lost(item, cause)`` (an error record naming how the process
    ended), the others give their reports, and the rest of the batch goes on in a new pool.

    Notes
    -----
    At most ``4 × jobs`` datasets are handed to the pool ahead of the one being written (a window), so a death
    costs at most that many re-runs, and a 10⁶-line batch does not hold 10⁶ futures.
    """
    if jobs <= 1 or len(work) <= 1:
        yield from map(fn, work)
        return
    from concurrent.futures.process import BrokenProcessPool

    from frfid.signals import stop_workers

    window = 4 * jobs
    pool, procs = _pool(jobs)
    futures: dict[int, Any] = {}
    try:
        nxt = 0
        for i in range(len(work)):
            try:
                while nxt < len(work) and nxt < i + window:
                    futures[nxt] = pool.submit(fn, work[nxt])  # raises too once the pool is broken
                    nxt += 1
                procs.update(getattr(pool, "_processes", None) or {})
                result = futures.pop(i).result()
            except BrokenProcessPool:
                futures.pop(i, None)
                cause = _death_cause(procs)
                broken = sorted({i, *futures})
                done = {k: f.result() for k, f in futures.items()
                        if not isinstance(f, _Done) and f.done() and f.exception() is None}
                done.update({k: f.result() for k, f in futures.items() if isinstance(f, _Done)})
                stop_workers(pool)
                _notice(f"a worker process died ({cause}) with {len(broken) - len(done)} dataset(s) in hand: "
                        "each runs again in a process of its own")
                futures = {k: _Done(done[k] if k in done else _alone(fn, lost, work[k])) for k in broken}
                result = futures.pop(i).result()
                pool, procs = _pool(jobs)
            yield result
    except BaseException:  # Ctrl-C, SIGTERM, a closed stdout, the consumer gone: the workers go now, too
        stop_workers(pool)
        raise
    pool.shutdown()


@dataclass(frozen=True)
class _Done:
    """A result already in hand, where :func:`run_entries` expects a future."""

    value: Any

    def result(self) -> Any:
        return self.value


def _pool(jobs: int) -> tuple[Any, dict[int, Any]]:
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    ctx = multiprocessing.get_context("fork") if sys.platform.startswith("linux") else None
    return ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_worker_init), {}


def _alone(fn: Callable[[tuple[Entry, Any]], Any], lost: Callable[[tuple[Entry, Any], str], Any],
           item: tuple[Entry, Any]) -> Any:
    """``fn(item)`` in a process of its own; ``lost(item, cause)`` when that process dies too."""
    from concurrent.futures.process import BrokenProcessPool

    from frfid.signals import stop_workers

    pool, procs = _pool(1)
    try:
        future = pool.submit(fn, item)
        procs.update(getattr(pool, "_processes", None) or {})
        try:
            return future.result()
        except BrokenProcessPool:
            return lost(item, f"the process identifying this dataset died ({_death_cause(procs)}), also when "
                              "run alone: a fault of frfid or a library (please report it), or too little memory")
    finally:
        stop_workers(pool)


def _death_cause(procs: dict[int, Any]) -> str:
    """How the pool's workers ended, e.g. ``killed by SIGKILL, as the out-of-memory killer does``."""
    import signal
    import time

    codes = []
    for proc in list(procs.values()):
        code = None
        for _ in range(40):  # the pool's manager thread may be reaping it at this moment: up to 2 s
            with contextlib.suppress(Exception):
                proc.join(0.05)
                code = proc.exitcode
            if code is not None:
                break
            time.sleep(0.01)
        if code:
            codes.append(code)
    kills = sorted({-c for c in codes if c < 0 and -c != signal.SIGTERM}) or sorted({-c for c in codes if c < 0})
    if kills:
        names = ", ".join(signal.Signals(k).name if k in signal.Signals._value2member_map_ else str(k) for k in kills)
        return f"killed by {names}" + (", as the out-of-memory killer does" if signal.SIGKILL in kills else "")
    if codes:
        return f"exit status {codes[0]}"
    return "ended abruptly"


def _notice(text: str) -> None:
    print(f"notice: {text}", file=sys.stderr, flush=True)


def run_batch(entries: Sequence[Entry], options: Any, jobs: int = 1,
              emit: Callable[[str], None] = print) -> int:
    """Run a batch, emitting one JSON line per entry; returns the exit status (2 bad input, 1 checks, 0 ok)."""
    from frfid.terminal import MessageSink

    worst_input = worst_check = False
    progress = progress_bar(len(entries), "datasets")
    sink = MessageSink()  # warnings and notices on stderr, each distinct one once for the whole batch
    try:
        work = _Paired(entries, options)
        for n, (line, status, msgs) in enumerate(run_entries(work, jobs, identify_entry_line, lost_line), start=1):
            emit(line)
            sink.emit_messages(msgs, f"manifest line {entries[n - 1].line}")
            worst_input |= status == EXIT_INPUT
            worst_check |= status == EXIT_CHECKS
            progress(n)
    finally:
        progress(-1)
    return EXIT_INPUT if worst_input else EXIT_CHECKS if worst_check else EXIT_OK


class _Paired(Sequence[tuple[Entry, Any]]):
    """``(entry, options)`` for each entry, made when asked for (a manifest's entries may be parsed lazily)."""

    def __init__(self, entries: Sequence[Entry], options: Any) -> None:
        self._entries, self._options = entries, options

    def __len__(self) -> int:
        return len(self._entries)

    def __getitem__(self, i: Any) -> Any:
        if isinstance(i, slice):
            return [(e, self._options) for e in self._entries[i]]
        return self._entries[i], self._options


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
