"""Outputs of the CLI: GeoPackage layers and styles, other formats, pictures, CRS
rigour, atomic writing (full disk, kill), bad output options."""

import errno
import hashlib
import io
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pyogrio = pytest.importorskip("pyogrio")
pytest.importorskip("geopandas")
pytest.importorskip("matplotlib")
pyproj = pytest.importorskip("pyproj")

sys.path.insert(0, str(Path(__file__).resolve().parent))
import forward  # noqa: E402

from profileshift.outputs import layers as L, styles  # noqa: E402
from profileshift import demo_survey_path
from profileshift.commands.main import main
from profileshift.commands.run import load_and_reduce  # noqa: E402

LAYERS = {"benchmarks": "Point", "vectors": "LineString", "ellipses": "Polygon",
          "alignments": "LineString", "profiles": "LineString"}


def run_cli(args, capsys):
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


def digest(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(Path(folder).iterdir()) if p.is_file()}


def hidden(folder):
    return [p.name for p in Path(folder).iterdir() if p.name.startswith(".")]


@pytest.fixture(scope="module")
def demo_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    assert main(["demo", "-o", str(out), "-q"]) == 0
    survey, res = load_and_reduce(demo_survey_path())
    return out, survey, res


# ---- GeoPackage ----------------------------------------------------------------

def test_default_outputs(demo_out):
    out, _, _ = demo_out
    assert sorted(digest(out)) == ["map.png", "profile_P1.png", "results.csv", "results.gpkg"]
    assert hidden(out) == []


def test_gpkg_layers_crs_geometry(demo_out):
    out, _, res = demo_out
    g = out / "results.gpkg"
    listed = {n: t for n, t in pyogrio.list_layers(g)}
    for name, gt in LAYERS.items():
        assert listed[name] == gt
        info = pyogrio.read_info(g, layer=name)
        assert info["crs"] == "EPSG:32635"
        assert info["geometry_type"] == gt
    assert pyogrio.read_info(g, layer="benchmarks")["features"] == len(res)


def test_benchmarks_layer_columns_and_lineage(demo_out):
    out, survey, res = demo_out
    df = pyogrio.read_dataframe(out / "results.gpkg", layer="benchmarks")
    for c in res.names:
        assert c in df.columns, c
    for c in ("reference_epoch", "current_epoch", "controls", "method", "focal_length_mm",
              "n_plates", "n_rejected", "alignment", "grid_scale"):
        assert c in df.columns, c
    assert set(df.reference_epoch) == {"1977-10-05"} and set(df.current_epoch) == {"1978-03-21"}
    r5 = df[df.id == "R5"].iloc[0]
    assert r5.controls == "R2" and r5.alignment == "A1" and r5.focal_length_mm == 190.0
    assert r5.n_plates == 8
    np.testing.assert_allclose(df.geometry.x, res["E_m"], atol=1e-6)
    np.testing.assert_allclose(df.geometry.y, res["N_m"], atol=1e-6)
    np.testing.assert_allclose(df.dE_mm, res["dE_mm"], atol=1e-9)
    from profileshift.outputs.gpkg import read_lineage
    lin = read_lineage(out / "results.gpkg")
    assert lin["epochs"] == ["1977-10-05", "1978-03-21"]
    assert "convergence_deg" in lin["crs_site"] and lin["exaggeration"] > 0
    assert "lineage" in {n for n, _ in pyogrio.list_layers(out / "results.gpkg")}
    assert not list(out.glob("*.aux.xml"))       # reading left nothing beside the file


def test_vector_end_points(demo_out):
    out, _, res = demo_out
    df = pyogrio.read_dataframe(out / "results.gpkg", layer="vectors")
    x = float(df.exaggeration.iloc[0])
    assert (df.exaggeration == x).all()
    assert x == L.choose_exaggeration(res["E_m"], res["N_m"], res["d_horizontal_mm"])
    i = {b: k for k, b in enumerate(res["id"])}
    for _, row in df.iterrows():
        k = i[row.id]
        (e0, n0), (e1, n1) = row.geometry.coords
        assert abs(e0 - res["E_m"][k]) < 1e-6 and abs(n0 - res["N_m"][k]) < 1e-6
        assert abs(e1 - (res["E_m"][k] + x * res["dE_mm"][k] / 1000)) < 1e-6
        assert abs(n1 - (res["N_m"][k] + x * res["dN_mm"][k] / 1000)) < 1e-6
        assert row.dE_mm == pytest.approx(res["dE_mm"][k], abs=1e-9)   # true shift kept


