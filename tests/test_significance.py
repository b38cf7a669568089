"""Synthetic tests of profileshift.statistics.significance."""

import math

import numpy as np
import pytest

from profileshift.statistics import distributions as stats, significance as sg


def _random_cov(rng, n, p):
    a = rng.normal(size=(n, p, p))
    return a @ np.swapaxes(a, 1, 2) + 0.1 * np.eye(p)


def test_quadratic_form_matches_inverse():
    rng = np.random.default_rng(1)
    Q = _random_cov(rng, 20, 3)
    d = rng.normal(size=(20, 3))
    ref = np.array([d[i] @ np.linalg.inv(Q[i]) @ d[i] for i in range(20)])
    assert np.allclose(sg.quadratic_form(d, Q), ref, rtol=1e-12)
    assert np.allclose(sg.quadratic_form(d, Q, pinv=True), ref, rtol=1e-9)


def test_displacement_test_chi2_and_f():
    d = np.array([[2.0, 0.0], [0.0, 3.0]])
    Q = np.array([np.eye(2), np.eye(2)])
    r = sg.displacement_test(d, Q, alpha=0.05)
    assert r.distribution == "chi2" and np.isinf(r.dof)
    assert abs(float(r.critical) - 5.9915) < 5e-5
    assert np.allclose(r.p_value, np.exp(-r.statistic / 2), rtol=1e-13)   # chi2(2)
    assert r.moving.tolist() == [False, True]
    r = sg.displacement_test(d, Q, alpha=0.05, dof=292)
    assert r.distribution == "F"
    assert abs(float(r.critical) - 6.053) < 5e-4
    assert np.allclose(r.ratio, r.statistic / 2)
    assert np.allclose(r.p_value, stats.f_sf(r.statistic / 2, 2, 292), rtol=1e-13)


def test_displacement_test_size_by_simulation():
    # under H0 the rejection rate equals alpha (Monte Carlo, 3 sigma band)
    rng = np.random.default_rng(7)
    n, p, alpha = 20000, 3, 0.05
    Q = _random_cov(rng, 1, p)[0]
    L = np.linalg.cholesky(Q)
    d = rng.normal(size=(n, p)) @ L.T
    r = sg.displacement_test(d, np.broadcast_to(Q, (n, p, p)), alpha=alpha)
    rate = r.moving.mean()
    assert abs(rate - alpha) < 3 * math.sqrt(alpha * (1 - alpha) / n)


def test_mdd_power_by_simulation():
    rng = np.random.default_rng(11)
    Q = np.array([[4.0, 1.0], [1.0, 1.0]])
    mdd, u = sg.minimal_detectable_displacement(Q, alpha=0.05, beta=0.2, return_direction=True)
    w, v = np.linalg.eigh(Q)
    lam0 = float(stats.noncentrality(2, 0.05, 0.2))
    assert abs(float(mdd) - math.sqrt(lam0 * w[-1])) < 1e-12
    assert abs(abs(float(u @ v[:, -1])) - 1) < 1e-12
    n = 20000
    L = np.linalg.cholesky(Q)
    d = float(mdd) * u + rng.normal(size=(n, 2)) @ L.T
    rate = sg.displacement_test(d, np.broadcast_to(Q, (n, 2, 2))).moving.mean()
    assert abs(rate - 0.8) < 3 * math.sqrt(0.16 / n)


def test_error_ellipse_axes_and_azimuth():
    # major axis along azimuth 30 deg (clockwise from north, in E-N)
    az = math.radians(30.0)
    u = np.array([math.sin(az), math.cos(az)])       # (E, N) of the major axis
    v = np.array([math.cos(az), -math.sin(az)])
    Q = 9.0 * np.outer(u, u) + 1.0 * np.outer(v, v)
    a, b, azd = sg.error_ellipse(Q, conf=None)
    assert abs(a - 3.0) < 1e-12 and abs(b - 1.0) < 1e-12 and abs(azd - 30.0) < 1e-10
    a95, b95, _ = sg.error_ellipse(Q, conf=0.95)
    k = math.sqrt(-2 * math.log(0.05))                # chi2_0.95(2) = -2 ln 0.05
    assert abs(a95 - 3 * k) < 1e-10 and abs(b95 - k) < 1e-10
    a_f, _, _ = sg.error_ellipse(Q, conf=0.95, dof=10)
    assert abs(a_f - 3 * math.sqrt(2 * float(stats.f_ppf(0.95, 2, 10)))) < 1e-10
    # azimuth 150 (negative correlation) and the E/N axes
    Q2 = 9.0 * np.outer(v, v) + 1.0 * np.outer(u, u)
    assert abs(sg.error_ellipse(Q2, conf=None)[2] - 120.0) < 1e-10
    stack = np.array([np.diag([1.0, 4.0]), np.diag([4.0, 1.0])])
    assert np.allclose(sg.error_ellipse(stack, conf=None)[2], [0.0, 90.0])


