"""The adjusted method through each algorithm equals the CLI's adjusted run
(``load_and_reduce``, the command's own path): every field of the benchmarks
and alignments layers, the w-tests table; the significance level is a
parameter; bad method parameters and survey files get one-line messages."""

import json

import numpy as np
import pytest
from qgis.core import QgsProcessingException

from demo_layers import core, demo_dir, layer_columns, shift_parameters

TOL = 1e-9
ALL = {"OUTPUT": "TEMPORARY_OUTPUT", "ALIGNMENTS": "TEMPORARY_OUTPUT",
       "W_TESTS": "TEMPORARY_OUTPUT"}


@pytest.fixture(scope="module")
def survey_path(plugin):
    return str(demo_dir() / "survey.toml")


def assert_same(got, ref, names=None, tol=TOL):
    """Layer columns ``got`` (dict of lists) equal the columns ``ref`` (dict of arrays)
    row by row (matched on id where the rows have one): to ``tol`` (mm, mm^2,
    p-values, ...), the chi-square statistics T_* (up to 2e5 here: d'Q^-1 d on an
    ill-conditioned Q) to ``tol`` relative.  QGIS's grid factor is PROJ's, as the
    CLI's, to PROJ's own noise (~3e-12)."""
    if "id" in got and len(set(ref["id"])) == len(ref["id"]):
        order = [list(ref["id"]).index(i) for i in got["id"]]
        assert sorted(got["id"]) == sorted(ref["id"])
    else:
        order = list(range(len(ref[next(iter(ref))])))
    for name in names or list(ref):
        r = np.asarray(ref[name])[order]
        assert name in got, name
        if r.dtype.kind in "fiub":
            v = np.array([np.nan if x is None else float(x) for x in got[name]])
            r = r.astype(float)
            assert np.array_equal(np.isnan(v), np.isnan(r)), name
            scale = np.maximum(np.abs(r), 1.0) if name.startswith("T_") else 1.0
            assert np.max((np.abs(v - r) / scale)[~np.isnan(r)], initial=0.0) <= tol, name
        else:
            assert [("" if x is None else str(x)) for x in got[name]] == \
                [("" if x is None else str(x)) for x in r], name


def cli(method="adjusted", alpha=None):
    SURVEY = str(demo_dir() / "survey.toml")
    """The CLI's run of the demo (``profileshift run --method adjusted``); with
    ``alpha`` the same reduction at that level (the CLI has no option for it)."""
    survey, res = core("commands.run").load_and_reduce(SURVEY, method=method)
    if alpha is not None:
        k = core("input.crs").survey_grid_scale(survey)
        res = core().reduce_survey(survey, method=method, grid_scale=k, alpha=alpha)
        core("input.crs").add_survey_crs_lineage(survey, res)
    return res


def check_outputs(out, ref):
    assert_same(layer_columns(out["OUTPUT"]), ref.columns, ref.names)
    al = core("outputs.gpkg").layer_tables(ref, layers=("alignments",))["alignments"][0]
    got = layer_columns(out["ALIGNMENTS"])
    assert set(got) == set(al)
    assert_same(got, al)
    w = core("outputs.layers").w_test_table(ref.meta)
    assert len(w["id"]) == 18
    assert_same(layer_columns(out["W_TESTS"]), {k: np.asarray(v) for k, v in w.items()})


def test_run_survey_adjusted_equals_the_cli(run_algorithm, survey_path):
    ref = cli()
    out = run_algorithm("runsurvey", dict(ALL, SURVEY=survey_path, METHOD=3))
    check_outputs(out, ref)
    assert set(layer_columns(out["OUTPUT"])["method"]) == {"adjusted"}
    assert "c_XX_mm2" in ref.names and "p_3d" in ref.names and "variance_factor" in \
        layer_columns(out["ALIGNMENTS"])


def test_benchmark_shifts_adjusted_equals_the_cli(run_algorithm, survey_path):
    ref = cli()
    out = run_algorithm("benchmarkshifts", shift_parameters(METHOD=2, **ALL))
    check_outputs(out, ref)


