"""core.outputs.sqlite_pages (rows written as SQLite pages) against SQLite
itself: the same rows INSERTed by SQLite into the same table are the
reference (values and storage classes), SQLite's integrity_check judges the
file, and SQLite must go on inserting, updating and deleting in it."""

import os
import sqlite3

import numpy as np
import pytest

from profileshift.outputs import sqlite_pages as sp

SCHEMA = ("CREATE TABLE t (fid INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL, g BLOB, "
          "a REAL, s TEXT, i INTEGER, b BOOLEAN)")


def new_table(path, page_size=4096, schema=SCHEMA, journal=None, extra=(), pragmas=()):
    con = sqlite3.connect(path)
    con.execute("PRAGMA page_size = %d" % page_size)
    for sql in pragmas:
        con.execute(sql)
    if journal:
        con.execute("PRAGMA journal_mode = %s" % journal)
    con.execute(schema)
    for sql in extra:
        con.execute(sql)
    con.commit()
    root = con.execute("SELECT rootpage FROM sqlite_master WHERE name = 't'").fetchone()[0]
    con.close()
    return root


def rows_of(n, seed=0, long_text=0):
    """Columns with NULLs of every kind, empty and multi-byte texts, extreme
    integers, infinities (stored NULL) and -0.0."""
    rng = np.random.default_rng(seed)
    a = rng.normal(0, 1e3, n)
    a[::7] = np.nan
    a[5::11] = np.inf
    if n > 2:
        a[2] = -0.0
    s = [None if k % 9 == 4 else ("é✓%d" % k) * (k % 4) for k in range(n)]
    if n > 6:
        s[6] = "x" * long_text
    i = rng.integers(-2 ** 63, 2 ** 63 - 1, n, dtype=np.int64, endpoint=True)
    b = rng.random(n) < 0.5
    g = rng.integers(0, 256, (n, 29)).astype(np.uint8)
    g_null = np.zeros(n, bool)
    g_null[3::13] = True
    return dict(a=a, s=s, i=i, b=b, g=g, g_null=g_null)


def paged(path, root, r, n, progress=None):
    cols = [sp.null_column(n), sp.blob_column(r["g"], r["g_null"]), sp.real_column(r["a"]),
            sp.text_column(r["s"]), sp.integer_column(r["i"]), sp.integer_column(r["b"])]
    sp.append_to_empty_table(path, root, cols, n, progress)


def inserted(path, r, n):
    """The reference: SQLite's own INSERT of the same rows."""
    con = sqlite3.connect(path)
    con.executemany("INSERT INTO t VALUES (?, ?, ?, ?, ?, ?)", zip(
        range(1, n + 1), [None if r["g_null"][k] else bytes(r["g"][k]) for k in range(n)],
        [float(v) if np.isfinite(v) else None for v in r["a"]], r["s"], r["i"].tolist(),
        r["b"].astype(int).tolist()))
    con.commit()
    con.close()


def content(path):
    con = sqlite3.connect(path)
    try:
        assert con.execute("PRAGMA integrity_check").fetchall() == [("ok",)]
        return con.execute("SELECT fid, typeof(g), g, typeof(a), a, typeof(s), s, typeof(i), i, "
                           "typeof(b), b FROM t ORDER BY fid").fetchall()
    finally:
        con.close()


@pytest.mark.parametrize("page_size,n", [(4096, 1), (4096, 40), (4096, 3000), (512, 4000),
                                         (1024, 20000), (65536, 9000)])
def test_pages_hold_what_sqlite_inserts(tmp_path, page_size, n):
    """One leaf as the root, one interior level, several levels (small pages)."""
    r = rows_of(n, seed=n)
    ours, ref = str(tmp_path / "ours.db"), str(tmp_path / "ref.db")
    root = new_table(ours, page_size)
    new_table(ref, page_size)
    paged(ours, root, r, n)
    inserted(ref, r, n)
    got, want = content(ours), content(ref)
    assert len(got) == n and got == want
    if n > 2:   # -0.0 keeps its sign in the pages (SQLite's INSERT may store it as 0)
        con = sqlite3.connect(ours)
        assert np.signbit(con.execute("SELECT a FROM t WHERE fid = 3").fetchone()[0])
        con.close()


