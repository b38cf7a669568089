"""Tests of profileshift.method.stereo against an exact forward model written here.

The forward model is independent of core/stereo.py: full rotation matrices,
collinearity projection, and the orientation corrections Fx, Fz taken as the
measured image of the point at infinity in the nominal axis direction,
levelled by the roll.
"""

import numpy as np
import pytest

from profileshift.input.errors import SurveyError
from profileshift.input.stereopair import read_stereopair_table
from profileshift.method.stereo import (
    intersect_stereopair,
    intersect_stereopair_approx,
    intersect_table,
    orientation_corrections,
    stereo_to_map,
    stereopair_accuracy,
    stereopair_accuracy_normal,
)

from stereo_forward import Camera, Rroll, Rx, Rz, make_pair, pair_kwargs  # noqa: F401,E402


def random_points(rng, n, B, Ymin=150.0, Ymax=500.0, half=0.08):
    Y = rng.uniform(Ymin, Ymax, n)
    X = B / 2 + rng.uniform(-half, half, n) * Y
    Z = rng.uniform(-half, half, n) * Y
    return np.column_stack([X, Y, Z])


# -- rigorous intersection -----------------------------------------------------


@pytest.mark.parametrize("method", ["midpoint", "left"])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_rigorous_recovers_points(method, seed):
    rng = np.random.default_rng(seed)
    B = rng.uniform(10, 40)
    left, right = make_pair(
        B, 100.0, 103.0, conv=rng.uniform(0, 0.06),
        yaw=rng.uniform(-0.03, 0.03, 2), tilt=rng.uniform(-0.05, 0.05, 2),
        roll=rng.uniform(-0.1, 0.1, 2), pp=rng.uniform(-0.2, 0.2, (2, 2)))
    P = random_points(rng, 200, B)
    x1, z1 = left.project(P)
    x2, z2 = right.project(P)
    X, Y, Z, gap = intersect_stereopair(x1, z1, x2, z2, B, 100.0, 103.0,
                                        method=method, return_gap=True,
                                        **pair_kwargs(left, right))
    np.testing.assert_allclose(np.column_stack([X, Y, Z]), P, rtol=0, atol=1e-9)
    assert np.all(gap < 1e-9)


def test_corrections_without_principal_point_split():
    """F lumped (no x0, z0 given): exact when the principal point is at the
    origin, and wrong only to second order when it is not."""
    rng = np.random.default_rng(7)
    B = 20.0
    P = random_points(rng, 100, B)
    left, right = make_pair(B, 100.0, 100.0, yaw=(0.01, -0.02),
                            tilt=(0.02, 0.01), roll=(0.05, -0.03))
    kw = pair_kwargs(left, right, with_pp=False)
    X, Y, Z = intersect_stereopair(*left.project(P), *right.project(P), B,
                                   100.0, 100.0, **kw)
    np.testing.assert_allclose(np.column_stack([X, Y, Z]), P, atol=1e-9)


def test_gap_measures_y_parallax():
    left, right = make_pair(20.0, 100.0, 100.0)
    P = np.array([[10.0, 300.0, 5.0]])
    x1, z1 = left.project(P)
    x2, z2 = right.project(P)
    # a y-parallax of dz mm on the right frame: the rays miss by ~ Y dz / f
    dz = 0.01
    *_, gap = intersect_stereopair(x1, z1, x2, z2 + dz, 20.0, 100.0, 100.0,
                                   return_gap=True)
    np.testing.assert_allclose(gap, 300.0 * dz / 100.0, rtol=1e-3)


def test_normal_case_closed_form():
    X, Y, Z = intersect_stereopair(4.0, -1.0, 1.0, -1.0, 15.0, 100.0, 100.0)
    np.testing.assert_allclose([X, Y, Z], [20.0, 500.0, -5.0], atol=1e-12)


def test_printed_rotation_sign():
    """A roll is a rotation: the printed Z' = x sin a - z cos a would flip z."""
    a = 0.2
    left, right = make_pair(20.0, 100.0, 100.0, roll=(a, a))
    P = np.array([[5.0, 300.0, 12.0]])
    x1, z1 = left.project(P)
    x2, z2 = right.project(P)
    X, Y, Z = intersect_stereopair_approx(x1, z1, x2, z2, 20.0, 100.0, 100.0,
                                          alpha1=a, alpha2=a)
    np.testing.assert_allclose([X[0], Y[0], Z[0]], P[0], atol=1e-9)
    # the printed sign (Z' = x sin a - z cos a) is a reflection, not a
    # rotation: with no roll at all it already turns Z upside down
    (xn,), (zn,) = make_pair(20.0, 100.0, 100.0)[0].project(P)
    Zp = (xn * np.sin(0.0) - zn * np.cos(0.0)) * Y / 100.0
    np.testing.assert_allclose(Zp, -P[0, 2], rtol=1e-9)
    Zp = (x1 * np.sin(a) - z1 * np.cos(a)) * Y / 100.0
    assert abs(Zp[0] - P[0, 2]) > 10.0


