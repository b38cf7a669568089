"""Tests of profileshift.stats against published table values and scipy.

Reference values are given with the number of digits printed in the tables
and a tolerance per quantity (half a unit of the last printed digit unless
stated), in the style of geographiclib's test data.
"""

import math

import numpy as np
import pytest

from profileshift.statistics import distributions as S

# (description, computed-by, reference, absolute tolerance)
# Sources: Student t and chi-square tables, e.g. Abramowitz & Stegun (1964)
# tables 26.7 and 26.8, NIST/SEMATECH e-Handbook 1.3.6.7.2/1.3.6.7.4; F table
# NIST 1.3.6.7.3; normal quantile A&S 26.2.
TABLE = [
    ("t_0.975,1", lambda: S.t_ppf(0.975, 1), 12.7062, 5e-5),
    ("t_0.975,7", lambda: S.t_ppf(0.975, 7), 2.3646, 5e-5),
    ("t_0.95,10", lambda: S.t_ppf(0.95, 10), 1.8125, 5e-5),
    ("t_0.995,30", lambda: S.t_ppf(0.995, 30), 2.750, 5e-4),
    ("t_0.975,inf", lambda: S.t_ppf(0.975, np.inf), 1.960, 5e-4),
    # 68.3 % two-sided with 7 dof: "about 1.08" in tables of t for 1 sigma
    ("t_0.8415,7", lambda: S.t_ppf(0.8415, 7), 1.08, 5e-3),
    ("chi2_0.95,1", lambda: S.chi2_ppf(0.95, 1), 3.8415, 5e-5),
    ("chi2_0.95,2", lambda: S.chi2_ppf(0.95, 2), 5.9915, 5e-5),
    ("chi2_0.95,10", lambda: S.chi2_ppf(0.95, 10), 18.307, 5e-4),
    ("chi2_0.05,10", lambda: S.chi2_ppf(0.05, 10), 3.940, 5e-4),
    ("chi2_0.99,3", lambda: S.chi2_ppf(0.99, 3), 11.345, 5e-4),
    ("F_0.95(3,10)", lambda: S.f_ppf(0.95, 3, 10), 3.7083, 5e-5),
    ("F_0.95(1,1)", lambda: S.f_ppf(0.95, 1, 1), 161.45, 5e-3),
    ("F_0.99(5,20)", lambda: S.f_ppf(0.99, 5, 20), 4.103, 5e-4),
    # Hannover dam-crown congruence: critical value 2 F_0.95(2, 292) = 6.053
    ("2F_0.95(2,292)", lambda: 2 * S.f_ppf(0.95, 2, 292), 6.053, 5e-4),
    # DefAn GNSS sample: F_0.95(3, 245366 + 246994) printed 2.6049
    ("F_0.95(3,492360)", lambda: S.f_ppf(0.95, 3, 245366 + 246994), 2.6049, 5e-5),
    ("z_0.975", lambda: S.norm_ppf(0.975), 1.959964, 5e-7),
    ("z_0.995", lambda: S.norm_ppf(0.995), 2.575829, 5e-7),
    ("Phi(1)", lambda: S.norm_cdf(1.0), 0.8413447, 5e-8),
    ("Phi(-3)", lambda: S.norm_cdf(-3.0), 0.0013499, 5e-8),
    # Baarda's non-centrality, alpha = 0.1 %, beta = 20 %: lambda0 = 17.075
    ("lambda0(1,0.001,0.2)", lambda: S.noncentrality(1, 0.001, 0.20), 17.075, 5e-3),
]


@pytest.mark.parametrize("name,fn,ref,tol", TABLE, ids=[t[0] for t in TABLE])
def test_table_values(name, fn, ref, tol):
    assert abs(float(fn()) - ref) <= tol


