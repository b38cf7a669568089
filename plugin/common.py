"""What the algorithms share: layers to core tables, QGIS's CRS facts, fast
feature sinks from core columns, styles, progress and cancellation.

No numbers are computed here beyond unit conversions of QGIS's answers: the
formulas live in ``..core`` (frames, layers, gridscale, reduction).
"""

import functools
import gc
import os
import sqlite3
import weakref

import numpy as np
from qgis.core import (
    QgsCoordinateReferenceSystem,
    QgsCoordinateTransform,
    QgsFeature,
    QgsFeatureRequest,
    QgsFeatureSink,
    QgsField,
    QgsFields,
    QgsGeometry,
    QgsPoint,
    QgsPointXY,
    QgsProcessingAlgorithm,
    QgsProcessingException,
    QgsProcessingLayerPostProcessorInterface,
    QgsProject,
    QgsUnitTypes,
    QgsVectorLayer,
)
from qgis.PyQt.QtCore import QCoreApplication, QVariant
from qgis.PyQt.QtGui import QIcon

from ..core.input import gridscale
from ..core.input.errors import SurveyError
from ..core.input.tables import RawTable, TextCodes, factorize
from ..core.outputs import gpkg_fill

PLUGIN_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ICON_PATH = os.path.join(PLUGIN_DIR, "resources", "icon.svg")
STYLE_DIR = os.path.join(PLUGIN_DIR, "core", "data", "styles")
CHUNK = 5000


def bulk_work(method):
    """Decorator of a ``processAlgorithm``: Python's cyclic garbage collector
    is paused while a survey's columns and cells are handled (they hold no
    reference cycles; on 10^5 benchmarks the collector's passes over those
    millions of objects cost about a tenth of the run), then restored."""

    @functools.wraps(method)
    def run(*args, **kwargs):
        was_enabled = gc.isenabled()
        gc.disable()
        try:
            return method(*args, **kwargs)
        finally:
            if was_enabled:
                gc.enable()

    return run


class Canceled(Exception):
    """Raised inside a computation when the user cancels."""


def style_path(layer_name):
    """QML of one of the project's layers ('benchmarks', 'vectors', ...), or None."""
    for folder in (STYLE_DIR, os.path.join(PLUGIN_DIR, "resources", "styles")):
        path = os.path.join(folder, layer_name + ".qml")
        if os.path.isfile(path):
            return path
    return None


class StylePostProcessor(QgsProcessingLayerPostProcessorInterface):
    """Applies a QML style to an output layer when QGIS loads it."""

    _alive = []  # QGIS does not own the post-processors: keep them referenced

    def __init__(self, qml):
        super().__init__()
        self.qml = qml

    def postProcessLayer(self, layer, context, feedback):  # noqa: N802 (QGIS's name)
        if isinstance(layer, QgsVectorLayer) and self.qml:
            layer.loadNamedStyle(self.qml)
            layer.triggerRepaint()

    @classmethod
    def create(cls, qml):
        pp = cls(qml)
        cls._alive.append(pp)
        return pp


class ProfileShiftAlgorithm(QgsProcessingAlgorithm):
    """Base class: icon, group, translation, sinks with cleanup on cancel."""

    GROUP = "Displacements"
    GROUP_ID = "displacements"

    def tr(self, text):
        return QCoreApplication.translate("ProfileShift", text)

    def createInstance(self):  # noqa: N802 (QGIS's name)
        return type(self)()

    def group(self):
        return self.tr(self.GROUP)

    def groupId(self):  # noqa: N802 (QGIS's name)
        return self.GROUP_ID

    def icon(self):
        return QIcon(ICON_PATH)

    def svgIconPath(self):  # noqa: N802 (QGIS's name)
        return ICON_PATH

    def helpUrl(self):  # noqa: N802 (QGIS's name)
        return "https://github.com/profileshift/profileshift"

    # ---- sinks ---------------------------------------------------------
    def open_sinks(self, parameters, context, specs):
        """Create the sinks named in ``specs`` [(key, fields, wkb_type, crs, style)].

        Returns a :class:`Sinks` (only the outputs the user asked for).
        """
        sinks = Sinks(context)
        for key, fields, wkb, crs, style in specs:
            new = [p for p in _destination_files(parameters.get(key), context)
                   if not os.path.exists(p)]
            sink, dest = self.parameterAsSink(parameters, key, context, fields, wkb, crs)
            if sink is None:
                continue
            sinks.add(key, sink, dest, new)
            qml = style_path(style) if style else None
            if qml and context.willLoadLayerOnCompletion(dest):
                context.layerToLoadOnCompletionDetails(dest).setPostProcessor(
                    StylePostProcessor.create(qml))
        return sinks


