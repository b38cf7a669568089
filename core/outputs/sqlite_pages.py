"""Rows written straight into the pages of an empty SQLite table.

Python's :mod:`sqlite3` binds the values of an ``INSERT`` one at a time; at
10^5 rows of 55 columns that binding, and SQLite's own work per row, is most
of a Processing run.  Here numpy encodes all the rows at once in SQLite's
record format, packs the records into table leaf pages, builds the interior
pages above them, and the new pages are appended to the database file; the
table's (empty) root page and the file header are then rewritten.

Only for a database file that nobody has open and that the caller made
itself, in rollback-journal mode (QGIS's temporary outputs of the plugin):
anything else this module is not sure of raises :class:`PagesDeclined`
before a byte is written, and the caller inserts with SQL instead.

The file format (https://www.sqlite.org/fileformat2.html), as used here:

* a record is a header (its own size, then one serial type per column, as
  varints) followed by the values: NULL (type 0, no bytes), a 64-bit
  integer (type 6, 8 bytes big endian), an IEEE double (type 7, 8 bytes big
  endian), a text or blob of N bytes (types 2N+13 and 2N+12);
* a table leaf cell is the record's size and the rowid (varints) and the
  record; a record that would need an overflow page is declined;
* a leaf page (type 13) and an interior page (type 5, cells of a child page
  number and the largest rowid under it, the last child in the page header)
  hold an 8- or 12-byte header, the cell pointers, free space, then the cells;
* the file header keeps the change counter (offset 24), the page count (28)
  and the change counter the page count is valid for (92).

Examples
--------
>>> varints(np.array([0, 127, 128, 16384]))[1].tolist()
[1, 1, 2, 3]
>>> bytes(varints(np.array([300]))[0][0])
b'\\x82,'
"""

import bisect
import os
import struct

import numpy as np

__all__ = ["PagesDeclined", "varints", "null_column", "real_column", "integer_column",
           "text_column", "blob_column", "leaf_pages", "interior_pages",
           "append_to_empty_table"]

CHUNK = 4096           # rows encoded at a time (memory, progress)
LOCK_BYTE = 0x40000000  # the page holding this offset is never used: files stay below
MAGIC = b"SQLite format 3\x00"


class PagesDeclined(Exception):
    """The rows or the file are not ones this module writes (nothing written)."""


def varints(v):
    """SQLite varints of non-negative integers below 2^56.

    Parameters
    ----------
    v : array_like of int, [n]

    Returns
    -------
    bytes : ndarray of uint8, [n, w]
        Each varint left aligned (7-bit groups, most significant first, the
        high bit set on all but the last), zero padded to the widest.
    widths : ndarray of int64, [n]
        Bytes of each varint (1 to 8).
    """
    v = np.asarray(v, np.int64)
    top = int(v.max()) if v.size else 0
    if v.size and (int(v.min()) < 0 or top >= 1 << 56):
        raise PagesDeclined("an integer beyond the 8-byte varints")
    if top < 128:                                        # one byte each: the value
        return v.astype(np.uint8)[..., None], np.ones(v.shape, np.int64)
    width = np.ones(v.shape, np.int64)
    for k in range(1, 8):
        if top < 1 << (7 * k):
            break
        width += v >= (1 << (7 * k))
    w = int(width.max())
    out = np.zeros(v.shape + (w,), np.uint8)
    for p in range(w):
        group = width - 1 - p                      # 7-bit groups still to come
        byte = (v >> (7 * np.maximum(group, 0))) & 0x7F
        out[..., p] = np.where(group >= 0, byte | np.where(group > 0, 0x80, 0), 0)
    return out, width


# A column of one table: (serial types [n], values [n, w] uint8, lengths [n] or
# None where every row uses all w bytes).

def null_column(n):
    """Every row NULL."""
    return np.zeros(n, np.int64), np.zeros((n, 0), np.uint8), None


