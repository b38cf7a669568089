"""QGIS styles for output layers: the core's QML files, applied when QGIS loads a layer."""

import os

from qgis.core import QgsProcessingLayerPostProcessorInterface, QgsVectorLayer

from ..paths import PLUGIN_DIR, STYLE_DIR

__all__ = ["style_path", "StylePostProcessor"]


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