def _destination_files(value, context):
    """File paths an output value names (to remove them again on cancel)."""
    try:
        from qgis.core import QgsProcessingOutputLayerDefinition
        if isinstance(value, QgsProcessingOutputLayerDefinition):
            value = value.sink.valueAsString(context.expressionContext())[0]
    except Exception:  # noqa: BLE001 - no path known: nothing to clean
        return []
    if not isinstance(value, str) or not value or value.startswith(("memory:", "TEMPORARY")):
        return []
    path = value.split("|")[0]
    if path.lower().startswith("ogr:"):
        return []
    return [path]


class Sinks:
    """The open sinks of one run; ``discard`` removes everything written."""

    def __init__(self, context):
        self.context = context
        self.sinks = {}
        self.dest = {}
        self.new_files = []

    def add(self, key, sink, dest, new_files):
        self.sinks[key] = sink
        self.dest[key] = dest
        self.new_files.extend(new_files)

    def __contains__(self, key):
        return key in self.sinks

    def get(self, key):
        return self.sinks.get(key)

    def release(self, key):
        """Close one sink (its file is complete on disk afterwards)."""
        sink = self.sinks.pop(key)
        try:
            sink.flushBuffer()
        except Exception:  # noqa: BLE001
            pass
        alive = weakref.ref(sink)
        del sink
        if alive() is not None:   # held by a cycle: collect it, so GDAL closes the file
            gc.collect()

    def close(self):
        for key in list(self.sinks):
            sink = self.sinks.pop(key)
            try:
                sink.flushBuffer()
            except Exception:  # noqa: BLE001
                pass
            del sink

    def discard(self):
        """Close every sink and remove what it wrote (new files, temporary layers)."""
        self.sinks.clear()
        store = self.context.temporaryLayerStore()
        for dest in self.dest.values():
            if store.mapLayer(dest) is not None:
                store.removeMapLayer(dest)
        gc.collect()
        for path in set(self.new_files):
            for p in (path, path + "-wal", path + "-shm", path + "-journal"):
                if os.path.exists(p):
                    try:
                        os.remove(p)
                    except OSError:
                        pass
        self.dest.clear()

    def results(self):
        return dict(self.dest)

    def finish(self, write):
        """Run ``write()``; on :class:`Canceled` discard everything written and
        re-raise, else close the sinks and return the outputs dict."""
        try:
            write()
        except Canceled:
            self.discard()
            raise
        out = self.results()
        self.close()
        return out


def progress_callback(feedback, lo, hi):
    """callable(fraction) for the core: sets progress in [lo, hi] and raises
    :class:`Canceled` once the user cancels."""

    def tick(fraction):
        if feedback is not None:
            if feedback.isCanceled():
                raise Canceled()
            feedback.setProgress(lo + (hi - lo) * float(fraction))

    return tick


def survey_exception(error):
    """The CLI's one-line message as a QgsProcessingException."""
    return QgsProcessingException(str(error))


# ---- input ----------------------------------------------------------------

def source_name(source, fallback):
    try:
        name = source.sourceName()
    except Exception:  # noqa: BLE001
        name = ""
    return name or fallback


def _clean_column(col):
    kinds = set(map(type, col))
    if kinds <= {str, float, int, bool, type(None)}:
        return col
    out = []
    for v in col:
        if isinstance(v, QVariant):
            out.append(None if v.isNull() else v.value())
        elif v is None or isinstance(v, (str, float, int)):
            out.append(v)
        elif hasattr(v, "toString"):
            out.append(v.toString(*(() if not hasattr(v, "toPyDate") else ("yyyy-MM-dd",))))
        else:
            out.append(str(v))
    return out


