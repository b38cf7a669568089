"""epochs.gpkg (``profileshift epochs``) opened in real QGIS: the layers' styles from
``layer_styles`` set the temporal properties, and the temporal controller's frames
show every benchmark once, at its latest epoch.

The GeoPackage is written by the project's venv (this python has QGIS and numpy but
not geopandas/pyogrio): the test is skipped when ``.venv`` is absent.

QGIS 3.22's ``QgsVectorLayer`` constructor applies the default style and then resets
the temporal properties from the provider's temporal capabilities (none for OGR), so
a layer just constructed shows the stored symbology but is not yet temporal;
``loadDefaultStyle()`` (Properties > Style > Restore Default, or the plugin when it loads
results) applies the stored temporal settings.  The test accepts either.
"""

import subprocess
from pathlib import Path

import pytest
from qgis.core import (QgsDateTimeRange, QgsFeatureRequest, QgsInterval, QgsProject,
                       QgsTemporalNavigationObject, QgsTemporalUtils, QgsUnitTypes,
                       QgsVectorLayer, QgsVectorLayerTemporalContext,
                       QgsVectorLayerTemporalProperties)
from qgis.PyQt.QtCore import QDate, QDateTime, QTime, QVariant

ROOT = Path(__file__).resolve().parents[2]
VENV_PYTHON = ROOT / ".venv" / "bin" / "python"
DATES = [(1977, 10, 5), (1978, 3, 21), (1978, 10, 12), (1979, 4, 18)]
N_BENCHMARKS = 12


@pytest.fixture(scope="module")
def epochs_gpkg(tmp_path_factory):
    if not VENV_PYTHON.exists():
        pytest.skip("no .venv (bash run.sh test creates it)")
    out = tmp_path_factory.mktemp("epochs") / "out"
    r = subprocess.run([str(VENV_PYTHON), "-m", "profileshift", "epochs", "--demo", "-o",
                        str(out), "-q", "--no-pictures"], capture_output=True, text=True,
                       cwd=str(ROOT), timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    path = out / "epochs.gpkg"
    assert path.exists()
    return path


def _open(path, name):
    layer = QgsVectorLayer(f"{path}|layername={name}", name, "ogr")
    assert layer.isValid(), name
    return layer


def _temporal(layer):
    tp = layer.temporalProperties()
    if not tp.isActive():                      # QGIS 3.22: see the module docstring
        msg, ok = layer.loadDefaultStyle()
        assert ok, msg
    return layer.temporalProperties()


def _dt(y, m, d):
    return QDateTime(QDate(y, m, d), QTime(0, 0))


@pytest.mark.parametrize("name,renderer", [("series", "singleSymbol"),
                                           ("series_vectors", "graduatedSymbol")])
def test_temporal_properties_from_the_stored_style(qgis_app, epochs_gpkg, name, renderer):
    layer = _open(epochs_gpkg, name)
    assert layer.renderer().type() == renderer          # the stored style was applied
    f = layer.fields()
    for fld in ("date", "next_date"):
        assert f.field(fld).type() in (QVariant.DateTime, QVariant.Date), fld
    tp = _temporal(layer)
    assert tp.isActive()
    assert tp.mode() == QgsVectorLayerTemporalProperties.ModeFeatureDateTimeStartAndEndFromFields
    assert tp.startField() == "date" and tp.endField() == "next_date"
    assert not tp.accumulateFeatures()
    assert layer.renderer().type() == renderer
    n = N_BENCHMARKS * len(DATES) if name == "series" else N_BENCHMARKS * (len(DATES) - 1)
    assert layer.featureCount() == n


def test_temporal_range_and_frames(qgis_app, epochs_gpkg):
    project = QgsProject()
    layers = {n: _open(epochs_gpkg, n) for n in ("series", "series_vectors", "velocities")}
    for n in ("series", "series_vectors"):
        _temporal(layers[n])
    project.addMapLayers(list(layers.values()), False)
    rng = QgsTemporalUtils.calculateTemporalRangeForProject(project)
    assert rng.begin() == _dt(*DATES[0]) and rng.end() == _dt(*DATES[-1])

    nav = QgsTemporalNavigationObject()
    nav.setTemporalExtents(rng)
    nav.setFrameDuration(QgsInterval(1, QgsUnitTypes.TemporalDays))
    nav.setNavigationMode(QgsTemporalNavigationObject.Animated)
    assert nav.totalFrameCount() > 500                  # 1.5 years of days
    series = layers["series"]
    ctx = QgsVectorLayerTemporalContext()
    ctx.setLayer(series)
    tp = series.temporalProperties()
    for k, d in enumerate(DATES):
        frame = _dt(*DATES[0]).daysTo(_dt(*d))
        fr = nav.dateTimeRangeForFrameNumber(frame)
        assert fr.begin() == _dt(*d)
        assert tp.isVisibleInTemporalRange(fr)
        req = QgsFeatureRequest().setFilterExpression(tp.createFilterString(ctx, fr))
        feats = list(series.getFeatures(req))
        # every benchmark once, at this epoch
        assert len(feats) == N_BENCHMARKS
        assert {f["epoch"] for f in feats} == {f"S{k + 1}"}
        assert len({f["id"] for f in feats}) == N_BENCHMARKS
    # the frame just before the second epoch still shows the reference epoch
    fr = nav.dateTimeRangeForFrameNumber(_dt(*DATES[0]).daysTo(_dt(*DATES[1])) - 1)
    req = QgsFeatureRequest().setFilterExpression(tp.createFilterString(ctx, fr))
    assert {f["epoch"] for f in series.getFeatures(req)} == {"S1"}
    # after the last epoch the latest state stays on
    late = QgsDateTimeRange(_dt(1985, 1, 1), _dt(1985, 1, 2))
    req = QgsFeatureRequest().setFilterExpression(tp.createFilterString(ctx, late))
    assert {f["epoch"] for f in series.getFeatures(req)} == {"S4"}


def test_velocities_layer_loads_with_its_style(qgis_app, epochs_gpkg):
    layer = _open(epochs_gpkg, "velocities")
    assert layer.featureCount() == N_BENCHMARKS
    assert layer.renderer().type() == "categorizedSymbol"
    assert layer.renderer().classAttribute() == "status"
    assert {c.value() for c in layer.renderer().categories()} == {
        "moving", "not significant", "no data"}
    assert layer.labelsEnabled()
    layer.loadDefaultStyle()
    assert not layer.temporalProperties().isActive()     # visible at every time
    statuses = {f["status"] for f in layer.getFeatures()}
    assert "moving" in statuses
    for f in layer.getFeatures():
        assert f["v_E_mm_yr"] == f["v_E_mm_yr"] and f["m_v_E_mm_yr"] > 0
