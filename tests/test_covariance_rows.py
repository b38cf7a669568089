"""Every row of every method carries its covariance, finite, in every frame it has.

On the demo and on generated surveys (bench/survey_generator.py), for the
rigorous, paper and adjusted methods and a survey without alignments:

* every row with a shift in a frame has finite covariance columns in that frame;
* the geodetic rows (stations, targets, controls) carry the geodetic covariance
  of geodetic.csv, read here with the csv module: diag(m_plan^2, m_plan^2, m_H^2)
  in the map, divided by k^2 in plan in their alignment frame;
* the frames only rotate: the trace of the horizontal covariance is the same in
  the alignment, map (times k^2) and common-line frames.
"""

import csv
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from profileshift import demo_survey_path
from profileshift.commands.run import load_and_reduce

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
import survey_generator  # noqa: E402

METHODS = ["rigorous", "paper", "adjusted"]
ALIGNMENT = ("dX_mm", "d_along_mm", "dZ_mm")
ALIGNMENT_SE = ("mp_dX_mm", "m_along_mm", "mp_dZ_mm")
ALIGNMENT_COV = ("c_XX_mm2", "c_XY_mm2", "c_XZ_mm2", "c_YY_mm2", "c_YZ_mm2", "c_ZZ_mm2")
MAP = ("dE_mm", "dN_mm", "dH_mm")
MAP_COV = ("cov_EE_mm2", "cov_EN_mm2", "cov_NN_mm2", "m_dH_mm")
MAP_COV_3D = ("cov_HH_mm2", "cov_EH_mm2", "cov_NH_mm2")
COMMON = ("d_across_common_mm", "d_along_common_mm")
COMMON_COV = ("c_across_common_mm2", "c_across_along_common_mm2", "c_along_common_mm2")


