"""The algorithms the profileshift Processing provider offers.

``ALGORITHMS`` lists QgsProcessingAlgorithm subclasses (the classes, not
instances); ``ProfileShiftProvider.loadAlgorithms`` instantiates each one.
Add an algorithm by writing ``plugin/alg_<name>.py`` (pattern: QGIS's
``processing/algs/qgis/HubDistancePoints.py``: parameter keys as class
constants, ``parameterAsSource``/``parameterAsSink``, ``feedback.isCanceled()``
and ``setProgress``, ``QgsProcessingException`` for user errors; the numbers
come from ``..core``) and appending its class here.  tests/qgis checks that
every listed algorithm is registered and shows up in ``qgis_process list``.
"""

# Filled in by the algorithms' author, e.g.:
#   from .alg_common_line import CommonLineAlgorithm
#   ALGORITHMS = [CommonLineAlgorithm]
ALGORITHMS = []