def test_ellipses_against_covariance(demo_out):
    out, _, res = demo_out
    df = pyogrio.read_dataframe(out / "results.gpkg", layer="ellipses")
    vec = pyogrio.read_dataframe(out / "results.gpkg", layer="vectors").set_index("id")
    assert len(df) == len(res)
    for _, row in df.iterrows():
        x = row.exaggeration
        tip = np.array(vec.loc[row.id].geometry.coords[1])
        ring = np.array(row.geometry.exterior.coords)
        Q = np.array([[row.cov_EE_mm2, row.cov_EN_mm2], [row.cov_EN_mm2, row.cov_NN_mm2]])
        p = (ring - tip) * 1000.0 / x
        q = np.einsum("ij,jk,ik->i", p, np.linalg.inv(Q), p)
        np.testing.assert_allclose(q, 1.0, rtol=1e-5)            # standard ellipse
        w, V = np.linalg.eigh(Q)
        assert row.semi_major_mm == pytest.approx(math.sqrt(w[1]), rel=1e-9)
        assert row.semi_minor_mm == pytest.approx(math.sqrt(w[0]), rel=1e-9)
        if w[1] > 1.01 * w[0]:
            t = math.radians(row.major_azimuth_deg)
            assert abs(abs(np.array([math.sin(t), math.cos(t)]) @ V[:, 1]) - 1) < 1e-6
    # photographed benchmarks: the across error is mp_dX, along m_along (rotated)
    r5 = df[df.id == "R5"].iloc[0]
    k = list(res["id"]).index("R5")
    g = res.meta["alignments"][0]["grid_scale"]
    assert sorted([r5.semi_major_mm, r5.semi_minor_mm]) == pytest.approx(
        sorted([g * res["mp_dX_mm"][k], g * res["m_along_mm"][k]]), rel=1e-9)


def test_alignments_and_profiles_layers(demo_out):
    out, _, res = demo_out
    al = pyogrio.read_dataframe(out / "results.gpkg", layer="alignments")
    assert list(al.id) == ["A1", "A2"]
    for _, a in al.iterrows():
        m = next(x for x in res.meta["alignments"] if x["id"] == a.id)
        assert a.length_m == pytest.approx(m["length_m"])
        assert a.azimuth_deg == pytest.approx(m["azimuth_deg"])
        assert a.station == m["station"] and a.target == m["target"]
        assert a.true_azimuth_deg == pytest.approx((m["azimuth_deg"] + a.convergence_deg) % 360)
    pr = pyogrio.read_dataframe(out / "results.gpkg", layer="profiles")
    assert list(pr.id) == ["P1"] and pr.iloc[0]["first"] == "R1"
    assert pr.iloc[0].length_m == pytest.approx(res.meta["profiles"][0]["length_m"])


def test_styles_in_layer_styles(demo_out):
    out, _, res = demo_out
    g = out / "results.gpkg"
    assert "layer_styles" in {n for n, _ in pyogrio.list_layers(g)}
    rows = styles.read_layer_styles(g)
    assert sorted(r["f_table_name"] for r in rows) == sorted(LAYERS)
    geomcol = pyogrio.read_info(g, layer="vectors")["geometry_name"]
    import xml.etree.ElementTree as ET
    for r in rows:
        assert r["useAsDefault"] == 1 and r["f_geometry_column"] == geomcol
        assert r["styleName"] == r["f_table_name"]
        ET.fromstring(r["styleQML"])
        if r["f_table_name"] == "vectors":
            assert r["styleQML"] == styles.qml("vectors", res["d_horizontal_mm"])
            assert "ArrowLine" in r["styleQML"] and "graduatedSymbol" in r["styleQML"]
        else:
            assert r["styleQML"] == styles.read_qml(r["f_table_name"])


QGIS_CHECK = r"""
import sys
from qgis.core import QgsApplication, QgsVectorLayer
app = QgsApplication([], False); app.initQgis()
for name, kind in [("vectors", "graduatedSymbol"), ("benchmarks", "categorizedSymbol"),
                   ("ellipses", "singleSymbol")]:
    l = QgsVectorLayer(sys.argv[1] + "|layername=" + name, name, "ogr")
    assert l.isValid(), name
    assert l.renderer().type() == kind, (name, l.renderer().type())
l = QgsVectorLayer(sys.argv[1] + "|layername=benchmarks", "b", "ogr")
assert l.labelsEnabled()
print("ok")
"""


