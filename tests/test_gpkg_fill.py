"""core.gpkg_fill (the plugin's bulk GeoPackage writer) against GDAL and
shapely: GDAL creates the empty table, gpkg_fill inserts, then GDAL (pyogrio),
SQLite's own rtreecheck() and shapely's WKB writer judge the result."""

import sqlite3

import numpy as np
import pytest

from profileshift.outputs import gpkg_fill

pyogrio = pytest.importorskip("pyogrio")
shapely = pytest.importorskip("shapely")
gpd = pytest.importorskip("geopandas")

CRS = "EPSG:32635"


def empty_layer(path, kind, columns, layer="t", **options):
    """A GDAL-made GeoPackage table with the columns' types and no rows
    (``options``: GDAL's layer creation options)."""
    proto = {"point": shapely.Point(0, 0), "line": shapely.LineString([(0, 0), (1, 1)]),
             "polygon": shapely.Polygon([(0, 0), (1, 0), (1, 1)])}[kind]
    data = {k: np.asarray(v)[:1] for k, v in columns.items()}
    gdf = gpd.GeoDataFrame(data, geometry=[proto], crs=CRS)
    gdf.iloc[:0].to_file(path, layer=layer, driver="GPKG", engine="pyogrio",
                         layer_options=options or None)


def sample(n, kind, seed=0):
    rng = np.random.default_rng(seed)
    cols = {"id": np.array(["B%d" % i for i in range(n)], dtype=object),
            "dX_mm": rng.normal(0, 5, n), "n_plates": rng.integers(1, 9, n),
            "moving": rng.random(n) < 0.5, "note": np.array(["é"] * n, dtype=object)}
    cols["dX_mm"][1] = np.nan
    cols["note"][2] = None
    base = np.column_stack([350000 + rng.uniform(0, 2000, n), 5420000 + rng.uniform(0, 2000, n)])
    if kind == "point":
        coords = base
    elif kind == "line":
        coords = np.stack([base, base + rng.normal(0, 3, (n, 2))], axis=1)
    else:
        t = np.linspace(0, 2 * np.pi, 9)
        ring = np.stack([np.cos(t), np.sin(t)], axis=1)
        coords = base[:, None, :] + 2.0 * ring[None, :, :]
        coords[:, -1] = coords[:, 0]
    coords = coords.copy()
    coords[3] = np.nan   # a NULL geometry
    return cols, coords


@pytest.mark.parametrize("kind,n", [("point", 5000), ("line", 700), ("polygon", 60),
                                    ("point", 4)])
def test_filled_table_reads_back_in_gdal(tmp_path, kind, n):
    cols, coords = sample(n, kind)
    path = str(tmp_path / "out.gpkg")
    empty_layer(path, kind, cols)
    assert gpkg_fill.fill_feature_table(path, "t", cols, list(cols), coords, kind) == n
    got = pyogrio.read_dataframe(path, layer="t", fid_as_index=True)
    assert len(got) == n and list(got.index) == list(range(1, n + 1))
    assert got.crs.to_epsg() == 32635
    assert list(got["id"]) == list(cols["id"])
    v = got["dX_mm"].to_numpy(float)
    assert np.isnan(v[1]) and np.array_equal(v[~np.isnan(v)], cols["dX_mm"][~np.isnan(v)])
    assert list(got["n_plates"]) == cols["n_plates"].tolist()
    assert list(got["moving"].astype(bool)) == cols["moving"].tolist()
    assert got["note"].iloc[3] == "é" and got["note"].isna().tolist()[2]
    geoms = got.geometry.to_numpy()
    assert geoms[3] is None
    ok = [i for i in range(n) if i != 3]
    got_xy = shapely.get_coordinates(geoms[ok])
    assert np.array_equal(got_xy, coords[ok].reshape(-1, 2))
    # GDAL's extent and feature count
    info = pyogrio.read_info(path, layer="t")
    assert info["features"] == n
    lo = np.nanmin(coords.reshape(-1, 2), axis=0)
    hi = np.nanmax(coords.reshape(-1, 2), axis=0)
    assert np.allclose(info["total_bounds"], [lo[0], lo[1], hi[0], hi[1]], rtol=0, atol=1e-9)


