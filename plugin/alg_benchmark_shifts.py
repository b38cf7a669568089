"""Benchmark shifts from pseudo-parallaxes (profileshift:benchmarkshifts)."""

import re

from qgis.core import (
    QgsProcessing,
    QgsProcessingException,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFeatureSource,
    QgsProcessingParameterNumber,
    QgsProcessingParameterString,
)

from ..core.input import survey as core_survey
from ..core.input.errors import SurveyError
from ..core.input.tables import RawTable
from .tools.algorithm import ProfileShiftAlgorithm
from .tools.crs import check_projected_metres, crs_label
from .tools.feedback import bulk_work, Canceled
from .tools.reading import bulk_layer, source_name, table_from_source
from .tools.result_layers import HELP_OUTPUTS, add_output_parameters, reduce_and_write

METHODS = ("rigorous", "paper")
ALIGNMENT_KEYS = ("id", "profile", "station", "target", "controls", "instrument_height_m",
                  "instrument_height_change_mm", "focal_length_change_mm")


def split_ids(value):
    """'R2, R3' or 'R2 R3' -> ['R2', 'R3'] (the alignments table's controls)."""
    if value is None:
        return []
    return [s for s in re.split(r"[,;\s]+", str(value).strip()) if s]


class BenchmarkShiftsAlgorithm(ProfileShiftAlgorithm):
    BENCHMARKS = "BENCHMARKS"
    PARALLAXES = "PARALLAXES"
    GEODETIC = "GEODETIC"
    TAPING = "TAPING"
    ALIGNMENT_TABLE = "ALIGNMENT_TABLE"
    PROFILE_TABLE = "PROFILE_TABLE"
    FOCAL_LENGTH = "FOCAL_LENGTH"
    METHOD = "METHOD"
    PASS_TOLERANCE = "PASS_TOLERANCE"
    REFERENCE_EPOCH = "REFERENCE_EPOCH"
    CURRENT_EPOCH = "CURRENT_EPOCH"
    SURVEY_NAME = "SURVEY_NAME"
    GRID_SCALE = "GRID_SCALE"

    def name(self):
        return "benchmarkshifts"

    def displayName(self):  # noqa: N802 (QGIS's name)
        return self.tr("Benchmark shifts from pseudo-parallaxes")

    def shortHelpString(self):  # noqa: N802 (QGIS's name)
        return self.tr("""
<p>Reduces a phototheodolite survey of profile-line benchmarks: stereocomparator
pseudo-parallaxes of two epochs (reference and current plates of each alignment) give each
benchmark's displacement across the alignment (dX) and in height (dZ); taped
measurements give the along-line component; geodetic shifts of the stations S, targets O
and controls correct the camera positions and orientation. The numbers are those of the
profileshift command line (same core, same messages).</p>
<h3>Inputs (field names as in the survey format profileshift/1)</h3>
<ul>
<li><b>Benchmarks</b> (point layer or table): id, profile, alignment, E_m, N_m, H_m.
Its CRS is the survey CRS (projected, metres); where E_m/N_m are missing the point
geometry gives them. Further fields are carried to the outputs.</li>
<li><b>Parallaxes</b> (table): alignment, plate, id, pass (F/B), x_mm, z_mm (optional),
px_mm, pz_mm (current minus reference plate, mm).</li>
<li><b>Geodetic shifts</b> (table): id, dE_mm, dN_mm, dH_mm, m_plan_mm, m_H_mm.</li>
<li><b>Taping</b> (table): id, d_along_mm (toward the target positive), m_along_mm.</li>
<li><b>Alignments</b> (table): the keys of [[alignment]]: id, profile, station, target,
controls (ids separated by commas or spaces), instrument_height_m,
instrument_height_change_mm, focal_length_change_mm.</li>
<li><b>Profiles</b> (optional table): id, common_line (two benchmark ids); by default each
profile of the benchmarks runs from its first to its last benchmark.</li>
<li>Focal length (mm), method (rigorous collinearity or the paper's linearised
formulas), pass tolerance (mm), the two epochs (YYYY-MM-DD), grid scale (0: the
combined factor of the CRS at each alignment, from QGIS).</li>
</ul>
<p>Signs: across is positive to the right looking from S toward O, along toward O,
up is up; every shift is current minus reference epoch, mm. Row numbers in messages are
feature ids (the line numbers of a CSV opened as delimited text).</p>
""" + HELP_OUTPUTS)

    def initAlgorithm(self, config=None):  # noqa: N802 (QGIS's name)
        self.addParameter(QgsProcessingParameterFeatureSource(
            self.BENCHMARKS, self.tr("Benchmarks (survey CRS)"), [QgsProcessing.TypeVectorPoint,
                                                                 QgsProcessing.TypeVector]))
        self.addParameter(QgsProcessingParameterFeatureSource(
            self.PARALLAXES, self.tr("Parallaxes (stereocomparator record)"),
            [QgsProcessing.TypeVector]))
        self.addParameter(QgsProcessingParameterFeatureSource(
            self.GEODETIC, self.tr("Geodetic shifts"), [QgsProcessing.TypeVector]))
        self.addParameter(QgsProcessingParameterFeatureSource(
            self.TAPING, self.tr("Taping (along-line shifts)"), [QgsProcessing.TypeVector]))
        self.addParameter(QgsProcessingParameterFeatureSource(
            self.ALIGNMENT_TABLE, self.tr("Alignments (keys of [[alignment]])"),
            [QgsProcessing.TypeVector]))
        self.addParameter(QgsProcessingParameterFeatureSource(
            self.PROFILE_TABLE, self.tr("Profiles (id, common_line)"),
            [QgsProcessing.TypeVector], optional=True))
        self.addParameter(QgsProcessingParameterNumber(
            self.FOCAL_LENGTH, self.tr("Focal length (mm)"), QgsProcessingParameterNumber.Double,
            190.0, False, 0.0))
        self.addParameter(QgsProcessingParameterEnum(
            self.METHOD, self.tr("Method"), list(METHODS), False, 0))
        self.addParameter(QgsProcessingParameterNumber(
            self.PASS_TOLERANCE, self.tr("Pass tolerance (mm)"),
            QgsProcessingParameterNumber.Double, 0.015, False, 0.0))
        self.addParameter(QgsProcessingParameterString(
            self.REFERENCE_EPOCH, self.tr("Reference epoch (YYYY-MM-DD)")))
        self.addParameter(QgsProcessingParameterString(
            self.CURRENT_EPOCH, self.tr("Current epoch (YYYY-MM-DD)")))
        self.addParameter(QgsProcessingParameterString(
            self.SURVEY_NAME, self.tr("Survey name"), "", optional=True))
        self.addParameter(QgsProcessingParameterNumber(
            self.GRID_SCALE, self.tr("Grid scale factor (0 = from the CRS)"),
            QgsProcessingParameterNumber.Double, 0.0, False, 0.0))
        add_output_parameters(self)

    # ---- the survey from the layers ------------------------------------
    def _source(self, parameters, key, context, fallback):
        src = self.parameterAsSource(parameters, key, context)
        if src is None:
            raise QgsProcessingException(self.invalidSourceError(parameters, key))
        return src, source_name(src, fallback)

    def _table(self, parameters, key, context, fallback, feedback):
        """(RawTable, name) of a table input (read column-wise when it is an OGR file)."""
        src, name = self._source(parameters, key, context, fallback)
        layer = bulk_layer(self, parameters, key, context)
        return table_from_source(src, name, feedback, layer=layer), name

    def build(self, parameters, context, feedback):
        """(Survey, CRS) from the inputs; SurveyError for bad input."""
        bsrc, bname = self._source(parameters, self.BENCHMARKS, context, "benchmarks")
        crs = bsrc.sourceCrs()
        check_projected_metres(crs)
        present = {f.name().strip() for f in bsrc.fields()}
        if {"E_m", "N_m"} <= present:
            bt = table_from_source(bsrc, bname, feedback,
                                   layer=bulk_layer(self, parameters, self.BENCHMARKS, context))
            missing = []
        else:
            bt, E, N = table_from_source(bsrc, bname, feedback, with_xy=True)
            missing = [h for h in ("E_m", "N_m") if not bt.has(h)]
        if missing:
            # coordinates from the points (the layer's CRS is the survey CRS)
            xy = {"E_m": E, "N_m": N}
            bt = RawTable.from_rows(bt.name, bt.header + missing,
                                    [r + [float(xy[h][i]) for h in missing]
                                     for i, r in enumerate(bt.rows)], bt.row_numbers)
        tables = {"benchmarks": bt}
        for key, tkey in ((self.PARALLAXES, "parallaxes"), (self.GEODETIC, "geodetic"),
                          (self.TAPING, "taping")):
            tables[tkey] = self._table(parameters, key, context, tkey, feedback)[0]
        at = self._table(parameters, self.ALIGNMENT_TABLE, context, "alignments", feedback)[0]
        alignments = []
        for i in range(len(at)):
            d = {}
            for k in ALIGNMENT_KEYS:
                if not at.has(k):
                    continue
                v = at.raw(k)[i]
                if v is None or (isinstance(v, str) and not v.strip()):
                    continue
                if k == "controls":
                    d[k] = split_ids(v)
                elif k.endswith(("_m", "_mm")):
                    try:
                        d[k] = float(v)
                    except (TypeError, ValueError):
                        raise at.error(f"expected a number, got {str(v)!r}", i, k) from None
                else:
                    d[k] = str(v).strip()
            alignments.append(d)
        profiles = []
        if parameters.get(self.PROFILE_TABLE):
            pt = self._table(parameters, self.PROFILE_TABLE, context, "profiles", feedback)[0]
            pt.require("id")
            for i, pid in enumerate(pt.strings("id")):
                d = {"id": pid}
                if pt.has("common_line"):
                    cl = split_ids(pt.raw("common_line")[i])
                    if cl:
                        d["common_line"] = cl
                profiles.append(d)
        else:
            seen = []
            if bt.has("profile"):
                for p in bt.strings("profile", required=False):
                    if p and p not in seen:
                        seen.append(p)
            profiles = [{"id": p} for p in seen]
        meta = {
            "format": "profileshift/1",
            "name": self.parameterAsString(parameters, self.SURVEY_NAME, context) or bname,
            "crs": crs_label(crs),
            "epochs": {"reference": self.parameterAsString(parameters, self.REFERENCE_EPOCH,
                                                           context).strip(),
                       "current": self.parameterAsString(parameters, self.CURRENT_EPOCH,
                                                         context).strip()},
            "camera": {"focal_length_mm": self.parameterAsDouble(parameters, self.FOCAL_LENGTH,
                                                                 context)},
            "profile": profiles,
            "alignment": alignments,
            "options": {"pass_tolerance_mm": self.parameterAsDouble(
                parameters, self.PASS_TOLERANCE, context),
                "method": METHODS[self.parameterAsEnum(parameters, self.METHOD, context)]},
        }
        k = self.parameterAsDouble(parameters, self.GRID_SCALE, context)
        if k > 0:
            meta["options"]["grid_scale"] = k
        survey = core_survey.build_survey(meta, tables, source=meta["name"])
        return survey, crs

    @bulk_work
    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802 (QGIS's name)
        try:
            feedback.setProgress(0)
            survey, crs = self.build(parameters, context, feedback)
            feedback.setProgress(20)
            return reduce_and_write(self, parameters, context, feedback, survey, crs)
        except SurveyError as e:
            raise QgsProcessingException(str(e))
        except Canceled:
            raise QgsProcessingException(self.tr("Canceled: no output written"))