def table_from_source(source, name, feedback=None, with_xy=False, transform=None, layer=None):
    """A core RawTable from a feature source; row numbers are the feature ids
    (for a CSV opened with the delimited-text provider: its line numbers, as
    in the CLI's messages).  With ``with_xy`` also returns the point
    coordinates (transformed with ``transform``) as two arrays.

    ``layer``: the source's QgsVectorLayer when :func:`bulk_layer` found it
    readable column-wise (an OGR file read as is): its attributes are then
    read in bulk with GDAL's Arrow stream, giving the same cells and feature
    ids as the features would."""
    fields = source.fields()
    header = [f.name() for f in fields]
    if layer is not None and not with_xy:
        columns = _ogr_columns(layer, fields, feedback)
        if columns is not None:
            cols, fids = columns
            pairs = [(h, c) for h, c in zip(header, cols) if h.lower() != "fid"]
            if not pairs:
                return RawTable.from_rows(name, [], [], fids)
            return RawTable.from_columns(name, pairs, fids)
    request = QgsFeatureRequest()
    if not with_xy:
        request.setFlags(QgsFeatureRequest.NoGeometry)
    rows, fids, xs, ys = [], [], [], []
    for i, feat in enumerate(source.getFeatures(request)):
        if i % CHUNK == 0 and feedback is not None and feedback.isCanceled():
            raise Canceled()
        rows.append(feat.attributes())
        fids.append(feat.id())
        if with_xy:
            g = feat.geometry()
            if g is None or g.isEmpty():
                xs.append(np.nan)
                ys.append(np.nan)
            else:
                if transform is not None:
                    g = QgsGeometry(g)
                    g.transform(transform)
                p = g.constGet()
                p = p if hasattr(p, "x") else g.centroid().constGet()
                xs.append(p.x())
                ys.append(p.y())
    # a GeoPackage's primary key "fid" is the row number, not a survey column
    keep = [j for j, h in enumerate(header) if h.lower() != "fid"]
    fids = np.asarray(fids, dtype=np.int64)
    if keep:
        cols = [_clean_column(list(c)) for c in zip(*rows)] if rows else [[] for _ in header]
        table = RawTable.from_columns(name, [(header[j], cols[j]) for j in keep], fids)
    else:
        table = RawTable.from_rows(name, [], [], fids)
    if with_xy:
        return table, np.asarray(xs, float), np.asarray(ys, float)
    return table


def bulk_layer(alg, parameters, key, context):
    """The QgsVectorLayer behind a source parameter when its attributes can be
    read column-wise from the file with GDAL (provider 'ogr', no subset, no
    edits, no selection or feature limit), else None."""
    try:
        from qgis.core import QgsProcessingFeatureSourceDefinition, QgsProviderRegistry
        value = parameters.get(key)
        if isinstance(value, QgsProcessingFeatureSourceDefinition):
            if value.selectedFeaturesOnly or value.featureLimit not in (-1, None) \
                    or getattr(value, "filterExpression", ""):
                return None
        layer = alg.parameterAsVectorLayer(parameters, key, context)
        if not isinstance(layer, QgsVectorLayer) or not layer.isValid() \
                or layer.providerType() != "ogr" or layer.isEditable() or layer.subsetString():
            return None
        if layer.dataProvider().encoding().lower().replace("-", "") != "utf8":
            return None
        parts = QgsProviderRegistry.instance().decodeUri("ogr", layer.source())
        for k, v in parts.items():
            if k not in ("path", "layerName", "layerId", "openOptions") and _given(v):
                return None
        if not os.path.isfile(parts.get("path") or ""):
            return None
        from osgeo import ogr  # noqa: F401 (GDAL's Python bindings, as QGIS ships them)
        if not hasattr(ogr.Layer, "GetArrowStreamAsNumPy"):
            return None
        return layer
    except Exception:  # noqa: BLE001 - no bulk path: the features are read
        return None


def _given(v):
    if v is None or (isinstance(v, QVariant) and v.isNull()):
        return False
    return bool(v) if isinstance(v, (str, list, dict, tuple)) else True


