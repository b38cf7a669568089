"""Validation of profileshift.statistics.significance on published real monitoring data.

The data live in ../shared/realdata (see SOURCES.txt there) and are not part
of the repository; the tests are skipped when the folder is absent.

* Hannover dam-crown congruence (AmirAbbasSaberi/Observation-Analysis, P002):
  pointwise T_i against 2 F_0.95(2, 292) = 6.053.
* DefAn-for-GNSS-networks sample (bbilgen, Konya, Bernese 5.2 SINEX): IWST
  with a translation datum, single-point test T / 3 against F_0.95(3, f1+f2)
  = 2.6049, local north/east/up displacements.
"""

from pathlib import Path

import numpy as np
import pyproj
import pytest

from profileshift.statistics import distributions as stats, significance as sg

REALDATA = Path(__file__).resolve().parents[1].parent / "shared" / "realdata"

pytestmark = pytest.mark.skipif(not REALDATA.is_dir(), reason="../shared/realdata is absent")

if REALDATA.is_dir():
    import realdata_readers as rr  # noqa: E402  (tests/ is on sys.path under pytest)


# ---------------------------------------------------------------------------
# Hannover dam crown
# ---------------------------------------------------------------------------

HANNOVER_T = {901: 1.195, 902: 0.733, 903: 0.158, 904: 0.614, 905: 0.882}
HANNOVER_CRIT = 6.053


@pytest.fixture(scope="module")
def hannover():
    base = REALDATA / "hannover_congruence"
    ids1, x1 = rr.read_points(base / "P002_Data_Koord1.dat")
    ids2, x2 = rr.read_points(base / "P002_Data_Koord2.dat")
    assert (ids1 == ids2).all()
    q1 = rr.read_lower_triangular(base / "P002_Data_Qxx1.dat")
    q2 = rr.read_lower_triangular(base / "P002_Data_Qxx2.dat")
    # coordinates in m -> differences in mm; s0 in mm; Q are cofactors
    res = sg.congruence_test(x1 * 1000.0, q1, 1.08, 146, x2 * 1000.0, q2, 1.01, 146, alpha=0.05)
    return ids1, res


def test_hannover_pointwise(hannover):
    ids, res = hannover
    for pid, t in zip(ids, res.points.statistic):
        assert abs(t - HANNOVER_T[pid]) <= 5e-4, (pid, t)
    assert abs(float(res.points.critical) - HANNOVER_CRIT) <= 5e-4
    assert res.points.distribution == "F" and res.points.dof == 292
    assert not res.points.moving.any()          # all stable, as published


def test_hannover_global(hannover):
    _, res = hannover
    # no published value for the standard global test (the student's report
    # fits a parabola instead); check consistency only
    assert res.global_rank == 10
    assert abs(res.global_critical - 10 * float(stats.f_ppf(0.95, 10, 292))) < 1e-9
    assert 0 < res.global_statistic < res.global_critical
    assert not res.global_moving


def test_hannover_pooled_close(hannover):
    # the pooled form s0^2 (Q1 + Q2) differs only slightly (s01 != s02)
    base = REALDATA / "hannover_congruence"
    _, x1 = rr.read_points(base / "P002_Data_Koord1.dat")
    _, x2 = rr.read_points(base / "P002_Data_Koord2.dat")
    q1 = rr.read_lower_triangular(base / "P002_Data_Qxx1.dat")
    q2 = rr.read_lower_triangular(base / "P002_Data_Qxx2.dat")
    res = sg.congruence_test(x1 * 1e3, q1, 1.08, 146, x2 * 1e3, q2, 1.01, 146, pooled=True)
    _, ref = hannover
    assert np.allclose(res.points.statistic, ref.points.statistic, rtol=0.15)
    assert not np.allclose(res.points.statistic, ref.points.statistic, rtol=1e-3)


# ---------------------------------------------------------------------------
# DefAn GNSS sample (Konya)
# ---------------------------------------------------------------------------

GEOCENTRIC_GRS80 = "+proj=geocent +ellps=GRS80 +units=m"


def ecef_to_enu_delta(d_mm, ref_xyz):
    """ECEF differences (mm) as local east, north, up (mm) at each reference point:
    PROJ's topocentric conversion of the two ends (it is affine, so the difference
    of the ends is the rotated difference)."""
    out = []
    for d, r in zip(np.asarray(d_mm, float), np.asarray(ref_xyz, float)):
        topo = pyproj.Transformer.from_pipeline(
            f"+proj=topocentric +ellps=GRS80 +X_0={float(r[0])!r} +Y_0={float(r[1])!r} +Z_0={float(r[2])!r}")
        e0, n0, u0 = topo.transform(*r)
        e1, n1, u1 = topo.transform(*(r + d / 1000.0))
        out.append([(e1 - e0) * 1000.0, (n1 - n0) * 1000.0, (u1 - u0) * 1000.0])
    return np.array(out)


