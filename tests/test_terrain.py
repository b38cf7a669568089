"""Terrain under the pictures (--dem): the section's terrain line equals the DEM sampled
along the common line (a DEM of a known surface in another CRS than the survey's), the
hillshade's values, and the bad DEMs: each one line naming the file, exit 2, nothing
written."""

import math
import os

import numpy as np
import pytest

rasterio = pytest.importorskip("rasterio")
from pyproj import Transformer  # noqa: E402
from rasterio.transform import from_origin  # noqa: E402

from profileshift import demo_survey_path  # noqa: E402
from profileshift.commands.main import main  # noqa: E402
from profileshift.commands.run import load_and_reduce  # noqa: E402
from profileshift.outputs.dem import open_dem  # noqa: E402
from profileshift.outputs.terrain import hillshade, sample_bilinear  # noqa: E402

LON0, LAT0 = 24.966, 48.928          # near the demo site (EPSG:32635)


def plane(lon, lat):
    """A plane in the DEM's own coordinates (degrees -> m of height)."""
    return 600.0 + 20000.0 * (lon - LON0) - 30000.0 * (lat - LAT0)


def bowl(lon, lat):
    """A quadratic surface, m."""
    return 590.0 + 4.0e6 * (lon - LON0) ** 2 + 2.5e6 * (lat - LAT0) ** 2


def write_dem(path, f, crs="EPSG:4326", res=2e-5, n=700, nodata=None, shift=(0.0, 0.0)):
    """A geographic DEM (pixel centres on the grid) of the surface ``f``."""
    x0 = LON0 - n * res / 2 + shift[0]
    y0 = LAT0 + n * res / 2 + shift[1]
    lon = x0 + (np.arange(n) + 0.5) * res
    lat = y0 - (np.arange(n) + 0.5) * res
    Z = f(*np.meshgrid(lon, lat))
    kw = dict(driver="GTiff", height=n, width=n, count=1, dtype="float64",
              transform=from_origin(x0, y0, res, res))
    if crs is not None:
        kw["crs"] = crs
    if nodata is not None:
        kw["nodata"] = nodata
    with rasterio.open(path, "w", **kw) as ds:
        ds.write(Z, 1)
    return str(path)


@pytest.fixture(scope="module")
def demo():
    return load_and_reduce(demo_survey_path())[1]


def _expected_line(profile, chainage, f):
    """The surface along the common line: points of the line (survey CRS) turned to
    lon/lat by pyproj, the surface evaluated there."""
    E, N = np.asarray(profile["E"]), np.asarray(profile["N"])
    t = chainage / profile["length_m"]
    lon, lat = Transformer.from_crs("EPSG:32635", "EPSG:4326", always_xy=True).transform(
        E[0] + t * (E[1] - E[0]), N[0] + t * (N[1] - N[0]))
    return f(lon, lat)


@pytest.mark.parametrize("surface,tol", [(plane, 1e-6), (bowl, 0.02)])
def test_section_terrain_is_the_dem_along_the_common_line(tmp_path, demo, surface, tol):
    dem = write_dem(tmp_path / "dem.tif", surface)
    terrain = open_dem(dem, demo)
    p = demo.meta["profiles"][0]
    ch, h = terrain.section(p)
    assert ch[0] == 0.0 and ch[-1] == pytest.approx(p["length_m"])
    assert len(ch) >= 200 and np.isfinite(h).all()
    want = _expected_line(p, ch, surface)
    # a plane is bilinear, exactly; the bowl within h^2/8 |f''| of the pixel
    # (2e-5 deg: 1.5 m in E, 2.2 m in N -> ~0.01 m)
    assert np.max(np.abs(h - want)) < tol
    assert np.ptp(want) > 10.0                       # the line does cross relief


def test_sample_bilinear_between_pixel_centres():
    z = np.array([[0.0, 10.0], [20.0, 30.0]])
    gt = (100.0, 1.0, 0.0, 200.0, 0.0, -1.0)        # centres at x 100.5, 101.5; y 199.5, 198.5
    v = sample_bilinear(z, gt, np.array([100.5, 101.5, 101.0, 101.0, 99.0]),
                        np.array([199.5, 198.5, 199.0, 199.5, 199.0]))
    assert v[:4] == pytest.approx([0.0, 30.0, 15.0, 5.0])
    assert math.isnan(v[4])                          # off the raster