def test_qgis_opens_the_styled_gpkg(demo_out):
    """QGIS (system python with qgis, when present) applies the stored styles."""
    py = "/usr/bin/python3"
    if not os.path.exists(py) or subprocess.run([py, "-c", "import qgis.core"],
                                                capture_output=True).returncode:
        pytest.skip("QGIS python bindings not available")
    out, _, _ = demo_out
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen")
    r = subprocess.run([py, "-c", QGIS_CHECK, str(out / "results.gpkg")], capture_output=True,
                       text=True, env=env, timeout=120)
    assert r.returncode == 0 and "ok" in r.stdout, r.stdout + r.stderr


# ---- other formats, options ----------------------------------------------------

def test_scale_and_formats(tmp_path, capsys):
    rc, out, err = run_cli(["demo", "-o", tmp_path, "--format", "geojson,shp", "--format",
                            "csv", "--layers", "vectors,benchmarks", "--scale", "250",
                            "--no-pictures"], capsys)
    assert rc == 0, err
    names = set(digest(tmp_path))
    assert names == {"results.csv", "vectors.geojson", "benchmarks.geojson"} | {
        f"{n}.{e}" for n in ("vectors", "benchmarks") for e in ("shp", "shx", "dbf", "prj", "cpg")}
    v = pyogrio.read_dataframe(tmp_path / "vectors.geojson")
    assert (v.exaggeration == 250).all()
    s = pyogrio.read_dataframe(tmp_path / "vectors.shp")
    assert all(len(c) <= 10 for c in s.columns)
    assert len(set(c.lower() for c in s.columns)) == len(s.columns)
    assert pyproj.CRS(pyogrio.read_info(tmp_path / "benchmarks.shp")["crs"]).to_epsg() == 32635


def test_overwrite_needed(tmp_path, capsys):
    assert run_cli(["demo", "-o", tmp_path, "-q"], capsys)[0] == 0
    before = digest(tmp_path)
    rc, out, err = run_cli(["demo", "-o", tmp_path, "--scale", "7"], capsys)
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "--overwrite" in err
    assert digest(tmp_path) == before
    rc, out, err = run_cli(["demo", "-o", tmp_path, "--scale", "7", "--overwrite", "-q"],
                           capsys)
    assert rc == 0 and digest(tmp_path)["results.gpkg"] != before["results.gpkg"]


def test_output_equal_to_input_refused(tmp_path, capsys):
    src = Path(demo_survey_path()).parent
    for f in src.iterdir():
        shutil.copy(f, tmp_path / f.name)
    (tmp_path / "benchmarks.csv").rename(tmp_path / "results.csv")
    toml = tmp_path / "survey.toml"
    toml.write_text(toml.read_text().replace('"benchmarks.csv"', '"results.csv"'))
    before = digest(tmp_path)
    rc, out, err = run_cli(["run", toml, "-o", tmp_path, "--overwrite"], capsys)
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "input" in err
    assert digest(tmp_path) == before and hidden(tmp_path) == []


@pytest.mark.parametrize("scale", ["0", "-3", "abc", "nan"])
def test_bad_exaggeration(tmp_path, capsys, scale):
    out = tmp_path / "o"
    rc, _, err = run_cli(["demo", "-o", out, f"--scale={scale}"], capsys)
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert "--scale" in err and "> 0" in err
    assert not out.exists()


@pytest.mark.parametrize("opt", [["--format", "pdf"], ["--layers", "vectors,roads"]])
def test_bad_format_or_layer(tmp_path, capsys, opt):
    rc, _, err = run_cli(["demo", "-o", tmp_path / "o", *opt], capsys)
    assert rc == 2 and len(err.strip().splitlines()) == 1 and not (tmp_path / "o").exists()


def test_unwritable_output_folder(tmp_path, capsys):
    rc, _, err = run_cli(["demo", "-o", "/proc/profileshift-out"], capsys)
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "output folder" in err
    f = tmp_path / "file"
    f.write_text("x")
    rc, _, err = run_cli(["demo", "-o", f / "sub"], capsys)
    assert rc == 2 and len(err.strip().splitlines()) == 1
    if os.geteuid() != 0:          # root ignores permission bits
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        try:
            rc, _, err = run_cli(["demo", "-o", ro], capsys)
            assert rc == 2 and "not writable" in err and list(ro.iterdir()) == []
        finally:
            ro.chmod(0o700)


