"""Statistics: distributions and tests, numpy only.

* :mod:`.distributions`: normal, chi-square, Student t, F and the
  noncentrality of the chi-square, in numpy (scipy is not always present in
  QGIS's Python; the tests check every function against scipy);
* :mod:`.significance`: tests of displacements against their covariance,
  minimal detectable displacements, error ellipses, congruence tests and
  S-transformations.

May import: numpy.  Nothing else of the package.
"""