# -- orientation corrections ---------------------------------------------------


def test_corrections_relation():
    f, yaw, tilt = 100.0, 0.01, -0.02
    cam = Camera([0, 0, 0], f, yaw=yaw, tilt=tilt, x0=0.05, z0=-0.03)
    Fx, Fz = cam.corrections()
    ex = orientation_corrections(f, yaw, tilt, x0_mm=0.05, z0_mm=-0.03)
    lin = orientation_corrections(f, yaw, tilt, x0_mm=0.05, z0_mm=-0.03,
                                  exact=False)
    np.testing.assert_allclose(ex, [Fx, Fz], atol=1e-12)
    # first order: F = x0 + f yaw, z0 + f tilt; the rest is third order
    assert abs(lin[0] - Fx) < f * (abs(yaw) ** 3 + abs(yaw) * tilt ** 2)
    assert abs(lin[1] - Fz) < f * abs(tilt) ** 3
    # signs: axis turned left -> the nominal direction images to the right
    assert Fx > 0.05 and Fz < -0.03


# -- approximate working formulas ----------------------------------------------


def test_approx_exact_for_roll_and_principal_point():
    rng = np.random.default_rng(11)
    B = 20.0
    P = random_points(rng, 100, B)
    left, right = make_pair(B, 100.0, 98.0, roll=(0.1, -0.05),
                            pp=((0.1, -0.2), (-0.15, 0.05)))
    kw = pair_kwargs(left, right)
    X, Y, Z = intersect_stereopair_approx(
        *left.project(P), *right.project(P), B, 100.0, 98.0,
        **{k: kw[k] for k in ("alpha1", "alpha2", "Fx1", "Fz1", "Fx2", "Fz2")})
    np.testing.assert_allclose(np.column_stack([X, Y, Z]), P, atol=1e-9)


def _approx_error_ratio(theta, rng_seed=5):
    """Max relative error of the approximate formulas, and its ratio to the
    first-order prediction Y theta (x1^2 + x2^2 + z1^2 + z2^2) / (f p)."""
    rng = np.random.default_rng(rng_seed)
    B, f = 20.0, 100.0
    P = random_points(rng, 400, B, half=0.1)
    left, right = make_pair(B, f, f, yaw=(theta, -theta), tilt=(theta, theta),
                            roll=(0.02, -0.02))
    kw = pair_kwargs(left, right)
    x1, z1 = left.project(P)
    x2, z2 = right.project(P)
    X, Y, Z = intersect_stereopair_approx(
        x1, z1, x2, z2, B, f, f,
        **{k: kw[k] for k in ("alpha1", "alpha2", "Fx1", "Fz1", "Fx2", "Fz2")})
    err = np.linalg.norm(np.column_stack([X, Y, Z]) - P, axis=1)
    scale = P[:, 1] * theta * (x1**2 + x2**2 + z1**2 + z2**2) / (f * (x1 - x2))
    return np.max(err / P[:, 1]), np.max(err / scale)


def test_approx_error_grows_linearly_with_the_angles():
    runs = [_approx_error_ratio(t) for t in (0.5e-3, 1e-3, 2e-3, 4e-3)]
    e = np.array([r[0] for r in runs])
    # first order in the angle: doubling the angle doubles the error
    np.testing.assert_allclose(e[1:] / e[:-1], 2.0, rtol=0.05)
    # and its size is the predicted theta * r^2 / (f p) (measured: 1.21 max)
    for _, worst in runs:
        assert 0.8 < worst < 1.6


# -- accuracy: full propagation vs Monte Carlo --------------------------------

SIG = dict(m_B=0.01, m_f=0.05, m_x=0.005, m_z=0.005, m_alpha=2e-4,
           m_Fx=0.01, m_Fz=0.01)