def test_full_disk_leaves_previous_outputs(tmp_path, capsys, monkeypatch):
    assert run_cli(["demo", "-o", tmp_path, "-q"], capsys)[0] == 0
    before = digest(tmp_path)
    from profileshift.outputs import gpkg, pictures

    def full_disk(path):
        with open(path, "wb") as fh:            # half a file, then the disk is full
            fh.write(b"SQLite format 3\0" + b"\0" * 1000)
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), path)

    fakes = [(gpkg, "write_gpkg", lambda path, *a, **k: full_disk(path)),
             (pictures.SectionPainter, "write", lambda self, pid, path: full_disk(path))]
    for target, name, fake in fakes:
        mp = pytest.MonkeyPatch()
        mp.setattr(target, name, fake)
        rc, out, err = run_cli(["demo", "-o", tmp_path, "--overwrite", "--scale", "3"], capsys)
        mp.undo()
        assert rc == 2, err
        assert len(err.strip().splitlines()) == 1 and "No space left on device" in err
        assert digest(tmp_path) == before            # nothing replaced, nothing half-written
        assert hidden(tmp_path) == []                # staging removed


def test_crs_in_degrees_names_utm_zone(tmp_path, capsys):
    src = Path(demo_survey_path()).parent
    for f in src.iterdir():
        shutil.copy(f, tmp_path / f.name)
    t = pyproj.Transformer.from_crs("EPSG:32635", "EPSG:4326", always_xy=True)
    lines = (tmp_path / "benchmarks.csv").read_text().splitlines()
    out = [lines[0]]
    for ln in lines[1:]:
        p = ln.split(",")
        lon, lat = t.transform(float(p[3]), float(p[4]))
        p[3], p[4] = f"{lon:.9f}", f"{lat:.9f}"
        out.append(",".join(p))
    (tmp_path / "benchmarks.csv").write_text("\n".join(out) + "\n")
    toml = tmp_path / "survey.toml"
    toml.write_text(toml.read_text().replace('crs = "EPSG:32635"', 'crs = "EPSG:4326"'))
    rc, _, err = run_cli(["run", toml, "-o", tmp_path / "o"], capsys)
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert "not projected" in err and "EPSG:32635" in err and "UTM zone 35N" in err
    assert "line 3" in err and not (tmp_path / "o").exists()


def test_verbose_reports_grid_azimuth_and_convergence(tmp_path, capsys):
    rc, out, _ = run_cli(["demo", "-o", tmp_path, "-v", "--no-pictures", "--format", "csv"],
                         capsys)
    assert rc == 0
    assert re.search(r"A1: grid azimuth 200\.\d+ deg, true azimuth 198\.\d+ deg", out)
    assert "meridian convergence -1.532" in out and "UTM zone 35N" in out


def test_progress_bar_only_on_terminal(capsys):
    from profileshift.commands.options import progress_bar
    from profileshift.outputs.progress import ProgressBar as _Bar

    class A:
        quiet = False
    bar = progress_bar(A())                     # stderr captured: not a terminal
    for f in np.linspace(0, 1, 11):
        bar(f)
    bar.close()
    assert capsys.readouterr().err == ""
    s = io.StringIO()
    b = _Bar(True, stream=s, delay=0.0)
    b.stage("writing", 0.5, 1.0)
    b(1.0)
    b.close()
    assert "writing" in s.getvalue() and "100%" in s.getvalue()


# ---- grid scale factor ---------------------------------------------------------

def _tmerc(k0):
    return (f"+proj=tmerc +lat_0=0 +lon_0=27 +k_0={k0} +x_0=500000 +y_0=0 +ellps=WGS84 "
            "+units=m +no_defs +type=crs")


