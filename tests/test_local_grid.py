"""The CLI on a local engineering grid (an ENGCRS / LOCAL_CS in metres, no
geographic base): accepted, reduced as a ground grid (k = 1), and the lineage
says so; one in feet is refused.  And the finite-difference grid factors that
the plugin uses where QGIS gives none, against pyproj's get_factors."""

import json
import sqlite3
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import forward as fw  # noqa: E402

from profileshift.commands.main import main  # noqa: E402
from profileshift.input.gridscale import numeric_factors  # noqa: E402

pyproj = pytest.importorskip("pyproj")

LOCAL = ('ENGCRS["Mine grid",EDATUM["Mine datum"],CS[Cartesian,2],'
         'AXIS["easting (X)",east,ORDER[1],LENGTHUNIT["metre",1]],'
         'AXIS["northing (Y)",north,ORDER[2],LENGTHUNIT["metre",1]]]')
LOCAL_WKT1 = 'LOCAL_CS["Mine grid",LOCAL_DATUM["local",32767],UNIT["metre",1],' \
             'AXIS["X",EAST],AXIS["Y",NORTH]]'


@pytest.mark.parametrize("crs", [LOCAL, LOCAL_WKT1], ids=["wkt2", "wkt1"])
def test_local_grid_is_reduced_as_ground(tmp_path, capsys, crs):
    site = fw.random_site(np.random.default_rng(5), n_benchmarks=5, station_EN=(1200.0, 3400.0),
                          station_H=800.0)
    site.crs = crs
    truth = fw.simulate(site, tmp_path / "s")
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "s" / "survey.toml"), "-o", str(out), "-v"]) == 0
    text = capsys.readouterr().out
    assert "grid = ground, k = 1" in text
    con = sqlite3.connect(out / "results.gpkg")
    try:
        meta = json.loads(con.execute("SELECT value FROM lineage WHERE key = 'meta_json'")
                          .fetchone()[0])
        cols = [r[1] for r in con.execute("PRAGMA table_info(alignments)")]
        k = con.execute("SELECT grid_scale FROM alignments").fetchall()
        rows = dict((r[0], r[1:]) for r in con.execute(
            "SELECT id, dX_mm, d_along_mm, dZ_mm, grid_scale FROM benchmarks"))
    finally:
        con.close()
    site_facts = meta["crs_site"]
    assert site_facts["combined"] == 1.0 and site_facts["height_factor"] == 1.0
    assert site_facts["lon"] is None and site_facts["convergence_deg"] is None
    assert "grid = ground" in site_facts["grid_scale_source"]
    assert k == [(1.0,)] and "true_azimuth_deg" not in cols
    for bid, t in truth.benchmarks.items():
        if t["role"] == "benchmark":
            dX, dY, dZ, kb = rows[bid]
            assert kb == 1.0
            assert abs(dX - t["dX_mm"]) < 1e-6 and abs(dY - t["d_along_mm"]) < 1e-6
            assert abs(dZ - t["dZ_mm"]) < 1e-6
    assert (out / "map.png").stat().st_size > 10000


