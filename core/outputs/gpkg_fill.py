"""Bulk filling of an empty GeoPackage feature table from numpy columns.

The QGIS plugin lets QGIS (GDAL) create each output table, so that the
destination syntax, the CRS, the field types, the spatial index and the
layer loading stay QGIS's; the features then go in here, in one SQLite
transaction, with the geometries packed by numpy instead of one
``QgsFeature`` per row.  Only the standard library's :mod:`sqlite3` and numpy
are used (QGIS's own Python has both).

What a GeoPackage 1.2/1.3 reader expects of the filled table, and what is done:

* geometry blobs: ``GP`` header (version 0, little endian, envelope
  [minx, maxx, miny, maxy] for lines and polygons and none for points, as GDAL
  writes them), the ``srs_id`` of ``gpkg_geometry_columns``, then ISO WKB;
  a row with a NaN coordinate gets a NULL geometry;
* the R*Tree ``rtree_<table>_<geometry>`` (if the table has one) gets the
  envelope of every non-NULL geometry;
* the table's triggers (R*Tree maintenance, GDAL's feature count) are dropped
  for the bulk insert and recreated from their own SQL afterwards, so later
  edits in QGIS keep the index and the count right;
* ``gpkg_contents`` gets the extent and ``last_change``; GDAL's
  ``gpkg_ogr_contents`` (if present) the feature count.

With ``direct`` (a file the caller made and nobody has open: the plugin's
temporary outputs) the rows are not INSERTed but written as the table's pages
by :mod:`.sqlite_pages`, where that stores exactly what the INSERT would (no
index or spatial index on the table, values of the columns' affinities, no
row needing an overflow page); ``sqlite_sequence`` is then set as the INSERT
would have set it, and the triggers are left alone (no row went through them).

Examples
--------
>>> import numpy as np
>>> blobs, env = geometry_blobs(np.array([[1.0, 2.0], [np.nan, 0.0]]), "point", 32635)
>>> bytes(blobs[0][:2]), blobs[1], env[0].tolist()
(b'GP', None, [1.0, 1.0, 2.0, 2.0])
"""

import sqlite3

import numpy as np

from . import sqlite_pages

__all__ = ["wkb_records", "geometry_records", "geometry_blobs", "sql_values", "feature_table", "fill_feature_table",
           "GpkgFillError"]

KINDS = {"point": 1, "line": 2, "polygon": 3}
CHUNK = 20000


class GpkgFillError(Exception):
    """The table is not one this module can fill (the caller falls back)."""


def wkb_records(coords, kind, header=()):
    """Little-endian ISO WKB of ``n`` points ([n, 2]), lines or single-ring
    polygons ([n, m, 2]) as one numpy structured array (one record each).

    ``header``: extra leading fields (name, dtype[, shape]) of every record,
    e.g. the GeoPackage binary header; they are left zero.
    """
    coords = np.ascontiguousarray(coords, dtype="<f8")
    n = coords.shape[0]
    head = list(header) + [("bo", "u1"), ("t", "<u4")]
    if kind == "point":
        dt = np.dtype(head + [("xy", "<f8", (2,))])
    else:
        m = coords.shape[1]
        head += [("r", "<u4")] if kind == "polygon" else []
        dt = np.dtype(head + [("n", "<u4"), ("xy", "<f8", (m, 2))])
    arr = np.zeros(n, dtype=dt)
    arr["bo"] = 1
    arr["t"] = KINDS[kind]
    if kind == "polygon":
        arr["r"] = 1
    if kind != "point":
        arr["n"] = coords.shape[1]
    arr["xy"] = coords.reshape((n,) + dt["xy"].shape)
    return arr