def test_exact_closed_forms():
    # Cauchy (t with 1 dof): F(t) = 1/2 + atan(t)/pi; t_p = tan(pi (p - 1/2))
    t = np.array([-50.0, -2.0, -0.3, 0.0, 0.7, 3.0, 1e3])
    assert np.allclose(S.t_cdf(t, 1), 0.5 + np.arctan(t) / np.pi, rtol=1e-13, atol=0)
    p = np.array([1e-8, 0.01, 0.3, 0.6, 0.975, 1 - 1e-6])
    # tan(pi (p - 1/2)) = -cot(pi p) = cot(pi (1 - p)); 1 - p is exact here
    cauchy = np.where(p < 0.5, -1 / np.tan(np.pi * p), 1 / np.tan(np.pi * (1 - p)))
    assert np.allclose(S.t_ppf(p, 1), cauchy, rtol=1e-11)
    # t with 2 dof: t_p = (2p - 1) sqrt(2 / (4 p (1 - p)))
    assert np.allclose(S.t_ppf(p, 2), (2 * p - 1) * np.sqrt(2.0 / (4 * p * (1 - p))), rtol=1e-11)
    # chi-square with 2 dof: exponential
    x = np.array([0.0, 1e-6, 0.5, 3.0, 40.0])
    assert np.allclose(S.chi2_cdf(x, 2), -np.expm1(-x / 2), rtol=1e-14, atol=0)
    assert np.allclose(S.chi2_sf(x, 2), np.exp(-x / 2), rtol=1e-13, atol=0)
    assert np.allclose(S.chi2_ppf(p, 2), -2 * np.log1p(-p), rtol=1e-12)
    # F(2, 2): cdf = x / (1 + x)
    assert np.allclose(S.f_ppf(p, 2, 2), p / (1 - p), rtol=1e-11)
    # erf relation for the normal
    z = np.array([-6.0, -1.5, 0.0, 0.25, 2.0, 8.0])
    ref = np.array([0.5 * math.erfc(-v / math.sqrt(2)) for v in z])
    assert np.allclose(S.norm_cdf(z), ref, rtol=1e-14, atol=0)
    refsf = np.array([0.5 * math.erfc(v / math.sqrt(2)) for v in z])
    assert np.allclose(S.norm_sf(z), refsf, rtol=1e-13, atol=0)
    # incomplete beta with integer parameters: binomial sums
    a, b, xx = 3.0, 4.0, 0.35
    n = int(a + b - 1)
    binom = sum(math.comb(n, j) * xx ** j * (1 - xx) ** (n - j) for j in range(int(a), n + 1))
    assert abs(float(S.betainc(a, b, xx)) - binom) < 1e-15
    # incomplete gamma, integer a: Poisson sums
    q = math.exp(-7.5) * sum(7.5 ** j / math.factorial(j) for j in range(5))
    assert abs(float(S.gammaincc(5.0, 7.5)) / q - 1) < 1e-13


def test_gammaln_values():
    x = np.array([0.1, 0.5, 1.0, 2.0, 3.7, 9.99, 10.0, 57.3, 1e6])
    ref = np.array([math.lgamma(v) for v in x])
    assert np.allclose(S.gammaln(x), ref, rtol=1e-14, atol=2e-15)
    assert np.isnan(S.gammaln(-1.0))


def test_roundtrip_and_symmetry():
    p = np.linspace(0.001, 0.999, 41)
    for df in (0.7, 1, 3, 7, 30, 1e4, np.inf):
        t = S.t_ppf(p, df)
        assert np.allclose(S.t_cdf(t, df), p, rtol=1e-12, atol=1e-15)
        assert np.allclose(S.t_ppf(1 - p, df), -t, rtol=1e-12, atol=1e-13)
    for k in (0.5, 1, 2, 5, 50, 500):
        x = S.chi2_ppf(p, k)
        assert np.allclose(S.chi2_cdf(x, k), p, rtol=1e-12)
    for d1, d2 in ((1, 1), (2, 292), (3, 10), (10, 3), (50, 50)):
        x = S.f_ppf(p, d1, d2)
        assert np.allclose(S.f_cdf(x, d1, d2), p, rtol=1e-12)
        # reciprocal property F_p(d1, d2) = 1 / F_{1-p}(d2, d1)
        assert np.allclose(x, 1 / S.f_ppf(1 - p, d2, d1), rtol=1e-11)


def test_upper_tail_quantiles_keep_accuracy():
    q = np.array([1e-3, 1e-6, 1e-10, 1e-15])
    x = S.chi2_ppf(1 - q, 3)      # 1 - q is exact enough for these q
    assert np.allclose(S.chi2_sf(x, 3), 1 - (1 - q), rtol=1e-10)
    z = S.norm_ppf(1e-20)
    assert abs(float(S.norm_cdf(z)) / 1e-20 - 1) < 1e-11