def test_hillshade_of_flat_and_of_a_slope_facing_the_light():
    flat = hillshade(np.zeros((5, 5)), 1.0, 1.0, azimuth_deg=315.0, altitude_deg=45.0)
    assert flat == pytest.approx(np.full((5, 5), math.sin(math.radians(45.0))))
    # a 45-degree slope that faces north-west (it rises to the south-east), lit from the
    # north-west at 45 degrees above the horizon: lit head-on; the opposite slope, which
    # faces south-east, is lit at a grazing 90 degrees: black
    y, x = np.mgrid[0:9, 0:9].astype(float)          # rows go south, columns east
    g = 1.0 / math.sqrt(2.0)
    z = g * x + g * y                                # rises to the east and to the south
    lit = hillshade(z, 1.0, 1.0, azimuth_deg=315.0, altitude_deg=45.0)
    assert lit[4, 4] == pytest.approx(1.0)
    dark = hillshade(-z, 1.0, 1.0, azimuth_deg=315.0, altitude_deg=45.0)
    assert dark[4, 4] == pytest.approx(0.0, abs=1e-12)


def test_report_and_run_with_a_dem(tmp_path):
    dem = write_dem(tmp_path / "dem.tif", bowl)
    assert main(["report", demo_survey_path(), "-o", str(tmp_path / "r"), "-q",
                 "--format", "html", "--dem", dem]) == 0
    text = (tmp_path / "r" / "report.html").read_text(encoding="utf-8")
    assert "dem.tif" in text and "WGS 84" in text             # title block and lineage
    assert main(["run", demo_survey_path(), "-o", str(tmp_path / "o"), "-q",
                 "--format", "csv", "--dem", dem]) == 0
    assert sorted(os.listdir(tmp_path / "o")) == ["map.png", "profile_P1.png", "results.csv"]


def _bad(tmp_path, kind):
    p = tmp_path / "bad.tif"
    if kind == "missing":
        return str(tmp_path / "nothing.tif"), "no such DEM file"
    if kind == "unreadable":
        p.write_text("not a raster\n")
        return str(p), "not a raster GDAL can read"
    if kind == "no crs":
        return write_dem(p, plane, crs=None), "has no CRS"
    if kind == "elsewhere":
        return write_dem(p, plane, shift=(0.5, 0.0)), "does not cover the site"
    if kind == "partly":
        return write_dem(p, plane, n=200), "does not cover the site: benchmark"
    if kind == "mars":
        from pyproj import CRS
        return write_dem(p, plane, crs=rasterio.crs.CRS.from_wkt(CRS("IAU_2015:49900").to_wkt())), \
            "cannot transform the survey's CRS EPSG:32635"
    raise ValueError(kind)


@pytest.mark.parametrize("command", ["report", "run"])
@pytest.mark.parametrize("kind", ["missing", "unreadable", "no crs", "elsewhere", "partly",
                                  "mars"])
def test_bad_dem_one_line_exit_2_nothing_written(tmp_path, capsys, kind, command):
    dem, why = _bad(tmp_path, kind)
    out = tmp_path / "out"
    rc = main([command, demo_survey_path(), "-o", str(out), "--dem", dem])
    err = capsys.readouterr().err
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    assert os.path.basename(dem) in lines[0] and why in lines[0], lines[0]
    assert not out.exists() or os.listdir(out) == []           # no partial report


def test_an_output_never_replaces_the_dem(tmp_path):
    """A DEM in the output folder under an output's name is an input: refused, intact."""
    out = tmp_path / "o"
    out.mkdir()
    dem = write_dem(out / "map.png", plane)            # a GeoTIFF, whatever its name
    before = (out / "map.png").read_bytes()
    assert main(["run", demo_survey_path(), "-o", str(out), "-q", "--format", "csv",
                 "--dem", dem, "--overwrite"]) == 2
    assert (out / "map.png").read_bytes() == before
    assert sorted(os.listdir(out)) == ["map.png"]