def test_geometry_blobs_are_shapelys_iso_wkb_after_the_gpkg_header():
    cols, coords = sample(50, "polygon")
    blobs, env = gpkg_fill.geometry_blobs(coords, "polygon", 7)
    for i in (0, 7, 49):
        b = blobs[i]
        assert b[:2] == b"GP" and b[2] == 0 and b[3] == 0x03
        assert int.from_bytes(b[4:8], "little") == 7
        e = np.frombuffer(b[8:40], "<f8")
        poly = shapely.Polygon(coords[i])
        x0, y0, x1, y1 = poly.bounds
        assert e.tolist() == [x0, x1, y0, y1] == env[i].tolist()
        assert b[40:] == shapely.to_wkb(poly, flavor="iso", byte_order=1)
    pts, _ = gpkg_fill.geometry_blobs(np.array([[1.5, -2.0]]), "point", 1)
    assert pts[0][3] == 0x01 and pts[0][8:] == shapely.to_wkb(shapely.Point(1.5, -2.0),
                                                             flavor="iso", byte_order=1)
    assert blobs[3] is None


def test_spatial_index_is_valid_and_answers_like_brute_force(tmp_path):
    n = 20000
    cols, coords = sample(n, "point", seed=3)
    path = str(tmp_path / "out.gpkg")
    empty_layer(path, "point", cols)
    gpkg_fill.fill_feature_table(path, "t", cols, list(cols), coords, "point")
    con = sqlite3.connect(path)
    assert con.execute("SELECT rtreecheck('rtree_t_geom')").fetchone()[0] == "ok"
    assert con.execute("SELECT count(*) FROM rtree_t_geom").fetchone()[0] == n - 1
    rng = np.random.default_rng(9)
    ok = np.isfinite(coords[:, 0])
    hits = 0
    for _ in range(20):
        x0, y0 = 350000 + rng.uniform(0, 1800), 5420000 + rng.uniform(0, 1800)
        w = rng.uniform(1, 400)
        box = (x0, x0 + w, y0, y0 + w)
        got = {r[0] for r in con.execute(
            "SELECT id FROM rtree_t_geom WHERE maxx >= ? AND minx <= ? AND maxy >= ? AND "
            "miny <= ?", box)}
        inside = ok & (coords[:, 0] >= box[0]) & (coords[:, 0] <= box[1]) & \
            (coords[:, 1] >= box[2]) & (coords[:, 1] <= box[3])
        want = set((np.flatnonzero(inside) + 1).tolist())
        assert want <= got                      # float32 boxes round outward only
        assert len(got - want) <= 0.01 * len(want) + 3
        # GDAL's bbox filter (which uses the index) gives exactly the brute force
        gdal = pyogrio.read_dataframe(path, layer="t", bbox=(box[0], box[2], box[1], box[3]),
                                      fid_as_index=True)
        assert set(gdal.index) == want
        hits += len(want)
    assert hits > 1000
    # the triggers are back: an insert and a delete through SQL keep the index right
    trig = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='trigger' "
                                      "AND tbl_name='t'")}
    assert {"rtree_t_geom_insert", "rtree_t_geom_delete"} <= trig
    con.close()


def test_rtree_levels_hold_every_box_once_within_its_parent():
    rng = np.random.default_rng(4)
    xy = rng.uniform(0, 100, (5000, 2))
    box = np.column_stack([xy[:, 0], xy[:, 0] + 1, xy[:, 1], xy[:, 1] + 1])
    levels, root = gpkg_fill.rtree_levels(box, 51)
    assert len(root) <= 51 and len(levels) == 2
    order, starts, sb = levels[0]
    assert sorted(order.tolist()) == list(range(5000))
    sizes = np.diff(np.r_[starts, len(order)])
    assert sizes.max() <= 51 and sizes.min() >= 1