def test_scale_factor_gives_same_ground_shifts(tmp_path, capsys):
    """The same site in a CRS with k0 = 0.9996 and with k0 = 1 (at the central
    meridian): the same ground shifts to 0.01 mm; grid shifts differ by the factor."""
    from profileshift.input.crs import site_factors
    shifts = {"B1": (3.0, -2.0, 1.0), "B2": (-180.0, 240.0, -60.0), "B3": (250.0, 90.0, 40.0),
              "O": (12.0, -8.0, 3.0), "S": (-5.0, 4.0, 2.0)}
    E0, N0, H0 = 500020.0, 5430000.0, 900.0
    res = {}
    for k0 in (0.9996, 1.0):
        crs = _tmerc(k0)
        k = float(site_factors(crs, [E0], [N0 + 60], [H0])["combined"][0])
        site = forward.straight_site(station_EN=(E0, N0), station_H=H0, azimuth_deg=10.0,
                                     grid_scale=k, shifts_mm=shifts,
                                     benchmark_distances_m=(25.0, 80.0, 130.0))
        site.crs = crs
        d = tmp_path / f"k{k0}"
        truth = forward.simulate(site, d)
        rc, _, err = run_cli(["run", d / "survey.toml", "-o", d / "out", "--format", "csv",
                              "--no-pictures", "-q"], capsys)
        assert rc == 0, err
        s, r = load_and_reduce(d / "survey.toml")
        res[k0] = (r, truth, k)
        for b in ("B1", "B2", "B3"):
            row, t = r.row(b), truth.benchmarks[b]
            for c in ("dX_mm", "d_along_mm", "dZ_mm"):
                assert abs(row[c] - t[c]) < 0.01, (k0, b, c, row[c], t[c])
    (r1, _, k1), (r2, _, k2) = res[0.9996], res[1.0]
    assert abs(k1 / k2 - 0.9996) < 1e-6
    for b in ("B1", "B2", "B3"):
        for c in ("dX_mm", "d_along_mm", "dZ_mm", "d_across_common_mm", "d_along_common_mm"):
            assert abs(r1.row(b)[c] - r2.row(b)[c]) < 0.01, (b, c)
        assert r1.row(b)["dE_mm"] / r2.row(b)["dE_mm"] == pytest.approx(k1 / k2, rel=1e-6)
    # the test is sensitive: ignoring the factor (grid_scale = 1) misses by far more
    d = tmp_path / "k0.9996"
    toml = d / "survey.toml"
    toml.write_text(toml.read_text().replace("[options]", "[options]\ngrid_scale = 1.0"))
    _, r0 = load_and_reduce(toml)
    assert max(abs(r0.row(b)["dX_mm"] - r1.row(b)["dX_mm"]) for b in ("B2", "B3")) > 0.05 or \
        max(abs(r0.row(b)["d_along_mm"] - r1.row(b)["d_along_mm"]) for b in ("B2", "B3")) > 0.05


# ---- a run killed while it writes ----------------------------------------------

KILL_SCRIPT = r"""
import sys, time, pyogrio
marker = sys.argv[1]
orig = pyogrio.write_dataframe
def slow(*a, **k):
    orig(*a, **k)                     # one layer of the GeoPackage is written ...
    open(marker, "w").write("writing")
    time.sleep(60)                    # ... and we are killed here
pyogrio.write_dataframe = slow
from profileshift.commands.main import main
sys.exit(main(sys.argv[2:]))
"""


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_killed_run_leaves_old_output(tmp_path, capsys, sig):
    out = tmp_path / "out"
    assert run_cli(["demo", "-o", out, "-q"], capsys)[0] == 0
    before = digest(out)
    marker = tmp_path / "marker"
    p = subprocess.Popen([sys.executable, "-c", KILL_SCRIPT, str(marker), "demo", "-o", str(out),
                          "--overwrite", "--scale", "11", "-q"], stderr=subprocess.PIPE)
    t0 = time.time()
    while not marker.exists():
        assert p.poll() is None, p.stderr.read()
        assert time.time() - t0 < 60
        time.sleep(0.05)
    assert any(n.startswith(".profileshift-") for n in hidden(out))   # it was writing
    p.send_signal(sig)
    p.wait(timeout=30)
    assert digest(out) == before                                      # old output intact
    assert pyogrio.read_info(out / "results.gpkg", layer="vectors")["features"] == 12
    if sig == signal.SIGTERM:
        assert p.returncode == 130 and hidden(out) == []
    # the next run cleans a staging folder left by a killed process and succeeds
    assert run_cli(["demo", "-o", out, "--overwrite", "-q"], capsys)[0] == 0
    assert hidden(out) == []


