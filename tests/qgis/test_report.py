"""The report algorithm (profileshift:report) in real QGIS: report.html with every
benchmark of the demo and no outside reference, report.pdf laid out by Qt (pages that
show something), the DEM read by GDAL's bindings, a bad DEM stopping with one line and
nothing written."""

import re
import shutil
import subprocess

import numpy as np
import pytest
from osgeo import gdal, osr
from qgis.core import QgsProcessingException

from demo_layers import demo_dir


def _dem(path, crs="EPSG:4326"):
    """A geographic DEM (a tilted plane) over the demo site."""
    n, res, lon0, lat0 = 400, 3e-5, 24.966, 48.928
    ds = gdal.GetDriverByName("GTiff").Create(str(path), n, n, 1, gdal.GDT_Float64)
    ds.SetGeoTransform((lon0 - n * res / 2, res, 0.0, lat0 + n * res / 2, 0.0, -res))
    if crs:
        sr = osr.SpatialReference()
        sr.SetFromUserInput(crs)
        ds.SetProjection(sr.ExportToWkt())
    x, y = np.meshgrid(np.arange(n), np.arange(n))
    ds.GetRasterBand(1).WriteArray(600.0 + 0.05 * x - 0.08 * y)
    ds = None
    return str(path)


def test_report_html_and_qt_pdf(run_algorithm, tmp_path):
    html, pdf = tmp_path / "report.html", tmp_path / "report.pdf"
    out = run_algorithm("report", {"SURVEY": str(demo_dir() / "survey.toml"), "METHOD": 0,
                                   "DEM": _dem(tmp_path / "dem.tif"),
                                   "OUTPUT_HTML": str(html), "OUTPUT_PDF": str(pdf)})
    assert out["OUTPUT_HTML"] == str(html)
    text = html.read_text(encoding="utf-8")
    for i in range(1, 13):
        assert re.search(rf"<td>R{i}</td><td>(station|target|control|benchmark)</td>", text)
    assert "dem.tif" in text and "(QGIS plugin)" in text
    assert not re.search(r"""(src|href)\s*=\s*["'](?!data:|#)""", text)
    if shutil.which("pdftoppm") is None:
        pytest.skip("poppler-utils is not installed")
    subprocess.run(["pdftoppm", "-r", "30", "-png", str(pdf), str(tmp_path / "p")], check=True)
    pages = sorted(tmp_path.glob("p-*.png"))
    assert len(pages) >= 2
    from qgis.PyQt.QtGui import QImage
    for p in pages:
        img = QImage(str(p))
        ink = sum(1 for y in range(0, img.height(), 3) for x in range(0, img.width(), 3)
                  if img.pixelColor(x, y).lightness() < 230)
        assert ink > 50, p
    words = subprocess.run(["pdftotext", str(pdf), "-"], capture_output=True, text=True).stdout
    assert all(f"R{i}" in words for i in range(1, 13))


def test_report_with_a_dem_without_crs_writes_nothing(run_algorithm, tmp_path):
    html = tmp_path / "report.html"
    with pytest.raises(QgsProcessingException) as e:
        run_algorithm("report", {"SURVEY": str(demo_dir() / "survey.toml"),
                                 "DEM": _dem(tmp_path / "nocrs.tif", crs=None),
                                 "OUTPUT_HTML": str(html), "OUTPUT_PDF": ""})
    msg = str(e.value)
    assert "\n" not in msg and "nocrs.tif" in msg and "has no CRS" in msg
    assert not html.exists()


@pytest.mark.parametrize("folder", ["demo", "demo_epochs"])
def test_report_of_a_survey_in_a_geographic_crs_names_its_crs_key(run_algorithm, tmp_path,
                                                                   folder):
    survey = tmp_path / "s"
    shutil.copytree(demo_dir().parent / folder, survey)
    toml = survey / "survey.toml"
    toml.write_text(toml.read_text().replace('crs = "EPSG:32635"', 'crs = "EPSG:4326"'))
    html = tmp_path / "report.html"
    with pytest.raises(QgsProcessingException) as e:
        run_algorithm("report", {"SURVEY": str(toml), "OUTPUT_HTML": str(html),
                                 "OUTPUT_PDF": ""})
    assert re.match(r"survey\.toml, line \d+, key crs: CRS 'EPSG:4326' \(WGS 84\) is not "
                    r"projected", str(e.value)), str(e.value)
    assert not html.exists()


def test_gdal_reader_gives_the_dem_along_the_common_line(tmp_path):
    """The terrain read by GDAL's bindings (the reader inside QGIS) of a plane in
    EPSG:4326: the section equals the plane at the common line's points, turned to
    lon/lat by QGIS's own transformation."""
    from qgis.core import (QgsCoordinateReferenceSystem, QgsCoordinateTransform,
                           QgsPointXY, QgsProject)
    from demo_layers import core
    dem_mod, survey_mod, dispatch = core("outputs.dem"), core("input.survey"), \
        core("method.dispatch")
    res = dispatch.reduce_survey(survey_mod.read_survey(demo_dir() / "survey.toml"))
    path = _dem(tmp_path / "plane.tif")
    terrain = dem_mod.open_dem(path, res, backend="gdal")
    p = res.meta["profiles"][0]
    ch, h = terrain.section(p)
    tr = QgsCoordinateTransform(QgsCoordinateReferenceSystem("EPSG:32635"),
                                QgsCoordinateReferenceSystem("EPSG:4326"), QgsProject.instance())
    n, res_deg, lon0, lat0 = 400, 3e-5, 24.966, 48.928
    x0, y0 = lon0 - n * res_deg / 2, lat0 + n * res_deg / 2
    want = []
    for t in ch / p["length_m"]:
        q = tr.transform(QgsPointXY(p["E"][0] + t * (p["E"][1] - p["E"][0]),
                                    p["N"][0] + t * (p["N"][1] - p["N"][0])))
        col, row = (q.x() - x0) / res_deg - 0.5, (y0 - q.y()) / res_deg - 0.5
        want.append(600.0 + 0.05 * col - 0.08 * row)
    assert np.max(np.abs(h - np.array(want))) < 1e-6
    assert np.ptp(want) > 5.0