def _monte_carlo(x1, z1, x2, z2, B, f1, f2, kw, sig, m_p, method, n, rng):
    def noise(s):
        return rng.normal(0.0, s, n) if s else 0.0

    p = x1 - x2
    x1n = x1 + noise(sig["m_x"])
    x2n = x1n - (p + noise(m_p)) if m_p is not None else x2 + noise(sig["m_x"])
    kwn = dict(kw)
    kwn.update(alpha1=kw["alpha1"] + noise(sig["m_alpha"]),
               alpha2=kw["alpha2"] + noise(sig["m_alpha"]),
               Fx1=kw["Fx1"] + noise(sig["m_Fx"]),
               Fx2=kw["Fx2"] + noise(sig["m_Fx"]),
               Fz1=kw["Fz1"] + noise(sig["m_Fz"]),
               Fz2=kw["Fz2"] + noise(sig["m_Fz"]))
    X, Y, Z = intersect_stereopair(
        x1n, z1 + noise(sig["m_z"]), x2n, z2 + noise(sig["m_z"]),
        B + noise(sig["m_B"]), f1 + noise(sig["m_f"]), f2 + noise(sig["m_f"]),
        method=method, **kwn)
    return np.array([X.std(ddof=1), Y.std(ddof=1), Z.std(ddof=1)])


GEOMETRIES = {
    "normal": dict(conv=0.0, yaw=(0, 0), tilt=(0, 0), roll=(0, 0)),
    "convergent_tilted": dict(conv=0.04, yaw=(0.01, -0.005),
                              tilt=(0.03, 0.02), roll=(0.05, -0.03)),
}


@pytest.mark.parametrize("geometry", sorted(GEOMETRIES))
@pytest.mark.parametrize("method", ["midpoint", "left"])
@pytest.mark.parametrize("m_p", [None, 0.004])
def test_full_propagation_matches_monte_carlo(geometry, method, m_p):
    rng = np.random.default_rng(2024)
    B, f1, f2 = 16.5, 100.0, 100.0
    left, right = make_pair(B, f1, f2, **GEOMETRIES[geometry])
    kw = pair_kwargs(left, right, with_pp=False)
    for P in ([8.25, 300.0, 20.0], [-20.0, 250.0, -25.0], [30.0, 450.0, 5.0]):
        (x1,), (z1,) = left.project(P)
        (x2,), (z2,) = right.project(P)
        mc = _monte_carlo(x1, z1, x2, z2, B, f1, f2, kw, SIG, m_p, method,
                          40000, rng)
        full = np.array(stereopair_accuracy(x1, z1, x2, z2, B, f1, f2, m_p=m_p,
                                            method=method, **SIG, **kw))
        np.testing.assert_allclose(full, mc, rtol=0.03)


# -- accuracy: the printed simplified form (7) --------------------------------


def _normal_point(x1, z, p, B=16.5, f=100.0):
    return x1, z, x1 - p, B, f


def test_normal_analytic_equals_numeric_jacobian():
    """Re-derived (3)-(5) = the numerical Jacobian of the N-form, normal case
    (the F terms to first order in x/f, as the print's Y' = f)."""
    for x1, z, p in [(11.0, 5.5, 5.5), (-4.0, 3.0, 2.0), (1.0, -8.0, 6.0)]:
        args = _normal_point(x1, z, p)
        kw = dict(SIG, m_Fx=0.0, m_Fz=0.0)
        for m_p in (None, 0.004):
            full = stereopair_accuracy(x1, z, x1 - p, z, args[3], 100.0, 100.0,
                                       m_p=m_p, method="left", **kw)
            ana = stereopair_accuracy_normal(*args, m_p=m_p, **kw)
            np.testing.assert_allclose(ana, full, rtol=1e-6)
        fullF = stereopair_accuracy(x1, z, x1 - p, z, args[3], 100.0, 100.0,
                                    m_p=0.004, method="left", m_Fx=0.01,
                                    m_Fz=0.01)
        anaF = stereopair_accuracy_normal(*args, m_p=0.004, m_Fx=0.01,
                                          m_Fz=0.01)
        # the rigorous rays also turn Y' with the angles in F: O(x/f) here
        np.testing.assert_allclose(anaF, fullF, rtol=0.01)