def test_cancel_rolls_back_and_refusals_write_nothing(tmp_path):
    cols, coords = sample(50000, "point")
    path = str(tmp_path / "out.gpkg")
    empty_layer(path, "point", cols)

    class Stop(Exception):
        pass

    def progress(f):
        if f > 0.3:
            raise Stop()

    with pytest.raises(Stop):
        gpkg_fill.fill_feature_table(path, "t", cols, list(cols), coords, "point", progress)
    assert pyogrio.read_info(path, layer="t")["features"] == 0
    con = sqlite3.connect(path)
    assert con.execute("SELECT count(*) FROM t").fetchone()[0] == 0
    assert con.execute("SELECT count(*) FROM sqlite_master WHERE type='trigger' AND "
                       "tbl_name='t'").fetchone()[0] >= 2
    con.close()
    with pytest.raises(gpkg_fill.GpkgFillError, match="lacks the columns extra"):
        gpkg_fill.fill_feature_table(path, "t", dict(cols, extra=cols["dX_mm"]),
                                     list(cols) + ["extra"], coords, "point")
    gpkg_fill.fill_feature_table(path, "t", cols, list(cols), coords, "point")
    with pytest.raises(gpkg_fill.GpkgFillError, match="not empty"):
        gpkg_fill.fill_feature_table(path, "t", cols, list(cols), coords, "point")
    assert pyogrio.read_info(path, layer="t")["features"] == 50000
    with pytest.raises(gpkg_fill.GpkgFillError, match="no feature table"):
        gpkg_fill.feature_table(path, "other")
    assert gpkg_fill.feature_table(path) == "t"


# SQLite 3.40 reads this decimal text one ulp off (155.84832449513829): a
# constant column of it must still be stored bit for bit (bound, not a literal)
HARD = 155.8483244951383


def test_constant_and_special_columns_are_stored_exactly(tmp_path):
    n = 300
    z = np.zeros(n)
    cols = {
        "c_sum": z + (0.1 + 0.2), "c_hard": z + HARD, "c_tiny": z + 5e-324,
        "c_nan": z + np.nan,
        "c_inf": np.r_[np.inf, -np.inf, np.ones(n - 2)],
        "c_zero": np.where(np.arange(n) % 2 == 0, 0.0, -0.0),
        "c_int": np.full(n, 2 ** 62, dtype=np.int64), "c_small": np.full(n, -7, np.int32),
        "c_bool": np.ones(n, bool), "c_mixed_bool": np.arange(n) % 3 == 0,
        "c_text": np.array(["O'Brien; δ -- x"] * n, dtype=object),
        "c_nul": np.array(["a\x00b"] * n, dtype=object),
        "c_none": np.array([None] * n, dtype=object),
    }
    proto = {k: v if k not in ("c_none", "c_nan") else np.array(["x"] * n, dtype=object)
             for k, v in cols.items()}
    proto["c_nan"] = z + 1.0
    coords = np.column_stack([350000.0 + np.arange(n), 5420000.0 + np.arange(n)])
    path = str(tmp_path / "out.gpkg")
    empty_layer(path, "point", proto)
    gpkg_fill.fill_feature_table(path, "t", cols, list(cols), coords, "point")
    con = sqlite3.connect(path)
    rows = con.execute("SELECT %s FROM t ORDER BY fid" % ", ".join(cols)).fetchall()
    con.close()
    got = {k: [r[j] for r in rows] for j, k in enumerate(cols)}

    def same_floats(a, b):
        return all(type(x) is float for x in a) and np.array_equal(
            np.array(a, float).view(np.int64), np.asarray(b, float).view(np.int64))

    assert same_floats(got["c_sum"], cols["c_sum"])
    assert same_floats(got["c_hard"], cols["c_hard"])
    assert same_floats(got["c_tiny"], cols["c_tiny"])
    assert got["c_nan"] == [None] * n
    assert got["c_inf"][:2] == [None, None] and got["c_inf"][2:] == [1.0] * (n - 2)
    assert got["c_zero"] == [0.0] * n   # SQLite keeps no sign of zero
    assert got["c_int"] == [2 ** 62] * n and got["c_small"] == [-7] * n
    assert got["c_bool"] == [1] * n
    assert got["c_mixed_bool"] == (np.arange(n) % 3 == 0).astype(int).tolist()
    assert got["c_text"] == ["O'Brien; δ -- x"] * n
    assert got["c_nul"] == ["a\x00b"] * n
    assert got["c_none"] == [None] * n
    # and GDAL reads the constant columns as the values they are
    gdf = pyogrio.read_dataframe(path, layer="t")
    assert (gdf["c_hard"].to_numpy(float) == HARD).all()
    assert (gdf["c_text"] == "O'Brien; δ -- x").all()


