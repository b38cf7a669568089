"""The base class of the profileshift algorithms: icon, group, help link, sinks."""

import os

from qgis.core import QgsProcessingAlgorithm
from qgis.PyQt.QtCore import QCoreApplication
from qgis.PyQt.QtGui import QIcon

from .sinks import Sinks, destination_files
from .styles import StylePostProcessor, style_path
from ..paths import ICON_PATH

__all__ = ["ProfileShiftAlgorithm"]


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
            new = [p for p in destination_files(parameters.get(key), context)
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
