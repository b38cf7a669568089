"""Run a survey file (profileshift:runsurvey): survey.toml in, the CLI's layers out."""

from qgis.core import (
    QgsCoordinateReferenceSystem,
    QgsProcessingException,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFile,
)

from ..core.input import survey as core_survey
from ..core.input.errors import SurveyError
from .tools.algorithm import ProfileShiftAlgorithm
from .tools.crs import check_projected_metres
from .tools.feedback import bulk_work, Canceled
from .tools.result_layers import HELP_OUTPUTS, add_output_parameters, reduce_and_write

METHOD_CHOICES = ("as in the survey file", "rigorous", "paper")


class RunSurveyAlgorithm(ProfileShiftAlgorithm):
    SURVEY = "SURVEY"
    METHOD = "METHOD"

    def name(self):
        return "runsurvey"

    def displayName(self):  # noqa: N802 (QGIS's name)
        return self.tr("Run a survey file")

    def shortHelpString(self):  # noqa: N802 (QGIS's name)
        return self.tr("""
<p>Reads a survey in the format profileshift/1 (a <code>survey.toml</code> naming its CSV
tables: benchmarks, geodetic, taping, parallaxes, or images instead of parallaxes, which
are then measured with the defaults of <i>Pseudo-parallaxes from images</i>; paths
relative to the TOML file) and
reduces it exactly as <code>profileshift run</code> does, with the grid scale of the
survey CRS at each alignment computed by QGIS. Bad input stops with the CLI's one-line
message (file, row or line, column or key).</p>
<p>Method: the survey's [options] method, or rigorous / paper to override it.
Signs and units: across positive to the right looking from station S toward target O,
along toward O, up; shifts current minus reference epoch in mm; azimuths grid,
clockwise from grid north, degrees.</p>
""" + HELP_OUTPUTS)

    def initAlgorithm(self, config=None):  # noqa: N802 (QGIS's name)
        self.addParameter(QgsProcessingParameterFile(
            self.SURVEY, self.tr("Survey file (survey.toml)"), QgsProcessingParameterFile.File,
            "toml"))
        self.addParameter(QgsProcessingParameterEnum(
            self.METHOD, self.tr("Method"), list(METHOD_CHOICES), False, 0))
        add_output_parameters(self)

    @bulk_work
    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802 (QGIS's name)
        path = self.parameterAsFile(parameters, self.SURVEY, context)
        choice = self.parameterAsEnum(parameters, self.METHOD, context)
        try:
            feedback.setProgress(0)
            survey = core_survey.read_survey(path)
            if survey.options.get("images") is not None:     # plates as images: measure
                from ..core.measurement.measure import measure_survey
                survey, _ = measure_survey(survey)
            feedback.setProgress(20)
            crs = QgsCoordinateReferenceSystem(survey.crs)
            check_projected_metres(crs)
            method = None if choice == 0 else METHOD_CHOICES[choice]
            return reduce_and_write(self, parameters, context, feedback, survey, crs, method)
        except SurveyError as e:
            raise QgsProcessingException(str(e))
        except Canceled:
            raise QgsProcessingException(self.tr("Canceled: no output written"))
