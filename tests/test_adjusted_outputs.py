"""What the adjusted method adds to the outputs: per alignment the variance factor
and its chi-square test at the level alpha, the largest w-test and the data
snooping's verdict (alignments layer), every base point's w (w_test_table);
the level reaches the adjustment's global test."""

import json
import sqlite3

import numpy as np
import pytest

from profileshift.commands.main import main
from profileshift.data import demo_survey_path
from profileshift.input.survey import read_survey
from profileshift.method.dispatch import reduce_survey
from profileshift.outputs import gpkg, layers
from profileshift.statistics.distributions import chi2_sf


@pytest.fixture(scope="module")
def survey():
    return read_survey(demo_survey_path())


@pytest.mark.parametrize("alpha", [0.05, 0.6])
def test_variance_factor_test_at_alpha(survey, alpha):
    res = reduce_survey(survey, method="adjusted", alpha=alpha)
    cols = gpkg.layer_tables(res, layers=("alignments",))["alignments"][0]
    for j in range(len(cols["id"])):
        vf, red, vtpv = cols["variance_factor"][j], cols["redundancy"][j], cols["vtpv"][j]
        assert red > 0 and vf == pytest.approx(vtpv / red, rel=1e-12)
        assert cols["sigma0"][j] == pytest.approx(np.sqrt(vf), rel=1e-12)
        p = float(chi2_sf(vtpv, red))
        assert cols["chi2_p_value"][j] == pytest.approx(p, rel=1e-9)
        assert cols["chi2_alpha"][j] == alpha
        assert bool(cols["chi2_passed"][j]) == (alpha / 2 <= p <= 1 - alpha / 2)
    # the demo's p-values (0.72, 0.53) pass at 0.05 and fail at 0.6
    assert cols["chi2_passed"].all() == (alpha == 0.05)
    assert res.meta["adjustment"]["alpha"] == alpha


def test_w_tests_and_the_largest(survey):
    res = reduce_survey(survey, method="adjusted")
    w = layers.w_test_table(res.meta)
    cols = gpkg.layer_tables(res, layers=("alignments",))["alignments"][0]
    for j, aid in enumerate(cols["id"]):
        mine = [i for i, a in enumerate(w["alignment"]) if a == aid]
        meta = res.meta["alignments"][j]
        # station, target and each control, three components each
        assert len(mine) == 3 * (2 + len(meta["controls"]))
        assert {w["id"][i] for i in mine} == {meta["station"], meta["target"],
                                               *meta["controls"]}
        vals = np.array([w["w"][i] for i in mine])
        k = int(np.nanargmax(np.abs(vals)))
        assert cols["w_max"][j] == abs(vals[k]) and cols["w_max_point"][j] == w["id"][mine[k]]
        assert not any(w["rejected"][i] for i in mine) and cols["snooping_rejects"][j] == ""
    assert layers.w_test_table(reduce_survey(survey).meta)["id"] == []


def test_cli_gpkg_alignments_carry_the_adjustment(tmp_path):
    out = tmp_path / "out"
    assert main(["run", str(demo_survey_path()), "-o", str(out), "--method", "adjusted",
                 "--format", "gpkg", "--no-pictures", "-q"]) == 0
    con = sqlite3.connect(out / "results.gpkg")
    try:
        cur = con.execute("SELECT id, variance_factor, chi2_passed, w_max_point FROM alignments")
        rows = cur.fetchall()
        meta = json.loads(con.execute("SELECT value FROM lineage WHERE key = 'meta_json'")
                          .fetchone()[0])
    finally:
        con.close()
    assert [r[0] for r in rows] == ["A1", "A2"]
    for r, a in zip(rows, meta["alignments"]):
        assert r[1] == pytest.approx(a["adjustment"]["variance_factor"], rel=1e-15)
        assert r[2] == 1 and r[3] in (a["station"], a["target"], *a["controls"])