def test_a_deep_tree_is_walked_in_rowid_order(tmp_path):
    """512-byte pages and 120 000 rows: three interior levels; every rowid
    found by a lookup (the interior keys) and by a scan (the leaf order)."""
    n = 120000
    path = str(tmp_path / "deep.db")
    root = new_table(path, 512, "CREATE TABLE t (fid INTEGER PRIMARY KEY, x REAL)")
    x = np.arange(n) * 0.5
    sp.append_to_empty_table(path, root, [sp.null_column(n), sp.real_column(x)], n)
    con = sqlite3.connect(path)
    assert con.execute("PRAGMA integrity_check").fetchall() == [("ok",)]
    assert [r[0] for r in con.execute("SELECT fid FROM t")] == list(range(1, n + 1))
    for k in (1, 2, 777, 12345, n - 1, n):
        assert con.execute("SELECT x FROM t WHERE fid = ?", (k,)).fetchone() == ((k - 1) * 0.5,)
    assert con.execute("SELECT x FROM t WHERE fid = ?", (n + 1,)).fetchone() is None
    con.close()
    # the depth, from the root page: interior pages (type 5) down to the leaves (13)
    with open(path, "rb") as f:
        levels, page = 0, root
        while True:
            f.seek((page - 1) * 512)
            head = f.read(12)
            if head[0] == 13:
                break
            levels += 1
            page = int.from_bytes(head[8:12], "big")
    assert levels >= 3


def test_sqlite_goes_on_writing_in_the_pages(tmp_path):
    n = 5000
    r = rows_of(n)
    path = str(tmp_path / "t.db")
    root = new_table(path)
    paged(path, root, r, n)
    con = sqlite3.connect(path)
    con.execute("UPDATE sqlite_sequence SET seq = ? WHERE name = 't'", (n,))
    con.execute("INSERT INTO t (a, s) VALUES (1.5, 'new')")
    assert con.execute("SELECT max(fid) FROM t").fetchone()[0] == n + 1
    con.execute("UPDATE t SET s = ? WHERE fid % 3 = 0", ("y" * 500,))   # cells grow: splits
    con.execute("DELETE FROM t WHERE fid % 5 = 0")                          # and merges
    con.commit()
    assert con.execute("PRAGMA integrity_check").fetchall() == [("ok",)]
    assert con.execute("SELECT count(*) FROM t").fetchone()[0] == n + 1 - n // 5
    assert con.execute("SELECT s FROM t WHERE fid = 3").fetchone()[0] == "y" * 500
    con.execute("VACUUM")
    assert con.execute("PRAGMA integrity_check").fetchall() == [("ok",)]
    con.close()


def test_varints_are_those_of_the_file_format():
    """Against the format's rule written out bit by bit (7 bits a byte, high
    bit set on all but the last byte, most significant group first)."""
    def reference(v):
        out = [v & 0x7F]
        v >>= 7
        while v:
            out.append(0x80 | (v & 0x7F))
            v >>= 7
        return bytes(reversed(out))

    edges = [0, 1, 127, 128, 300, 16383, 16384, 2 ** 21 - 1, 2 ** 21, 2 ** 28, 2 ** 35 + 3,
             2 ** 49 - 1, 2 ** 56 - 1]
    m, w = sp.varints(np.array(edges))
    assert [bytes(m[k, :w[k]]) for k in range(len(edges))] == [reference(v) for v in edges]
    assert not m[0, 1:].any()                      # padding is zero
    with pytest.raises(sp.PagesDeclined):
        sp.varints(np.array([2 ** 56]))
    with pytest.raises(sp.PagesDeclined):
        sp.varints(np.array([-1]))


