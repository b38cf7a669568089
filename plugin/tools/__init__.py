"""What the algorithms share, split by what it does (as QGIS's own
``processing/algs/qgis`` keeps its helpers in ``tools/``):

* :mod:`.algorithm`: the base class (icon, group, sinks with cleanup on cancel);
* :mod:`.reading`: input layers to the core's ``RawTable`` (features, or GDAL's
  Arrow stream in bulk);
* :mod:`.crs`: the CLI's CRS rules and the grid factors, asked of QGIS;
* :mod:`.features`: core columns to fields, attributes and WKB geometries;
* :mod:`.sinks`: output sinks, bulk GeoPackage filling, discard on cancel;
* :mod:`.result_layers`: the five result layers of a reduction as sinks;
* :mod:`.styles`: the core's QML styles applied when QGIS loads a layer;
* :mod:`.feedback`: progress, cancellation, messages.

May import qgis and the core; never an algorithm module.
"""