def geometry_records(coords, kind, srs_id):
    """GeoPackage geometry blobs of core coordinate arrays, as one record array.

    Parameters
    ----------
    coords : ndarray, [n, 2] (points) or [n, m, 2] (lines; polygons as closed rings), m
    kind : {'point', 'line', 'polygon'}
    srs_id : int
        ``gpkg_spatial_ref_sys.srs_id`` of the table's geometry column.

    Returns
    -------
    records : ndarray, structured, [n]
        One blob each (``records.dtype.itemsize`` bytes).
    ok : ndarray of bool, [n]
        False where a coordinate is not finite (a NULL geometry).
    envelopes : ndarray, [n, 4]
        minx, maxx, miny, maxy of each geometry (NaN for NULL ones), m.
    """
    coords = np.asarray(coords, float)
    n = coords.shape[0]
    xy = coords.reshape(n, -1, 2)
    ok = np.isfinite(xy).all(axis=(1, 2)) if n else np.zeros(0, bool)
    env = np.full((n, 4), np.nan)
    every = bool(ok.all())
    rows = slice(None) if every else ok   # all rows: views, no copies of the coordinates
    if n:
        env[rows, 0], env[rows, 1] = xy[rows, :, 0].min(axis=1), xy[rows, :, 0].max(axis=1)
        env[rows, 2], env[rows, 3] = xy[rows, :, 1].min(axis=1), xy[rows, :, 1].max(axis=1)
    header = [("magic", "S2"), ("version", "u1"), ("flags", "u1"), ("srs_id", "<i4")]
    if kind != "point":
        header.append(("envelope", "<f8", (4,)))
    arr = wkb_records(coords if every else np.where(np.isfinite(coords), coords, 0.0), kind,
                      header)
    arr["magic"] = b"GP"
    arr["flags"] = 0x01 if kind == "point" else 0x03   # little endian; envelope xy or none
    arr["srs_id"] = srs_id
    if kind != "point":
        arr["envelope"] = np.nan_to_num(env)
    return arr, ok, env


def geometry_blobs(coords, kind, srs_id):
    """GeoPackage geometry blobs of core coordinate arrays, one a row.

    Parameters are those of :func:`geometry_records`.

    Returns
    -------
    blobs : list of bytearray or None
        None where a coordinate is not finite (NULL geometry).
    envelopes : ndarray, [n, 4]
        minx, maxx, miny, maxy of each geometry (NaN for NULL ones), m.
    """
    coords = np.asarray(coords, float)
    n = coords.shape[0]
    if n == 0:
        return [], np.zeros((0, 4))
    arr, ok, env = geometry_records(coords, kind, srs_id)
    # bytearrays: Python's sqlite3 binds them directly, bytes go through its
    # adaptation look-ups first (about twice the cost per blob)
    buf, size = bytearray(arr), arr.dtype.itemsize
    blobs = [buf[i * size:(i + 1) * size] for i in range(n)]
    for i in np.flatnonzero(~ok).tolist():
        blobs[i] = None
    return blobs, env


def sql_values(a):
    """A column as a list of SQLite values: floats with NULL for NaN/inf,
    ints, bools (stored 0/1), str or NULL."""
    a = np.asarray(a)
    if a.dtype.kind == "f":
        bad = ~np.isfinite(a)
        if bad.any():
            out = a.astype(object)
            out[bad] = None
            return out.tolist()
        return a.tolist()
    if a.dtype.kind in "iub":
        return a.tolist()
    cells = a.tolist()
    if set(map(type, cells)) <= {str, type(None)}:
        return cells
    return [None if v is None else str(v) for v in cells]