@pytest.mark.parametrize("alg", ["runsurvey", "benchmarkshifts"])
def test_the_significance_level_is_a_parameter(run_algorithm, survey_path, alg):
    ref = cli(alpha=0.6)
    params = (dict(ALL, SURVEY=survey_path, METHOD=3, ALPHA=0.6) if alg == "runsurvey" else
              shift_parameters(METHOD=2, ALPHA=0.6, **ALL))
    out = run_algorithm(alg, params)
    check_outputs(out, ref)
    al = layer_columns(out["ALIGNMENTS"])
    # p = 0.72 and 0.53: outside and inside [0.3, 0.7]
    assert al["chi2_alpha"] == [0.6, 0.6] and al["chi2_passed"] == [False, True]
    # the shift tests at that level too (rigorous: no adjustment, no w-tests table)
    o = run_algorithm(alg, dict(params, METHOD=1 if alg == "runsurvey" else 0))
    rig = cli(method="rigorous", alpha=0.6)
    assert_same(layer_columns(o["OUTPUT"]), rig.columns, ["moving", "p_3d", "mdd_3d_mm"])
    assert "W_TESTS" not in o and "variance_factor" not in layer_columns(o["ALIGNMENTS"])


@pytest.mark.parametrize("alpha", [0.0, 1.0])
def test_alpha_outside_zero_one(run_algorithm, survey_path, alpha):
    with pytest.raises(QgsProcessingException, match="alpha must lie between 0 and 1"):
        run_algorithm("runsurvey", dict(ALL, SURVEY=survey_path, ALPHA=alpha))


def test_survey_method_adjusted_is_taken(run_algorithm, tmp_path):
    import shutil
    for n in ("benchmarks.csv", "geodetic.csv", "taping.csv", "parallaxes.csv"):
        shutil.copy(demo_dir() / n, tmp_path / n)
    toml = (demo_dir() / "survey.toml").read_text(encoding="utf-8")
    toml = toml.replace('method = "rigorous"', 'method = "adjusted"')
    assert 'method = "adjusted"' in toml
    (tmp_path / "survey.toml").write_text(toml, encoding="utf-8")
    out = run_algorithm("runsurvey", dict(ALL, SURVEY=str(tmp_path / "survey.toml"), METHOD=0))
    check_outputs(out, cli())


def test_many_series_file_names_the_algorithm(run_algorithm, survey_path):
    path = core("data").demo_epochs_path()
    with pytest.raises(QgsProcessingException) as e:
        run_algorithm("runsurvey", dict(ALL, SURVEY=str(path)))
    msg = str(e.value)
    assert msg.startswith("survey.toml, line 1, key format: this is a many-series survey "
                          "(format profileshift/2)")
    assert '"Run a many-series survey file" (profileshift:runepochs)' in msg
    assert "\n" not in msg


def test_bad_survey_files_are_one_line(run_algorithm, tmp_path):
    import shutil
    for n in ("benchmarks.csv", "geodetic.csv", "taping.csv", "parallaxes.csv"):
        shutil.copy(demo_dir() / n, tmp_path / n)
    toml = (demo_dir() / "survey.toml").read_text(encoding="utf-8")
    bad = tmp_path / "survey.toml"
    bad.write_text(toml.replace("profileshift/1", "profileshift/9"), encoding="utf-8")
    with pytest.raises(QgsProcessingException, match=r"^survey\.toml, line 1, key format: "
                                                     r"unknown format 'profileshift/9'"):
        run_algorithm("runsurvey", dict(ALL, SURVEY=str(bad)))
    bad.write_text('format = "profileshift/1\n', encoding="utf-8")
    with pytest.raises(QgsProcessingException) as e:
        run_algorithm("runsurvey", dict(ALL, SURVEY=str(bad)))
    assert str(e.value).startswith("survey.toml") and "\n" not in str(e.value)
    assert json.dumps(str(e.value))
