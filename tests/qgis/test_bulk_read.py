"""OGR layers (GeoPackage) are read column-wise with GDAL's Arrow stream: the
same cells, the same row numbers (feature ids), the same numbers and the same
messages as reading their features one by one."""

import csv
import gc
import importlib

import numpy as np
import pytest
from qgis.core import QgsProcessingException, QgsVectorLayer

from demo_layers import demo_dir, layer_columns, shift_parameters
from plugin_harness import PLUGIN_NAME

ogr = pytest.importorskip("osgeo.ogr")
if not hasattr(ogr.Layer, "GetArrowStreamAsNumPy"):
    pytest.skip("GDAL < 3.6: no Arrow stream", allow_module_level=True)

TABLES = ("benchmarks", "parallaxes", "geodetic", "taping")
INTEGERS = {"plate"}
TEXT = {"id", "profile", "alignment", "pass"}


def _common(plugin_package):
    """The plugin's layer reading helpers."""
    return importlib.import_module(PLUGIN_NAME + ".plugin.tools.reading")


def _gpkg(folder, table, edit=None):
    """The demo CSV as a typed GeoPackage table (empty cells NULL); ``edit``:
    {(row index, column): value}."""
    from osgeo import osr
    with open(demo_dir() / (table + ".csv"), newline="") as fh:
        rows = list(csv.reader(fh))
    header, rows = rows[0], [r for r in rows[1:] if any(c.strip() for c in r)]
    path = folder / (table + ".gpkg")
    ds = ogr.GetDriverByName("GPKG").CreateDataSource(str(path))
    points = table == "benchmarks"
    srs = osr.SpatialReference()
    srs.ImportFromEPSG(32635)
    lyr = ds.CreateLayer(table, srs if points else None,
                         ogr.wkbPoint if points else ogr.wkbNone)
    for h in header:
        kind = ogr.OFTInteger if h in INTEGERS else ogr.OFTString if h in TEXT else ogr.OFTReal
        lyr.CreateField(ogr.FieldDefn(h, kind))
    lyr.StartTransaction()
    for i, r in enumerate(rows):
        f = ogr.Feature(lyr.GetLayerDefn())
        for h, v in zip(header, r):
            v = (edit or {}).get((i, h), v)
            if v is None or (v.strip() == "" and h not in TEXT):
                f.SetFieldNull(h)
            elif h in INTEGERS:
                f.SetField(h, int(v))
            elif h in TEXT:
                f.SetField(h, v)
            else:
                f.SetField(h, float(v))
        if points:
            d = dict(zip(header, r))
            f.SetGeometry(ogr.CreateGeometryFromWkt("POINT (%s %s)" % (d["E_m"], d["N_m"])))
        lyr.CreateFeature(f)
    lyr.CommitTransaction()
    ds = None
    layer = QgsVectorLayer(str(path), table, "ogr")
    assert layer.isValid() and layer.providerType() == "ogr"
    return layer


BAD = (("parallaxes", 11, "px_mm"), ("taping", 3, "d_along_mm"), ("benchmarks", 5, "id"))


@pytest.fixture(scope="module")
def gpkg_layers(tmp_path_factory):
    folder = tmp_path_factory.mktemp("gpkg")
    (folder / "bad").mkdir()
    layers = {t: _gpkg(folder, t) for t in TABLES}
    for table, row, column in BAD:
        layers["bad " + table] = _gpkg(folder / "bad", table, {(row, column): None})
    (folder / "odd").mkdir()
    # texts the Arrow path must decode and strip as QGIS's features give them
    layers["odd parallaxes"] = _gpkg(folder / "odd", "parallaxes", {
        (0, "pass"): " F", (1, "alignment"): "Ä1 ", (2, "id"): None, (3, "id"): "",
        (4, "id"): "  ", (5, "alignment"): "名前", (6, "id"): "a-benchmark-id-longer-than-8",
        (7, "id"): "Ä-longer-than-8-bytes"})
    yield layers
    layers.clear()  # no layer may outlive QgsApplication.exitQgis()
    gc.collect()


def test_bulk_cells_are_the_features_cells(plugin_package, gpkg_layers):
    common = _common(plugin_package)
    for name, layer in gpkg_layers.items():
        assert common._ogr_columns(layer, layer.fields(), None) is not None, name
        slow = common.table_from_source(layer, name)
        fast = common.table_from_source(layer, name, layer=layer)
        assert fast.header == slow.header and "fid" not in fast.header
        assert list(fast.row_numbers) == list(slow.row_numbers) == [f.id() for f in
                                                                   layer.getFeatures()]
        for h in slow.header:
            a, b = slow.raw(h), fast.raw(h)
            assert a == b and list(map(type, a)) == list(map(type, b)), (name, h)
            if h in TEXT:
                for required in (True, False):
                    for call in ("strings", "factorized"):
                        out = []
                        for t in (slow, fast):
                            try:
                                r = getattr(t, call)(h, required)
                                out.append(("ok", r[0], np.asarray(r[1]).tolist())
                                           if call == "factorized" else ("ok", r.tolist()))
                            except plugin_package.core.SurveyError as e:
                                out.append(("error", str(e), e.row, e.column))
                        assert out[0] == out[1], (name, h, call, required)