def test_binding_makes_literals_of_constant_columns_only():
    def b(a):
        return gpkg_fill._binding(a)[:2]
    assert gpkg_fill._binding(np.full(4, 2.5)) == ("2.5", None, 2.5)
    assert b(np.array([0.0, -0.0]))[0] is None     # not bit-equal
    assert b(np.array([np.nan, np.inf])) == ("NULL", None)
    lit, v = b(np.array([1.0, np.nan]))
    assert lit is None and v[0] == 1.0 and np.isnan(v[1])
    assert b(np.array([True, True])) == ("1", None)
    assert b(np.array([True, False])) == (None, [1, 0])
    assert all(type(x) is int for x in b(np.array([True, False]))[1])
    assert b(np.array(["it's", "it's"], dtype=object)) == ("'it''s'", None)
    assert b(np.array(["a", None], dtype=object)) == (None, ["a", None])
    assert b(np.zeros(0)) == (None, [])
    assert b(np.array([], dtype=object)) == (None, [])
    # masked cells are NULL, whatever the data under the mask
    lit, v = b(np.ma.array([5.0, 5.0, 5.0], mask=[True, False, False]))
    assert lit is None and np.isnan(v[0]) and v[1:] == [5.0, 5.0]
    assert b(np.ma.array([7, 7], mask=[False, True])) == (None, [7, None])
    assert b(np.ma.array([True, True], mask=[True, False])) == (None, [None, 1])
    assert b(np.ma.array(["a", "a"], dtype=object, mask=[False, True])) == (None, ["a", None])
    assert b(np.ma.array([3.0, 3.0], mask=[False, False])) == ("3.0", None)


def test_masked_constant_column_is_stored_with_its_nulls(tmp_path):
    v = np.ma.array([5.0, 5.0, 5.0], mask=[True, False, False])
    path = str(tmp_path / "out.gpkg")
    empty_layer(path, "point", {"v": np.array([1.0])})
    gpkg_fill.fill_feature_table(path, "t", {"v": v}, ["v"], np.zeros((3, 2)), "point")
    con = sqlite3.connect(path)
    assert con.execute("SELECT v FROM t ORDER BY fid").fetchall() == [(None,), (5.0,), (5.0,)]
    con.close()


@pytest.mark.parametrize("kind,shape", [("point", (0, 2)), ("line", (0, 2, 2)),
                                        ("polygon", (0, 9, 2))])
def test_an_empty_layer_is_filled_with_nothing(tmp_path, kind, shape):
    cols, _ = sample(5, kind)
    path = str(tmp_path / "out.gpkg")
    empty_layer(path, kind, cols)
    none = {k: np.asarray(v)[:0] for k, v in cols.items()}
    assert gpkg_fill.fill_feature_table(path, "t", none, list(none), np.zeros(shape), kind) == 0
    assert pyogrio.read_info(path, layer="t")["features"] == 0
    con = sqlite3.connect(path)
    assert con.execute("SELECT count(*) FROM sqlite_master WHERE type='trigger' AND "
                       "tbl_name='t'").fetchone()[0] >= 2
    con.close()


