"""The monitoring report (profileshift:report): survey.toml in, report.html and
report.pdf out, as ``profileshift report`` writes them."""

import os
import shutil
import tempfile

from qgis.core import (
    QgsCoordinateReferenceSystem,
    QgsProcessingException,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterRasterLayer,
)

from ..core import __version__
from ..core.input import survey as core_survey
from ..core.input.errors import SurveyError
from ..core.method.dispatch import reduce_survey
from ..core.outputs.atomic import check_not_input, write_atomic
from ..core.outputs.dem import open_dem
from ..core.outputs.report_content import build_report, lineage
from ..core.outputs.report_html import write_html
from .tools.algorithm import ProfileShiftAlgorithm
from .tools.crs import check_projected_metres, survey_grid_scale
from .tools.feedback import Canceled, progress_callback
from .tools.report_pdf import write_pdf_qt

METHOD_CHOICES = ("as in the survey file", "rigorous", "paper", "adjusted")


class ReportAlgorithm(ProfileShiftAlgorithm):
    SURVEY = "SURVEY"
    METHOD = "METHOD"
    DEM = "DEM"
    HTML = "OUTPUT_HTML"
    PDF = "OUTPUT_PDF"

    def name(self):
        return "report"

    def displayName(self):  # noqa: N802 (QGIS's name)
        return self.tr("Monitoring report (HTML, PDF)")

    def shortHelpString(self):  # noqa: N802 (QGIS's name)
        return self.tr("""
<p>Reduces a survey in the format profileshift/1 (as <i>Run a survey file</i>) and writes
the monitoring report: a title block (site, epochs, method, CRS, software), a summary
(benchmarks moving significantly, the largest shift, the variance factor of the adjusted
method), the site map, per profile its section picture and the table of its benchmarks
with the moving ones marked, the diagnostics (plates, pointings rejected by the pass
tolerance, controls and residuals, the adjustment's tests) and the lineage (input files
with their SHA-256).</p>
<p><b>report.html</b> is one self-contained page (figures embedded, no network
reference), printable. <b>report.pdf</b> is the same report laid out by Qt here (the
command-line <code>profileshift report</code> lays it out with reportlab, which QGIS does
not carry); leave it empty to skip it.</p>
<p>Terrain (optional): any raster GDAL reads, in any CRS: a hillshade under the map and
the terrain line along each common line. A DEM without a CRS, one that does not cover
the benchmarks, or one whose CRS cannot be transformed to the survey's stops with one
line and writes nothing.</p>
<p>Many series (profileshift/2) are reported by <code>profileshift report</code> on the
command line; this algorithm reads profileshift/1 surveys.</p>
""")

    def initAlgorithm(self, config=None):  # noqa: N802 (QGIS's name)
        self.addParameter(QgsProcessingParameterFile(
            self.SURVEY, self.tr("Survey file (survey.toml)"), QgsProcessingParameterFile.File,
            "toml"))
        self.addParameter(QgsProcessingParameterEnum(
            self.METHOD, self.tr("Method"), list(METHOD_CHOICES), False, 0))
        self.addParameter(QgsProcessingParameterRasterLayer(
            self.DEM, self.tr("Terrain model (DEM)"), optional=True))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.HTML, self.tr("Report (HTML)"), self.tr("HTML files (*.html)")))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.PDF, self.tr("Report (PDF)"), self.tr("PDF files (*.pdf)"), optional=True,
            createByDefault=True))

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802 (QGIS's name)
        try:
            return self._run(parameters, context, feedback)
        except SurveyError as e:
            raise QgsProcessingException(str(e))
        except Canceled:
            raise QgsProcessingException(self.tr("Canceled: no output written"))

    def _run(self, parameters, context, feedback):
        path = self.parameterAsFile(parameters, self.SURVEY, context)
        survey, results = self._reduce(path, parameters, context, feedback)
        dem_layer = self.parameterAsRasterLayer(parameters, self.DEM, context)
        dem = dem_layer.source() if dem_layer is not None else None
        terrain = open_dem(dem, results, backend="gdal") if dem else None
        html = self.parameterAsFileOutput(parameters, self.HTML, context)
        pdf = self.parameterAsFileOutput(parameters, self.PDF, context)
        inputs = [path] + list(survey.options.get("table_paths", {}).values())
        for out in (html, pdf):
            if out:
                check_not_input(out, inputs + ([dem] if dem else []))
        info = lineage(inputs + ([dem] if dem else []), self._options(results, dem),
                       self._command(parameters), f"profileshift {__version__} (QGIS plugin)")
        work = tempfile.mkdtemp(prefix="profileshift-report-")
        try:
            report = build_report(results, survey, work, info, terrain=terrain,
                                  progress=progress_callback(feedback, 50, 85))
            write_atomic(html, lambda p: write_html(report, p))
            if pdf:
                feedback.setProgress(90)
                write_atomic(pdf, lambda p: write_pdf_qt(report, p))
        finally:
            shutil.rmtree(work, ignore_errors=True)
        feedback.setProgress(100)
        return {self.HTML: html, self.PDF: pdf or None}

    def _reduce(self, path, parameters, context, feedback):
        feedback.setProgress(0)
        survey = core_survey.read_survey(path)
        crs = QgsCoordinateReferenceSystem(survey.crs)
        check_projected_metres(crs)
        choice = self.parameterAsEnum(parameters, self.METHOD, context)
        k, add_lineage = survey_grid_scale(survey, crs, context)
        results = reduce_survey(survey, method=None if choice == 0 else METHOD_CHOICES[choice],
                                grid_scale=k, progress=progress_callback(feedback, 5, 50))
        add_lineage(results)
        return survey, results

    def _options(self, results, dem):
        return dict(method=results.meta.get("method"), dem=dem or "none",
                    **{f"survey {k}": v for k, v in results.meta.items()
                       if k in ("pass_tolerance_mm", "focal_length_mm")})

    def _command(self, parameters):
        shown = {k: (v.source() if hasattr(v, "source") else v) for k, v in parameters.items()}
        return "processing.run('profileshift:report', %r)" % (
            {k: os.fspath(v) if isinstance(v, os.PathLike) else v for k, v in shown.items()},)
