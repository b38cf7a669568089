"""Transform partial-alignment shifts to a common line (profileshift:commonline)."""

import numpy as np
from qgis.core import (
    QgsField,
    QgsFields,
    QgsGeometry,
    QgsProcessing,
    QgsProcessingException,
    QgsProcessingParameterFeatureSink,
    QgsProcessingParameterFeatureSource,
    QgsProcessingParameterField,
    QgsProcessingParameterString,
)
from qgis.PyQt.QtCore import QVariant

from ..core.input.errors import SurveyError
from ..core.input.tables import RawTable
from ..core.method import frames
from .tools.algorithm import ProfileShiftAlgorithm
from .tools.crs import check_projected_metres, transform_to
from .tools.features import column_values, write_features
from .tools.feedback import bulk_work, Canceled, CHUNK
from .tools.reading import check_fields, clean_column, source_name


def line_ends(geometry):
    """First and last vertex (x, y) of a (multi)line geometry."""
    verts = [v for v in geometry.vertices()]
    if len(verts) < 2:
        return None
    return (verts[0].x(), verts[0].y()), (verts[-1].x(), verts[-1].y())


class CommonLineAlgorithm(ProfileShiftAlgorithm):
    INPUT = "INPUT"
    FIELD_ALIGNMENT = "FIELD_ALIGNMENT"
    FIELD_DX = "FIELD_DX"
    FIELD_DALONG = "FIELD_DALONG"
    FIELD_AZIMUTH = "FIELD_AZIMUTH"
    ALIGNMENT_LINES = "ALIGNMENT_LINES"
    ALIGNMENT_ID = "ALIGNMENT_ID"
    COMMON_LINE = "COMMON_LINE"
    FIELD_ID = "FIELD_ID"
    COMMON_FROM = "COMMON_FROM"
    COMMON_TO = "COMMON_TO"
    OUTPUT = "OUTPUT"

    NEW_FIELDS = ("d_across_common_mm", "d_along_common_mm", "common_azimuth_deg")

    def name(self):
        return "commonline"

    def displayName(self):  # noqa: N802 (QGIS's name)
        return self.tr("Transform partial-alignment shifts to a common line")

    def shortHelpString(self):  # noqa: N802 (QGIS's name)
        return self.tr("""
<p>Rotates horizontal shifts given in partial-alignment frames (dX_mm across, positive to
the right looking from the station S toward the target O; d_along_mm toward O) into the
frame of a common line: d_across_common_mm (right of the common line's direction) and
d_along_common_mm (along it, from its first toward its last point). The rotation angle is
the difference of the two grid azimuths; both frames are ground frames, so no scale
enters (millimetres in, millimetres out).</p>
<h3>Inputs</h3>
<ul>
<li><b>Shifts</b>: a point layer or table with the alignment id and the two components
(e.g. the output of "Benchmark shifts").</li>
<li>The alignments' direction: an <b>alignments line layer</b> (each line from S to O, its
id field naming the alignment, e.g. the "Alignments" output) or a field with the
alignment's grid azimuth (degrees clockwise from grid north).</li>
<li>The common line: a <b>line layer</b> (its first feature, first to last vertex), or
<b>two benchmark ids</b> whose points are taken from the shifts layer.</li>
</ul>
<p>Line layers in another CRS are reprojected to the shifts layer's CRS (projected, metres)
before the azimuths are taken. Rows whose alignment is unknown get NULL.</p>
""")

    def initAlgorithm(self, config=None):  # noqa: N802 (QGIS's name)
        self.addParameter(QgsProcessingParameterFeatureSource(
            self.INPUT, self.tr("Shifts in partial-alignment frames"), [QgsProcessing.TypeVector]))
        self.addParameter(QgsProcessingParameterField(
            self.FIELD_ALIGNMENT, self.tr("Alignment id field"), "alignment", self.INPUT,
            optional=True))
        self.addParameter(QgsProcessingParameterField(
            self.FIELD_DX, self.tr("Across shift field (mm)"), "dX_mm", self.INPUT,
            QgsProcessingParameterField.Numeric, optional=True))
        self.addParameter(QgsProcessingParameterField(
            self.FIELD_DALONG, self.tr("Along shift field (mm)"), "d_along_mm", self.INPUT,
            QgsProcessingParameterField.Numeric, optional=True))
        self.addParameter(QgsProcessingParameterFeatureSource(
            self.ALIGNMENT_LINES, self.tr("Alignments (lines S -> O)"),
            [QgsProcessing.TypeVectorLine], optional=True))
        self.addParameter(QgsProcessingParameterField(
            self.ALIGNMENT_ID, self.tr("Alignment id field of the alignments layer"), "id",
            self.ALIGNMENT_LINES, optional=True))
        self.addParameter(QgsProcessingParameterField(
            self.FIELD_AZIMUTH, self.tr("Or: alignment grid azimuth field (degrees)"), None,
            self.INPUT, QgsProcessingParameterField.Numeric, optional=True))
        self.addParameter(QgsProcessingParameterFeatureSource(
            self.COMMON_LINE, self.tr("Common line (line layer)"), [QgsProcessing.TypeVectorLine],
            optional=True))
        self.addParameter(QgsProcessingParameterField(
            self.FIELD_ID, self.tr("Benchmark id field"), "id", self.INPUT, optional=True))
        self.addParameter(QgsProcessingParameterString(
            self.COMMON_FROM, self.tr("Or: common line from benchmark"), optional=True))
        self.addParameter(QgsProcessingParameterString(
            self.COMMON_TO, self.tr("... to benchmark"), optional=True))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.OUTPUT, self.tr("Shifts on the common line")))

    def _line_azimuths(self, src, id_field, crs, context, feedback):
        tr = transform_to(src.sourceCrs(), crs, context)
        out = {}
        for feat in src.getFeatures():
            if feedback.isCanceled():
                raise Canceled()
            g = QgsGeometry(feat.geometry())
            if g.isEmpty():
                continue
            if tr is not None:
                g.transform(tr)
            ends = line_ends(g)
            if ends is None:
                continue
            key = str(feat[id_field]) if id_field else None
            out[key] = float(frames.grid_azimuth(ends[1][0] - ends[0][0], ends[1][1] - ends[0][1]))
            if key is None:
                break
        return out

    @bulk_work
    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802 (QGIS's name)
        try:
            return self._process(parameters, context, feedback)
        except SurveyError as e:
            raise QgsProcessingException(str(e))
        except Canceled:
            raise QgsProcessingException(self.tr("Canceled: no output written"))

    def _process(self, parameters, context, feedback):
        src = self.parameterAsSource(parameters, self.INPUT, context)
        if src is None:
            raise QgsProcessingException(self.invalidSourceError(parameters, self.INPUT))
        name = source_name(src, "shifts")
        f_al = self.parameterAsString(parameters, self.FIELD_ALIGNMENT, context) or "alignment"
        f_dx = self.parameterAsString(parameters, self.FIELD_DX, context) or "dX_mm"
        f_dy = self.parameterAsString(parameters, self.FIELD_DALONG, context) or "d_along_mm"
        f_az = self.parameterAsString(parameters, self.FIELD_AZIMUTH, context)
        f_id = self.parameterAsString(parameters, self.FIELD_ID, context) or "id"
        check_fields(src, [f_al, f_dx, f_dy, f_az], name)
        lines = self.parameterAsSource(parameters, self.ALIGNMENT_LINES, context)
        common = self.parameterAsSource(parameters, self.COMMON_LINE, context)
        c_from = self.parameterAsString(parameters, self.COMMON_FROM, context).strip()
        c_to = self.parameterAsString(parameters, self.COMMON_TO, context).strip()
        if lines is None and not f_az:
            raise QgsProcessingException(
                "give the alignments' direction: an alignments line layer or an azimuth field")
        if common is None and not (c_from and c_to):
            raise QgsProcessingException(
                "give the common line: a line layer or two benchmark ids (from, to)")
        crs = src.sourceCrs()
        if not crs.isValid():
            crs = (common or lines).sourceCrs() if (common or lines) else crs
        check_projected_metres(crs, "the shifts layer")

        feats = []
        for i, feat in enumerate(src.getFeatures()):
            if i % CHUNK == 0 and feedback.isCanceled():
                raise Canceled()
            feats.append(feat)
        feedback.setProgress(20)
        header = [f.name() for f in src.fields()]
        rows = [feat.attributes() for feat in feats]
        if rows:
            cols = [clean_column(list(c)) for c in zip(*rows)]
            rows = [list(r) for r in zip(*cols)]
        table = RawTable.from_rows(name, header, rows, [f.id() for f in feats])
        dX = table.floats(f_dx, allow_empty=True)
        dY = table.floats(f_dy, allow_empty=True)
        al = table.strings(f_al, required=False)

        if f_az:
            az_a = table.floats(f_az, allow_empty=True)
        else:
            id_field = self.parameterAsString(parameters, self.ALIGNMENT_ID, context) or "id"
            check_fields(lines, [id_field], source_name(lines, "alignments"))
            azs = self._line_azimuths(lines, id_field, crs, context, feedback)
            az_a = np.array([azs.get(a, np.nan) for a in al], dtype=float)
        if common is not None:
            az_c = self._line_azimuths(common, None, crs, context, feedback).get(None)
            if az_c is None:
                raise QgsProcessingException(
                    "the common line layer has no line with two or more vertices")
        else:
            check_fields(src, [f_id], name)
            ids = table.strings(f_id, required=False)
            pts = {}
            for want in (c_from, c_to):
                hit = np.flatnonzero(ids == want)
                if not hit.size:
                    raise QgsProcessingException(str(SurveyError(
                        f"common line benchmark '{want}' is not in {name}", name, None, f_id)))
                g = QgsGeometry(feats[hit[0]].geometry())
                tr = transform_to(src.sourceCrs(), crs, context)
                if tr is not None:
                    g.transform(tr)
                p = g.asPoint() if not g.isEmpty() else None
                if p is None:
                    raise QgsProcessingException(f"benchmark '{want}' in {name} has no point")
                pts[want] = (p.x(), p.y())
            az_c = float(frames.grid_azimuth(pts[c_to][0] - pts[c_from][0],
                                             pts[c_to][1] - pts[c_from][1]))
        feedback.setProgress(40)
        d_across, d_along = frames.alignment2common(dX, dY, az_a, az_c)
        new = {"d_across_common_mm": d_across, "d_along_common_mm": d_along,
               "common_azimuth_deg": np.full(len(feats), az_c)}

        fields = QgsFields(src.fields())
        keep = [n for n in self.NEW_FIELDS if fields.indexOf(n) < 0]
        for n in keep:
            fields.append(QgsField(n, QVariant.Double))
        replace = {n: fields.indexOf(n) for n in self.NEW_FIELDS if n not in keep}
        values = {n: column_values(new[n]) for n in self.NEW_FIELDS}
        out_rows = []
        for i, feat in enumerate(feats):
            attrs = list(feat.attributes())
            for n, j in replace.items():
                attrs[j] = values[n][i]
            attrs.extend(values[n][i] for n in keep)
            out_rows.append(attrs)
        sinks = self.open_sinks(parameters, context, [(self.OUTPUT, fields, src.wkbType(),
                                                       src.sourceCrs(),
                                                       "benchmarks" if fields.indexOf("role") >= 0
                                                       else None)])
        return sinks.finish(lambda: write_features(sinks.get(self.OUTPUT), fields, out_rows,
                                                   [f.geometry() for f in feats], feedback, 40,
                                                   100))
