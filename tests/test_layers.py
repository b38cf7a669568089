"""core/layers.py (numpy geometry of the layers) and core/styles.py (QML)."""

import math
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from profileshift.outputs import layers as L
from profileshift.outputs import styles


def test_layers_is_numpy_only():
    code = ("import sys, profileshift.outputs.layers, profileshift.outputs.styles; "
            "bad = [m for m in ('shapely', 'geopandas', 'pyogrio', 'matplotlib', 'pyproj', "
            "'pandas') if m in sys.modules]; print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_vector_lines_end_points():
    E, N = np.array([100.0, 200.0]), np.array([5000.0, 5100.0])
    dE, dN = np.array([12.5, -3.0]), np.array([-7.0, 40.0])
    v = L.vector_lines(E, N, dE, dN, 250.0)
    assert v.shape == (2, 2, 2)
    np.testing.assert_allclose(v[:, 0], np.column_stack([E, N]), atol=1e-9)
    np.testing.assert_allclose(v[:, 1, 0], E + 250.0 * dE / 1000.0, atol=1e-9)
    np.testing.assert_allclose(v[:, 1, 1], N + 250.0 * dN / 1000.0, atol=1e-9)
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError):
            L.vector_lines(E, N, dE, dN, bad)


def _is_125(x):
    m = x / 10.0 ** math.floor(math.log10(x) + 1e-9)
    return any(abs(m - c) < 1e-9 for c in (1.0, 2.0, 5.0))


@settings(max_examples=200, deadline=None)
@given(st.floats(1.0, 1e5), st.floats(0.01, 5e4), st.integers(2, 30), st.integers(0, 2 ** 31))
def test_choose_exaggeration_draws_largest_shift_at_5_to_10_percent(size, dmax, n, seed):
    rng = np.random.default_rng(seed)
    E = 400000 + rng.uniform(0, size, n)
    N = 5000000 + rng.uniform(0, size, n)
    E[0], E[1] = 400000, 400000 + size
    d = rng.uniform(0, dmax, n)
    d[0] = dmax
    x = L.choose_exaggeration(E, N, d)
    assert _is_125(x)
    extent = max(np.ptp(E), np.ptp(N), 10.0)
    frac = x * dmax / 1000.0 / extent
    # nearest 1-2-5 number to 7 %: within a factor sqrt(2.5) of it
    assert 0.07 / math.sqrt(2.5) - 1e-9 <= frac <= 0.07 * math.sqrt(2.5) + 1e-9


def test_choose_exaggeration_degenerate():
    assert L.choose_exaggeration([1, 2], [1, 2], [0.0, np.nan]) == 1.0
    assert L.choose_exaggeration([1.0], [1.0], [10.0]) > 0


@settings(max_examples=150, deadline=None)
@given(st.floats(0.01, 100.0), st.floats(0.01, 100.0), st.floats(-0.99, 0.99),
       st.floats(1.0, 1000.0), st.sampled_from([None, 0.95, 0.683]))
def test_error_ellipses_against_covariance(sE, sN, rho, ex, conf):
    cee, cnn, cen = sE ** 2, sN ** 2, rho * sE * sN
    Q = np.array([[cee, cen], [cen, cnn]])
    rings, a, b, az = L.error_ellipses([1000.0], [2000.0], [cee], [cen], [cnn], ex,
                                       confidence=conf, n_vertices=48)
    assert rings.shape == (1, 49, 2)
    np.testing.assert_array_equal(rings[0, 0], rings[0, -1])          # closed ring
    k2 = 1.0 if conf is None else -2.0 * math.log(1.0 - conf)       # chi2(2) quantile
    # every vertex lies on p' Q^-1 p = k^2 (p: true-size mm offset from the tip)
    p = (rings[0] - [1000.0, 2000.0]) * 1000.0 / ex
    q = np.einsum("ij,jk,ik->i", p, np.linalg.inv(Q), p)
    # vertices are stored as absolute map metres: their float64 rounding (eps * 2000 m)
    # moves a vertex by d mm true size, and q by about 2 d / b relative on a thin ellipse
    d = 4 * np.finfo(float).eps * 2000.0 * 1000.0 / ex
    # and inverting Q in this test costs eps * cond(Q) relative
    tol = 1e-9 + 2 * d / (b[0] / math.sqrt(k2)) + 8 * np.finfo(float).eps * np.linalg.cond(Q)
    np.testing.assert_allclose(q, k2, rtol=tol)
    # axes: eigenvalues of Q; major axis along the eigenvector of the larger one
    w, V = np.linalg.eigh(Q)
    # a backward-stable eigen solver errs by about eps * |Q| in absolute terms, so on a
    # thin ellipse the minor axis has a large relative error (both solvers do)
    np.testing.assert_allclose([a[0] ** 2, b[0] ** 2], [k2 * w[1], k2 * w[0]], rtol=1e-9,
                               atol=16 * np.finfo(float).eps * k2 * w[1])
    assert 0.0 <= az[0] < 180.0
    if w[1] - w[0] > 1e-6 * w[1]:
        u = np.array([math.sin(math.radians(az[0])), math.cos(math.radians(az[0]))])
        assert abs(abs(u @ V[:, 1]) - 1.0) < 1e-6