def _fixed(values, serial, null):
    """8-byte big-endian values, NULL where ``null``."""
    n = len(values)
    body = values.view(np.uint8).reshape(n, 8)
    if null is None or not null.any():
        return np.full(n, serial, np.int64), body, None
    return np.where(null, 0, serial), body, np.where(null, 0, 8)


def real_column(a, null=None):
    """Doubles (type 7); NULL where not finite or ``null``."""
    a = np.asarray(a, float)
    bad = ~np.isfinite(a)
    if null is not None:
        bad |= null
    return _fixed(a.astype(">f8"), 7, bad)


def integer_column(a, null=None):
    """64-bit integers (type 6); NULL where ``null``."""
    a = np.asarray(a)
    if a.dtype.kind == "u" and a.size and int(a.max()) >= 1 << 63:
        raise PagesDeclined("an unsigned integer beyond 2^63 - 1")
    return _fixed(a.astype(">i8"), 6, null)


def text_column(cells):
    """UTF-8 texts (type 2N+13) of a list of str or None."""
    n = len(cells)
    if n == 0:
        return np.zeros(0, np.int64), np.zeros((0, 0), np.uint8), None
    if cells.count(cells[0]) == n:                     # one value in every row
        if cells[0] is None:
            return null_column(n)
        data = np.frombuffer(cells[0].encode("utf-8"), np.uint8)
        if not data.all():
            raise PagesDeclined("a text with a NUL character")
        return (np.full(n, 2 * len(data) + 13, np.int64),
                np.broadcast_to(data, (n, len(data))), None)
    null = None
    try:
        joined = "\x00".join(cells)                      # NUL: the cells' boundaries
    except TypeError:                                    # None among them
        null = np.equal(np.array(cells, dtype=object), None)
        joined = "\x00".join(["" if c is None else c for c in cells])
    data = np.frombuffer((joined + "\x00").encode("utf-8"), np.uint8)
    ends = np.flatnonzero(data == 0)
    if len(ends) != n:
        raise PagesDeclined("a text with a NUL character")
    starts = np.r_[0, ends[:-1] + 1]
    lengths = ends - starts
    width = int(lengths.max())
    body = np.zeros((n, width), np.uint8)
    if width <= 64:                                      # byte j of every text at once
        last = len(data) - 1
        for j in range(width):
            col = data[np.minimum(starts + j, last)]
            col[lengths <= j] = 0
            body[:, j] = col
    else:                                                # long texts: one gather
        at = starts[:, None] + np.arange(width)
        inside = np.arange(width) < lengths[:, None]
        body[inside] = data[at[inside]]
    serial = 2 * lengths + 13
    if null is not None:
        serial[null] = 0
        return serial, body, np.where(null, 0, lengths)
    if (lengths == width).all():
        return serial, body, None
    return serial, body, lengths


def blob_column(body, null=None):
    """Blobs of one size (type 2N+12): ``body`` [n, N] uint8; NULL where ``null``."""
    n, size = body.shape
    if null is None or not null.any():
        return np.full(n, 2 * size + 12, np.int64), body, None
    return np.where(null, 0, 2 * size + 12), body, np.where(null, 0, size)


def _scratch(scratch, key, shape, dtype):
    """An array of ``shape`` in a buffer kept in ``scratch`` from one chunk to
    the next (fresh megabytes cost more in page faults than in filling)."""
    size = int(np.prod(shape))
    buf = scratch.get(key)
    if buf is None or buf.size < size or buf.dtype != dtype:
        buf = scratch[key] = np.empty(size, dtype)
    return buf[:size].reshape(shape)


def _interleave(pieces, n, scratch):
    """Row by row concatenation of ``pieces`` ([n, w] uint8 and lengths or
    None): (flat uint8, bytes per row)."""
    width = sum(m.shape[1] for m, _ in pieces)
    whole = _scratch(scratch, "whole", (n, width), np.uint8)
    keep = None
    total = np.zeros(n, np.int64)
    col = 0
    for m, lengths in _words(pieces, n, scratch):
        w = m.shape[1]
        whole[:, col:col + w] = m
        if lengths is None:
            total += w
        else:
            if keep is None:
                keep = _scratch(scratch, "keep", (n, width), bool)
                keep.fill(True)
            np.less(np.arange(w), lengths[:, None], out=keep[:, col:col + w])
            total += lengths
        col += w
    return (whole.ravel() if keep is None else whole[keep]), total


