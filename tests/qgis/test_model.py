"""The example model (resources/models/*.model3, shipped in the zip) loads
with QgsProcessingModelAlgorithm.fromFile and runs end to end; qgis_process
runs the algorithms from the command line."""

import json

import numpy as np
from qgis.core import QgsProcessingContext, QgsProcessingFeedback, QgsProcessingModelAlgorithm

from demo_layers import core, demo_dir


def _model_path(qgis_profile):
    paths = sorted((qgis_profile.plugin_dir / "resources" / "models").glob("*.model3"))
    assert paths, "no model in the plugin"
    return paths[0]


def test_model_runs_end_to_end(provider, qgis_profile):
    import processing

    model = QgsProcessingModelAlgorithm()
    assert model.fromFile(str(_model_path(qgis_profile)))
    ids = sorted(c.algorithmId() for c in model.childAlgorithms().values())
    assert ids == ["native:extractbyexpression", "profileshift:displacementvectors",
                   "profileshift:runsurvey"]
    names = {p.name() for p in model.parameterDefinitions()}
    assert {"survey", "threshold_mm", "k_sigma"} <= names
    outs = {o.name() for o in model.outputDefinitions()}
    params = {"survey": str(demo_dir() / "survey.toml"), "threshold_mm": 20.0, "k_sigma": 1e9,
              "exaggeration": 100.0}
    for d in model.destinationParameterDefinitions():
        params[d.name()] = "TEMPORARY_OUTPUT"
    context = QgsProcessingContext()
    feedback = QgsProcessingFeedback()
    results = processing.run(model, params, context=context, feedback=feedback)
    key = [k for k in results if k.endswith("significant")][0]
    sig = results[key]
    sig = sig if hasattr(sig, "getFeatures") else context.getMapLayer(sig)
    got = sorted(f["id"] for f in sig.getFeatures())
    res = core().reduce_survey(core().read_survey(demo_dir() / "survey.toml"))
    d = np.asarray(res.columns["d_horizontal_mm"])
    want = sorted(str(i) for i, v in zip(res.columns["id"], d) if np.isfinite(v) and v > 20.0)
    assert got == want and 0 < len(got) < len(res), (got, outs)
    # the k-sigma branch: k = 0 keeps every vector with a finite covariance
    params.update(threshold_mm=1e9, k_sigma=0.0)
    results = processing.run(model, params, context=context, feedback=feedback)
    sig = results[key]
    sig = sig if hasattr(sig, "getFeatures") else context.getMapLayer(sig)
    assert sig.featureCount() == int(np.isfinite(d).sum())


def test_qgis_process_runs_a_survey(qgis_process, tmp_path):
    out = tmp_path / "benchmarks.gpkg"
    result = qgis_process("--json", "run", "profileshift:runsurvey", "--",
                          "SURVEY=%s" % (demo_dir() / "survey.toml"), "OUTPUT=%s" % out)
    data = json.loads(result.stdout)
    assert data["results"]["OUTPUT"] == str(out)
    assert out.is_file()
    bad = qgis_process("run", "profileshift:runsurvey", "--", "SURVEY=%s" % (tmp_path / "x.toml"),
                       "OUTPUT=%s" % (tmp_path / "o.gpkg"), check=False)
    assert bad.returncode != 0
    assert "survey file not found" in bad.stdout + bad.stderr


def test_qgis_process_help_shows_the_help_string(qgis_process):
    text = qgis_process("help", "profileshift:benchmarkshifts").stdout
    assert "pseudo-parallaxes" in text and "current minus reference" in text
