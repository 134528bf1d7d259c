"""Universal File Format dataset 58 / 58b (function at nodal DOF): read FRFs into :class:`FRFData`, write them.

Reading goes through pyuff's dataset parsers, but pyuff is not trusted on its own: it raises a bare ``Exception``
for every problem, and hides others, as listed below.
frfid scans the raw file for its ``    -1`` delimiter lines itself (pyuff's rule, plus a check for non-standard
``-1`` lines pyuff would misread) and the header lines of every dataset 58, so that this module can

* detect a truncated file (an odd number of delimiters, or text after the last one), which pyuff drops silently;
* tell ASCII 58 from binary 58b itself (pyuff's messages say "58b" for both);
* check node and direction fields of record 6, which pyuff turns into 0 when they are not numbers;
* decode header text that is not UTF-8 (Latin-1 ``²`` in unit labels) instead of pyuff's replacement characters.

Only the function-type 4 (FRF) and 6 (coherence) records and dataset 164 (units) are handed to pyuff — each
dataset's bytes to the parser ``pyuff.UFF.read_sets`` would call on them, so pyuff does not scan the file a
second time — one dataset at a time, so that a failure names its dataset and a malformed record of a kind frfid
ignores does not stop the read. pyuff parses every header; the data lines of ASCII datasets in the standard
fixed-width layout are parsed vectorised by :mod:`frfid.io.uff.values` (bit-identical to pyuff's values), all
others by pyuff.

Precision of the files written here (pyuff 2.5.8, measured): ASCII values are written ``%20.11e`` — 12
significant digits, relative error <= 5e-12 per real/imaginary part; binary 58b stores IEEE doubles, exact in
file units. The abscissa start and step (and, for uneven spacing in ASCII, every abscissa value) are written
``%13.5e`` — 6 significant digits — so frequency lines come back within ~5e-6 relative; compare grids with
:data:`frfid.frf.GRID_RTO

One module per job, as pyuff lays out its own datasets:

- :mod:`~frfid.io.uff.codes` — dataset 58 codes and the patterns shared by reader and writer;
- :mod:`~frfid.io.uff.scan` — the datasets found in the raw bytes (delimiters, type lines, headers);
- :mod:`~frfid.io.uff.headers` — every dataset's header checked into a record, no value parsed (first pass);
- :mod:`~frfid.io.uff.unread` — datasets a selective or header-only read does not parse, checked cheaply;
- :mod:`~frfid.io.uff.bridge` — each dataset's bytes through pyuff's own parser;
- :mod:`~frfid.io.uff.values` — standard-layout ASCII data lines parsed vectorised;
- :mod:`~frfid.io.uff.records` — one dataset checked into a record (abscissa, values, units);
- :mod:`~frfid.io.uff.assemble` — the values parsed into :class:`FRFData` (:func:`read_uff`, second pass; all
  or some DOFs) or the headers into :class:`~frfid.frf.FRFHeader` (:func:`read_uff_header`);
- :mod:`~frfid.io.uff.write` — :func:`write_uff`.
"""

from __future__ import annotations

from frfid.io.uff.assemble import read_uff, read_uff_header
from frfid.io.uff.codes import FUNCTION_TYPES, function_type_name
from frfid.io.uff.records import split_frf_unit_label
from frfid.io.uff.write import write_uff

__all__ = ["FUNCTION_TYPES", "function_type_name", "read_uff", "read_uff_header", "split_frf_unit_label", "write_uff"]