def _words(pieces, n, scratch):
    """``pieces`` with each run of whole 8-byte values (the numbers) copied
    into one block first, as 8-byte words: numpy copies a [n, 8] byte slice
    row by row, a column of words at once (4 to 5 times faster)."""
    run = []

    def flush():
        if len(run) == 1:
            out.append((run[0], None))
        elif run:
            block = _scratch(scratch, "words%d" % len(out), (n, len(run)), np.uint64)
            for j, m in enumerate(run):
                block[:, j] = m.view(np.uint64)[:, 0]
            out.append((block.view(np.uint8), None))
        run.clear()

    out = []
    for m, lengths in pieces:
        if lengths is None and m.shape[1] == 8 and m.strides == (8, 1):
            run.append(m)
            continue
        flush()
        out.append((m, lengths))
    flush()
    return out


def _varint_piece(v):
    m, widths = varints(v)
    return m, (None if (widths == m.shape[1]).all() else widths)


def _record_pieces(columns):
    """The record parts of all rows: (serial types as varints, runs of
    fixed-width ones joined in one block; the values), each a list of
    ([n, w] uint8, lengths or None)."""
    serials, run = [], []
    for serial, _, _ in columns:
        m, widths = _varint_piece(serial)
        if widths is None:
            run.append(m)
            continue
        if run:
            serials.append((np.hstack(run), None))
            run = []
        serials.append((m, widths))
    if run:
        serials.append((np.hstack(run), None))
    return serials, [(values, lengths) for _, values, lengths in columns]


def _row_bytes(pieces, n):
    return sum((np.full(n, m.shape[1]) if w is None else w) for m, w in pieces)


def _cells(serials, bodies, rowids, usable, scratch):
    """Table leaf cells of the rows ``rowids`` (records of these pieces)."""
    n = len(rowids)
    head = _row_bytes(serials, n)
    head = head + np.where(head + 1 < 128, 1, 2)      # the header's size counts itself
    if n and int(head.max()) >= 16384:
        raise PagesDeclined("a record header beyond 16 kB")
    payload = head + _row_bytes(bodies, n)
    if n and int(payload.max()) > usable - 35:
        raise PagesDeclined("a row of %d bytes would need an overflow page" % payload.max())
    pieces = [_varint_piece(payload), _varint_piece(rowids), _varint_piece(head)]
    return _interleave(pieces + serials + bodies, n, scratch)


def leaf_pages(serials, bodies, rowids, page_size, scratch=None):
    """Rows ``rowids`` (consecutive) as table leaf pages.

    Parameters
    ----------
    serials, bodies : list of ([k, w] uint8, lengths [k] or None)
        The rows' serial types and values (see :func:`_record_pieces`).
    rowids : ndarray of int64, [k]
    page_size : int
        Bytes of a page, all usable (no reserved bytes).
    scratch : dict or None
        Buffers reused from one call to the next (the returned pages are one
        of them: valid until the next call with the same ``scratch``).

    Returns
    -------
    pages : ndarray of uint8, [L, page_size]
        Filled greedily in rowid order.
    last : ndarray of int64, [L]
        The largest rowid on each page.
    """
    scratch = {} if scratch is None else scratch
    cells, size = _cells(serials, bodies, rowids, page_size, scratch)
    offsets = np.zeros(len(size) + 1, np.int64)
    np.cumsum(size, out=offsets[1:])
    n = len(size)
    cum = (offsets + 2 * np.arange(n + 1)).tolist()   # cells and their pointers
    room = page_size - 8
    starts = [0]
    while starts[-1] < n:
        s = starts[-1]
        starts.append(bisect.bisect_right(cum, cum[s] + room, lo=s + 1) - 1)
    starts = np.array(starts, np.int64)
    count = np.diff(starts)
    lo, hi = offsets[starts[:-1]], offsets[starts[1:]]
    pages = _scratch(scratch, "pages", (len(count), page_size), np.uint8)
    pages.fill(0)
    for p, (a, b) in enumerate(zip(lo.tolist(), hi.tolist())):
        pages[p, page_size - (b - a):] = cells[a:b]
    content = page_size - (hi - lo)
    pages[:, 0] = 13
    pages[:, 3], pages[:, 4] = count >> 8, count & 0xFF
    pages[:, 5], pages[:, 6] = content >> 8, content & 0xFF
    page_of = np.repeat(np.arange(len(count)), count)
    slot = np.arange(n) - starts[:-1][page_of]
    pointer = content[page_of] + offsets[:-1] - lo[page_of]
    flat = pages.reshape(-1)
    at = page_of * page_size + 8 + 2 * slot
    flat[at], flat[at + 1] = pointer >> 8, pointer & 0xFF
    return pages, rowids[starts[1:] - 1]