def test_edges_and_broadcasting():
    assert float(S.t_ppf(0.5, 4)) == 0.0
    assert np.isinf(S.t_ppf(1.0, 4)) and S.t_ppf(0.0, 4) < 0
    assert float(S.chi2_ppf(0.0, 3)) == 0.0 and np.isinf(S.chi2_ppf(1.0, 3))
    assert np.isnan(S.chi2_ppf(1.5, 3)) and np.isnan(S.f_ppf(-0.1, 2, 2))
    assert np.isnan(S.t_cdf(1.0, -1.0))
    assert float(S.chi2_cdf(-1.0, 3)) == 0.0
    r = S.t_ppf(np.array([[0.9], [0.95]]), np.array([1.0, 5.0, 10.0]))
    assert r.shape == (2, 3)
    assert np.ndim(S.f_ppf(0.95, 2, 10)) == 0
    # F with infinite denominator dof is chi2 / dfn; t with inf is normal
    assert abs(float(S.f_ppf(0.95, 3, np.inf)) - float(S.chi2_ppf(0.95, 3)) / 3) < 1e-13
    assert abs(float(S.t_cdf(1.3, np.inf)) - float(S.norm_cdf(1.3))) < 1e-15


def test_t_halfwidth_and_bessel():
    s = np.array([1.0, 2.0])
    hw = S.t_halfwidth(s, 8)
    t = float(S.t_ppf(0.8415, 7))
    assert np.allclose(hw, t * s / math.sqrt(8), rtol=1e-14)
    assert abs(float(S.t_halfwidth(1.0, 8, 0.95)) - 2.3646 / math.sqrt(8)) < 5e-5
    x = np.array([[1.0, 2.0, 3.0, 4.0], [2.0, 2.0, 2.0, np.nan]])
    out = S.bessel_std(x, axis=1)
    assert np.allclose(out, [np.std([1, 2, 3, 4], ddof=1), 0.0])
    assert np.isnan(S.bessel_std([1.0]))


def test_noncentrality_power_definition():
    for p, a, b, dof in ((1, 0.05, 0.2, np.inf), (2, 0.05, 0.2, np.inf), (3, 0.01, 0.1, 20.0)):
        lam = S.noncentrality(p, a, b, dof)
        crit = S.f_ppf(1 - a, p, dof)
        assert abs(float(S.ncf_cdf(crit, p, dof, lam)) - b) < 1e-10
    # an array of designs (as per benchmark) gives each design's own value
    p = np.array([[1, 2], [3, 2]])
    dof = np.array([[np.inf, np.inf], [20.0, 7.0]])
    arr = S.noncentrality(p, 0.05, 0.2, dof)
    assert arr.shape == (2, 2)
    for i in range(2):
        for j in range(2):
            one = float(S._noncentrality(p[i, j], 0.05, 0.2, dof[i, j])[()])
            assert abs(arr[i, j] - one) <= 1e-12 * one   # the bisection stops at 1e-13
    assert arr[0, 1] != arr[1, 1]
    # p = 1, known variance: power = Phi(sqrt(l) - c) + Phi(-sqrt(l) - c)
    lam = float(S.noncentrality(1, 0.05, 0.2))
    c = float(S.norm_ppf(0.975))
    power = float(S.norm_cdf(math.sqrt(lam) - c) + S.norm_cdf(-math.sqrt(lam) - c))
    assert abs(power - 0.8) < 1e-10


# ---------------------------------------------------------------------------
# cross-checks against scipy (skipped when scipy is absent)
# ---------------------------------------------------------------------------

def _close(a, b, rtol):
    # relative difference where the reference is representable with full
    # precision (above 1e-250), absolute difference below
    a, b = np.asarray(a), np.asarray(b)
    return np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-250))


def test_special_functions_vs_scipy():
    sp = pytest.importorskip("scipy.special")
    rng = np.random.default_rng(20240601)
    a = np.exp(rng.uniform(-3, 7, 4000))
    b = np.exp(rng.uniform(-3, 7, 4000))
    x = rng.uniform(0, 1, 4000)
    for ours, ref in ((S.betainc, sp.betainc), (S.betaincc, sp.betaincc)):
        r, e = ours(a, b, x), ref(a, b, x)
        m = e > 1e-250
        assert np.max(np.abs(r[m] - e[m]) / e[m]) < 5e-12
    # deep tails (< 1e-80) with a ~ 2000: scipy itself is off by up to ~6e-12
    # there (checked against mpmath), hence the tolerance 1e-11
    ag = np.exp(rng.uniform(-3, 8, 4000))
    xg = np.exp(rng.uniform(-4, 9, 4000))
    for ours, ref in ((S.gammainc, sp.gammainc), (S.gammaincc, sp.gammaincc)):
        r, e = ours(ag, xg), ref(ag, xg)
        m = e > 1e-250
        assert np.max(np.abs(r[m] - e[m]) / e[m]) < 1e-11
    z = np.exp(rng.uniform(-5, 12, 2000))
    assert np.max(np.abs(S.gammaln(z) - sp.gammaln(z)) / np.maximum(1, np.abs(sp.gammaln(z)))) < 1e-14
    # scipy's betaln loses ~3e-12 for (~1000, ~0.2) (ours is right to 1e-15
    # there, checked against mpmath): compare at 5e-12
    assert np.max(np.abs(S.betaln(a, b) - sp.betaln(a, b)) / np.maximum(1, np.abs(sp.betaln(a, b)))) < 5e-12