def test_simplified_form7_versus_full():
    """How far the simplified (7) is from the full propagation, measured.

    Blyumin's one-point case x1 = l/2 = 2p, x2 = p, z = l/2 with a 22 mm frame,
    f = 100 mm, Y = 300 m (B = 16.5 m)."""
    x1, z, p = 11.0, 11.0, 5.5
    args = _normal_point(x1, z, p)
    full = np.array(stereopair_accuracy(x1, z, x1 - p, z, 16.5, 100.0, 100.0,
                                        m_p=0.004, method="left", **SIG))
    simp = np.array(stereopair_accuracy_normal(*args, m_p=0.004, **SIG,
                                               form="simplified"))
    printed = np.array(stereopair_accuracy_normal(*args, m_p=0.004, **SIG,
                                                  form="printed"))
    # at the author's own geometry the printed constants are the re-derived ones
    np.testing.assert_allclose(printed, simp, rtol=1e-12)
    # (7) drops m_B, m_f and the roll: with these errors it underestimates
    ratio = simp / full
    assert np.all(ratio < 1.0)
    np.testing.assert_allclose(ratio, [0.903, 0.882, 0.923], atol=0.002)
    # with only the kept sources it is the full propagation up to O(x/f)
    kept = dict(m_x=0.005, m_z=0.005, m_Fx=0.01, m_Fz=0.01)
    full_k = np.array(stereopair_accuracy(x1, z, x1 - p, z, 16.5, 100.0, 100.0,
                                          m_p=0.004, method="left", **kept))
    simp_k = np.array(stereopair_accuracy_normal(*args, m_p=0.004, **kept,
                                                 form="simplified"))
    np.testing.assert_allclose(simp_k, full_k, rtol=0.01)


def test_printed_constant_five_off_the_authors_geometry():
    """The printed 5 m_Fx^2 in m_X stands for (x1^2 + x2^2)/p^2; at the frame
    centre (x1 = p/2, x2 = -p/2) that is 0.5, so the printed m_X is too big."""
    x1, z, p = 2.75, 2.0, 5.5
    args = _normal_point(x1, z, p)
    kw = dict(m_x=0.0, m_z=0.0, m_Fx=0.01, m_Fz=0.0)
    simp = np.array(stereopair_accuracy_normal(*args, m_p=0.0, **kw,
                                               form="simplified"))
    printed = np.array(stereopair_accuracy_normal(*args, m_p=0.0, **kw,
                                                  form="printed"))
    np.testing.assert_allclose(printed[0] / simp[0], np.sqrt(5 / 0.5), rtol=1e-9)
    np.testing.assert_allclose(printed[1:], simp[1:], rtol=1e-12)


def test_form7_m_Z_for_the_midpoint_method():
    """(7) follows the N-form: Z from the left ray alone.  The midpoint uses
    both rays, so the m_z term of m_Z is 1/sqrt(2) of (7)'s."""
    x1, z, p = 11.0, 11.0, 5.5
    args = _normal_point(x1, z, p)
    mid = stereopair_accuracy(x1, z, x1 - p, z, 16.5, 100.0, 100.0,
                              m_p=0.0, m_z=0.005, method="midpoint")
    simp = stereopair_accuracy_normal(*args, m_p=0.0, m_z=0.005,
                                      form="simplified")
    np.testing.assert_allclose(mid[2] / simp[2], 1 / np.sqrt(2), rtol=1e-3)


def test_form7_on_a_convergent_pair():
    """(7) is a normal-case formula.  Fed the raw coordinates of a convergent
    pair (x1 - x2 is then not B f / Y) it is off by factors of 2 to 500; fed
    the normal-case (pre-transformed) coordinates of the same points, it
    keeps within 0.80-0.99 of the full propagation (it drops m_B, m_f and the
    roll), and the re-derived full normal form (3)-(5) within 4 %."""
    B, f = 16.5, 100.0
    left, right = make_pair(B, f, f, **GEOMETRIES["convergent_tilted"])
    kw = pair_kwargs(left, right, with_pp=False)
    nl, nr = make_pair(B, f, f)
    for P in ([8.25, 300.0, 20.0], [-20.0, 250.0, -25.0], [30.0, 450.0, 5.0]):
        (x1,), (z1,) = left.project(P)
        (x2,), (z2,) = right.project(P)
        (u1,), (w1,) = nl.project(P)
        (u2,), _ = nr.project(P)
        full = np.array(stereopair_accuracy(x1, z1, x2, z2, B, f, f, m_p=0.004,
                                            method="left", **SIG, **kw))
        raw = np.array(stereopair_accuracy_normal(x1, z1, x2, B, f, m_p=0.004,
                                                  **SIG, form="simplified"))
        simp = np.array(stereopair_accuracy_normal(u1, w1, u2, B, f, m_p=0.004,
                                                   **SIG, form="simplified"))
        norm = np.array(stereopair_accuracy_normal(u1, w1, u2, B, f, m_p=0.004,
                                                   **SIG, form="full"))
        assert np.all(raw / full > 1.8)
        assert np.all((simp / full > 0.80) & (simp / full < 0.99))
        np.testing.assert_allclose(norm / full, 1.0, atol=0.04)


# -- georeferencing ------------------------------------------------------------