def _ogr_columns(layer, fields, feedback):
    """The layer's attributes as columns read with GDAL's Arrow stream:
    ([cells per field of ``fields``], fids): text columns as TextCodes, numbers
    as masked arrays, holding what QGIS gives (str, int, float, None); None
    when a field is of a type this path does not read exactly like QGIS
    (dates, booleans, JSON, binary, float32, ...)."""
    try:
        from osgeo import gdal, ogr
        from qgis.core import QgsProviderRegistry
        parts = QgsProviderRegistry.instance().decodeUri("ogr", layer.source())
        opts = parts.get("openOptions")
        opts = [str(o) for o in opts] if isinstance(opts, (list, tuple)) else []
        ds = gdal.OpenEx(parts["path"], gdal.OF_VECTOR | gdal.OF_READONLY, open_options=opts)
        if ds is None:
            return None
        lname, lid = parts.get("layerName"), parts.get("layerId")
        if _given(lname):
            lyr = ds.GetLayerByName(str(lname))
        elif _given(lid):
            lyr = ds.GetLayer(int(lid))
        elif ds.GetLayerCount() == 1:
            lyr = ds.GetLayer(0)
        else:
            return None
        if lyr is None:
            return None
        defn = lyr.GetLayerDefn()
        fid_name = lyr.GetFIDColumn() or "OGC_FID"
        ogr_names = [defn.GetFieldDefn(j).GetName() for j in range(defn.GetFieldCount())]
        if fid_name in ogr_names:
            return None
        exact = {ogr.OFTString: QVariant.String, ogr.OFTInteger: QVariant.Int,
                 ogr.OFTInteger64: QVariant.LongLong, ogr.OFTReal: QVariant.Double}
        wanted = []   # (kind, arrow column) per QGIS field; kind None: the fid column
        for f in fields:
            fname = f.name()
            if fname == fid_name and fname.lower() == "fid" and fname not in ogr_names:
                wanted.append((None, fid_name))
                continue
            j = defn.GetFieldIndex(fname)
            if j < 0 or ogr_names[j] != fname:
                return None
            fd = defn.GetFieldDefn(j)
            if fd.GetType() not in exact or fd.GetSubType() != ogr.OFSTNone \
                    or exact[fd.GetType()] != f.type():
                return None
            wanted.append((fd.GetType(), fname))
        used = {c for _, c in wanted}
        lyr.SetIgnoredFields([n for n in ogr_names if n not in used] + ["OGR_GEOMETRY", "OGR_STYLE"])
        pieces, fids = [[] for _ in wanted], []
        lyr.ResetReading()
        stream = lyr.GetArrowStreamAsNumPy(options=["INCLUDE_FID=YES", "USE_MASKED_ARRAYS=YES",
                                                    "MAX_FEATURES_IN_BATCH=65536"])
        for batch in stream:
            if feedback is not None and feedback.isCanceled():
                raise Canceled()
            fids.append(np.asarray(batch[fid_name], dtype=np.int64))
            for k, (kind, col) in enumerate(wanted):
                pieces[k].append(_cells(batch[col], kind == ogr.OFTString))
        # release in order: the stream, then the layer, then the dataset
        batch = stream = None
        lyr = None
        ds = None
        fids = np.concatenate(fids) if fids else np.zeros(0, np.int64)
        count = layer.featureCount()
        if count >= 0 and count != len(fids):
            return None
        cols = [ps[0] if len(ps) == 1 else np.ma.concatenate(ps)
                if isinstance(ps[0], np.ndarray) else TextCodes.concatenate(ps) for ps in pieces]
        return cols, fids
    except Canceled:
        raise
    except Exception:  # noqa: BLE001 - GDAL could not: the features are read
        return None


def _cells(a, text):
    """Cells of one Arrow column: text as :class:`TextCodes` (each distinct
    text decoded once as UTF-8; masked -> None), numbers as a masked array."""
    mask = np.ma.getmaskarray(a)
    data = np.ma.getdata(a)
    if not text:
        # numbers stay an array (masked: empty cells), see RawTable.from_columns
        return np.ma.array(data, mask=mask, copy=False)
    if data.dtype.kind == "S":
        if 0 < data.dtype.itemsize <= 8:
            # short texts: distinct 8-byte integers (NUL padded) sort faster than
            # strings; read big-endian, their order is the texts' order (the labels,
            # and the str objects made from them, stay in the order of sorted texts,
            # which is near the rows' order for ids: later passes touch memory in order)
            keys = data.astype("S8").view(">u8").astype(np.uint64)
            keys, codes = np.unique(keys, return_inverse=True)
            uniq = keys.astype(">u8").view("S8")
        else:
            uniq, codes = np.unique(data, return_inverse=True)
        if uniq.size == 0 or uniq.view(np.uint8).max() < 128:
            labels = uniq.astype(str).tolist()   # ASCII: one C cast
        else:
            labels = [v.decode("utf-8", "replace") for v in uniq.tolist()]
    else:
        labels, codes = factorize([v if isinstance(v, str) else bytes(v).decode(
            "utf-8", "replace") for v in data.tolist()])
    codes = np.asarray(codes, dtype=np.int64).ravel()
    if mask.any():
        codes = np.where(mask, len(labels), codes)
        labels.append(None)
    return TextCodes(codes, labels)


