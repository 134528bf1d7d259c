"""What the machine gives a run: the memory available to this process, and the share a file read may take.

One low-level module (it imports nothing of frfid) for every part that sizes its work to memory: the readers
(:mod:`frfid.io.source` reads a file whole only when it fits, :mod:`frfid.io.h5guard` bounds what a chunked
HDF5 dataset may claim).
"""

from __future__ import annotations

import os

READ_SHARE = 0.5
"""A file is read into memory only when it needs at most this share of the memory available: parsing takes a
few times its size again, and a MemoryError half-way (a 6 GB sparse file) helps nobody."""

_CGROUP_FILES = (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
                 ("/sys/fs/cgroup/memory/memory.limit_in_bytes", "/sys/fs/cgroup/memory/memory.usage_in_bytes"))
"""(limit, usage) files of the memory control group: cgroup v2, then v1."""


def available_memory() -> int | None:
    """Bytes of memory available to this process, or None when nothing says.

    Returns
    -------
    int or None
        Linux ``MemAvailable`` (``/proc/meminfo``), bounded by the control group's limit less its usage (a
        container's ``memory.max``) when one is set; without either, the free physical pages
        (``SC_AVPHYS_PAGES`` × page size); None when none of these can be read.

    Notes
    -----
    A cgroup v2 limit reads ``max`` when there is none; v1 reports "no limit" as a number near 2**63, so limits
    of 2**60 bytes and more are taken as none.
    """
    found: list[int] = []
    try:
        with open("/proc/meminfo", "rb") as fh:
            for line in fh:
                if line.startswith(b"MemAvailable:"):
                    found.append(int(line.split()[1]) * 1024)
                    break
    except (OSError, ValueError, IndexError):
        pass
    for limit_file, usage_file in _CGROUP_FILES:
        try:
            with open(limit_file, "rb") as fh:
                text = fh.read().strip()
            if text and text != b"max" and int(text) < 1 << 60:
                with open(usage_file, "rb") as fh:
                    found.append(max(0, int(text) - int(fh.read().strip())))
                break
        except (OSError, ValueError):
            continue
    if found:
        return min(found)
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (OSError, ValueError, AttributeError):
        return None


def read_limit() -> int | None:
    """Bytes one file read may take: :data:`READ_SHARE` of :func:`available_memory` (None when unknown)."""
    avail = available_memory()
    return None if avail is None else int(avail * READ_SHARE)
