"""The many-series example model (resources/models/
profileshift_significant_velocities.model3, shipped in the zip) runs end to end:
a many-series run -> its velocities -> the benchmarks whose velocity is
significant, which are those of the CLI's velocities layer (significant_v) at
the same level alpha, for memory and GeoPackage outputs."""

import pytest
from qgis.core import QgsProcessingContext, QgsProcessingFeedback, QgsProcessingModelAlgorithm

from epochs_data import demo_epochs_dir, gpkg_layer, run_cli

MODEL = "profileshift_significant_velocities.model3"


@pytest.fixture(scope="module")
def model(provider, qgis_profile):
    m = QgsProcessingModelAlgorithm()
    assert m.fromFile(str(qgis_profile.plugin_dir / "resources" / "models" / MODEL))
    return m


def _cli_significant(tmp_path, alpha):
    out = tmp_path / ("cli-%g" % alpha)
    run_cli("epochs", demo_epochs_dir() / "survey.toml", "-o", out, "-q", "--no-pictures",
            "--alpha", alpha)
    v = gpkg_layer(out / "epochs.gpkg", "velocities")
    return sorted(f["id"] for f in v.getFeatures() if f["significant_v"]), v.featureCount()


def _run(model, alpha, velocities="TEMPORARY_OUTPUT", history=None):
    import processing
    params = {"survey": str(demo_epochs_dir() / "survey.toml"), "alpha": alpha,
              "exaggeration": 0.0}
    for d in model.destinationParameterDefinitions():
        params[d.name()] = "TEMPORARY_OUTPUT"
    params["runepochs:velocities"] = velocities
    params["runepochs:history"] = history
    context = QgsProcessingContext()
    results = processing.run(model, params, context=context, feedback=QgsProcessingFeedback())
    sig = results["significant:significant_velocities"]
    sig = sig if hasattr(sig, "getFeatures") else context.getMapLayer(sig)
    return sorted(f["id"] for f in sig.getFeatures()), results


def test_model_chains_the_velocities(model):
    ids = sorted(c.algorithmId() for c in model.childAlgorithms().values())
    assert ids == ["native:extractbyexpression", "profileshift:runepochs"]
    assert {p.name() for p in model.parameterDefinitions()} >= {"survey", "alpha", "exaggeration"}
    outs = {o.name() for o in model.outputDefinitions()}
    assert {"runepochs:series", "runepochs:series_vectors", "runepochs:velocities",
            "significant:significant_velocities"} <= outs


def test_model_keeps_the_significant_benchmarks(model, tmp_path):
    """At alpha 0.05 the station R1 (p about 0.09) is not significant, at 0.1 it is."""
    kept = {}
    for alpha in (0.05, 0.1):
        want, n = _cli_significant(tmp_path, alpha)
        got, results = _run(model, alpha)
        assert got == want, alpha
        assert results["CHILD_RESULTS"]["runepochs"]["MOVING"] == len(want)
        kept[alpha] = got
    assert "R1" in kept[0.1] and "R1" not in kept[0.05]
    assert 0 < len(kept[0.05]) < n


def test_model_with_geopackage_outputs_and_pictures(model, tmp_path):
    """The boolean significant_v is 1/0 in a GeoPackage and true/false in memory:
    the selection is the same."""
    want, _ = _cli_significant(tmp_path, 0.05)
    got, results = _run(model, 0.05, velocities=str(tmp_path / "velocities.gpkg"),
                        history=str(tmp_path / "pictures"))
    assert got == want
    assert (tmp_path / "pictures" / "history_P1.png").is_file()
    assert results["runepochs:history"] == str(tmp_path / "pictures")