def _interior_page(children, keys, page_size):
    """One interior page: cells (child, key) for all but the last child,
    which goes in the header."""
    k = len(children) - 1
    child = np.asarray(children[:-1], ">u4").view(np.uint8).reshape(k, 4)
    key, widths = varints(keys[:-1])
    whole = np.concatenate([child, key], axis=1)
    cells = whole[np.arange(whole.shape[1]) < 4 + widths[:, None]]
    size = 4 + widths
    end = page_size - int(size.sum())
    page = np.zeros(page_size, np.uint8)
    page[end:] = cells
    pointers = end + np.cumsum(size) - size
    page[12:12 + 2 * k] = pointers.astype(">u2").view(np.uint8)
    head = bytearray(12)
    head[0] = 5
    struct.pack_into(">HHHBI", head, 1, 0, k, end, 0, int(children[-1]))
    page[:12] = np.frombuffer(bytes(head), np.uint8)
    return page.tobytes()


def _interior_groups(keys, page_size):
    """Children [a, b) of each interior page of one level (greedy)."""
    cost = (2 + 4 + varints(keys)[1]).tolist()        # pointer, child, key
    room = page_size - 12
    groups, a = [], 0
    while a < len(cost):
        used, b = 0, a
        while b < len(cost) - 1 and used + cost[b] <= room:
            used += cost[b]
            b += 1
        groups.append((a, b + 1))                     # child b is the right-most one
        a = b + 1
    if len(groups) > 1 and groups[-1][1] - groups[-1][0] == 1:   # no interior page
        (a, b), (_, c) = groups[-2], groups[-1]                   # without a cell
        groups[-2:] = [(a, b - 1), (b - 1, c)]
    return groups


def interior_pages(children, keys, page_size, first_new):
    """The interior levels above ``children`` (page numbers) whose largest
    rowids are ``keys``: (root page, the other pages as bytes, numbered from
    ``first_new``)."""
    new = []
    nxt = first_new
    while True:
        groups = _interior_groups(keys, page_size)
        if len(groups) == 1:
            return _interior_page(children, keys, page_size), b"".join(new)
        new.extend(_interior_page(children[a:b], keys[a:b], page_size) for a, b in groups)
        children = nxt + np.arange(len(groups), dtype=np.int64)
        keys = np.array([keys[b - 1] for _, b in groups], np.int64)
        nxt += len(groups)