def test_extra_benchmark_columns_are_carried_to_every_output(tmp_path):
    """FORMAT.md: columns beyond the format's are allowed and carried to the outputs."""
    import csv as _csv
    import shutil as _sh
    import pyogrio
    from profileshift import demo_survey_path
    from profileshift.commands.main import main
    src = tmp_path / "s"
    _sh.copytree(os.path.dirname(demo_survey_path()), src)
    rows = list(_csv.reader(open(src / "benchmarks.csv")))
    rows[0].append("owner")
    for i, r in enumerate(rows[1:]):
        r.append(f"team-{i % 3}")
    with open(src / "benchmarks.csv", "w", newline="") as fh:
        _csv.writer(fh).writerows(rows)
    out = tmp_path / "o"
    assert main(["run", str(src / "survey.toml"), "-o", str(out), "-q", "--no-pictures"]) == 0
    res = list(_csv.DictReader(open(out / "results.csv")))
    assert list(res[0])[-1] == "owner"                       # extras last
    assert {r["id"]: r["owner"] for r in res}["R5"] == "team-1"
    for layer in ("benchmarks", "vectors", "ellipses"):
        df = pyogrio.read_dataframe(out / "results.gpkg", layer=layer)
        assert "owner" in df.columns, layer
        assert dict(zip(df["id"], df["owner"]))["R5"] == "team-1", layer
    assert "moving" in pyogrio.read_dataframe(out / "results.gpkg", layer="vectors").columns


def test_alpha_is_the_level_of_the_shift_test(tmp_path, capsys):
    """--alpha reaches the test of every shift: the critical value of T_3d (chi2(3))
    and so the moving flag follow it; a level outside (0, 1) is one line, exit 2."""
    import csv as _csv
    from profileshift.statistics.distributions import chi2_ppf
    rows = {}
    for a in ("0.05", "0.6"):
        out = tmp_path / a
        assert main(["demo", "-o", str(out), "--format", "csv", "--no-pictures", "-q",
                     "--alpha", a]) == 0
        rows[a] = list(_csv.DictReader(open(out / "results.csv")))
    for a, rs in rows.items():
        crit = float(chi2_ppf(1 - float(a), 3))
        for r in rs:
            if r["T_3d"]:
                assert (r["moving"] == "True") == (float(r["T_3d"]) > crit), (a, r["id"])
    moving = {a: sum(r["moving"] == "True" for r in rs) for a, rs in rows.items()}
    assert moving["0.6"] > moving["0.05"]            # R1 (p = 0.51) moves at 0.6 only
    assert main(["demo", "-o", str(tmp_path / "bad"), "--alpha", "1.5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["profileshift: error: --alpha must lie between 0 and 1, got 1.5"]
    assert not (tmp_path / "bad").exists()


def test_demo_alpha_reaches_its_many_series_part(tmp_path):
    """`demo --alpha` is also the level of the four-series demo's velocity test: a
    velocity is significant where one of its components' p-values is below it."""
    import csv as _csv
    for a in ("0.05", "0.6"):
        out = tmp_path / a
        assert main(["demo", "-o", str(out), "--format", "csv", "--no-pictures", "-q",
                     "--alpha", a]) == 0
        rows = list(_csv.DictReader(open(out / "epochs" / "velocities.csv")))
        for r in rows:
            p = min(float(r[f"p_v_{c}"]) for c in ("E", "N", "H"))
            assert (r["significant_v"] == "true") == (p < float(a)), (a, r["id"], p)
    assert any(0.05 < min(float(r[f"p_v_{c}"]) for c in "ENH") < 0.6 for r in rows)


def test_demo_writes_both_halves_or_neither(tmp_path, capsys):
    """An output of the four-series half that exists already stops the demo before
    the single-pair half writes anything (and the other way round)."""
    out = tmp_path / "o"
    (out / "epochs").mkdir(parents=True)
    (out / "epochs" / "series.csv").write_text("old")
    rc, _, err = run_cli(["demo", "-o", out], capsys)
    assert rc == 2 and "'series.csv' exists already" in err, err
    assert sorted(p.name for p in out.rglob("*")) == ["epochs", "series.csv"]
    (out / "epochs" / "series.csv").unlink()
    (out / "results.csv").write_text("old")
    rc, _, err = run_cli(["demo", "-o", out], capsys)
    assert rc == 2 and "'results.csv' exists already" in err, err
    assert sorted(p.name for p in out.rglob("*")) == ["epochs", "results.csv"]