# ---- CRS ------------------------------------------------------------------

def crs_label(crs):
    return crs.authid() or crs.toWkt()


def check_projected_metres(crs, what="benchmark coordinates"):
    """QgsProcessingException unless ``crs`` is projected with metre units
    (the CLI's rule; its message)."""
    label = crs_label(crs) if crs.isValid() else ""
    if not crs.isValid():
        raise QgsProcessingException(f"unknown CRS {label!r}: expected a projected CRS in "
                                     "metres such as EPSG:32635")
    if crs.isGeographic():
        raise QgsProcessingException(f"CRS {label!r} ({crs.description()}) is not projected: "
                                     f"{what} must be in a projected CRS in metres (e.g. the "
                                     "UTM zone of the site)")
    if crs.mapUnits() != QgsUnitTypes.DistanceMeters:
        raise QgsProcessingException(
            f"CRS {label!r} ({crs.description()}) has axis units "
            f"{QgsUnitTypes.toString(crs.mapUnits())}: expected metres")


def transform_to(source_crs, dest_crs, context):
    """QgsCoordinateTransform, or None when the CRSs are the same."""
    if not source_crs.isValid() or not dest_crs.isValid() or source_crs == dest_crs:
        return None
    return QgsCoordinateTransform(source_crs, dest_crs, context.transformContext())


def qgis_factors(crs, E, N, H=None, context=None):
    """QGIS's projection factors at grid points: dict of arrays like
    ``core.crs.site_factors`` (combined, scale, height_factor, convergence_deg,
    lon, lat), combined with ``core.gridscale.combined_factor``."""
    geo_id = crs.geographicCrsAuthId() or "EPSG:4326"
    geographic = QgsCoordinateReferenceSystem(geo_id)
    tc = context.transformContext() if context is not None else QgsProject.instance().transformContext()
    tr = QgsCoordinateTransform(crs, geographic, tc)
    E, N = np.atleast_1d(np.asarray(E, float)), np.atleast_1d(np.asarray(N, float))
    lon, lat, mer, par, conv = (np.empty(len(E)) for _ in range(5))
    for i in range(len(E)):
        p = tr.transform(QgsPointXY(float(E[i]), float(N[i])))
        f = crs.factors(QgsPoint(p.x(), p.y()))
        if not f.isValid():
            raise QgsProcessingException(
                f"CRS {crs_label(crs)!r}: QGIS cannot compute its scale factors at E {E[i]:.3f}, "
                f"N {N[i]:.3f} (coordinates outside the projection?)")
        lon[i], lat[i] = p.x(), p.y()
        mer[i], par[i], conv[i] = f.meridionalScale(), f.parallelScale(), f.meridianConvergence()
    combined, scale, hf = gridscale.combined_factor(mer, par, H)
    return dict(combined=combined, scale=scale, height_factor=hf, convergence_deg=conv,
                lon=lon, lat=lat)


def survey_grid_scale(survey, crs, context):
    """Combined grid factor per alignment (as the CLI) and the CRS lineage
    function to apply to the results: (k, add_lineage(results))."""
    if survey.options.get("grid_scale") is not None:
        k = float(survey.options["grid_scale"])
    else:
        E, N, H = gridscale.alignment_sites(survey)
        k = qgis_factors(crs, E, N, H, context)["combined"]
        if not survey.alignments:
            k = float(k[0])

    def add_lineage(results):
        bm = survey.benchmarks
        c = gridscale.site_centre(bm.E, bm.N, bm.H)
        f = qgis_factors(crs, c[0], c[1], c[2], context)
        site = dict(crs=survey.crs, crs_name=crs.description(), lon=float(f["lon"][0]),
                    lat=float(f["lat"][0]), scale=float(f["scale"][0]),
                    height_factor=float(f["height_factor"][0]),
                    combined=float(f["combined"][0]), convergence_deg=float(f["convergence_deg"][0]))
        al = results.meta.get("alignments", [])
        conv = []
        if al:
            mE = [sum(a["E"]) / 2 for a in al]
            mN = [sum(a["N"]) / 2 for a in al]
            conv = qgis_factors(crs, mE, mN, None, context)["convergence_deg"]
        gridscale.add_crs_lineage(results.meta, site, conv)
        return results

    return k, add_lineage


