"""Input: everything a survey is read from, checked and turned into arrays.

* :mod:`.errors`: :class:`~.errors.SurveyError`, the one-line message naming
  file, row and column;
* :mod:`.tables`: :class:`~.tables.RawTable`, the one door for tabular input
  (CSV files, QGIS layers);
* :mod:`.survey_file`: the survey file (TOML), with line numbers for its messages;
* :mod:`.model`: the validated survey (:class:`~.model.Survey` and its parts);
* :mod:`.survey`: :func:`~.survey.read_survey` and
  :func:`~.survey.build_survey` (format ``profileshift/1``);
* :mod:`.epoch_survey`: format ``profileshift/2``, split into epoch pairs;
* :mod:`.stereopair`: the stereopair measurement table;
* :mod:`.crs`, :mod:`.gridscale`: the survey's CRS (pyproj, lazily) and the
  grid factors at the site.

May import: the standard library, numpy, pyproj (lazily, in :mod:`.crs`).
Nothing else of the package: every other layer builds on this one.
"""
