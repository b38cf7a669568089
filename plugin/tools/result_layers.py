"""The five result layers (benchmarks, vectors, ellipses, alignments,
profiles) as Processing feature sinks: shared by "Benchmark shifts" and "Run a
survey file".  Attributes and coordinates come from ``core.gpkg.layer_tables``
(numpy only), the one place that defines those layers; styles from
``core.styles``."""

import numpy as np
from qgis.core import (
    QgsProcessing,
    QgsProcessingException,
    QgsProcessingOutputNumber,
    QgsProcessingParameterFeatureSink,
    QgsProcessingParameterNumber,
    QgsWkbTypes,
)
from qgis.PyQt.QtXml import QDomDocument

from .crs import survey_grid_scale
from .features import fields_for
from .feedback import Canceled, progress_callback
from .sinks import write_layer
from .styles import StylePostProcessor
from ...core.method.dispatch import reduce_survey
from ...core.outputs import gpkg as core_layers
from ...core.outputs import styles as core_styles

EXAGGERATION = "EXAGGERATION"
CONFIDENCE = "CONFIDENCE"
EXAGGERATION_USED = "EXAGGERATION_USED"

# key, layer name, geometry kind, wkb type, description
OUTPUTS = (
    ("OUTPUT", "benchmarks", "point", QgsWkbTypes.Point, "Benchmark shifts"),
    ("VECTORS", "vectors", "line", QgsWkbTypes.LineString, "Displacement vectors"),
    ("ELLIPSES", "ellipses", "polygon", QgsWkbTypes.Polygon, "Error ellipses"),
    ("ALIGNMENTS", "alignments", "line", QgsWkbTypes.LineString, "Alignments"),
    ("PROFILES", "profiles", "line", QgsWkbTypes.LineString, "Common lines"),
)

HELP_OUTPUTS = """
<h3>Outputs (survey CRS)</h3>
<ul>
<li><b>Benchmark shifts</b> (points at the reference positions): every result column:
dX_mm (across, right of S&rarr;O positive), d_along_mm (toward O positive), dZ_mm (up),
their standard errors m_* (from plates and passes) and a-priori mp_*, the common-line
components d_across_common_mm / d_along_common_mm, the map shift dE_mm, dN_mm, dH_mm
(grid), d_horizontal_mm and azimuth_deg (grid azimuth, clockwise from grid north),
the covariance cov_*_mm2, n_plates, n_rejected, role (station, target, control,
benchmark) and the lineage (survey, epochs, controls, focal length, grid factor).
All shifts are current minus reference epoch, in millimetres.</li>
<li><b>Displacement vectors</b>: lines from each benchmark to benchmark + exaggeration
&times; (dE, dN); the true shift in the attributes.</li>
<li><b>Error ellipses</b> of (dE, dN) at the vector tips, same exaggeration; semi-axes
in mm (1-sigma, or at the confidence given).</li>
<li><b>Alignments</b> S&rarr;O and <b>common lines</b> with ground/grid lengths and
grid (and true) azimuths.</li>
</ul>
<p>Exaggeration 0 chooses one so that the largest vector is about 7 % of the site.</p>
"""


def add_output_parameters(alg):
    alg.addParameter(QgsProcessingParameterNumber(
        EXAGGERATION, alg.tr("Vector exaggeration (0 = automatic)"),
        QgsProcessingParameterNumber.Double, 0.0, False, 0.0))
    alg.addParameter(QgsProcessingParameterNumber(
        CONFIDENCE, alg.tr("Ellipse confidence probability (0 = 1-sigma standard ellipse)"),
        QgsProcessingParameterNumber.Double, 0.0, False, 0.0, 0.999999))
    for key, _, kind, _, label in OUTPUTS:
        t = {"point": QgsProcessing.TypeVectorPoint, "line": QgsProcessing.TypeVectorLine,
             "polygon": QgsProcessing.TypeVectorPolygon}[kind]
        alg.addParameter(QgsProcessingParameterFeatureSink(
            key, alg.tr(label), t, None, key != "OUTPUT", key in ("OUTPUT", "VECTORS", "ELLIPSES")))
    alg.addOutput(QgsProcessingOutputNumber(EXAGGERATION_USED, alg.tr("Exaggeration used")))