def _file_layout(f, path, root):
    """(header bytes, page size, page count) of a database this module may
    append to, with ``root`` an empty leaf page; else :class:`PagesDeclined`."""
    header = bytearray(f.read(100))
    if len(header) < 100 or header[:16] != MAGIC:
        raise PagesDeclined("%s is not an SQLite database" % path)
    page_size = struct.unpack(">H", header[16:18])[0]
    page_size = 65536 if page_size == 1 else page_size
    change, count = struct.unpack(">II", header[24:32])
    valid_for = struct.unpack(">I", header[92:96])[0]
    size = os.fstat(f.fileno()).st_size
    if header[18] != 1 or header[19] != 1:
        raise PagesDeclined("not in rollback-journal mode")
    if header[20] != 0 or struct.unpack(">I", header[52:56])[0] != 0:
        raise PagesDeclined("reserved page bytes or auto-vacuum")
    if struct.unpack(">I", header[56:60])[0] != 1 or valid_for != change \
            or size != count * page_size or not 1 < root <= count:
        raise PagesDeclined("not UTF-8, or a page count that does not match the file")
    f.seek((root - 1) * page_size)
    page = f.read(8)
    if page[0] != 13 or page[3:5] != b"\x00\x00":
        raise PagesDeclined("the table is not empty")
    return header, page_size, count


def append_to_empty_table(path, root, columns, n, progress=None):
    """Write rows 1..n of ``columns`` into the empty table whose root page is
    ``root`` in the closed database ``path``.

    :data:`CHUNK` rows at a time are encoded and their leaf pages appended to
    the file; the interior pages, the root and the header come last, so that
    until then the database is unchanged (the pages past its page count are
    cut off again on an error or a cancel).

    Parameters
    ----------
    path : str
        A database in rollback-journal mode that no connection has open,
        with no hot journal.
    root : int
        The table's ``rootpage`` in ``sqlite_master``; the table must be a
        rowid table with no index (the caller checks the schema).
    columns : list of (serial, values, lengths)
        One per table column, in the table's order, n rows each (see
        :func:`real_column` and the others).
    n : int
    progress : callable(fraction) or None
        Called after each chunk; what it raises propagates, and the
        database is left as it was.

    Raises
    ------
    PagesDeclined
        The file or a row is not one this module writes; nothing written.
    """
    for companion in ("-journal", "-wal"):
        if os.path.exists(path + companion) and os.path.getsize(path + companion):
            raise PagesDeclined("%s%s exists" % (path, companion))
    with open(path, "r+b") as f:
        header, page_size, count = _file_layout(f, path, root)
        if n == 0:
            return
        try:
            root_page, total = _write_pages(f, columns, n, page_size, count, progress)
        except BaseException:
            f.truncate(count * page_size)
            raise
        f.seek((root - 1) * page_size)
        f.write(root_page)
        change = (struct.unpack(">I", header[24:28])[0] + 1) & 0xFFFFFFFF
        struct.pack_into(">II", header, 24, change, total)
        struct.pack_into(">I", header, 92, change)
        f.seek(0)
        f.write(header)


def _write_pages(f, columns, n, page_size, count, progress):
    """Append the leaf and interior pages after page ``count``: (root page,
    new page count)."""
    f.seek(count * page_size)
    written, last, scratch = 0, [], {}
    serials, bodies = _record_pieces(columns)

    def rows(pieces, start, stop):
        return [(m[start:stop], None if ln is None else ln[start:stop]) for m, ln in pieces]

    for start in range(0, n, CHUNK):
        stop = min(n, start + CHUNK)
        pages, keys = leaf_pages(rows(serials, start, stop), rows(bodies, start, stop),
                                 np.arange(start + 1, stop + 1, dtype=np.int64), page_size,
                                 scratch)
        if written == 0 and stop == n and len(pages) == 1:
            return pages[0].tobytes(), count            # one leaf: the root itself
        leaves = written + len(pages)                    # and interior pages above them
        if (count + leaves + leaves // 16 + 8) * page_size > LOCK_BYTE:
            raise PagesDeclined("a database past %d bytes (SQLite's lock-byte page)" % LOCK_BYTE)
        f.write(pages.data)
        written += len(pages)
        last.append(keys)
        if progress is not None:
            progress(stop / n)
    children = count + 1 + np.arange(written, dtype=np.int64)
    root_page, upper = interior_pages(children, np.concatenate(last), page_size,
                                      count + 1 + written)
    f.write(upper)
    return root_page, count + written + len(upper) // page_size
