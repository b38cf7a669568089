"""epochs.gpkg of ``profileshift epochs``: time-aware layers series, series_vectors, velocities."""

import csv
import sqlite3
import xml.etree.ElementTree as ET

import numpy as np
import pytest

pyogrio = pytest.importorskip("pyogrio")
pyproj = pytest.importorskip("pyproj")

from profileshift.outputs import layers as L  # noqa: E402
from profileshift.commands.main import main  # noqa: E402
from profileshift.outputs.epochs_layers import EPOCH_LAYER_NAMES  # noqa: E402
from profileshift.outputs.styles import read_layer_styles, read_qml  # noqa: E402

DATES = ["1977-10-05", "1978-03-21", "1978-10-12", "1979-04-18"]


def read_csv(path):
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def epochs_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("epochs")
    assert main(["epochs", "--demo", "-o", str(out), "-q"]) == 0
    return out


def test_outputs_and_layers(epochs_out):
    names = sorted(p.name for p in epochs_out.iterdir())
    assert names == ["epochs.gpkg", "history_P1.png", "pairs.csv", "series.csv",
                     "velocities.csv"]
    layers = {n for n, _ in pyogrio.list_layers(epochs_out / "epochs.gpkg")}
    assert set(EPOCH_LAYER_NAMES) <= layers
    for n, geom in (("series", "Point"), ("series_vectors", "LineString"),
                    ("velocities", "Point")):
        info = pyogrio.read_info(epochs_out / "epochs.gpkg", layer=n)
        assert info["geometry_type"] == geom
        assert pyproj.CRS(info["crs"]).to_epsg() == 32635


def test_date_fields_are_dates(epochs_out):
    gp = epochs_out / "epochs.gpkg"
    for n, fields in (("series", ("date", "next_date")), ("series_vectors", ("date", "next_date")),
                      ("velocities", ("first_date", "last_date"))):
        info = pyogrio.read_info(gp, layer=n)
        types = dict(zip(info["fields"], info["dtypes"]))
        for f in fields:
            assert types[f].startswith("datetime64"), (n, f, types[f])
    con = sqlite3.connect(gp)
    try:
        decl = {r[1]: r[2] for r in con.execute("PRAGMA table_info(series)")}
    finally:
        con.close()
    assert decl["date"] == "DATETIME" and decl["next_date"] == "DATETIME"


def test_series_one_feature_per_benchmark_and_epoch(epochs_out):
    s = pyogrio.read_dataframe(epochs_out / "epochs.gpkg", layer="series")
    rows = read_csv(epochs_out / "series.csv")
    assert len(s) == len(rows) == 12 * 4
    assert sorted(zip(s.id, s.epoch)) == sorted((r["id"], r["epoch"]) for r in rows)
    assert sorted(set(s.date.dt.strftime("%Y-%m-%d"))) == DATES
    # next_date: the following epoch, empty for the last one
    nxt = dict(zip(DATES, DATES[1:] + [None]))
    for d, n in zip(s.date.dt.strftime("%Y-%m-%d"), s.next_date):
        assert (n is None or n != n) if nxt[d] is None else n.strftime("%Y-%m-%d") == nxt[d]
    by = {(r["id"], r["epoch"]): r for r in rows}
    for _, f in s.iterrows():
        r = by[(f.id, f.epoch)]
        assert f.geometry.x == pytest.approx(float(r["E_m"]), abs=1e-6)
        assert f.geometry.y == pytest.approx(float(r["N_m"]), abs=1e-6)
        for c in ("dE_mm", "se_dE_mm", "dN_mm", "se_dN_mm", "dH_mm", "se_dH_mm",
                  "d_along_common_mm", "se_d_along_common_mm"):
            if r[c] == "":
                assert np.isnan(f[c])
            else:
                assert f[c] == pytest.approx(float(r[c]), abs=6e-4)
    ref = s[s.epoch == "S1"]
    assert (ref.dE_mm == 0).all() and (ref.source == "reference").all()


def test_one_exaggeration_and_vector_end_points(epochs_out):
    gp = epochs_out / "epochs.gpkg"
    s = pyogrio.read_dataframe(gp, layer="series")
    v = pyogrio.read_dataframe(gp, layer="series_vectors")
    x = L.choose_exaggeration(s.geometry.x, s.geometry.y, np.hypot(s.dE_mm, s.dN_mm))
    assert (s.exaggeration == x).all() and (v.exaggeration == x).all()
    known = s[(s.source != "reference") & np.isfinite(s.dE_mm)]
    assert len(v) == len(known) > 0
    ref = {(i, e): g for i, e, g in zip(s.id, s.epoch, s.geometry)}
    for _, f in v.iterrows():
        (E0, N0), (E1, N1) = f.geometry.coords
        p = ref[(f.id, f.epoch)]
        assert (E0, N0) == pytest.approx((p.x, p.y), abs=1e-6)
        assert E1 == pytest.approx(E0 + x * f.dE_mm / 1000.0, abs=1e-6)
        assert N1 == pytest.approx(N0 + x * f.dN_mm / 1000.0, abs=1e-6)
        assert f.drawn_length_m == pytest.approx(np.hypot(E1 - E0, N1 - N0), abs=1e-6)
    # the series points carry the same tips
    np.testing.assert_allclose(s.E_tip_m, s.geometry.x + x * s.dE_mm / 1000.0, atol=1e-6)
    np.testing.assert_allclose(s.N_tip_m, s.geometry.y + x * s.dN_mm / 1000.0, atol=1e-6)


