"""Displacement vectors from shifts (profileshift:displacementvectors)."""

import numpy as np
from qgis.core import (
    QgsField,
    QgsFields,
    QgsGeometry,
    QgsProcessing,
    QgsProcessingException,
    QgsProcessingOutputNumber,
    QgsProcessingParameterCrs,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFeatureSink,
    QgsProcessingParameterFeatureSource,
    QgsProcessingParameterField,
    QgsProcessingParameterNumber,
    QgsWkbTypes,
)
from qgis.PyQt.QtCore import QVariant

from ..core.input import gridscale
from ..core.input.errors import SurveyError
from ..core.input.tables import RawTable
from ..core.method import frames
from ..core.outputs import layers
from .tools.algorithm import ProfileShiftAlgorithm
from .tools.crs import check_projected_metres, qgis_factors, transform_to
from .tools.features import column_values, geometries, write_features
from .tools.feedback import bulk_work, Canceled, CHUNK
from .tools.reading import check_fields, clean_column, source_name

MODES = ("map components dE, dN (grid mm)", "alignment components across, along + azimuth")


class DisplacementVectorsAlgorithm(ProfileShiftAlgorithm):
    INPUT = "INPUT"
    MODE = "MODE"
    FIELD_DE = "FIELD_DE"
    FIELD_DN = "FIELD_DN"
    FIELD_ACROSS = "FIELD_ACROSS"
    FIELD_ALONG = "FIELD_ALONG"
    FIELD_AZIMUTH = "FIELD_AZIMUTH"
    AZIMUTH = "AZIMUTH"
    GRID_SCALE = "GRID_SCALE"
    FIELD_COV_EE = "FIELD_COV_EE"
    FIELD_COV_EN = "FIELD_COV_EN"
    FIELD_COV_NN = "FIELD_COV_NN"
    FIELD_M_PLAN = "FIELD_M_PLAN"
    EXAGGERATION = "EXAGGERATION"
    CONFIDENCE = "CONFIDENCE"
    TARGET_CRS = "TARGET_CRS"
    VECTORS = "VECTORS"
    ELLIPSES = "ELLIPSES"
    EXAGGERATION_USED = "EXAGGERATION_USED"

    VECTOR_FIELDS = ("dE_mm", "dN_mm", "d_horizontal_mm", "azimuth_deg", "exaggeration",
                     "drawn_length_m")
    ELLIPSE_FIELDS = ("semi_major_mm", "semi_minor_mm", "major_azimuth_deg", "confidence",
                      "exaggeration")

    def name(self):
        return "displacementvectors"

    def displayName(self):  # noqa: N802 (QGIS's name)
        return self.tr("Displacement vectors from shifts")

    def shortHelpString(self):  # noqa: N802 (QGIS's name)
        return self.tr("""
<p>Draws horizontal shifts of any point layer as exaggerated vectors (a shift of d mm is a
line of exaggeration &times; d / 1000 map metres from the point) and, where a covariance
is known, error ellipses at the vector tips. It serves the photogrammetric results and
geodetic-only shifts alike.</p>
<h3>Inputs</h3>
<ul>
<li><b>Points</b> with either the map components dE_mm, dN_mm (grid millimetres, current
minus reference epoch) or the alignment components across (positive to the right
looking from S toward O) and along (toward O), ground millimetres, with the alignment's
grid azimuth (a field or one value, degrees clockwise from grid north) and the grid scale
(0: QGIS's point scale factor of the CRS at the centre of the points).</li>
<li>Optional covariance fields cov_EE_mm2, cov_EN_mm2, cov_NN_mm2 (grid mm&sup2;), or a
plan standard error per axis m_plan_mm: they give the ellipses (1-sigma, or at the
confidence probability given).</li>
<li>Exaggeration: 0 chooses one so that the largest vector is about 7 % of the site.</li>
<li>Output CRS: by default the layer's (it must be projected, metres); a layer in another
CRS (e.g. geographic) is reprojected to the output CRS first.</li>
</ul>
<p>Outputs keep the input attributes and add dE_mm, dN_mm, d_horizontal_mm, azimuth_deg
(grid), exaggeration, drawn_length_m; the ellipses semi_major_mm, semi_minor_mm (true
size, mm), major_azimuth_deg.</p>
""")

    def initAlgorithm(self, config=None):  # noqa: N802 (QGIS's name)
        self.addParameter(QgsProcessingParameterFeatureSource(
            self.INPUT, self.tr("Points with shifts"), [QgsProcessing.TypeVectorPoint]))
        self.addParameter(QgsProcessingParameterEnum(self.MODE, self.tr("Shift components"),
                                                     list(MODES), False, 0))
        num = QgsProcessingParameterField.Numeric
        for key, label, default in (
                (self.FIELD_DE, "dE field (mm)", "dE_mm"), (self.FIELD_DN, "dN field (mm)", "dN_mm"),
                (self.FIELD_ACROSS, "Across field (mm)", "dX_mm"),
                (self.FIELD_ALONG, "Along field (mm)", "d_along_mm"),
                (self.FIELD_AZIMUTH, "Alignment azimuth field (degrees)", None),
                (self.FIELD_COV_EE, "cov EE field (mm2)", "cov_EE_mm2"),
                (self.FIELD_COV_EN, "cov EN field (mm2)", "cov_EN_mm2"),
                (self.FIELD_COV_NN, "cov NN field (mm2)", "cov_NN_mm2"),
                (self.FIELD_M_PLAN, "Or: plan standard error field (mm per axis)", None)):
            self.addParameter(QgsProcessingParameterField(
                key, self.tr(label), default, self.INPUT, num, optional=True))
        self.addParameter(QgsProcessingParameterNumber(
            self.AZIMUTH, self.tr("Alignment azimuth when no field (degrees)"),
            QgsProcessingParameterNumber.Double, 0.0, True, 0.0, 360.0))
        self.addParameter(QgsProcessingParameterNumber(
            self.GRID_SCALE, self.tr("Grid scale factor for across/along (0 = from the CRS)"),
            QgsProcessingParameterNumber.Double, 0.0, False, 0.0))
        self.addParameter(QgsProcessingParameterNumber(
            self.EXAGGERATION, self.tr("Exaggeration (0 = automatic)"),
            QgsProcessingParameterNumber.Double, 0.0, False, 0.0))
        self.addParameter(QgsProcessingParameterNumber(
            self.CONFIDENCE, self.tr("Ellipse confidence probability (0 = 1-sigma)"),
            QgsProcessingParameterNumber.Double, 0.0, False, 0.0, 0.999999))
        self.addParameter(QgsProcessingParameterCrs(
            self.TARGET_CRS, self.tr("Output CRS (default: the layer's)"), optional=True))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.VECTORS, self.tr("Displacement vectors"), QgsProcessing.TypeVectorLine))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.ELLIPSES, self.tr("Error ellipses"), QgsProcessing.TypeVectorPolygon,
            optional=True, createByDefault=True))
        self.addOutput(QgsProcessingOutputNumber(self.EXAGGERATION_USED,
                                                 self.tr("Exaggeration used")))

    @bulk_work
    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802 (QGIS's name)
        try:
            return self._process(parameters, context, feedback)
        except SurveyError as e:
            raise QgsProcessingException(str(e))
        except ValueError as e:
            raise QgsProcessingException(str(e))
        except Canceled:
            raise QgsProcessingException(self.tr("Canceled: no output written"))

    def _field(self, parameters, key, context):
        return self.parameterAsString(parameters, key, context) or ""

    def _process(self, parameters, context, feedback):
        src = self.parameterAsSource(parameters, self.INPUT, context)
        if src is None:
            raise QgsProcessingException(self.invalidSourceError(parameters, self.INPUT))
        name = source_name(src, "points")
        crs = self.parameterAsCrs(parameters, self.TARGET_CRS, context)
        if not crs.isValid():
            crs = src.sourceCrs()
        check_projected_metres(crs, "the vectors")
        tr = transform_to(src.sourceCrs(), crs, context)
        mode = self.parameterAsEnum(parameters, self.MODE, context)
        defaults = {self.FIELD_DE: "dE_mm", self.FIELD_DN: "dN_mm", self.FIELD_ACROSS: "dX_mm",
                    self.FIELD_ALONG: "d_along_mm", self.FIELD_COV_EE: "cov_EE_mm2",
                    self.FIELD_COV_EN: "cov_EN_mm2", self.FIELD_COV_NN: "cov_NN_mm2"}
        f = {k: self._field(parameters, k, context) or
             ("" if k in parameters else defaults.get(k, "")) for k in (
            self.FIELD_DE, self.FIELD_DN, self.FIELD_ACROSS, self.FIELD_ALONG, self.FIELD_AZIMUTH,
            self.FIELD_COV_EE, self.FIELD_COV_EN, self.FIELD_COV_NN, self.FIELD_M_PLAN)}
        needed = [f[self.FIELD_DE], f[self.FIELD_DN]] if mode == 0 else \
            [f[self.FIELD_ACROSS], f[self.FIELD_ALONG], f[self.FIELD_AZIMUTH]]
        if any(not n for n in needed[:2]):
            raise QgsProcessingException("choose the fields of the two shift components")
        check_fields(src, needed, name)

        feats, E, N = [], [], []
        for i, feat in enumerate(src.getFeatures()):
            if i % CHUNK == 0 and feedback.isCanceled():
                raise Canceled()
            g = QgsGeometry(feat.geometry())
            if tr is not None and not g.isEmpty():
                g.transform(tr)
            p = g.constGet() if not g.isEmpty() else None
            if p is not None and not hasattr(p, "x"):
                p = g.centroid().constGet()
            E.append(p.x() if p is not None else np.nan)
            N.append(p.y() if p is not None else np.nan)
            feats.append(feat)
        E, N = np.asarray(E, float), np.asarray(N, float)
        feedback.setProgress(20)
        header = [fl.name() for fl in src.fields()]
        rows = [feat.attributes() for feat in feats]
        if rows:
            cols = [clean_column(list(c)) for c in zip(*rows)]
            rows = [list(r) for r in zip(*cols)]
        table = RawTable.from_rows(name, header, rows, [ft.id() for ft in feats])
        if mode == 0:
            dE = table.floats(f[self.FIELD_DE], allow_empty=True)
            dN = table.floats(f[self.FIELD_DN], allow_empty=True)
        else:
            dX = table.floats(f[self.FIELD_ACROSS], allow_empty=True)
            dY = table.floats(f[self.FIELD_ALONG], allow_empty=True)
            if f[self.FIELD_AZIMUTH]:
                az = table.floats(f[self.FIELD_AZIMUTH], allow_empty=True)
            else:
                az = np.full(len(feats), self.parameterAsDouble(parameters, self.AZIMUTH, context))
            k = self.parameterAsDouble(parameters, self.GRID_SCALE, context)
            if not k > 0:
                # the CLI's combined factor (scale x R/(R+H)) where heights are given
                H = table.floats("H_m", allow_empty=True) if table.has("H_m") else None
                c = gridscale.site_centre(E, N, H)
                fac = qgis_factors(crs, c[0], c[1], c[2] if H is not None else None, context)
                k = float(fac["combined"][0])
                if H is None:
                    feedback.pushInfo("No H_m field: the grid factor is the projection's "
                                      "point scale alone (no height reduction).")
            dE, dN, _ = frames.shift_alignment2map(dX, dY, np.zeros(len(feats)), az, k)
        cov = None
        if all(f[k] and table.has(f[k]) for k in (self.FIELD_COV_EE, self.FIELD_COV_EN,
                                                  self.FIELD_COV_NN)):
            cov = [table.floats(f[k], allow_empty=True) for k in (
                self.FIELD_COV_EE, self.FIELD_COV_EN, self.FIELD_COV_NN)]
        elif f[self.FIELD_M_PLAN] and table.has(f[self.FIELD_M_PLAN]):
            m = table.floats(f[self.FIELD_M_PLAN], allow_empty=True)
            cov = [m ** 2, np.zeros_like(m), m ** 2]

        d_h = np.hypot(dE, dN)
        x = self.parameterAsDouble(parameters, self.EXAGGERATION, context)
        if not x > 0:
            x = layers.choose_exaggeration(E, N, d_h)
        conf = self.parameterAsDouble(parameters, self.CONFIDENCE, context)
        ok = np.isfinite(E) & np.isfinite(N) & np.isfinite(dE) & np.isfinite(dN)
        idx = np.flatnonzero(ok)
        lines = layers.vector_lines(E[idx], N[idx], dE[idx], dN[idx], x)
        vec_new = {"dE_mm": dE[idx], "dN_mm": dN[idx], "d_horizontal_mm": d_h[idx],
                   "azimuth_deg": frames.grid_azimuth(dE[idx], dN[idx]),
                   "exaggeration": np.full(len(idx), x),
                   "drawn_length_m": np.hypot(lines[:, 1, 0] - lines[:, 0, 0],
                                              lines[:, 1, 1] - lines[:, 0, 1])}
        specs = []
        vfields, vrows = self._rows(src.fields(), feats, idx, vec_new, self.VECTOR_FIELDS)
        specs.append((self.VECTORS, vfields, QgsWkbTypes.LineString, crs, "vectors"))
        ell = None
        if cov is not None and parameters.get(self.ELLIPSES) is not None:
            rings, a, b, az_e = layers.error_ellipses(
                lines[:, 1, 0], lines[:, 1, 1], cov[0][idx], cov[1][idx], cov[2][idx], x,
                confidence=conf if conf > 0 else None)
            good = np.isfinite(a) & np.isfinite(b)
            eidx = idx[good]
            ell_new = {"semi_major_mm": a[good], "semi_minor_mm": b[good],
                       "major_azimuth_deg": az_e[good],
                       "confidence": np.full(len(eidx), conf if conf > 0 else np.nan),
                       "exaggeration": np.full(len(eidx), x)}
            efields, erows = self._rows(src.fields(), feats, eidx, ell_new, self.ELLIPSE_FIELDS)
            ell = (efields, erows, rings[good])
            specs.append((self.ELLIPSES, efields, QgsWkbTypes.Polygon, crs, "ellipses"))
        feedback.setProgress(40)
        sinks = self.open_sinks(parameters, context, specs)

        def write():
            write_features(sinks.get(self.VECTORS), vfields, vrows, geometries(lines, "line"),
                           feedback, 40, 75 if ell else 100)
            if ell is not None and self.ELLIPSES in sinks:
                write_features(sinks.get(self.ELLIPSES), ell[0], ell[1],
                               geometries(ell[2], "polygon"), feedback, 75, 100)

        out = sinks.finish(write)
        out[self.EXAGGERATION_USED] = x
        return out

    @staticmethod
    def _rows(in_fields, feats, idx, new, names):
        fields = QgsFields(in_fields)
        add = [n for n in names if fields.indexOf(n) < 0]
        for n in add:
            fields.append(QgsField(n, QVariant.Double))
        replace = {n: fields.indexOf(n) for n in names if n not in add}
        values = {n: column_values(new[n]) for n in names}
        rows = []
        for j, i in enumerate(idx):
            attrs = list(feats[i].attributes())
            for n, col in replace.items():
                attrs[col] = values[n][j]
            attrs.extend(values[n][j] for n in add)
            rows.append(attrs)
        return fields, rows