def test_stereo_to_map_axes():
    # base toward east: X east, Y (optical axis) north
    E, N, H = stereo_to_map(3.0, 100.0, -2.0, 1000.0, 5000.0, 200.0, 90.0,
                            instrument_height_m=1.5)
    np.testing.assert_allclose([E, N, H], [1003.0, 5100.0, 199.5], atol=1e-9)
    # base toward north: Y points west
    E, N, H = stereo_to_map(0.0, 100.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    np.testing.assert_allclose([E, N], [-100.0, 0.0], atol=1e-9)


def test_stereo_to_map_azimuths_and_convergence():
    rng = np.random.default_rng(3)
    az = rng.uniform(0, 360, 50)
    conv = rng.uniform(-0.1, 0.1, 50)
    d = rng.uniform(10, 500, 50)
    E, N, _ = stereo_to_map(0.0, d, 0.0, 0.0, 0.0, 0.0, az, convergence=conv)
    got = np.degrees(np.arctan2(E, N)) % 360
    want = (az - 90.0 + np.degrees(conv)) % 360
    np.testing.assert_allclose((got - want + 180) % 360 - 180, 0, atol=1e-9)
    np.testing.assert_allclose(np.hypot(E, N), d, rtol=1e-12)
    E, N, _ = stereo_to_map(d, 0.0, 0.0, 0.0, 0.0, 0.0, az)
    np.testing.assert_allclose(np.degrees(np.arctan2(E, N)) % 360, az % 360,
                               atol=1e-9)


# -- table reader --------------------------------------------------------------


def _write(tmp_path, text, name="pair.csv"):
    fn = tmp_path / name
    fn.write_text(text, encoding="utf-8")
    return fn


def test_read_table_and_intersect(tmp_path):
    fn = _write(tmp_path, "id,x1_mm,z1_mm,x2_mm,z2_mm,p_mm,note\n"
                          "A,4,-1,1,-1,3,ok\n"
                          "B,2,1,,1,1,parallax only\n"
                          "\n")
    t = read_stereopair_table(fn, base_m=15.0, f1_mm=100.0)
    assert t.ids == ["A", "B"]
    np.testing.assert_allclose(t.x2_mm, [1.0, 1.0])
    np.testing.assert_allclose(t.p_mm, [3.0, 1.0])
    X, Y, Z = intersect_table(t)
    np.testing.assert_allclose(Y, [500.0, 1500.0])
    np.testing.assert_allclose(X, [20.0, 30.0])


@pytest.mark.parametrize("text, row, column", [
    ("id,x1_mm,z1_mm,x2_mm\nA,1,2,3\n", 1, "z2_mm"),
    ("id,x1_mm,z1_mm,x2_mm,z2_mm\nA,1,2,3,4\nB,1,2,x,4\n", 3, "x2_mm"),
    ("id,x1_mm,z1_mm,x2_mm,z2_mm\nA,1,2,3,4\nA,1,2,3,4\n", 3, "id"),
    ("id,x1_mm,z1_mm,x2_mm,z2_mm\nA,1,,3,4\n", 2, "z1_mm"),
    ("id,x1_mm,z1_mm,x2_mm,z2_mm,p_mm\nA,4,2,3,4,1.5\n", 2, "p_mm"),
    ("id,x1_mm,z1_mm,x2_mm,z2_mm,p_mm\nA,4,2,,4,\n", 2, "x2_mm"),
    ("id,x1_mm,z1_mm,x2_mm,z2_mm\nA,1,2,3,nan\n", 2, "z2_mm"),
    ("id,x1_mm,z1_mm,x2_mm,z2_mm\nA,1,2,3,4,5\n", 2, None),
])
def test_read_table_errors_name_file_row_column(tmp_path, text, row, column):
    fn = _write(tmp_path, text)
    with pytest.raises(SurveyError) as info:
        read_stereopair_table(fn)
    err = info.value
    assert err.file.endswith("pair.csv") and err.row == row
    assert err.column == column
    msg = str(err)
    assert "pair.csv" in msg and f"row {row}" in msg
    if column is not None:
        assert f"column {column}" in msg
    assert "\n" not in msg


def test_read_table_empty_and_unknown_keyword(tmp_path):
    with pytest.raises(SurveyError, match="row 1"):
        read_stereopair_table(_write(tmp_path, ""))
    with pytest.raises(SurveyError, match="no data rows"):
        read_stereopair_table(_write(tmp_path, "id,x1_mm,z1_mm,x2_mm,z2_mm\n"))
    with pytest.raises(TypeError):
        read_stereopair_table(_write(tmp_path, "id\n"), alpha=0.1)