def test_congruence_blocks_and_full_agree_without_correlation():
    rng = np.random.default_rng(3)
    n, p = 4, 2
    b1, b2 = _random_cov(rng, n, p), _random_cov(rng, n, p)
    full1 = np.zeros((n * p, n * p))
    full2 = np.zeros((n * p, n * p))
    for i in range(n):
        full1[2 * i:2 * i + 2, 2 * i:2 * i + 2] = b1[i]
        full2[2 * i:2 * i + 2, 2 * i:2 * i + 2] = b2[i]
    x1 = rng.normal(size=(n, p))
    x2 = x1 + rng.normal(size=(n, p))
    r1 = sg.congruence_test(x1, b1, 1.2, 30, x2, b2, 0.9, 40)
    r2 = sg.congruence_test(x1, full1, 1.2, 30, x2, full2, 0.9, 40)
    assert np.allclose(r1.points.statistic, r2.points.statistic)
    assert abs(r1.global_statistic - r2.global_statistic) < 1e-9
    assert abs(r1.global_statistic - r1.points.statistic.sum()) < 1e-9
    assert r1.dof == 70 and r1.global_rank == 8
    ref = [(x2 - x1)[i] @ np.linalg.solve(1.44 * b1[i] + 0.81 * b2[i], (x2 - x1)[i]) for i in range(n)]
    assert np.allclose(r1.points.statistic, ref)


def test_s_transformation_translation():
    rng = np.random.default_rng(5)
    n = 5
    d = rng.normal(size=3 * n)
    Q = _random_cov(rng, 1, 3 * n)[0]
    G = sg.translation_datum(n, 3)
    w = np.array([1, 1, 1, 1, 0] * 3, dtype=float).reshape(3, n).T.ravel()
    ds, qs = sg.s_transformation(d, Q, G, w)
    D = ds.reshape(n, 3)
    assert np.allclose(D[:4].mean(axis=0), 0.0, atol=1e-12)
    assert np.allclose(D - d.reshape(n, 3), (D - d.reshape(n, 3))[0], atol=1e-12)  # pure shift
    assert np.allclose(G @ np.diag(w) @ qs, 0.0, atol=1e-10)
    # path independence: S_w S_1 = S_w
    d1, q1 = sg.s_transformation(d, Q, G)
    ds2, qs2 = sg.s_transformation(d1, q1, G, w)
    assert np.allclose(ds, ds2) and np.allclose(qs, qs2)


def test_iwst_finds_the_moved_point():
    rng = np.random.default_rng(9)
    n = 8
    d = rng.normal(scale=0.05, size=(n, 3)) + np.array([0.3, -0.2, 0.1])   # common shift
    d[2] += [5.0, -4.0, 2.0]                                                # point 2 moved
    Q = np.eye(3 * n)
    ds, _, w, it = sg.iwst(d.ravel(), Q, sg.translation_datum(n, 3), tol=1e-4, zero=1e-6)
    D = ds.reshape(n, 3)
    big = np.linalg.norm(D, axis=1)
    assert np.argmax(big) == 2 and big[2] > 6.0
    assert np.all(np.delete(big, 2) < 0.3)
    assert 1 <= it <= 20


def test_largest_eigenvalue_closed_form_against_eigvalsh():
    """The closed form used for the MDD equals LAPACK's, degenerate cases included."""
    from profileshift.statistics.significance import largest_eigenvalue
    rng = np.random.default_rng(7)
    A = rng.normal(size=(20000, 3, 3))
    Q = A @ np.swapaxes(A, 1, 2)
    Q[:100] = np.eye(3)                               # triple eigenvalue
    Q[100:200] = np.diag([4.0, 1.0, 1.0])             # double
    Q[200:300] = np.diag([1e-6, 2e-6, 3.0])           # near singular
    Q[300:400] = np.diag([2.0, 2.0, 1.0]) * 1e-8      # tiny scale
    ref = np.linalg.eigvalsh(Q)[:, -1]
    got = largest_eigenvalue(Q)
    # generic matrices to rounding; at a double largest root the cubic's arccos is
    # ill-conditioned: sqrt(eps) ~ 1.5e-8 relative (documented in the docstring)
    np.testing.assert_allclose(got[400:], ref[400:], rtol=1e-12)
    np.testing.assert_allclose(got[:400], ref[:400], rtol=3e-8)
    Q2 = Q[:, :2, :2]
    np.testing.assert_allclose(largest_eigenvalue(Q2), np.linalg.eigvalsh(Q2)[:, -1],
                               rtol=1e-12)


def test_quadratic_form_closed_form_against_solve():
    from profileshift.statistics.significance import quadratic_form
    rng = np.random.default_rng(3)
    for p in (1, 2, 3):
        A = rng.normal(size=(5000, p, p))
        Q = A @ np.swapaxes(A, 1, 2) + 1e-3 * np.eye(p)
        d = rng.normal(size=(5000, p))
        ref = np.einsum("ni,ni->n", d, np.linalg.solve(Q, d[..., None])[..., 0])
        np.testing.assert_allclose(quadratic_form(d, Q), ref, rtol=1e-8)