class FittedStyle(StylePostProcessor):
    """A style given as QML text (e.g. classes fitted to the data)."""

    def __init__(self, text):
        super().__init__(None)
        self.text = text

    def postProcessLayer(self, layer, context, feedback):  # noqa: N802 (QGIS's name)
        doc = QDomDocument()
        if doc.setContent(self.text)[0]:
            layer.importNamedStyle(doc)
            layer.triggerRepaint()


def write_result_layers(alg, parameters, context, feedback, results, crs, lo=50.0, hi=100.0):
    """Write the requested result layers; returns the outputs dict.

    On cancel every sink of the run is discarded (nothing left behind).
    """
    x = alg.parameterAsDouble(parameters, EXAGGERATION, context)
    conf = alg.parameterAsDouble(parameters, CONFIDENCE, context)
    wanted = [o for o in OUTPUTS if parameters.get(o[0]) is not None]
    names = tuple(o[1] for o in wanted) or ("benchmarks",)
    try:
        tables = core_layers.layer_tables(results, layers=names,
                                          exaggeration=x if x > 0 else None,
                                          confidence=conf if conf > 0 else None)
    except ValueError as e:
        raise QgsProcessingException(str(e))
    specs, data = [], {}
    for key, name, kind, wkb, _ in wanted:
        if name not in tables:
            continue
        cols, coords = tables[name]
        order = list(cols)
        fields = fields_for(cols, order)
        data[key] = (fields, cols, order, coords, kind, name)
        specs.append((key, fields, wkb, crs, None))
    if feedback.isCanceled():
        raise Canceled()
    sinks = alg.open_sinks(parameters, context, specs)

    def write():
        total = sum(len(d[3]) for d in data.values()) or 1
        done = 0
        for key, (fields, cols, order, coords, kind, name) in data.items():
            if key not in sinks:
                continue
            n = len(coords)
            a = lo + (hi - lo) * done / total
            b = lo + (hi - lo) * (done + n) / total
            write_layer(sinks, key, fields, cols, order, coords, kind, feedback, a, b)
            done += n
            dest = sinks.dest[key]
            if context.willLoadLayerOnCompletion(dest):
                values = cols.get("d_horizontal_mm") if name == "vectors" else None
                details = context.layerToLoadOnCompletionDetails(dest)
                details.setPostProcessor(FittedStyle.create(core_styles.qml(name, values)))
        if feedback.isCanceled():
            raise Canceled()

    out = sinks.finish(write)
    out[EXAGGERATION_USED] = tables["exaggeration"]
    return out


def reduce_and_write(alg, parameters, context, feedback, survey, crs, method=None):
    """Grid scale from QGIS, the core's reduction, the result layers."""
    k, add_lineage = survey_grid_scale(survey, crs, context)
    ks = np.atleast_1d(np.asarray(k, float))
    feedback.pushInfo("grid scale factor per alignment: %s" % (
        ", ".join("%.9f" % v for v in ks) if ks.size <= 10 else
        "%.9f to %.9f (%d alignments)" % (ks.min(), ks.max(), ks.size)))
    if feedback.isCanceled():
        raise Canceled()
    results = reduce_survey(survey, method=method, grid_scale=k,
                            progress=progress_callback(feedback, 20, 50))
    add_lineage(results)
    for w in results.meta.get("warnings", []):
        feedback.pushWarning("warning: " + w) if hasattr(feedback, "pushWarning") \
            else feedback.reportError("warning: " + w)
    feedback.pushInfo("%s: %d benchmarks, method %s, epochs %s -> %s" % (
        survey.name, len(results), results.meta["method"], survey.epochs[0], survey.epochs[1]))
    return write_result_layers(alg, parameters, context, feedback, results, crs, 50, 100)