def test_error_ellipse_orientation_examples():
    # variance larger in E: major axis east-west (azimuth 90)
    _, a, b, az = L.error_ellipses([0.0], [0.0], [4.0], [0.0], [1.0], 1.0)
    assert (a[0], b[0], az[0]) == pytest.approx((2.0, 1.0, 90.0))
    # positive correlation of E and N: major axis to the north-east (45)
    _, a, b, az = L.error_ellipses([0.0], [0.0], [2.0], [1.0], [2.0], 1.0)
    assert az[0] == pytest.approx(45.0)
    # non-finite covariance: NaN ring, NaN axes
    r, a, b, az = L.error_ellipses([0.0], [0.0], [np.nan], [0.0], [1.0], 1.0)
    assert np.isnan(r).all() and np.isnan(a[0])


def test_variance_along():
    assert L.variance_along(4.0, 0.0, 1.0, 90.0) == pytest.approx(4.0)
    assert L.variance_along(4.0, 0.0, 1.0, 0.0) == pytest.approx(1.0)
    assert L.variance_along(2.0, 1.0, 2.0, 45.0) == pytest.approx(3.0)


def test_alignment_and_profile_lines_from_demo_meta():
    from profileshift import demo_survey_path
    from profileshift.commands.run import load_and_reduce
    survey, res = load_and_reduce(demo_survey_path())
    coords, attrs = L.alignment_lines(res.meta)
    assert attrs["id"] == ["A1", "A2"]
    bm = survey.benchmarks
    bi = survey.benchmark_index()
    for j, a in enumerate(survey.alignments):
        np.testing.assert_allclose(coords[j, 0], [bm.E[bi[a.station]], bm.N[bi[a.station]]])
        np.testing.assert_allclose(coords[j, 1], [bm.E[bi[a.target]], bm.N[bi[a.target]]])
        g = math.hypot(*(coords[j, 1] - coords[j, 0]))
        assert attrs["grid_length_m"][j] == pytest.approx(g)
        assert attrs["length_m"][j] == pytest.approx(g / attrs["grid_scale"][j])
        az = math.degrees(math.atan2(*(coords[j, 1] - coords[j, 0]))) % 360
        assert attrs["azimuth_deg"][j] == pytest.approx(az)
        assert attrs["true_azimuth_deg"][j] == pytest.approx(
            (az + attrs["convergence_deg"][j]) % 360)
    pc, pa = L.profile_lines(res.meta)
    assert pa["id"] == ["P1"] and pa["first"] == ["R1"] and pa["last"] == ["R12"]
    np.testing.assert_allclose(pc[0, 0], [bm.E[bi["R1"]], bm.N[bi["R1"]]])


def test_convergence_sign_true_azimuth():
    """true azimuth = grid azimuth + convergence (checked against pyproj directly)."""
    pyproj = pytest.importorskip("pyproj")
    from profileshift.input.crs import site_report
    t = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32635", always_xy=True)
    e0, n0 = t.transform(28.0, 49.0)
    e1, n1 = t.transform(28.0, 49.001)             # true north from the point
    grid_az_of_true_north = math.degrees(math.atan2(e1 - e0, n1 - n0))
    g = site_report("EPSG:32635", [e0], [n0])["convergence_deg"]
    assert (grid_az_of_true_north + g) == pytest.approx(0.0, abs=1e-4)


# ---- styles -------------------------------------------------------------------

@pytest.mark.parametrize("name", L.LAYER_NAMES)
def test_qml_files_are_qgis_styles(name):
    root = ET.fromstring(styles.read_qml(name))
    assert root.tag == "qgis"
    r = root.find("renderer-v2")
    assert r is not None
    geom = {"benchmarks": "0", "vectors": "1", "alignments": "1", "profiles": "1",
            "ellipses": "2"}[name]
    assert root.findtext("layerGeometryType") == geom


def test_vector_style_graduated_arrows_fitted_to_data():
    root = ET.fromstring(styles.qml("vectors", [3.0, 48.0, 270.0, np.nan]))
    r = root.find("renderer-v2")
    assert r.get("type") == "graduatedSymbol" and r.get("attr") == "d_horizontal_mm"
    ranges = r.findall("ranges/range")
    lows = [float(x.get("lower")) for x in ranges]
    ups = [float(x.get("upper")) for x in ranges]
    assert lows[0] == 0 and ups[-1] >= 270 and lows == sorted(lows)
    assert all(u == l2 for u, l2 in zip(ups[:-1], lows[1:]))
    assert {x.get("class") for x in root.iter("layer")} >= {"ArrowLine"}


def test_labels_show_id_and_shift():
    root = ET.fromstring(styles.read_qml("benchmarks"))
    assert root.get("labelsEnabled") == "1"
    f = root.find("labeling/settings/text-style").get("fieldName")
    assert '"id"' in f and "d_horizontal_mm" in f and "mm" in f
    ell = ET.fromstring(styles.read_qml("ellipses"))
    props = {p.get("k"): p.get("v") for p in ell.iter("prop")}
    assert props["style"] == "no"                                   # outline only


def test_class_breaks():
    # step = the 1-2-5 number at or above max/5: 270/5 = 54 -> 100, 42/5 = 8.4 -> 10
    assert styles.class_breaks([0.0, 270.0]) == [0, 100, 200, 300, 400, 500]
    assert styles.class_breaks([1.0, 9.0, 42.0]) == [0, 10, 20, 30, 40, 50]
    assert styles.class_breaks([0.0, 3.1]) == [0, 1, 2, 3, 4, 5]
    assert styles.class_breaks([]) == [0, 1, 2, 3, 4, 5]