def _binding(a):
    """How one column goes into the INSERT: ``(literal, values, value)``.

    ``literal`` is SQL text when every row holds the same value and that
    value can be written exactly in SQL (NULL, an integer, a text without NUL,
    a float: ``value``, checked by :func:`fill_feature_table`); ``values`` is
    then None.  Otherwise ``literal`` is None and ``values`` the list to bind:
    floats with NaN for NULL (SQLite stores a bound NaN as NULL; infinities
    become NULL too, as in :func:`sql_values`), ints (bools as 0/1), str or
    None.  Masked cells of a masked array are NULL.  Python's sqlite3 binds
    exact float/int/str objects without its adaptation step, which None, bool
    and bytes pay.
    """
    mask = np.ma.getmaskarray(a) if np.ma.isMaskedArray(a) else None
    a = np.asarray(np.ma.getdata(a))
    n = len(a)
    if mask is not None and mask.any():
        if a.dtype.kind == "f":
            a = np.where(mask, np.nan, a.astype(float))
        else:
            cells = (a.astype(np.int64) if a.dtype.kind == "b" else a).tolist()
            for i in np.flatnonzero(mask).tolist():
                cells[i] = None
            if a.dtype.kind not in "iub":
                cells = [None if v is None else v if isinstance(v, str) else str(v)
                         for v in cells]
            return None, cells, None
    if a.dtype.kind == "f":
        a = a.astype(float, copy=False)
        bad = ~np.isfinite(a)
        if bad.all():
            return ("NULL" if n else None), (None if n else []), None
        if bad.any():
            a = np.where(bad, np.nan, a)
        elif (a.view(np.int64) == a[:1].view(np.int64)).all():   # bit for bit
            v = float(a[0])
            return repr(v), None, v
        return None, a.tolist(), None
    if a.dtype.kind in "iub":
        if a.dtype.kind == "b":
            a = a.astype(np.int64)
        if n and (a == a[0]).all() and -2 ** 63 <= int(a[0]) < 2 ** 63:
            return str(int(a[0])), None, None
        return None, a.tolist(), None
    cells = sql_values(a)
    if n and cells.count(cells[0]) == n:
        v = cells[0]
        if v is None:
            return "NULL", None, None
        if "\x00" not in v:
            return "'" + v.replace("'", "''") + "'", None, None
    return None, cells, None


def _round_out(box):
    """Boxes [minx, maxx, miny, maxy] widened to float32 values (min down,
    max up), as SQLite's R*Tree stores them; returned as float64."""
    f = box.astype(np.float32)
    lo, hi = f[:, 0::2], f[:, 1::2]
    lo = np.where(lo.astype(float) > box[:, 0::2], np.nextafter(lo, np.float32(-np.inf)), lo)
    hi = np.where(hi.astype(float) < box[:, 1::2], np.nextafter(hi, np.float32(np.inf)), hi)
    out = np.empty(box.shape, np.float32)
    out[:, 0::2], out[:, 1::2] = lo, hi
    return out.astype(float)