def test_local_grid_in_feet_is_refused(tmp_path, capsys):
    site = fw.random_site(np.random.default_rng(5), n_benchmarks=3, station_EN=(1200.0, 3400.0))
    site.crs = LOCAL.replace('LENGTHUNIT["metre",1]', 'LENGTHUNIT["foot",0.3048]')
    fw.simulate(site, tmp_path / "s")
    assert main(["run", str(tmp_path / "s" / "survey.toml"), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert "survey.toml, line 3, key crs: CRS " in err and "units foot: expected metres" in err
    assert "UTM" not in err and "metre axes" in err   # a site grid has no UTM zone to take
    assert not (tmp_path / "o").exists()


def test_an_explicit_grid_scale_overrides_the_local_grid(tmp_path):
    from profileshift.commands.run import load_and_reduce
    site = fw.random_site(np.random.default_rng(6), n_benchmarks=3, station_EN=(1200.0, 3400.0),
                          grid_scale=1.0003)
    site.crs = LOCAL
    truth = fw.simulate(site, tmp_path / "s")
    p = tmp_path / "s" / "survey.toml"
    p.write_text(p.read_text(encoding="utf-8") + "grid_scale = 1.0003\n", encoding="utf-8")
    _, res = load_and_reduce(p)
    assert res.meta["alignments"][0]["grid_scale"] == 1.0003
    assert res.meta["crs_site"]["grid_scale_source"].startswith("given")
    row = res.row("B2")
    assert abs(row["dX_mm"] - truth.benchmarks["B2"]["dX_mm"]) < 1e-6


@pytest.mark.parametrize("crs,lon,lat", [
    ("EPSG:32635", 24.3, 46.2),
    ("+proj=lcc +lat_1=44 +lat_2=48 +lat_0=46 +lon_0=25 +x_0=500000 +y_0=500000 +ellps=intl",
     23.1, 47.5),
    ("+proj=cass +lat_0=46 +lon_0=25 +ellps=bessel", 25.4, 46.5),
    ("EPSG:3035", 24.3, 46.2),
    ("EPSG:22275", 19.0, -34.0),
])
def test_numeric_factors_equal_pyproj(crs, lon, lat):
    c = pyproj.CRS(crs)
    fwd = pyproj.Transformer.from_crs(c.geodetic_crs, c, always_xy=True)
    el = c.ellipsoid
    a, es = el.semi_major_metre, 1 - (el.semi_minor_metre / el.semi_major_metre) ** 2
    f = numeric_factors(lambda lo, la: fwd.transform(lo, la), [lon], [lat], a, es)
    p = pyproj.Proj(c).get_factors(lon, lat)
    # PROJ's own differences (one step of 1e-5 rad) are good to ~5e-11
    assert f["meridional_scale"][0] == pytest.approx(p.meridional_scale, rel=2e-10)
    assert f["parallel_scale"][0] == pytest.approx(p.parallel_scale, rel=2e-10)
    assert f["convergence_deg"][0] == pytest.approx(p.meridian_convergence, abs=1e-8)


@pytest.mark.parametrize("lon,lat", [(2.0, 46.0), (4.5, 10.0), (-3.0, 60.0)])
def test_site_factors_of_spheres_are_exact(lon, lat):
    """Transverse Mercator and Lambert conformal conic on a sphere (exact formulas)."""
    from profileshift.input.crs import site_factors
    R = 6371000.0
    p, t = np.radians(lat), np.radians(lon)
    tm = f"+proj=tmerc +R={R} +lon_0=0 +k_0=1 +units=m +no_defs"
    E, N = pyproj.Transformer.from_crs("+proj=longlat +R=6371000", tm,
                                       always_xy=True).transform(lon, lat)
    f = site_factors(tm, [E], [N])
    B = np.cos(p) * np.sin(t)
    assert f["scale"][0] == pytest.approx(1 / np.sqrt(1 - B * B), rel=5e-12)
    assert f["convergence_deg"][0] == pytest.approx(
        np.degrees(np.arctan(np.tan(t) * np.sin(p))), abs=5e-11)
    p1, p2 = np.radians(20.0), np.radians(50.0)
    lcc = f"+proj=lcc +R={R} +lat_1=20 +lat_2=50 +lat_0=35 +lon_0=0 +units=m +no_defs"
    E, N = pyproj.Transformer.from_crs("+proj=longlat +R=6371000", lcc,
                                       always_xy=True).transform(lon, lat)
    f = site_factors(lcc, [E], [N])
    tq = lambda x: np.tan(np.pi / 4 + x / 2)  # noqa: E731
    n = np.log(np.cos(p1) / np.cos(p2)) / np.log(tq(p2) / tq(p1))
    F = np.cos(p1) * tq(p1) ** n / n
    k = F * n / (np.cos(p) * tq(p) ** n)
    assert f["scale"][0] == pytest.approx(k, rel=5e-12)
    assert f["convergence_deg"][0] == pytest.approx(np.degrees(n * t), abs=5e-11)