def _table_dump(path):
    con = sqlite3.connect(path)
    try:
        assert con.execute("PRAGMA integrity_check").fetchall() == [("ok",)]
        names = [r[1] for r in con.execute("PRAGMA table_info(t)")]
        rows = con.execute("SELECT %s FROM t ORDER BY fid" % ", ".join(
            "typeof(%s), %s" % (c, c) for c in names)).fetchall()
        meta = con.execute("SELECT min_x, min_y, max_x, max_y FROM gpkg_contents WHERE "
                           "table_name = 't'").fetchall()
        meta += con.execute("SELECT feature_count FROM gpkg_ogr_contents WHERE "
                            "table_name = 't'").fetchall()
        meta += con.execute("SELECT seq FROM sqlite_sequence WHERE name = 't'").fetchall()
        return rows, meta
    finally:
        con.close()


@pytest.mark.parametrize("kind,n", [("point", 5000), ("line", 700), ("polygon", 60),
                                    ("point", 4)])
def test_direct_pages_are_the_insert(tmp_path, kind, n, monkeypatch):
    """``direct``: the rows written as pages are, column by column and
    storage class by storage class, what the INSERT stores; the extent, GDAL's
    count and the AUTOINCREMENT sequence too; GDAL reads the same layer."""
    cols, coords = sample(n, kind)
    cols["masked"] = np.ma.array(np.arange(n) * 1.5, mask=np.arange(n) % 4 == 1)
    cols["big"] = np.arange(n, dtype=np.int64) * (2 ** 40) - 2 ** 62
    files = {}
    for direct in (False, True):
        path = files[direct] = str(tmp_path / ("d%d.gpkg" % direct))
        empty_layer(path, kind, {k: np.asarray(v) for k, v in cols.items()},
                    SPATIAL_INDEX="NO")
        with monkeypatch.context() as m:
            if direct:   # the pages, not a fallback to the INSERT
                m.setattr(gpkg_fill, "_insert_rows", None)
            gpkg_fill.fill_feature_table(path, "t", cols, list(cols), coords, kind,
                                         direct=direct)
    want, got = _table_dump(files[False]), _table_dump(files[True])
    assert len(got[0]) == n and got == want
    a = pyogrio.read_dataframe(files[False], layer="t", fid_as_index=True)
    b = pyogrio.read_dataframe(files[True], layer="t", fid_as_index=True)
    assert a.drop(columns="geometry").equals(b.drop(columns="geometry"))
    assert list(a.geometry.to_wkb()) == list(b.geometry.to_wkb())
    # and GDAL can go on editing the layer
    b = b.iloc[:1]
    pyogrio.write_dataframe(b, files[True], layer="t", append=True)
    assert pyogrio.read_info(files[True], layer="t")["features"] == n + 1


def test_direct_falls_back_to_the_insert_where_pages_would_differ(tmp_path, monkeypatch):
    """A spatial index, a number into a text column, a text with NUL: the
    INSERT is used (same rows as without ``direct``)."""
    n = 300
    cols, coords = sample(n, "point")
    cases = {
        "rtree": (cols, cols, {}),
        "number as text": (dict(cols, dX_mm=np.array(["x"] * n, dtype=object)), cols,
                           dict(SPATIAL_INDEX="NO")),
        "nul": (cols, dict(cols, note=np.array(["a\x00b"] * n, dtype=object)),
                dict(SPATIAL_INDEX="NO")),
    }
    calls = []
    real = gpkg_fill._insert_rows
    monkeypatch.setattr(gpkg_fill, "_insert_rows", lambda *a: calls.append(1) or real(*a))
    for what, (proto, values, options) in cases.items():
        dumps = []
        for direct in (False, True):
            path = str(tmp_path / ("%s%d.gpkg" % (what.replace(" ", "_"), direct)))
            empty_layer(path, "point", proto, **options)
            gpkg_fill.fill_feature_table(path, "t", values, list(values), coords, "point",
                                         direct=direct)
            dumps.append(_table_dump(path))
        assert dumps[0] == dumps[1], what
    assert len(calls) == 2 * len(cases)