def _str_pack(box, m):
    """Sort-Tile-Recursive grouping of boxes into nodes of at most ``m``:
    (order of the entries, start of each node in that order)."""
    n = len(box)
    nodes = -(-n // m)
    slices = int(np.ceil(np.sqrt(nodes)))
    cx, cy = box[:, 0] + box[:, 1], box[:, 2] + box[:, 3]
    by_x = np.argsort(cx, kind="stable")
    slice_of = np.empty(n, np.int64)
    slice_of[by_x] = np.arange(n) // (slices * m)
    order = np.lexsort((cy, slice_of))
    pos = np.arange(n)
    sl = slice_of[order]
    first = np.searchsorted(sl, sl, side="left")     # start of each entry's slice
    node_key = sl * (slices + 1) + (pos - first) // m
    starts = np.flatnonzero(np.r_[True, node_key[1:] != node_key[:-1]])
    return order, starts


def rtree_levels(box, max_cells):
    """An R-tree over ``box`` ([n, 4] minx, maxx, miny, maxy) packed bottom-up
    by STR: a list of levels (leaves first), each (order, starts, node boxes);
    the root holds the last level's node boxes (or ``box`` itself)."""
    levels = []
    while len(box) > max_cells:
        order, starts = _str_pack(box, max_cells)
        sb = box[order]
        up = np.column_stack([np.minimum.reduceat(sb[:, 0], starts),
                              np.maximum.reduceat(sb[:, 1], starts),
                              np.minimum.reduceat(sb[:, 2], starts),
                              np.maximum.reduceat(sb[:, 3], starts)])
        levels.append((order, starts, sb))
        box = up
    return levels, box


def _node_blobs(ids, boxes, starts, node_size, depth=0):
    """SQLite R*Tree node blobs: big-endian u16 depth (root only) and cell
    count, then cells of i64 id and 4 float32 coordinates, zero padded."""
    count = len(starts)
    sizes = np.diff(np.r_[starts, len(ids)])
    cell = np.dtype([("id", ">i8"), ("c", ">f4", (4,))])
    m = (node_size - 4) // cell.itemsize
    fields = [("depth", ">u2"), ("n", ">u2"), ("cells", cell, (m,))]
    if node_size - 4 - m * cell.itemsize:
        fields.append(("pad", "u1", (node_size - 4 - m * cell.itemsize,)))
    nodes = np.zeros(count, dtype=fields)
    nodes["depth"][:] = depth
    nodes["n"] = sizes
    node_of = np.repeat(np.arange(count), sizes)
    slot = np.arange(len(ids)) - starts[node_of]
    nodes["cells"]["id"][node_of, slot] = ids
    nodes["cells"]["c"][node_of, slot] = boxes
    buf, size = nodes.tobytes(), nodes.dtype.itemsize
    return [buf[i * size:(i + 1) * size] for i in range(count)]


def _write_rtree(con, rtree, rowids, box):
    """Bulk-load the empty R*Tree ``rtree`` (its shadow tables _node, _parent
    and _rowid, as GDAL's own bulk loader does) with ``rowids`` and their
    boxes; the node size is the existing root node's."""
    q = _quote(rtree + "_node")
    size = con.execute("SELECT length(data) FROM %s WHERE nodeno = 1" % q).fetchone()
    if size is None or con.execute("SELECT count(*) FROM %s" % _quote(rtree + "_rowid")
                                   ).fetchone()[0]:
        raise GpkgFillError("the spatial index %s is not empty" % rtree)
    node_size = size[0]
    max_cells = (node_size - 4) // 24
    box = _round_out(np.asarray(box, float))
    levels, root_box = rtree_levels(box, max_cells)
    depth = len(levels)
    # node numbers: the root is 1, then its children's level, down to the leaves
    counts = [len(lv[1]) for lv in levels]
    first = {}
    nxt = 2
    for k in range(depth - 1, -1, -1):
        first[k] = nxt
        nxt += counts[k]
    nodes, parents = [], []
    leaf_of = None
    ids = np.asarray(rowids, np.int64)
    for k, (order, starts, sb) in enumerate(levels):
        numbers = first[k] + np.arange(counts[k])
        cell_ids = ids[order]
        nodes.extend(zip(numbers.tolist(), _node_blobs(cell_ids, sb, starts, node_size)))
        if k == 0:
            leaf_of = (cell_ids, np.repeat(numbers, np.diff(np.r_[starts, len(cell_ids)])))
        else:
            parents.append((cell_ids, np.repeat(numbers, np.diff(np.r_[starts, len(cell_ids)]))))
        ids = numbers
    root = _node_blobs(ids, root_box, np.array([0]), node_size, depth)[0]
    if depth:
        parents.append((ids, np.ones(len(ids), np.int64)))
    else:
        leaf_of = (ids, np.ones(len(ids), np.int64))
    con.execute("UPDATE %s SET data = ? WHERE nodeno = 1" % q, (root,))
    con.executemany("INSERT INTO %s VALUES (?, ?)" % q, nodes)
    for child, parent in parents:
        con.executemany("INSERT INTO %s VALUES (?, ?)" % _quote(rtree + "_parent"),
                        zip(child.tolist(), parent.tolist()))
    # in rowid order: appends to the _rowid B-tree instead of inserts at random
    by_rowid = np.argsort(leaf_of[0], kind="stable")
    con.executemany("INSERT INTO %s VALUES (?, ?)" % _quote(rtree + "_rowid"),
                    zip(leaf_of[0][by_rowid].tolist(), leaf_of[1][by_rowid].tolist()))


def _quote(name):
    return '"' + str(name).replace('"', '""') + '"'


def feature_table(path, layer_name=None):
    """The feature table to fill in the GeoPackage at ``path``: its name, or
    raises :class:`GpkgFillError` (not a GeoPackage, no such layer, several
    layers and none named)."""
    try:
        con = sqlite3.connect("file:%s?mode=ro" % path, uri=True)
    except sqlite3.Error as e:
        raise GpkgFillError(str(e)) from None
    try:
        rows = con.execute("SELECT table_name FROM gpkg_contents "
                           "WHERE data_type = 'features'").fetchall()
    except sqlite3.Error as e:
        raise GpkgFillError(str(e)) from None
    finally:
        con.close()
    names = [r[0] for r in rows]
    if layer_name is not None:
        for t in names:
            if t.lower() == str(layer_name).lower():
                return t
        raise GpkgFillError("no feature table %r in %s" % (layer_name, path))
    if len(names) != 1:
        raise GpkgFillError("%d feature tables in %s and none named" % (len(names), path))
    return names[0]


def fill_feature_table(path, table, columns, names, coords, kind, progress=None,
                       direct=False):
    """Insert every row into the empty feature table ``table`` of ``path``.

    Parameters
    ----------
    path : str
        The GeoPackage (closed by whoever created it).
    table : str
        Its feature table, with a column for each of ``names`` (and nothing
        else that needs a value).
    columns : mapping of name -> 1-D array
        Attribute values, NaN as NULL.
    names : sequence of str
        The columns to write, in order.
    coords : ndarray
        [n, 2] or [n, m, 2] coordinates in the table's CRS (see
        :func:`geometry_blobs`).
    kind : {'point', 'line', 'polygon'}
    progress : callable(fraction) or None
        Called after each chunk; an exception it raises (a cancel) rolls the
        whole insert back and propagates.
    direct : bool
        The caller made ``path`` and nobody has it open: where the table
        allows (no index, no spatial index, values that SQLite would store
        as given), the rows are written as pages by :mod:`.sqlite_pages`,
        several times faster than an ``INSERT``; else they are inserted.

    Raises
    ------
    GpkgFillError
        The table is missing, not empty, or lacks one of ``names``; nothing
        has been written then.
    """
    coords = np.asarray(coords, float)
    n = coords.shape[0]
    paged = _write_pages(path, table, columns, names, coords, kind, progress) \
        if direct and n else None
    con = sqlite3.connect(path, isolation_level=None)
    try:
        layout = _table_layout(con, path, table, names)[:3] if paged is None else None
        con.execute("BEGIN IMMEDIATE")
        try:
            if paged is None:
                env = _insert_all(con, table, layout, columns, names, coords, kind, progress)
            else:
                env, sequence = paged
                _set_sequence(con, sequence, n)
            _update_contents(con, table, env, n)
            con.execute("COMMIT")
        except BaseException:
            con.execute("ROLLBACK")
            raise
    finally:
        con.close()
    if progress is not None:
        progress(1.0)
    return n


def _insert_all(con, table, layout, columns, names, coords, kind, progress):
    """The INSERT route of :func:`fill_feature_table` inside its transaction:
    the table's triggers dropped, the rows inserted, the spatial index
    bulk-loaded, the triggers recreated; returns the geometries' envelopes."""
    gcol, srs_id, pk = layout
    n = len(coords)
    if con.execute("SELECT count(*) FROM %s" % _quote(table)).fetchone()[0]:
        raise GpkgFillError("table %r is not empty" % table)
    triggers = con.execute("SELECT name, sql FROM sqlite_master WHERE type = 'trigger'"
                           " AND lower(tbl_name) = lower(?)", (table,)).fetchall()
    rtree = "rtree_%s_%s" % (table, gcol)
    has_rtree = con.execute("SELECT 1 FROM sqlite_master WHERE type = 'table' AND "
                            "lower(name) = lower(?)", (rtree,)).fetchone() is not None
    for name, _ in triggers:
        con.execute("DROP TRIGGER %s" % _quote(name))
    blobs, env = geometry_blobs(coords, kind, srs_id)
    binding = _bindings(con, columns, names, n)
    _insert_rows(con, table, [pk, gcol] + list(names), binding, blobs, progress)
    ok = np.isfinite(env[:, 0]) if n else np.zeros(0, bool)
    if has_rtree and ok.any():
        idx = np.flatnonzero(ok)
        _write_rtree(con, rtree, idx + 1, env[idx])
    for _, trigger_sql in triggers:
        con.execute(trigger_sql)
    return env


def _affinity(declared):
    """SQLite's column affinity of a declared type (its datatype rules 3.1)."""
    t = (declared or "").upper()
    if "INT" in t:
        return "INTEGER"
    if "CHAR" in t or "CLOB" in t or "TEXT" in t:
        return "TEXT"
    if "BLOB" in t or not t:
        return "BLOB"
    if "REAL" in t or "FLOA" in t or "DOUB" in t:
        return "REAL"
    return "NUMERIC"


def _page_column(a, affinity, n):
    """One attribute column for :mod:`.sqlite_pages`, stored as an INSERT of
    :func:`_binding`'s values would store it under ``affinity``; raises
    :class:`.sqlite_pages.PagesDeclined` where SQLite would convert them
    (a number into a TEXT column, a real into an INTEGER one, ...)."""
    mask = np.ma.getmaskarray(a) if np.ma.isMaskedArray(a) else None
    a = np.asarray(np.ma.getdata(a))
    if len(a) != n:
        raise sqlite_pages.PagesDeclined("a column of %d rows for %d features" % (len(a), n))
    if (a.dtype.kind == "f" and affinity in ("REAL", "BLOB")) or \
            (a.dtype.kind in "iu" and affinity == "REAL"):       # REAL makes reals of ints
        return sqlite_pages.real_column(a, mask)
    if a.dtype.kind in "iub" and affinity in ("INTEGER", "NUMERIC", "BLOB"):
        return sqlite_pages.integer_column(a, mask)
    if a.dtype.kind not in "fiub" and affinity in ("TEXT", "BLOB"):
        cells = sql_values(a)
        if mask is not None:
            for i in np.flatnonzero(mask).tolist():
                cells[i] = None
        return sqlite_pages.text_column(cells)
    raise sqlite_pages.PagesDeclined("%s values in a column of %s affinity" % (a.dtype, affinity))


def _write_pages(path, table, columns, names, coords, kind, progress):
    """The rows as pages of the empty ``table`` (:func:`fill_feature_table`'s
    ``direct``): (the geometries' envelopes, the table's name in
    ``sqlite_sequence`` or None), or None where the table or the values are not
    ones :mod:`.sqlite_pages` writes (nothing written then)."""
    con = sqlite3.connect("file:%s?mode=ro" % path, uri=True)
    try:
        gcol, srs_id, pk, info = _table_layout(con, path, table, names)
        exact, root, sql = con.execute(
            "SELECT name, rootpage, sql FROM sqlite_master WHERE type = 'table' AND "
            "lower(name) = lower(?)", (table,)).fetchone()
        others = con.execute(
            "SELECT count(*) FROM sqlite_master WHERE (type = 'index' AND lower(tbl_name) = "
            "lower(?)) OR (type = 'table' AND lower(name) = lower(?))",
            (table, "rtree_%s_%s" % (table, gcol))).fetchone()[0]
    except sqlite3.Error:
        return None
    finally:
        con.close()
    if others or "WITHOUT ROWID" in sql.upper():
        return None
    n = len(coords)
    wanted = {c.lower(): c for c in names}
    geom, ok, env = geometry_records(coords, kind, srs_id)
    try:
        cols = []
        for _, name, declared, notnull, default, is_pk in info:
            if name == pk:
                cols.append(sqlite_pages.null_column(n))    # the rowid itself
            elif name == gcol:
                cols.append(sqlite_pages.blob_column(
                    geom.view(np.uint8).reshape(n, geom.dtype.itemsize), ~ok))
            elif name.lower() in wanted:
                cols.append(_page_column(columns[wanted[name.lower()]], _affinity(declared), n))
            elif default is None and not notnull:
                cols.append(sqlite_pages.null_column(n))
            else:
                return None
        sqlite_pages.append_to_empty_table(
            path, root, cols, n, None if progress is None else (lambda f: progress(0.9 * f)))
    except sqlite_pages.PagesDeclined:
        return None
    return env, (exact if "AUTOINCREMENT" in sql.upper() else None)


def _set_sequence(con, name, n):
    """``sqlite_sequence`` of the AUTOINCREMENT table ``name`` (None: not one)
    after rows 1..n were written as pages (an INSERT would have set it)."""
    if name is None:
        return
    if con.execute("UPDATE sqlite_sequence SET seq = ? WHERE name = ?", (n, name)).rowcount == 0:
        con.execute("INSERT INTO sqlite_sequence (name, seq) VALUES (?, ?)", (name, n))


def _table_layout(con, path, table, names):
    """The geometry column, its ``srs_id``, the primary key of ``table`` and its
    ``PRAGMA table_info``; :class:`GpkgFillError` if it is no feature table or
    lacks one of ``names``."""
    try:
        geo = con.execute("SELECT column_name, srs_id FROM gpkg_geometry_columns "
                          "WHERE lower(table_name) = lower(?)", (table,)).fetchone()
        info = con.execute("PRAGMA table_info(%s)" % _quote(table)).fetchall()
    except sqlite3.Error as e:
        raise GpkgFillError(str(e)) from None
    if geo is None or not info:
        raise GpkgFillError("%s has no feature table %r" % (path, table))
    gcol, srs_id = geo
    present = {r[1].lower(): r[1] for r in info}
    pk = [r[1] for r in info if r[5]]
    missing = [c for c in names if c.lower() not in present]
    if missing or len(pk) != 1:
        raise GpkgFillError("table %r lacks the columns %s" % (table, ", ".join(missing)
                                                              or "(primary key)"))
    return gcol, srs_id, pk[0], info


def _bindings(con, columns, names, n):
    """:func:`_binding` of each of ``names``; a constant column is a literal of
    the statement, a float literal only when SQLite reads it back bit for bit
    (else its ``n`` values are bound)."""
    binding = [_binding(columns[c]) for c in names]
    floats = [(j, b[2]) for j, b in enumerate(binding) if b[2] is not None]
    if floats:
        back = con.execute("SELECT " + ", ".join(binding[j][0] for j, _ in floats)).fetchone()
        for (j, v), b in zip(floats, back):
            if not (isinstance(b, float) and
                    np.float64(b).view(np.int64) == np.float64(v).view(np.int64)):
                binding[j] = (None, [v] * n, None)
    return binding


def _insert_rows(con, table, sql_columns, binding, blobs, progress):
    """INSERT the rows (fid 1..n, geometry blob, the bound columns) in chunks of
    :data:`CHUNK`, calling ``progress`` up to 0.9 after each."""
    n = len(blobs)
    values = [v for lit, v, _ in binding if lit is None]
    fids = range(1, n + 1)
    sql = "INSERT INTO %s (%s) VALUES (%s)" % (
        _quote(table), ", ".join(_quote(c) for c in sql_columns),
        ", ".join(["?", "?"] + [lit or "?" for lit, _, _ in binding]))
    for start in range(0, n, CHUNK):
        stop = min(n, start + CHUNK)
        con.executemany(sql, zip(fids[start:stop], blobs[start:stop],
                                 *[v[start:stop] for v in values]))
        if progress is not None:
            progress(0.9 * stop / n)


def _update_contents(con, table, env, n):
    """The extent (of the envelopes ``env``) and ``last_change`` of ``table`` in
    ``gpkg_contents``, its feature count in GDAL's ``gpkg_ogr_contents`` (if
    present)."""
    ok = np.isfinite(env[:, 0]) if n else np.zeros(0, bool)
    ext = ((float(env[ok, 0].min()), float(env[ok, 2].min()), float(env[ok, 1].max()),
            float(env[ok, 3].max())) if ok.any() else (None, None, None, None))
    con.execute("UPDATE gpkg_contents SET min_x = ?, min_y = ?, max_x = ?, max_y = ?, "
                "last_change = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') "
                "WHERE lower(table_name) = lower(?)", ext + (table,))
    if con.execute("SELECT 1 FROM sqlite_master WHERE type = 'table' AND "
                   "name = 'gpkg_ogr_contents'").fetchone():
        con.execute("UPDATE gpkg_ogr_contents SET feature_count = ? "
                    "WHERE lower(table_name) = lower(?)", (n, table))