def test_velocities_layer_equals_csv(epochs_out):
    v = pyogrio.read_dataframe(epochs_out / "epochs.gpkg", layer="velocities")
    rows = read_csv(epochs_out / "velocities.csv")
    assert list(v.id) == [r["id"] for r in rows]
    for f, r in zip(v.itertuples(), rows):
        assert (f.geometry.x, f.geometry.y) == pytest.approx((float(r["E_m"]), float(r["N_m"])),
                                                             abs=1e-6)
        for c, val in r.items():
            got = getattr(f, c)
            if c in ("first_date", "last_date"):
                assert got.strftime("%Y-%m-%d") == val
            elif val in ("true", "false"):
                assert bool(got) == (val == "true"), c
            elif val == "":
                assert got is None or got != got, c
            elif c.startswith("p_v"):
                assert got == pytest.approx(float(val), rel=6e-3, abs=1e-300), c
            else:
                try:
                    num = float(val)
                except ValueError:
                    assert str(got) == val, c
                else:
                    assert got == pytest.approx(num, abs=6e-4 if not c.endswith("_m")
                                                else 1e-6), c
        assert f.moving == (r["significant_v"] == "true")
        assert f.status == ("moving" if f.moving else "not significant")
    assert v.moving.any() and not v.moving.all()


def test_styles_with_temporal_properties(epochs_out):
    st = {r["f_table_name"]: r for r in read_layer_styles(epochs_out / "epochs.gpkg")}
    assert set(st) == set(EPOCH_LAYER_NAMES)
    for n in ("series", "series_vectors"):
        assert st[n]["useAsDefault"] == 1 and st[n]["f_geometry_column"] == "geom"
        root = ET.fromstring(st[n]["styleQML"])
        assert "Temporal" in root.get("styleCategories").split("|")
        t = root.find("temporal")
        assert t is not None
        assert t.get("enabled") == "1"
        assert t.get("mode") == "2"                 # ModeFeatureDateTimeStartAndEndFromFields
        assert t.get("startField") == "date" and t.get("endField") == "next_date"
        assert t.get("accumulate") == "0" and t.get("limitMode") == "0"
    vroot = ET.fromstring(st["velocities"]["styleQML"])
    assert vroot.find("temporal") is None
    assert vroot.find("renderer-v2").get("attr") == "status"
    # the vector classes are fitted to the shifts of all epochs; the last is open upwards
    v = pyogrio.read_dataframe(epochs_out / "epochs.gpkg", layer="series_vectors")
    ranges = ET.fromstring(st["series_vectors"]["styleQML"]).findall(
        "renderer-v2/ranges/range")
    assert float(ranges[-2].get("upper")) < v.d_horizontal_mm.max() <= \
        float(ranges[-1].get("upper"))


@pytest.mark.parametrize("name,geom", [("series", "0"), ("series_vectors", "1"),
                                       ("velocities", "0")])
def test_qml_files(name, geom):
    root = ET.fromstring(read_qml(name))
    assert root.tag == "qgis" and root.find("renderer-v2") is not None
    assert root.findtext("layerGeometryType") == geom


def test_lineage_and_scale(tmp_path):
    from profileshift.outputs.gpkg import read_lineage
    out = tmp_path / "o"
    assert main(["epochs", "--demo", "-o", str(out), "-q", "--scale", "20",
                 "--no-pictures"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["epochs.gpkg", "pairs.csv", "series.csv",
                                                      "velocities.csv"]
    v = pyogrio.read_dataframe(out / "epochs.gpkg", layer="series_vectors")
    assert (v.exaggeration == 20).all()
    meta = read_lineage(out / "epochs.gpkg")
    assert [e["date"] for e in meta["epochs"]] == DATES and meta["exaggeration"] == 20
    con = sqlite3.connect(out / "epochs.gpkg")
    try:
        kv = dict(con.execute("SELECT key, value FROM lineage"))
    finally:
        con.close()
    assert kv["epochs"] == "S1;S2;S3;S4" and kv["reference_epoch"] == "S1"
    assert main(["epochs", "--demo", "-o", str(tmp_path / "n"), "-q", "--no-layers"]) == 0
    assert not (tmp_path / "n" / "epochs.gpkg").exists()
    assert main(["epochs", "--demo", "-o", str(tmp_path / "b"), "--scale", "-1"]) == 2
    assert not (tmp_path / "b").exists()


def test_failed_gpkg_leaves_nothing(tmp_path, monkeypatch, capsys):
    from profileshift.outputs import epochs_layers
    out = tmp_path / "o"

    def broken(path, *a, **k):
        open(path, "wb").write(b"half")
        raise OSError(28, "No space left on device", path)
    monkeypatch.setattr(epochs_layers, "write_epochs_gpkg", broken)
    assert main(["epochs", "--demo", "-o", str(out)]) == 2
    assert "No space left on device" in capsys.readouterr().err
    assert list(out.iterdir()) == []                 # no csv, no half GeoPackage


def test_demo_runs_the_epochs_too(tmp_path):
    out = tmp_path / "d"
    assert main(["demo", "-o", str(out), "-q"]) == 0
    assert sorted(p.name for p in (out / "epochs").iterdir()) == [
        "epochs.gpkg", "history_P1.png", "pairs.csv", "series.csv", "velocities.csv"]
    assert pyogrio.read_info(out / "epochs" / "epochs.gpkg", layer="series")["features"] == 48
    out2 = tmp_path / "c"
    assert main(["demo", "-o", str(out2), "-q", "--format", "csv", "--no-pictures"]) == 0
    assert sorted(p.name for p in (out2 / "epochs").iterdir()) == ["pairs.csv", "series.csv",
                                                                   "velocities.csv"]