P_GRID = np.concatenate([np.linspace(0.001, 0.999, 61), [1e-12, 1e-6, 0.683, 0.8415, 0.975, 0.995, 1 - 1e-9]])


@pytest.mark.parametrize("df", [0.5, 1, 2, 3, 7, 10, 30, 146, 1000])
def test_t_vs_scipy(df):
    st = pytest.importorskip("scipy.stats")
    q = S.t_ppf(P_GRID, df)
    ref = st.t.ppf(P_GRID, df)
    assert np.all(np.abs(q - ref) <= 1e-12 * np.maximum(np.abs(ref), 1))
    x = np.linspace(-60, 60, 241)
    assert _close(S.t_cdf(x, df), st.t.cdf(x, df), 0) < 1e-12
    assert _close(S.t_sf(x, df), st.t.sf(x, df), 0) < 1e-12


@pytest.mark.parametrize("df", [0.5, 1, 2, 3, 5, 10, 30, 100, 1000])
def test_chi2_vs_scipy(df):
    st = pytest.importorskip("scipy.stats")
    assert _close(S.chi2_ppf(P_GRID, df), st.chi2.ppf(P_GRID, df), 0) < 1e-12
    x = np.linspace(0.01, 3 * df + 60, 200)
    assert _close(S.chi2_cdf(x, df), st.chi2.cdf(x, df), 0) < 1e-12
    assert _close(S.chi2_sf(x, df), st.chi2.sf(x, df), 0) < 1e-12


@pytest.mark.parametrize("dfn", [1, 2, 3, 5, 10, 50])
@pytest.mark.parametrize("dfd", [1, 3, 10, 30, 292, 5000])
def test_f_vs_scipy(dfn, dfd):
    st = pytest.importorskip("scipy.stats")
    assert _close(S.f_ppf(P_GRID, dfn, dfd), st.f.ppf(P_GRID, dfn, dfd), 0) < 1e-11
    x = np.exp(np.linspace(-6, 6, 150))
    assert _close(S.f_cdf(x, dfn, dfd), st.f.cdf(x, dfn, dfd), 0) < 1e-12
    assert _close(S.f_sf(x, dfn, dfd), st.f.sf(x, dfn, dfd), 0) < 1e-11


def test_f_huge_dof_vs_scipy():
    # degrees of freedom of a GNSS adjustment; accuracy degrades like eps * dof
    st = pytest.importorskip("scipy.stats")
    p = np.array([0.5, 0.9, 0.95, 0.99, 0.999])
    d2 = 245366.0 + 246994.0
    assert _close(S.f_ppf(p, 3, d2), st.f.ppf(p, 3, d2), 0) < 1e-9
    assert _close(S.f_ppf(p, 1, d2), st.f.ppf(p, 1, d2), 0) < 1e-9


def test_normal_vs_scipy():
    st = pytest.importorskip("scipy.stats")
    assert np.allclose(S.norm_ppf(P_GRID), st.norm.ppf(P_GRID), rtol=1e-12, atol=1e-14)
    z = np.linspace(-37, 37, 300)
    assert _close(S.norm_cdf(z), st.norm.cdf(z), 0) < 1e-12
    assert _close(S.norm_sf(z), st.norm.sf(z), 0) < 1e-12


def test_noncentral_vs_scipy():
    st = pytest.importorskip("scipy.stats")
    x = np.linspace(0.05, 60, 80)
    for df, nc in ((1, 7.85), (2, 0.3), (3, 25.0), (5, 60.0)):
        assert _close(S.ncx2_cdf(x, df, nc), st.ncx2.cdf(x, df, nc), 0) < 1e-10
        assert _close(S.ncf_cdf(x / 5, df, 20, nc), st.ncf.cdf(x / 5, df, 20, nc), 0) < 1e-9