@pytest.fixture(scope="module")
def defan():
    base = REALDATA / "defan_gnss_konya"
    e1 = rr.read_bernese_out(base / "F1_162080.OUT")
    e2 = rr.read_bernese_out(base / "F1_162090.OUT")
    lab1, _, c1 = rr.read_sinex(base / "F1_162080.SNX")
    lab2, _, c2 = rr.read_sinex(base / "F1_162090.SNX")
    rep = rr.read_defan_report(base / "Reporting_sample_output_extracted.txt")
    names = sorted(e1["coords"])
    assert names == sorted(e2["coords"])
    o1 = [lab1.index((n, c)) for n in names for c in "XYZ"]
    o2 = [lab2.index((n, c)) for n in names for c in "XYZ"]
    C1 = c1[np.ix_(o1, o1)]
    C2 = c2[np.ix_(o2, o2)]
    x1 = np.array([e1["coords"][n] for n in names])
    x2 = np.array([e2["coords"][n] for n in names])
    # DefAn: displacements from the printed (.OUT) coordinates, in mm;
    # cofactors Q = C / rms^2 from the SINEX covariances; pooled m0^2
    d = ((x2 - x1) * 1000.0).ravel()
    Qd = C1 / e1["rms"] ** 2 + C2 / e2["rms"] ** 2
    m02 = float(sg.pooled_variance(e1["rms"], e1["dof"], e2["rms"], e2["dof"])) * 1e6
    f = e1["dof"] + e2["dof"]
    G = sg.translation_datum(len(names), 3)
    dy, qy, _, iterations = sg.iwst(d, Qd, G, tol=0.1, zero=0.01)
    # component tests d_k^2 / (m0^2 q_kk) against F_0.95(1, f) decide stability
    comp = dy ** 2 / (m02 * np.diag(qy))
    unstable = (comp.reshape(-1, 3) > stats.f_ppf(0.95, 1, f)).any(axis=1)
    w = np.repeat(np.where(unstable, 0.0, 1.0), 3)
    dfin, qfin = sg.s_transformation(dy, qy, G, w)
    D = dfin.reshape(-1, 3)
    blocks = np.array([qfin[3 * i:3 * i + 3, 3 * i:3 * i + 3] for i in range(len(names))]) * m02
    res = sg.displacement_test(D, blocks, alpha=0.05, dof=f)
    enu = ecef_to_enu_delta(D, x1)
    return dict(names=names, rep=rep, D=D, res=res, enu=enu, iterations=iterations,
                unstable=unstable, f=f)


def test_defan_critical_value(defan):
    res = defan["res"]
    assert abs(float(res.critical) / 3 - defan["rep"]["critical"]) <= 5e-5
    assert defan["f"] == 245366 + 246994


def test_defan_iterations(defan):
    assert defan["iterations"] == defan["rep"]["iterations"] == 3


def test_defan_single_point_test(defan):
    rep = defan["rep"]["single"]
    res = defan["res"]
    for i, name in enumerate(defan["names"]):
        dx, dy, dz, norm, tval, status = rep[name]
        assert np.allclose(defan["D"][i], [dx, dy, dz], atol=5e-5), name
        assert abs(np.linalg.norm(defan["D"][i]) - norm) <= 5e-5, name
        assert abs(res.ratio[i] - tval) <= 5e-5, name
        assert bool(res.moving[i]) == (status == "unstable"), name
    assert defan["names"][0] == "OBJ1" and res.moving[0] and not res.moving[1:].any()
    assert defan["unstable"].tolist() == [True] + [False] * 6


def test_defan_local_displacements(defan):
    rep = defan["rep"]["local"]
    for i, name in enumerate(defan["names"]):
        dn, de, du, norm = rep[name]
        e, n, u = defan["enu"][i]
        assert abs(n - dn) <= 5e-5 and abs(e - de) <= 5e-5 and abs(u - du) <= 5e-5, name
        assert abs(np.linalg.norm(defan["enu"][i]) - norm) <= 5e-5, name


def test_defan_chi2_equivalent(defan):
    # with f ~ 4.9e5 the F test is the chi-square test to 4 decimals
    crit = float(stats.chi2_ppf(0.95, 3)) / 3
    assert abs(crit - defan["rep"]["critical"]) <= 5e-5


def test_geodetic_position_matches_bernese():
    # the .OUT file prints latitude/longitude of OBJ1: 38.0221973, 32.5055418 deg
    e1 = rr.read_bernese_out(REALDATA / "defan_gnss_konya" / "F1_162080.OUT")
    tr = pyproj.Transformer.from_crs(GEOCENTRIC_GRS80, "+proj=longlat +ellps=GRS80",
                                     always_xy=True)
    lon, lat, h = tr.transform(*e1["coords"]["OBJ1"])
    assert abs(lat - 38.0221973) < 1e-7
    assert abs(lon - 32.5055418) < 1e-7
    assert abs(h - 1204.57958) < 1e-4