@pytest.fixture(scope="module")
def surveys(tmp_path_factory):
    base = tmp_path_factory.mktemp("cov")
    gen = survey_generator.write_survey(str(base / "gen"), 6, photographed=(4, 2, 3), seed=5)
    geo_only = base / "geodetic_only"
    shutil.copytree(Path(demo_survey_path()).parent, geo_only)
    text = (geo_only / "survey.toml").read_text()
    (geo_only / "survey.toml").write_text(text[:text.index("[[alignment]]")]
                                          + text[text.index("[tables]"):])
    with open(geo_only / "benchmarks.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    j = rows[0].index("alignment")
    for r in rows[1:]:
        r[j] = ""
    with open(geo_only / "benchmarks.csv", "w", newline="") as fh:
        csv.writer(fh, lineterminator="\n").writerows(rows)
    return {"demo": Path(demo_survey_path()), "generated": Path(gen),
            "geodetic only": geo_only / "survey.toml"}


def _geodetic_table(path):
    """{id: (m_plan, m_H)} of the survey's geodetic.csv, read with the csv module."""
    with open(Path(path).parent / "geodetic.csv", newline="", encoding="utf-8") as fh:
        return {r["id"]: (float(r["m_plan_mm"]), float(r["m_H_mm"]))
                for r in csv.DictReader(fh)}


def _row_scale(res):
    """The grid factor of each row's alignment frame (NaN without one)."""
    k = {a["id"]: a["grid_scale"] for a in res.meta["alignments"]}
    return np.array([k.get(a, np.nan) for a in res.columns["alignment"]], dtype=float)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("which", ["demo", "generated", "geodetic only"])
def test_every_row_carries_finite_covariances(surveys, method, which):
    _, res = load_and_reduce(surveys[which], method)
    c = res.columns
    framed = np.isfinite(np.stack([c[n] for n in ALIGNMENT])).all(axis=0)
    mapped = np.isfinite(np.stack([c[n] for n in MAP])).all(axis=0)
    common = np.isfinite(np.stack([c[n] for n in COMMON])).all(axis=0)
    role = c["role"]
    if which != "geodetic only":
        # every station, target, control and benchmark has all three frames
        assert framed[role != "geodetic"].all() and mapped.all() and common.all()
    else:
        assert mapped.sum() >= 5 and not framed.any()   # the rows with a geodetic shift
    full = "c_XX_mm2" in c
    assert full == (method == "adjusted" and which != "geodetic only")
    for names, rows in ((ALIGNMENT_SE, framed), (MAP_COV, mapped), (COMMON_COV, common),
                        (ALIGNMENT_COV if full else (), framed),
                        (MAP_COV_3D if full else (), mapped)):
        for n in names:
            if n in c:
                bad = np.flatnonzero(rows & ~np.isfinite(c[n]))
                assert not bad.size, (n, c["id"][bad][:5], c["role"][bad][:5])
    if full:
        C = np.empty((len(res), 3, 3))
        for n, (i, j) in zip(ALIGNMENT_COV, [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]):
            C[:, i, j] = C[:, j, i] = c[n]
        ev = np.linalg.eigvalsh(C[framed])
        assert (ev > -1e-9 * np.abs(ev).max()).all()


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("which", ["demo", "generated"])
def test_geodetic_rows_carry_the_geodetic_covariance(surveys, method, which):
    path = surveys[which]
    _, res = load_and_reduce(path, method)
    c = res.columns
    table = _geodetic_table(path)
    geo = np.isin(c["role"], ["station", "target", "control"])
    assert geo.sum() >= 3
    m_plan = np.array([table[b][0] for b in c["id"][geo]])
    m_H = np.array([table[b][1] for b in c["id"][geo]])
    k = _row_scale(res)[geo]
    np.testing.assert_allclose(c["cov_EE_mm2"][geo], m_plan ** 2, rtol=1e-12)
    np.testing.assert_allclose(c["cov_NN_mm2"][geo], m_plan ** 2, rtol=1e-12)
    np.testing.assert_allclose(c["cov_EN_mm2"][geo], 0.0, atol=0)
    np.testing.assert_allclose(c["mp_dX_mm"][geo], m_plan / k, rtol=1e-12)
    np.testing.assert_allclose(c["m_along_mm"][geo], m_plan / k, rtol=1e-12)
    np.testing.assert_allclose(c["mp_dZ_mm"][geo], m_H, rtol=1e-12)
    if method == "adjusted":
        np.testing.assert_allclose(c["c_XX_mm2"][geo], (m_plan / k) ** 2, rtol=1e-12)
        np.testing.assert_allclose(c["c_YY_mm2"][geo], (m_plan / k) ** 2, rtol=1e-12)
        np.testing.assert_allclose(c["c_ZZ_mm2"][geo], m_H ** 2, rtol=1e-12)
        for n in ("c_XY_mm2", "c_XZ_mm2", "c_YZ_mm2", "cov_EH_mm2", "cov_NH_mm2"):
            np.testing.assert_array_equal(c[n][geo], 0.0)
        np.testing.assert_allclose(c["cov_HH_mm2"][geo], m_H ** 2, rtol=1e-12)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("which", ["demo", "generated"])
def test_frames_only_rotate_the_covariance(surveys, method, which):
    _, res = load_and_reduce(surveys[which], method)
    c = res.columns
    k = _row_scale(res)
    rows = np.isfinite(k)
    map_trace = (c["cov_EE_mm2"] + c["cov_NN_mm2"])[rows]
    common_trace = (c["c_across_common_mm2"] + c["c_along_common_mm2"]) if \
        "c_across_common_mm2" in c else None
    if method == "adjusted":
        align_trace = (c["c_XX_mm2"] + c["c_YY_mm2"])[rows]
        np.testing.assert_allclose(common_trace[rows], align_trace, rtol=1e-9)
    else:       # across mp_dX, along m_along, uncorrelated
        align_trace = (c["mp_dX_mm"] ** 2 + c["m_along_mm"] ** 2)[rows]
    np.testing.assert_allclose(map_trace / k[rows] ** 2, align_trace, rtol=1e-9)