# ---- output ---------------------------------------------------------------

def fields_for(columns, names=None):
    """QgsFields for core columns (float -> Double, int -> LongLong, else String)."""
    fields = QgsFields()
    for name in names or list(columns):
        a = np.asarray(columns[name])
        if a.dtype.kind == "f":
            fields.append(QgsField(name, QVariant.Double))
        elif a.dtype.kind in "iu":
            fields.append(QgsField(name, QVariant.LongLong))
        elif a.dtype.kind == "b":
            fields.append(QgsField(name, QVariant.Bool))
        else:
            fields.append(QgsField(name, QVariant.String))
    return fields


def column_values(a):
    """A Python list for feature attributes (NaN -> None)."""
    return gpkg_fill.sql_values(a)


def attribute_rows(columns, names):
    cols = [column_values(columns[n]) for n in names]
    return [list(r) for r in zip(*cols)] if cols else []


def _wkb_buffer(coords, kind):
    """WKB of n points ([n, 2]), lines or single-ring polygons ([n, m, 2]),
    packed with numpy in one go: (bytes, size of one geometry)."""
    arr = gpkg_fill.wkb_records(coords, kind)
    return arr.tobytes(), arr.dtype.itemsize


class WkbGeometries:
    """Geometries of core coordinate arrays, made on demand from one WKB
    buffer: ``geoms[i]`` is a QgsGeometry (empty where a coordinate is NaN).

    kind: 'point' (coords [n, 2]), 'line' ([n, m, 2]) or 'polygon' ([n, m, 2],
    closed rings)."""

    def __init__(self, coords, kind):
        coords = np.asarray(coords, float)
        self.n = coords.shape[0]
        self.ok = (np.isfinite(coords).all(axis=tuple(range(1, coords.ndim)))
                   if coords.ndim > 1 else np.zeros(self.n, dtype=bool)).tolist()
        if self.n and coords.ndim > 1:
            self.buf, self.size = _wkb_buffer(np.nan_to_num(coords), kind)
        else:
            self.buf, self.size = b"", 0

    def __len__(self):
        return self.n

    def __getitem__(self, i):
        g = QgsGeometry()
        if self.ok[i]:
            g.fromWkb(self.buf[i * self.size:(i + 1) * self.size])
        return g


def geometries(coords, kind):
    """QgsGeometry list from core coordinate arrays.

    kind: 'point' (coords [n, 2]), 'line' ([n, m, 2]) or 'polygon' ([n, m, 2],
    closed rings).  Rows with any NaN get an empty geometry.
    """
    g = WkbGeometries(coords, kind)
    return [g[i] for i in range(len(g))]


def write_features(sink, fields, rows, geoms, feedback, lo, hi):
    """Add features in chunks, with progress in [lo, hi]; raises Canceled.

    ``rows``: attribute lists (or a callable(start, stop) giving those of a
    chunk); ``geoms``: QgsGeometry sequence (e.g. :class:`WkbGeometries`) or None."""
    if sink is None:
        return
    n = len(geoms) if callable(rows) else len(rows)
    for start in range(0, n, CHUNK):
        if feedback is not None and feedback.isCanceled():
            raise Canceled()
        stop = min(n, start + CHUNK)
        chunk = rows(start, stop) if callable(rows) else rows[start:stop]
        feats = []
        append = feats.append
        for i, attrs in enumerate(chunk, start):
            f = QgsFeature(fields)
            f.setAttributes(attrs)
            if geoms is not None:
                f.setGeometry(geoms[i])
            append(f)
        ok = sink.addFeatures(feats, QgsFeatureSink.FastInsert)
        if not (ok[0] if isinstance(ok, tuple) else ok):   # providers answer (ok, features)
            raise QgsProcessingException("could not write features: " + str(
                sink.lastError() if hasattr(sink, "lastError") else ""))
        if feedback is not None and n:
            feedback.setProgress(lo + (hi - lo) * stop / n)


