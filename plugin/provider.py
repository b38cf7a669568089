"""The profileshift Processing provider."""

from qgis.core import QgsProcessingProvider
from qgis.PyQt.QtGui import QIcon

from .algorithms import ALGORITHMS
from .paths import ICON_PATH


class ProfileShiftProvider(QgsProcessingProvider):
    """Offers every algorithm class listed in ``plugin.algorithms.ALGORITHMS``."""

    PROVIDER_ID = "profileshift"

    def id(self):
        return self.PROVIDER_ID

    def name(self):
        return "profileshift"

    def longName(self):  # noqa: N802 (QGIS's name)
        return "profileshift: displacements of landslide profile-line benchmarks"

    def icon(self):
        return QIcon(ICON_PATH)

    def svgIconPath(self):  # noqa: N802 (QGIS's name)
        return ICON_PATH

    def loadAlgorithms(self):  # noqa: N802 (QGIS's name)
        for algorithm_class in ALGORITHMS:
            self.addAlgorithm(algorithm_class())
