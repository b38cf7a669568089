"""profileshift: displacements of landslide profile-line benchmarks from
phototheodolite pseudo-parallaxes, taped distances and geodetic shifts.

The package is layered; each layer imports only the layers below it::

    commands     the ``profileshift`` command (argparse, messages, exit status)
       |
    outputs      results.csv, GeoPackage and files, QGIS styles, pictures
       |
    method       frames, the reduction (rigorous, paper, adjusted), accuracy,
       |         many series, stereopairs
    input   statistics
                 survey format, tables, CRS      distributions, tests (numpy only)

The numerics need numpy alone; pyproj, geopandas/pyogrio and matplotlib are
imported lazily at the edges (CRS, layers, pictures).  The package never
imports qgis, and uses relative imports only, so that the QGIS plugin can
carry the same folder under another name.

The public API, importable from here (loaded on first use)::

    from profileshift import read_survey, reduce_survey, write_outputs

* input: :func:`read_survey`, :func:`build_survey`, :class:`Survey`,
  :func:`read_epoch_survey`, :func:`build_epoch_survey`, :class:`RawTable`,
  :func:`read_csv_table`, :class:`SurveyError`, :func:`survey_grid_scale`;
* method: :func:`reduce_survey`, :class:`Results`, :func:`reduce_epochs`;
* outputs: :func:`write_outputs`, :class:`OutputRequest`,
  :func:`write_epoch_outputs`;
* measurement: :func:`measure_survey`, :class:`MeasureOptions` (pseudo-parallaxes
  from images);
* data: :func:`demo_survey_path`, :func:`demo_epochs_path`, :func:`demo_images_path`.
"""

import importlib

__version__ = "0.1.0"

_API = {
    "read_survey": "input.survey", "build_survey": "input.survey", "Survey": "input.survey",
    "read_epoch_survey": "input.epoch_survey", "build_epoch_survey": "input.epoch_survey",
    "RawTable": "input.tables", "read_csv_table": "input.tables",
    "SurveyError": "input.errors", "survey_grid_scale": "input.crs",
    "reduce_survey": "method.dispatch", "Results": "method.results",
    "reduce_epochs": "method.epochs",
    "write_outputs": "outputs.writing", "OutputRequest": "outputs.writing",
    "write_epoch_outputs": "outputs.writing",
    "demo_survey_path": "data", "demo_epochs_path": "data", "demo_images_path": "data",
    "measure_survey": "measurement.measure", "MeasureOptions": "measurement.measure",
}

__all__ = sorted(_API) + ["__version__"]


def __getattr__(name):
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return __all__
