"""Checks that keep a damaged HDF5 file from hanging or crashing the HDF5 C library (and so frfid).

The HDF5 library trusts most of what it reads. Byte-flip fuzzing of frfid's own, generic HDF5 and MATLAB files
(``fuzz/``, ``make fuzz``) found three hazards, together behind about one damaged file in six hundred (38 hangs
and crashes in 24,000 cases before these checks, none in 125,000 after them):

- **hangs** — a global heap collection (``GCOL``, where variable-length strings live) whose object sizes no
  longer add up: the library's parser loops for ever on a free-space object of size 0;
- **crashes** (heap corruption, abort, segfault) — a datatype message describing a floating-point format that
  is not IEEE 754 (a flipped exponent size or bias), or a variable-length string turned into a variable-length
  sequence: converting such data overruns buffers;
- **memory exhaustion** — a variable-length string whose stored length was flipped: the library allocates and
  touches that many bytes (gigabytes) before it notices the heap object is smaller.

All are cheap to check before the library acts on them: :func:`check_file` walks every global heap collection
(one memory-mapped scan for the ``GCOL`` signature, cached per file), :func:`check_type` validates a dataset's
or attribute's datatype before its values are read, and :func:`check_dataset` also bounds the bytes a
dataspace claims and checks each contiguously stored variable-length string against its heap object. What the
checks refuse is an :class:`~frfid.errors.InputError`; valid files pass them unchanged (every reader test and
the fuzz seeds run through them). Not covered: the lengths of variable-length string *attributes* (h5py gives
no access to their stored form) and chunked or compact string datasets.

**Nothing outside the named file** (:func:`check_reach`, run when a file is opened): HDF5 lets a file point
elsewhere — an *external link* (an object that lives in another HDF5 file), *external raw storage* (a dataset
whose bytes are any other file: a key file, a FIFO that blocks for ever) and a *virtual dataset* (values mapped
from datasets of other files, silently the fill value where a source is missing). frfid reads only the file it
is given: any of the three anywhere in the file is refused, the error naming the object and where it points,
so the file is never followed, hung on, or read as zeros. A dataset compressed with a filter this HDF5 library
lacks is refused naming the filter (:func:`check_dataset`); chunked datasets with chunks never written are
valid (they read as the fill value, e.g. NaN for unmeasured pairs).
"""

from __future__ import annotations

import functools
import mmap
import os
import struct
from dataclasses import dataclass

import h5py

from frfid import resources
from frfid.errors import InputError
from frfid.filekind import HDF5_SIGNATURE as SIGNATURE

GCOL = b"GCOL"
GCOL_MIN_SIZE = 4096
"""The library never writes a global heap collection smaller than this (``H5HG_MINSIZE``)."""

IEEE_FLOATS: dict[int, tuple[tuple[int, int, int, int, int], int]] = {
    2: ((15, 10, 5, 0, 10), 15),
    4: ((31, 23, 8, 0, 23), 127),
    8: ((63, 52, 11, 0, 52), 1023),
}
"""Size → ((sign pos, exponent pos, exponent size, mantissa pos, mantissa size), exponent bias) of IEEE 754."""

MAX_INFLATION = 64
"""A dataset may declare at most this many times the file's size in bytes (plus 1 MiB): compression of FRF data
gains far less, so a larger claim is a damaged dataspace, and reading it could exhaust memory."""


def _superblock(mm: mmap.mmap | bytes, size: int) -> tuple[int, int, int]:
    """Base address, size of offsets and size of lengths (the signature is looked for at 0, 512, 1024, …)."""
    pos = 0
    while pos + 8 <= size:
        if mm[pos:pos + 8] == SIGNATURE:
            break
        pos = 512 if pos == 0 else pos * 2
    else:
        raise InputError("no HDF5 superblock signature found", None)
    version = mm[pos + 8] if pos + 8 < size else -1
    if version in (0, 1):
        at = pos + 13
    elif version in (2, 3):
        at = pos + 9
    else:
        raise InputError(f"HDF5 superblock version {version} is unknown: damaged", None)
    if at + 2 > size:
        raise InputError("the file ends inside the HDF5 superblock (truncated)", None)
    offsets, lengths = mm[at], mm[at + 1]
    if offsets not in (2, 4, 8, 16, 32) or lengths not in (2, 4, 8, 16, 32):
        raise InputError(f"HDF5 superblock gives {offsets}-byte addresses and {lengths}-byte lengths: damaged",
                         None)
    # base address, then (v0/1) free-space address or (v2/3) superblock-extension address, then end of file
    base_at = pos + {0: 24, 1: 28}.get(version, 12)
    eof_at = base_at + 2 * offsets
    if eof_at + offsets > size:
        raise InputError("the file ends inside the HDF5 superblock (truncated)", None)
    base, eof = _uint(mm, base_at, offsets), _uint(mm, eof_at, offsets)
    if eof > size:  # the library compares it with the file size, user block included
        raise InputError(f"truncated: the file has {size} bytes, its HDF5 superblock says {eof}", None)
    if base > size:
        raise InputError(f"HDF5 base address {base} lies beyond the file's {size} bytes: damaged", None)
    return base, offsets, lengths


