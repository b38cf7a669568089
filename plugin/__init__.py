"""QGIS side of profileshift: the Processing provider and its algorithms.

Modules here may import qgis; they reach the pure-Python core as the sibling
package, e.g. ``from ..core.method.dispatch import reduce_survey``.
"""