def test_text_cells_are_utf8_with_nulls_and_empties():
    serial, body, lengths = sp.text_column(["ab", None, "", "é"])
    assert serial.tolist() == [2 * 2 + 13, 0, 13, 2 * 2 + 13]
    assert lengths.tolist() == [2, 0, 0, 2]
    assert bytes(body[3, :2]) == "é".encode() and bytes(body[0, :2]) == b"ab"
    with pytest.raises(sp.PagesDeclined):
        sp.text_column(["a\x00b"])
    serial, body, lengths = sp.text_column(["abc", "abc"])
    assert lengths is None and body.shape == (2, 3)


def file_bytes(path):
    with open(path, "rb") as f:
        return f.read()


def test_declined_files_and_rows_are_left_as_they_were(tmp_path):
    n = 50
    r = rows_of(n)
    cases = {
        "wal": dict(journal="WAL"),
        "not empty": dict(extra=["INSERT INTO t (a) VALUES (1)"]),
        "autovacuum": dict(pragmas=["PRAGMA auto_vacuum = FULL"]),
    }
    for what, kw in cases.items():
        path = str(tmp_path / ("%s.db" % what.replace(" ", "_")))
        root = new_table(path, **kw)
        for companion in ("-wal", "-shm"):
            if os.path.exists(path + companion) and what != "wal":
                os.remove(path + companion)
        before = file_bytes(path)
        with pytest.raises(sp.PagesDeclined):
            paged(path, root, r, n)
        assert file_bytes(path) == before, what
    # a row that would need an overflow page (and one just short of it is taken)
    path = str(tmp_path / "long.db")
    root = new_table(path, 1024)
    before = file_bytes(path)
    with pytest.raises(sp.PagesDeclined):
        paged(path, root, rows_of(n, long_text=1000), n)
    assert file_bytes(path) == before
    paged(path, root, rows_of(n, long_text=800), n)
    assert content(path)[6][6] == "x" * 800


def test_a_cancel_leaves_the_database_as_it_was(tmp_path):
    n = 20000
    path = str(tmp_path / "t.db")
    root = new_table(path)
    before = file_bytes(path)
    seen = []

    def progress(f):
        seen.append(f)
        if f > 0.5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        paged(path, root, rows_of(n), n, progress)
    assert len(seen) >= 3 and file_bytes(path) == before
    assert content(path) == []


def test_constant_and_all_null_text_columns(tmp_path):
    n = 3000
    path, ref = str(tmp_path / "c.db"), str(tmp_path / "r.db")
    schema = "CREATE TABLE t (fid INTEGER PRIMARY KEY, s TEXT, u TEXT, v TEXT)"
    root = new_table(path, schema=schema)
    new_table(ref, schema=schema)
    s, u, v = ["EPSG:32635"] * n, [None] * n, ["δ"] * n
    sp.append_to_empty_table(path, root, [sp.null_column(n), sp.text_column(s),
                                          sp.text_column(u), sp.text_column(v)], n)
    con = sqlite3.connect(ref)
    con.executemany("INSERT INTO t VALUES (?, ?, ?, ?)", zip(range(1, n + 1), s, u, v))
    con.commit()
    con.close()
    q = "SELECT fid, typeof(s), s, typeof(u), u, v FROM t ORDER BY fid"
    got, want = [sqlite3.connect(p).execute(q).fetchall() for p in (path, ref)]
    assert got == want and len(got) == n
    assert sqlite3.connect(path).execute("PRAGMA integrity_check").fetchall() == [("ok",)]


def test_no_page_at_the_lock_byte(tmp_path, monkeypatch):
    """SQLite never uses the page at offset 2^30; a table that would reach it
    is declined (here with the offset moved to 256 kB), nothing written."""
    monkeypatch.setattr(sp, "LOCK_BYTE", 256 * 1024)
    n = 5000
    path = str(tmp_path / "t.db")
    root = new_table(path)
    before = file_bytes(path)
    with pytest.raises(sp.PagesDeclined, match="lock-byte"):
        paged(path, root, rows_of(n), n)
    assert file_bytes(path) == before
    paged(path, root, rows_of(20), 20)   # what stays below it is written
    assert len(content(path)) == 20