def _uint(buf: mmap.mmap | bytes, at: int, n: int) -> int:
    return int.from_bytes(buf[at:at + n], "little")


@dataclass(frozen=True)
class _FileMap:
    """What :func:`check_file` learnt about a file: address sizes and its global heap objects."""

    base: int
    offsets: int
    heaps: dict[int, dict[int, int]]
    """Collection address (relative to the base address, as heap IDs give it) → {object index: size}."""


def check_file(path: str | os.PathLike[str]) -> None:
    """Refuse an HDF5 file whose global heap collections would make the library loop or read out of bounds.

    Raises
    ------
    InputError
        Naming the file and the damaged collection.
    """
    _file_map(path)


def _file_map(path: str | os.PathLike[str]) -> _FileMap:
    st = os.stat(path)
    if st.st_size == 0:
        raise InputError("file is empty", path)
    return _scan(os.path.realpath(path), st.st_size, st.st_mtime_ns, os.fspath(path))


@functools.lru_cache(maxsize=8)
def _scan(real: str, size: int, mtime_ns: int, path: str) -> _FileMap:
    """One pass over the file (memory-mapped); cached per file version (a read opens several datasets)."""
    with open(real, "rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
        try:
            base, offsets, lengths = _superblock(mm, size)
        except InputError as exc:
            raise InputError(f"not a readable HDF5 file ({exc.message})", path) from None
        heaps: dict[int, dict[int, int]] = {}
        pos = mm.find(GCOL)
        while pos >= 0:
            end, objects = _check_collection(mm, size, pos, lengths, path)
            if objects is not None:
                heaps[pos - base] = objects
            pos = mm.find(GCOL, end if end > pos else pos + 1)
    return _FileMap(base, offsets, heaps)


def _check_collection(mm: mmap.mmap, size: int, pos: int, lengths: int, path: str | os.PathLike[str]
                      ) -> tuple[int, dict[int, int] | None]:
    """Walk one collection as the library does (``H5HG__cache_heap_deserialize``); returns its end and objects.

    A ``GCOL`` that is not followed by version 1 and three zero bytes is not a collection (e.g. the letters in
    some data) and is skipped.
    """
    head = pos + 8 + lengths
    if head > size or mm[pos + 4] != 1 or mm[pos + 5:pos + 8] != b"\0\0\0":
        return pos + 1, None
    total = _uint(mm, pos + 8, lengths)
    where = f"damaged HDF5 file: global heap collection at byte {pos}"
    if total < GCOL_MIN_SIZE or pos + total > size:
        raise InputError(f"{where} claims {total} bytes ({size - pos} left in the file)", path)
    end = pos + total
    obj_header = 8 + lengths
    objects: dict[int, int] = {}
    p = head
    while p < end:
        if p + obj_header > end:  # a tail too short for an object header is free space
            break
        index = struct.unpack_from("<H", mm, p)[0]
        obj_size = _uint(mm, p + 8, lengths)
        need = obj_size if index == 0 else obj_header + (obj_size + 7) // 8 * 8
        if need <= 0 or p + need > end:
            what = "free space" if index == 0 else f"object {index}"
            raise InputError(f"{where}: {what} at byte {p} has size {obj_size}, which does not fit the "
                             "collection", path)
        if index:
            objects[index] = obj_size
        p += need
    return end, objects


MAX_WALK = 1_000_000
"""At most this many links are inspected by :func:`check_reach` (a bound on work for a damaged file); a file
with more is refused, never passed unchecked. The walk is linear in the links: 200,000 soft links take 1.3 s
on the 2-core development machine, so the bound is about 7 s of checking; an FRF file holds a few dozen."""

FILTER_NAMES: dict[int, str] = {1: "deflate (gzip)", 2: "shuffle", 3: "fletcher32", 4: "szip", 5: "nbit",
                                6: "scaleoffset", 307: "bzip2", 32000: "lzf", 32001: "blosc", 32004: "lz4",
                                32008: "bitshuffle", 32013: "zfp", 32015: "zstd", 32017: "SZ", 32026: "blosc2"}
"""Registered HDF5 filter IDs, for messages."""


def check_reach(f: h5py.File, path: str | os.PathLike[str]) -> None:
    """Refuse a file that points outside itself: external links, external raw storage, virtual datasets.

    Walks every link of every group reachable by hard links (each object once) without following any link out
    of the file. Objects the walk cannot open are left to the reader, which reports them. A file with more than
    :data:`MAX_WALK` links is refused: what the walk did not reach is not passed.

    Raises
    ------
    InputError
        Naming the object and the file (and object) it points to.
    """
    seen: set[int] = set()
    stack: list[tuple[h5py.h5g.GroupID, str]] = [(f.id, "")]
    walked = 0
    while stack:
        gid, prefix = stack.pop()
        try:
            names = list(h5py.Group(gid))
        except (KeyError, OSError, RuntimeError, TypeError, ValueError):
            continue
        for name in names:
            walked += 1
            if walked > MAX_WALK:
                raise InputError(f"holds more than {MAX_WALK:,} links (groups, datasets, soft links): frfid checks "
                                 "every link of an HDF5 file for references outside it before reading it, and "
                                 "stops checking there; refusing a file it could not check completely", path)
            bname = name.encode("utf-8", errors="surrogateescape") if isinstance(name, str) else name
            where = f"{prefix}/{name if isinstance(name, str) else name.decode('utf-8', 'replace')}"
            try:
                ltype = gid.links.get_info(bname).type
            except (KeyError, OSError, RuntimeError, TypeError, ValueError):
                continue
            if ltype == h5py.h5l.TYPE_SOFT:
                continue  # resolved inside this file (through the objects checked here)
            if ltype != h5py.h5l.TYPE_HARD:
                raise InputError(_link_text(gid, bname, where, ltype), path)
            try:
                oid = h5py.h5o.open(gid, bname)
                kind = h5py.h5o.get_info(oid).type
            except (KeyError, OSError, RuntimeError, TypeError, ValueError):
                continue
            key = hash(oid)
            if key in seen:
                continue
            seen.add(key)
            if kind == h5py.h5o.TYPE_GROUP:
                stack.append((oid, where))  # type: ignore[arg-type]
            elif kind == h5py.h5o.TYPE_DATASET:
                _check_storage(oid, where, path)  # type: ignore[arg-type]


def _link_text(gid: h5py.h5g.GroupID, name: bytes, where: str, ltype: int) -> str:
    if ltype == h5py.h5l.TYPE_EXTERNAL:
        try:
            target_file, target = (v.decode("utf-8", "replace") for v in gid.links.get_val(name))
        except (KeyError, OSError, RuntimeError, TypeError, ValueError, AttributeError):
            target_file, target = "?", "?"
        return (f"'{where}' is an external link to '{target}' in the file '{target_file}': frfid reads only the "
                "file it is given (copy the object into this file, e.g. with h5copy)")
    return f"'{where}' is a user-defined link (type {ltype}) frfid does not follow"


def _check_storage(did: h5py.h5d.DatasetID, where: str, path: str | os.PathLike[str]) -> None:
    try:
        dcpl = did.get_create_plist()
        layout = dcpl.get_layout()
        externals = dcpl.get_external_count()
    except (KeyError, OSError, RuntimeError, TypeError, ValueError):
        return
    if layout == h5py.h5d.VIRTUAL:
        try:
            n = dcpl.get_virtual_count()
            sources = [f"'{dcpl.get_virtual_dsetname(i)}' in '{dcpl.get_virtual_filename(i)}'"
                       for i in range(min(n, 3))]
        except (KeyError, OSError, RuntimeError, TypeError, ValueError):
            n, sources = 0, []
        shown = ", ".join(sources) + (f" and {n - 3} more" if n > 3 else "")
        raise InputError(f"dataset '{where}' is a virtual dataset mapping {shown or 'other datasets'}: frfid reads "
                         "only data stored in the file it is given (a missing source would read as fill values); "
                         "store the data itself, e.g. copy it with h5py", path)
    if externals:
        try:
            name, offset, size = dcpl.get_external(0)
            target = f"'{name.decode('utf-8', 'replace') if isinstance(name, bytes) else name}' (byte {offset}, " \
                     f"{size} bytes)"
        except (KeyError, OSError, RuntimeError, TypeError, ValueError):
            target = "another file"
        more = f" and {externals - 1} more file(s)" if externals > 1 else ""
        raise InputError(f"dataset '{where}' stores its values in the external file {target}{more}: frfid reads "
                         "only the file it is given (store the data in the file itself)", path)


def _check_filters(ds: h5py.Dataset, what: str, path: str | os.PathLike[str]) -> None:
    """Every filter of a chunked dataset's pipeline must be available to this HDF5 library."""
    try:
        dcpl = ds.id.get_create_plist()
        n = dcpl.get_nfilters()
        filters = [dcpl.get_filter(i) for i in range(n)]
    except (KeyError, OSError, RuntimeError, TypeError, ValueError):
        return
    for code, _flags, _values, name in filters:
        if not h5py.h5z.filter_avail(code):
            stored = name.decode("utf-8", "replace") if isinstance(name, bytes) else str(name)
            label = FILTER_NAMES.get(code, stored or "unregistered")
            raise InputError(f"{what} is compressed with HDF5 filter {code} ({label}), which this installation "
                             "of HDF5 does not have (the hdf5plugin package provides the common ones)", path)


def check_type(tid: h5py.h5t.TypeID, what: str, path: str | os.PathLike[str]) -> None:
    """Refuse a datatype frfid does not read, or one whose conversion would make the library misbehave.

    Accepted: integers, IEEE 754 floats, fixed- and variable-length strings, compounds of these (complex
    numbers), object references and enums (booleans).
    """
    problem = _type_problem(tid)
    if problem:
        raise InputError(f"{what} has a datatype frfid cannot read safely ({problem}): damaged or unsupported",
                         path)


def _type_problem(tid: h5py.h5t.TypeID) -> str | None:
    size = tid.get_size()
    if isinstance(tid, h5py.h5t.TypeFloatID):
        expected = IEEE_FLOATS.get(size)
        fields, bias = tid.get_fields(), tid.get_ebias()
        if expected is None or (fields, bias) != expected or tid.get_precision() != 8 * size \
                or tid.get_offset() != 0 or tid.get_norm() != h5py.h5t.NORM_IMPLIED:
            return f"{size}-byte float with fields {fields} and exponent bias {bias}, not IEEE 754"
        return None
    if isinstance(tid, h5py.h5t.TypeEnumID):
        return _type_problem(tid.get_super())
    if isinstance(tid, h5py.h5t.TypeIntegerID):
        if size not in (1, 2, 4, 8) or tid.get_precision() != 8 * size or tid.get_offset() != 0:
            return f"{size}-byte integer of precision {tid.get_precision()} at bit offset {tid.get_offset()}"
        return None
    if isinstance(tid, h5py.h5t.TypeStringID):
        if tid.get_cset() not in (h5py.h5t.CSET_ASCII, h5py.h5t.CSET_UTF8):
            return f"string of character set {tid.get_cset()}"
        return None
    if isinstance(tid, h5py.h5t.TypeCompoundID):
        n = tid.get_nmembers()
        if n == 0:
            return "compound without members"
        for i in range(n):
            member = tid.get_member_type(i)
            if tid.get_member_offset(i) + member.get_size() > size:
                return f"compound member {i} beyond the compound's {size} bytes"
            problem = _type_problem(member)
            if problem:
                return f"compound member {i}: {problem}"
        return None
    if isinstance(tid, h5py.h5t.TypeReferenceID):
        return None
    names = {h5py.h5t.VLEN: "variable-length sequence", h5py.h5t.ARRAY: "array", h5py.h5t.OPAQUE: "opaque",
             h5py.h5t.BITFIELD: "bitfield", h5py.h5t.TIME: "time"}
    return f"type class {names.get(tid.get_class(), tid.get_class())}"


def check_dataset(ds: h5py.Dataset, what: str, path: str | os.PathLike[str]) -> None:
    """:func:`check_type` for a dataset, a bound on the bytes its dataspace claims, and (for variable-length
    strings stored contiguously) each string's heap reference and length."""
    tid = ds.id.get_type()
    check_type(tid, what, path)
    _check_filters(ds, what, path)
    limit = MAX_INFLATION * os.path.getsize(path) + (1 << 20)
    nbytes = ds.size * tid.get_size() if ds.size is not None else 0
    if nbytes > limit:
        if _chunked(ds):  # valid however large (chunks never written take no room): bounded by memory instead
            cap = _memory_cap()
            if nbytes > cap:
                why = ("half the memory available" if resources.read_limit() is not None
                       else "the bound when the available memory is unknown")
                raise InputError(f"{what} declares {ds.shape} elements: reading it would need {_size(nbytes)}, "
                                 f"more than the {_size(cap)} frfid may use for one read ({why}): refused from its "
                                 "size (a chunked dataset may declare more than it stores)", path)
        else:
            raise InputError(f"{what} claims {ds.shape} elements ({nbytes} bytes), far more than the file could "
                             "hold: damaged", path)
    if isinstance(tid, h5py.h5t.TypeStringID) and tid.is_variable_str():
        _check_vlen_strings(ds, what, path)


def _size(nbytes: int) -> str:
    """Bytes as the messages about memory give them (``51.2 GB``)."""
    return f"{nbytes / 1e9:.1f} GB" if nbytes >= 1e8 else f"{nbytes / 1e6:.1f} MB"


def _chunked(ds: h5py.Dataset) -> bool:
    try:
        return ds.id.get_create_plist().get_layout() == h5py.h5d.CHUNKED
    except (KeyError, OSError, RuntimeError, TypeError, ValueError):
        return False


def _memory_cap() -> int:
    """What a chunked dataset may claim beyond :data:`MAX_INFLATION`: chunks never written hold the fill value
    and take no room in the file (a matrix measured on its diagonal only), so it is bounded by the memory frfid
    may use for one read instead (4 GiB when the available memory is unknown)."""
    limit = resources.read_limit()
    return limit if limit is not None else 1 << 32


def _check_vlen_strings(ds: h5py.Dataset, what: str, path: str | os.PathLike[str]) -> None:
    """Each string's stored length must match its global heap object: the library allocates (and touches) as
    many bytes as the length claims before it looks at the heap, so one flipped bit means gigabytes."""
    if ds.id.get_create_plist().get_layout() != h5py.h5d.CONTIGUOUS or not ds.size:
        return  # compact or chunked storage: not parsed here
    offset, stored = ds.id.get_offset(), ds.id.get_storage_size()
    if offset is None or stored == 0:
        return
    fmap = _file_map(path)
    element = 4 + fmap.offsets + 4  # length, collection address, object index
    if stored < ds.size * element:
        raise InputError(f"{what}: {stored} bytes stored for {ds.size} variable-length strings: damaged", path)
    with open(path, "rb") as fh:
        fh.seek(offset)
        raw = fh.read(ds.size * element)
    for k in range(ds.size):
        at = k * element
        length = _uint(raw, at, 4)
        address = _uint(raw, at + 4, fmap.offsets)
        index = _uint(raw, at + 4 + fmap.offsets, 4)
        if length == 0:
            continue
        size = fmap.heaps.get(address, {}).get(index)
        if size is None or length > size:
            target = "no heap object" if size is None else f"a heap object of {size} bytes"
            raise InputError(f"{what}: string {k + 1} claims {length} bytes in {target} (collection {address}, "
                             f"object {index}): damaged", path)


def object_name(obj: h5py.HLObject) -> str:
    """An object's HDF5 path as text (h5py gives bytes when a damaged name is not UTF-8)."""
    try:
        name = obj.name
    except (KeyError, OSError, RuntimeError, ValueError):
        return "<unnamed>"
    if isinstance(name, bytes):
        return name.decode("utf-8", errors="replace")
    return name or "<unnamed>"


def attribute(obj: h5py.HLObject, name: str, what: str, path: str | os.PathLike[str]) -> object | None:
    """An attribute's value after :func:`check_type` (None when absent)."""
    if name not in obj.attrs:
        return None
    aid = h5py.h5a.open(obj.id, name.encode("utf-8"))
    check_type(aid.get_type(), f"attribute '{name}' of {what}", path)
    return obj.attrs[name]