def test_not_read_in_bulk(plugin_package, gpkg_layers, tmp_path):
    common = _common(plugin_package)
    layer = gpkg_layers["geodetic"]
    sub = QgsVectorLayer(layer.source(), "sub", "ogr")
    sub.setSubsetString("\"dE_mm\" > 0")
    params = {"A": sub, "B": layer}

    class Alg:
        def parameterAsVectorLayer(self, parameters, key, context):  # noqa: N802
            return parameters[key]

    assert common.bulk_layer(Alg(), params, "A", None) is None
    assert common.bulk_layer(Alg(), params, "B", None) is layer
    edited = QgsVectorLayer(layer.source(), "edited", "ogr")
    edited.startEditing()
    assert common.bulk_layer(Alg(), {"A": edited}, "A", None) is None
    edited.rollBack()
    del sub, edited, params
    gc.collect()


def _gpkg_parameters(layers, **extra):
    params = shift_parameters(GRID_SCALE=1.0, EXAGGERATION=500.0, **extra)
    params.update(BENCHMARKS=layers["benchmarks"], PARALLAXES=layers["parallaxes"],
                  GEODETIC=layers["geodetic"], TAPING=layers["taping"])
    return params


def test_gpkg_inputs_give_the_csv_numbers(run_algorithm, gpkg_layers):
    ref = run_algorithm("benchmarkshifts", shift_parameters(GRID_SCALE=1.0, EXAGGERATION=500.0))
    out = run_algorithm("benchmarkshifts", _gpkg_parameters(gpkg_layers))
    for key in ("OUTPUT", "VECTORS", "ELLIPSES", "ALIGNMENTS", "PROFILES"):
        a, b = layer_columns(ref[key]), layer_columns(out[key])
        assert list(a) == list(b), key
        for col in a:
            if col in ("survey",):
                continue
            va, vb = a[col], b[col]
            if all(isinstance(v, (float, int)) or v is None for v in va + vb):
                x = np.array([np.nan if v is None else v for v in va], float)
                y = np.array([np.nan if v is None else v for v in vb], float)
                assert np.array_equal(x, y, equal_nan=True), (key, col)
            else:
                assert va == vb, (key, col)
        ga = [f.geometry().asWkt(12) for f in ref[key].getFeatures()]
        gb = [f.geometry().asWkt(12) for f in out[key].getFeatures()]
        assert ga == gb, key


@pytest.mark.parametrize("table,row,column", BAD)
def test_bulk_messages_are_the_features_messages(plugin_package, gpkg_layers, table, row,
                                                 column):
    # at the table level: a failing processing.run on OGR layers makes this
    # QGIS (3.22) crash at exit, with or without the bulk path
    common = _common(plugin_package)
    layer = gpkg_layers["bad " + table]
    errors = []
    for t in (common.table_from_source(layer, table),
              common.table_from_source(layer, table, layer=layer)):
        with pytest.raises(plugin_package.core.SurveyError) as e:
            t.strings(column) if column == "id" else t.floats(column)
        errors.append((str(e.value), e.value.row, e.value.column))
    assert errors[0] == errors[1]
    fid = [f.id() for f in layer.getFeatures()][row]
    assert errors[0][0].startswith("%s, row %d" % (table, fid)), errors[0]


def test_unique_of_few_values_is_numpys(plugin_package):
    """The search in a sample's values, and the sort of runs of one value,
    give numpy's unique and inverse; a value missing from the sample falls
    back to the sort."""
    reading = _common(plugin_package)
    rng = np.random.default_rng(3)
    cases = [rng.integers(0, 5, 100000), np.repeat(rng.integers(0, 2 ** 63, 50), 2000),
             rng.integers(0, 10 ** 6, 100000), np.r_[np.zeros(99999, int), 7], np.arange(10),
             np.repeat(rng.integers(0, 10 ** 6, 30000), 2),                     # runs
             np.repeat(rng.integers(0, 10 ** 6, 9000), rng.integers(1, 4, 9000))]
    for keys in cases:
        keys = np.asarray(keys).astype(np.uint64)
        got, want = reading._unique_inverse(keys), np.unique(keys, return_inverse=True)
        assert np.array_equal(got[0], want[0])
        assert np.array_equal(np.ravel(got[1]), np.ravel(want[1]))