def gpkg_destination(dest):
    """(path, layer name or None) when a sink's destination is a GeoPackage
    file on disk, else None."""
    if not isinstance(dest, str):
        return None
    parts = dest.split("|")
    path = parts[0]
    if not path.lower().endswith(".gpkg") or not os.path.isfile(path):
        return None
    layer = None
    for p in parts[1:]:
        k, _, v = p.partition("=")
        if k.strip().lower() != "layername":
            return None   # a subset string or another option: QGIS writes it
        layer = v
    return path, layer


def write_layer(sinks, key, fields, columns, names, coords, kind, feedback, lo, hi):
    """Write one output layer: core columns ``names`` and coordinates
    ``coords`` ('point' [n, 2], 'line'/'polygon' [n, m, 2]).

    A GeoPackage file destination is filled in bulk by
    :func:`..core.gpkg_fill.fill_feature_table` once QGIS has created it (same
    table, CRS, fields and spatial index as its own sink writes); any other
    destination (memory layer, shapefile, ...) gets features through the sink.
    Progress in [lo, hi]; raises :class:`Canceled`.
    """
    if key not in sinks:
        return
    target = gpkg_destination(sinks.dest[key])
    if target is None:
        write_features(sinks.get(key), fields, column_rows(columns, names),
                       WkbGeometries(coords, kind), feedback, lo, hi)
        return
    sinks.release(key)
    try:
        table = gpkg_fill.feature_table(*target)
        gpkg_fill.fill_feature_table(target[0], table, columns, names, coords, kind,
                                     progress_callback(feedback, lo, hi))
    except sqlite3.Error as e:   # e.g. a full disk: the transaction is rolled back
        raise QgsProcessingException("could not write %s: %s" % (target[0], e)) from None
    except gpkg_fill.GpkgFillError as e:
        if feedback is not None:
            feedback.pushDebugInfo("bulk GeoPackage insert not possible (%s): writing "
                                   "feature by feature" % e)
        write_through_provider(sinks.dest[key], fields, columns, names, coords, kind,
                               feedback, lo, hi)


def write_through_provider(dest, fields, columns, names, coords, kind, feedback, lo, hi):
    """Add the features to the existing layer ``dest`` through its data
    provider (the fallback of :func:`write_layer`)."""
    layer = QgsVectorLayer(dest, "output", "ogr")
    if not layer.isValid():
        raise QgsProcessingException("could not open the output %s" % dest)
    lf = layer.fields()
    where = [lf.indexOf(f.name()) for f in fields]
    if min(where, default=0) < 0:
        raise QgsProcessingException("the output %s lacks the field %s" % (
            dest, fields[where.index(-1)].name()))
    rows = column_rows(columns, names)
    width = lf.count()

    def mapped(start, stop):
        out = []
        for r in rows(start, stop):
            a = [None] * width
            for j, v in zip(where, r):
                a[j] = v
            out.append(a)
        return out

    write_features(layer.dataProvider(), lf, mapped, WkbGeometries(coords, kind), feedback,
                   lo, hi)


def column_rows(columns, names):
    """callable(start, stop) -> attribute lists of those rows (for write_features)."""
    cols = [np.asarray(columns[k]) for k in names]

    def rows(start, stop):
        part = [column_values(c[start:stop]) for c in cols]
        return [list(r) for r in zip(*part)] if part else [[] for _ in range(stop - start)]

    return rows


def check_fields(source, names, layer_label):
    """SurveyError-style message for a missing field of an input layer."""
    present = [f.name() for f in source.fields()]
    for n in names:
        if n and n not in present:
            raise QgsProcessingException(str(SurveyError(
                f"missing column '{n}' (columns present: {', '.join(present) or 'none'})",
                layer_label, 1, n)))


def field_floats(source, names, feedback=None, transform=None, name="layer"):
    """Numeric columns of ``source`` via the core's RawTable (same checks and
    messages as the CSV reader), plus point coordinates: (table, E, N)."""
    return table_from_source(source, name, feedback, with_xy=True, transform=transform)
