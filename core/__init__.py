"""profileshift: displacements of landslide profile-line benchmarks from
phototheodolite pseudo-parallaxes, taped distances and geodetic shifts.

The package is pure: numpy for the numbers; pyproj, geopandas and matplotlib
are imported lazily at the edges (CRS, layers, pictures).  It never imports
qgis, and uses relative imports only so that the QGIS plugin can carry the
same folder under another name.
"""

__version__ = "0.1.0"
