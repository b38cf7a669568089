"""Distribution functions for the significance tests, in numpy alone.

The project must not depend on scipy, so the few distribution functions the
accuracy and significance computations need are built here from two special
functions:

* the regularised incomplete beta function :math:`I_x(a, b)`
  (:func:`betainc`), by the continued fraction of Didonato & Morris / Numerical
  Recipes with the modified Lentz algorithm, and
* the regularised incomplete gamma functions :math:`P(a, x)` and
  :math:`Q(a, x)` (:func:`gammainc`, :func:`gammaincc`), by the power series
  for ``x < a + 1`` and the Legendre continued fraction otherwise.

The logarithms of the gamma and beta functions use the Lanczos approximation
for small arguments and Stirling's series with the exact correction term for
large ones, so that the prefactors :math:`x^a (1-x)^b / B(a, b)` and
:math:`x^a e^{-x} / \\Gamma(a)` keep their relative accuracy (about 1e-13)
even for the hundreds of thousands of degrees of freedom of a GNSS
adjustment.  Both complements (lower and upper tail) are computed directly,
so small tail probabilities are not lost by cancellation.

From them: cumulative distribution functions (``*_cdf``), survival functions
(``*_sf`` = 1 - cdf) and quantiles (``*_ppf``, the inverse of the cdf) of the
normal, Student t, chi-square and Fisher F distributions, the non-central
chi-square and F distributions (power of a test) and the non-centrality
parameter of Baarda's method (:func:`noncentrality`).  A Student-t confidence
half-width (:func:`t_halfwidth`) and Bessel's standard deviation
(:func:`bessel_std`) serve the plate means of a survey series.

Every function is vectorised: the arguments are broadcast against each other
as numpy ufuncs are.  Degrees of freedom may be ``numpy.inf`` for the t and F
distributions (the limits: normal, chi-square divided by its dof).

Quantiles are found by bracketing followed by Newton's method safeguarded by
(geometric) bisection; for ``p > 0.5`` the upper tail ``sf(x) = 1 - p`` is
solved instead of ``cdf(x) = p``, which keeps the relative accuracy of upper
quantiles such as the critical values of tests.
"""

import math

import functools

import numpy as np

__all__ = [
    "gammaln",
    "betaln",
    "betainc",
    "betaincc",
    "gammainc",
    "gammaincc",
    "norm_cdf",
    "norm_sf",
    "norm_ppf",
    "t_cdf",
    "t_sf",
    "t_ppf",
    "chi2_cdf",
    "chi2_sf",
    "chi2_ppf",
    "f_cdf",
    "f_sf",
    "f_ppf",
    "ncx2_cdf",
    "ncf_cdf",
    "noncentrality",
    "t_halfwidth",
    "bessel_std",
]

_EPS = np.finfo(float).eps
_TINY = 1e-300
_LN_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)
_MAXITER = 20000

# Lanczos approximation, g = 7, n = 9 (Godfrey's coefficients).
_LANCZOS_G = 7.0
_LANCZOS_C = (
    0.99999999999980993,
    676.5203681218851,
    -1259.1392167224028,
    771.32342877765313,
    -176.61502916214059,
    12.507343278686905,
    -0.13857109526572012,
    9.9843695780195716e-6,
    1.5056327351493116e-7,
)
_STIRLING_SWITCH = 10.0


# ---------------------------------------------------------------------------
# log gamma, log beta
# ---------------------------------------------------------------------------

def _lgamma_lanczos(x):
    """log Gamma(x) for x >= 0.5 by the Lanczos approximation."""
    z = x - 1.0
    s = np.full_like(z, _LANCZOS_C[0])
    for i in range(1, len(_LANCZOS_C)):
        s = s + _LANCZOS_C[i] / (z + i)
    t = z + _LANCZOS_G + 0.5
    return _LN_SQRT_2PI + (z + 0.5) * np.log(t) - t + np.log(s)


def _stirlerr(x):
    """Correction delta(x) = lgamma(x) - [(x - 1/2) ln x - x + ln sqrt(2 pi)].

    Series in 1/x for x >= 10 (truncation error below 2e-14 relative to
    delta), direct difference below.
    """
    x = np.asarray(x, dtype=float)
    out = np.empty_like(x)
    big = x >= _STIRLING_SWITCH
    if np.any(big):
        xb = x[big]
        r = 1.0 / xb
        r2 = r * r
        out[big] = r * (1.0 / 12.0 - r2 * (1.0 / 360.0 - r2 * (1.0 / 1260.0 - r2 * (
            1.0 / 1680.0 - r2 * (1.0 / 1188.0 - r2 * (691.0 / 360360.0))))))
    small = ~big
    if np.any(small):
        xs = x[small]
        out[small] = gammaln(xs) - ((xs - 0.5) * np.log(xs) - xs + _LN_SQRT_2PI)
    return out


def gammaln(x):
    """Natural logarithm of the gamma function for positive arguments.

    Parameters
    ----------
    x : array_like
        Positive real numbers.

    Returns
    -------
    ndarray
        ``ln Gamma(x)``; ``nan`` where ``x <= 0`` or ``x`` is nan, ``inf`` at
        ``x = inf``.

    Notes
    -----
    Lanczos approximation (g = 7) for ``x < 10`` (with ``ln Gamma(x) =
    ln Gamma(x + 1) - ln x`` below 0.5), Stirling's series with six terms
    above.  Absolute error about 1e-15 near the zeros at 1 and 2, relative
    error about 1e-15 elsewhere.

    Examples
    --------
    >>> from profileshift.statistics.distributions import gammaln
    >>> round(float(gammaln(0.5)), 14)  # ln sqrt(pi)
    0.5723649429247
    >>> round(float(gammaln(171.0)), 6)   # ln(170!)
    706.573062
    """
    x = np.asarray(x, dtype=float)
    shape = x.shape
    x = np.atleast_1d(x).ravel()
    out = np.full_like(x, np.nan)
    ok = x > 0
    big = ok & (x >= _STIRLING_SWITCH)
    mid = ok & (x >= 0.5) & ~big
    low = ok & (x < 0.5)
    if np.any(big):
        xb = x[big]
        with np.errstate(invalid="ignore"):
            out[big] = (xb - 0.5) * np.log(xb) - xb + _LN_SQRT_2PI + _stirlerr(np.minimum(xb, 1e300))
        out[big & np.isinf(x)] = np.inf
    if np.any(mid):
        out[mid] = _lgamma_lanczos(x[mid])
    if np.any(low):
        xl = x[low]
        out[low] = _lgamma_lanczos(xl + 1.0) - np.log(xl)
    return out.reshape(shape)


def betaln(a, b):
    """Natural logarithm of the beta function B(a, b) = Gamma(a)Gamma(b)/Gamma(a+b).

    Parameters
    ----------
    a, b : array_like
        Positive real numbers (broadcast together).

    Returns
    -------
    ndarray
        ``ln B(a, b)``.

    Notes
    -----
    When the larger argument exceeds 10 the large gamma functions are not
    subtracted directly; Stirling's form with the exact corrections
    ``delta(x)`` is used, as in TOMS 708, which keeps the relative accuracy
    for, e.g., ``B(1.5, 245366)``.

    Examples
    --------
    >>> from profileshift.statistics.distributions import betaln
    >>> import math
    >>> abs(float(betaln(0.5, 0.5)) - math.log(math.pi)) < 1e-14
    True
    """
    a, b = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    shape = a.shape
    p = np.minimum(a, b).ravel()
    q = np.maximum(a, b).ravel()
    out = np.full(p.shape, np.nan)
    ok = (p > 0) & np.isfinite(q)
    both = ok & (p >= _STIRLING_SWITCH)
    one = ok & (q >= _STIRLING_SWITCH) & ~both
    none = ok & ~both & ~one
    if np.any(none):
        pn, qn = p[none], q[none]
        out[none] = gammaln(pn) + gammaln(qn) - gammaln(pn + qn)
    if np.any(one):
        pn, qn = p[one], q[one]
        corr = _stirlerr(qn) - _stirlerr(pn + qn)
        out[one] = (gammaln(pn) + corr + pn - pn * np.log(pn + qn)
                    - (qn - 0.5) * np.log1p(pn / qn))
    if np.any(both):
        pn, qn = p[both], q[both]
        corr = _stirlerr(pn) + _stirlerr(qn) - _stirlerr(pn + qn)
        out[both] = (corr + _LN_SQRT_2PI - 0.5 * np.log(qn)
                     + (pn - 0.5) * np.log(pn / (pn + qn)) - qn * np.log1p(pn / qn))
    return out.reshape(shape)


# ---------------------------------------------------------------------------
# incomplete beta
# ---------------------------------------------------------------------------

def _betacf(a, b, x):
    """Continued fraction of I_x(a, b), modified Lentz (vectorised, 1-d)."""
    qab = a + b
    qap = a + 1.0
    qam = a - 1.0
    c = np.ones_like(x)
    d = 1.0 - qab * x / qap
    d = np.where(np.abs(d) < _TINY, _TINY, d)
    d = 1.0 / d
    h = d.copy()
    active = np.arange(x.size)
    for m in range(1, _MAXITER + 1):
        if active.size == 0:
            break
        aa_, bb_, xx = a[active], b[active], x[active]
        qa, qp, qm = qab[active], qap[active], qam[active]
        cc, dd, hh = c[active], d[active], h[active]
        m2 = 2.0 * m
        num = m * (bb_ - m) * xx / ((qm + m2) * (aa_ + m2))
        dd = 1.0 + num * dd
        dd = np.where(np.abs(dd) < _TINY, _TINY, dd)
        cc = 1.0 + num / cc
        cc = np.where(np.abs(cc) < _TINY, _TINY, cc)
        dd = 1.0 / dd
        hh = hh * dd * cc
        num = -(aa_ + m) * (qa + m) * xx / ((aa_ + m2) * (qp + m2))
        dd = 1.0 + num * dd
        dd = np.where(np.abs(dd) < _TINY, _TINY, dd)
        cc = 1.0 + num / cc
        cc = np.where(np.abs(cc) < _TINY, _TINY, cc)
        dd = 1.0 / dd
        delta = dd * cc
        hh = hh * delta
        c[active], d[active], h[active] = cc, dd, hh
        active = active[np.abs(delta - 1.0) > 2.0 * _EPS]
    return h


def _rlog1(e):
    """e - ln(1 + e), accurate for small |e| (series below 0.1)."""
    out = np.empty_like(e)
    small = np.abs(e) < 0.1
    es = e[small]
    acc = np.zeros_like(es)
    term = -es
    for k in range(2, 22):
        term = -term * es
        acc += term / k
    out[small] = acc
    el = e[~small]
    with np.errstate(divide="ignore"):
        out[~small] = el - np.log1p(el)
    return out


def _beta_logfront(a, b, x, y):
    """ln(x^a y^b / B(a, b)), y = 1 - x; accurate when a and b are large.

    For a, b >= 10 the large terms are expanded about the mode
    x0 = a/(a+b): a ln(x/x0) + b ln(y/y0) = -a rlog1(e) - b rlog1(f) with
    e = (x - x0)/x0, f = (y - y0)/y0 (as in TOMS 708, brcomp).
    """
    with np.errstate(divide="ignore"):
        # ln x from y when x is close to 1 (and vice versa): the parameter
        # multiplies the logarithm, so its absolute error must stay ~eps
        lnx = np.where(x > 0.5, np.log1p(-y), np.log(x))
        lny = np.where(y > 0.5, np.log1p(-x), np.log(y))
        out = a * lnx + b * lny - betaln(a, b)
    both = (a >= _STIRLING_SWITCH) & (b >= _STIRLING_SWITCH)
    if np.any(both):
        ab, bb, xb, yb = a[both], b[both], x[both], y[both]
        s = ab + bb
        x0 = ab / s
        y0 = bb / s
        dx = np.where(xb <= yb, xb - x0, y0 - yb)
        e = dx / x0
        f = -dx / y0
        corr = _stirlerr(ab) + _stirlerr(bb) - _stirlerr(s)
        out[both] = (-ab * _rlog1(e) - bb * _rlog1(f) + 0.5 * np.log(x0) + 0.5 * np.log(bb)
                     - corr - _LN_SQRT_2PI)
    return out


def _betainc_pair(a, b, x, y=None):
    """(I_x(a, b), 1 - I_x(a, b)) for broadcast arrays; y = 1 - x if given."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    x = np.asarray(x, dtype=float)
    if y is None:
        y = 1.0 - x
    y = np.asarray(y, dtype=float)
    a, b, x, y = np.broadcast_arrays(a, b, x, y)
    shape = a.shape
    a, b, x, y = (np.array(v, dtype=float).ravel() for v in (a, b, x, y))
    lower = np.full(a.shape, np.nan)
    upper = np.full(a.shape, np.nan)
    valid = (a > 0) & (b > 0) & (x >= 0) & (y >= 0) & np.isfinite(a) & np.isfinite(b)
    at0 = valid & (x == 0)
    at1 = valid & (y == 0)
    lower[at0], upper[at0] = 0.0, 1.0
    lower[at1], upper[at1] = 1.0, 0.0
    inner = valid & (x > 0) & (y > 0)
    direct = inner & (x < (a + 1.0) / (a + b + 2.0))
    swap = inner & ~direct
    for sel, aa, bb, xx, yy, flip in (
        (direct, a, b, x, y, False),
        (swap, b, a, y, x, True),
    ):
        if not np.any(sel):
            continue
        ai, bi, xi, yi = aa[sel], bb[sel], xx[sel], yy[sel]
        logfront = _beta_logfront(ai, bi, xi, yi) - np.log(ai)
        with np.errstate(divide="ignore", invalid="ignore"):
            val = np.exp(logfront + np.log(_betacf(ai, bi, xi)))
        val = np.clip(val, 0.0, 1.0)
        if flip:
            lower[sel], upper[sel] = 1.0 - val, val
        else:
            lower[sel], upper[sel] = val, 1.0 - val
    return lower.reshape(shape), upper.reshape(shape)


def betainc(a, b, x):
    """Regularised incomplete beta function I_x(a, b).

    .. math:: I_x(a, b) = \\frac{1}{B(a, b)} \\int_0^x t^{a-1} (1-t)^{b-1} dt

    Parameters
    ----------
    a, b : array_like
        Positive shape parameters.
    x : array_like
        Upper limit in [0, 1].

    Returns
    -------
    ndarray
        Values in [0, 1]; nan for invalid arguments.

    Notes
    -----
    Continued fraction (Numerical Recipes ``betacf``) with the modified
    Lentz algorithm, on ``I_x(a, b)`` when ``x < (a + 1)/(a + b + 2)``
    and on ``1 - I_{1-x}(b, a)`` otherwise.  Relative accuracy about 1e-13.

    Examples
    --------
    >>> from profileshift.statistics.distributions import betainc
    >>> round(float(betainc(1.0, 1.0, 0.3)), 14)   # uniform
    0.3
    >>> round(float(betainc(2.0, 3.0, 0.4)), 12)
    0.5248
    """
    return _betainc_pair(a, b, x)[0]


def betaincc(a, b, x):
    """Complement 1 - I_x(a, b) of the regularised incomplete beta function.

    Computed directly (not by subtraction), so that it keeps its relative
    accuracy where ``I_x(a, b)`` is close to 1.

    Examples
    --------
    >>> from profileshift.statistics.distributions import betaincc
    >>> round(float(betaincc(2.0, 3.0, 0.4)), 12)
    0.4752
    """
    return _betainc_pair(a, b, x)[1]


# ---------------------------------------------------------------------------
# incomplete gamma
# ---------------------------------------------------------------------------

def _gamma_logfront(a, x):
    """ln(x^a e^-x / Gamma(a)), accurate for large a."""
    out = np.empty_like(x)
    big = a >= _STIRLING_SWITCH
    if np.any(big):
        ab, xb = a[big], x[big]
        u = (xb - ab) / ab
        near = np.abs(u) < 0.5
        with np.errstate(divide="ignore"):
            core = np.where(near, -ab * (u - np.log1p(u)), ab * np.log(xb / ab) + ab - xb)
        out[big] = core + 0.5 * np.log(ab) - _LN_SQRT_2PI - _stirlerr(ab)
    sm = ~big
    if np.any(sm):
        out[sm] = a[sm] * np.log(x[sm]) - x[sm] - gammaln(a[sm])
    return out


def _gamma_series(a, x):
    """sum_{n>=0} x^n / (a (a+1) ... (a+n)) (vectorised, 1-d)."""
    ap = a.copy()
    term = 1.0 / a
    total = term.copy()
    active = np.arange(a.size)
    for _ in range(_MAXITER):
        if active.size == 0:
            break
        ap[active] += 1.0
        term[active] *= x[active] / ap[active]
        total[active] += term[active]
        active = active[np.abs(term[active]) > np.abs(total[active]) * _EPS]
    return total


def _gamma_cf(a, x):
    """Continued fraction for Q(a, x) without its prefactor (Lentz, 1-d)."""
    bb = x + 1.0 - a
    c = np.full_like(x, 1.0 / _TINY)
    d = 1.0 / bb
    h = d.copy()
    active = np.arange(x.size)
    for i in range(1, _MAXITER + 1):
        if active.size == 0:
            break
        an = -i * (i - a[active])
        bb[active] += 2.0
        dd = an * d[active] + bb[active]
        dd = np.where(np.abs(dd) < _TINY, _TINY, dd)
        cc = bb[active] + an / c[active]
        cc = np.where(np.abs(cc) < _TINY, _TINY, cc)
        dd = 1.0 / dd
        delta = dd * cc
        h[active] *= delta
        c[active], d[active] = cc, dd
        active = active[np.abs(delta - 1.0) > 2.0 * _EPS]
    return h


def _gammainc_pair(a, x):
    """(P(a, x), Q(a, x)) for broadcast arrays."""
    a, x = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(x, dtype=float))
    shape = a.shape
    a = np.array(a, dtype=float).ravel()
    x = np.array(x, dtype=float).ravel()
    lower = np.full(a.shape, np.nan)
    upper = np.full(a.shape, np.nan)
    valid = (a > 0) & np.isfinite(a) & (x >= 0)
    z = valid & (x == 0)
    lower[z], upper[z] = 0.0, 1.0
    inf = valid & np.isinf(x)
    lower[inf], upper[inf] = 1.0, 0.0
    inner = valid & (x > 0) & np.isfinite(x)
    ser = inner & (x < a + 1.0)
    cf = inner & ~ser
    if np.any(ser):
        aa, xx = a[ser], x[ser]
        val = np.exp(_gamma_logfront(aa, xx) + np.log(_gamma_series(aa, xx)))
        val = np.clip(val, 0.0, 1.0)
        lower[ser], upper[ser] = val, 1.0 - val
    if np.any(cf):
        aa, xx = a[cf], x[cf]
        with np.errstate(divide="ignore", invalid="ignore"):
            val = np.exp(_gamma_logfront(aa, xx) + np.log(_gamma_cf(aa, xx)))
        val = np.clip(val, 0.0, 1.0)
        lower[cf], upper[cf] = 1.0 - val, val
    return lower.reshape(shape), upper.reshape(shape)


def gammainc(a, x):
    """Regularised lower incomplete gamma function P(a, x).

    .. math:: P(a, x) = \\frac{1}{\\Gamma(a)} \\int_0^x t^{a-1} e^{-t} dt

    Parameters
    ----------
    a : array_like
        Positive shape parameter.
    x : array_like
        Non-negative upper limit (``inf`` allowed).

    Returns
    -------
    ndarray
        Values in [0, 1]; nan for invalid arguments.

    Notes
    -----
    Power series for ``x < a + 1``, Legendre's continued fraction for the
    complement otherwise (Numerical Recipes ``gser``/``gcf``).

    Examples
    --------
    >>> from profileshift.statistics.distributions import gammainc
    >>> import math
    >>> abs(float(gammainc(1.0, 2.0)) - (1 - math.exp(-2))) < 1e-15
    True
    """
    return _gammainc_pair(a, x)[0]


def gammaincc(a, x):
    """Regularised upper incomplete gamma function Q(a, x) = 1 - P(a, x).

    Computed directly, so small upper tails keep their relative accuracy.

    Examples
    --------
    >>> from profileshift.statistics.distributions import gammaincc
    >>> import math
    >>> abs(float(gammaincc(1.0, 30.0)) / math.exp(-30) - 1) < 1e-13
    True
    """
    return _gammainc_pair(a, x)[1]


# ---------------------------------------------------------------------------
# distributions
# ---------------------------------------------------------------------------

def _norm_pair(z):
    z = np.asarray(z, dtype=float)
    half = 0.5 * z * z
    p_small, q_big = _gammainc_pair(0.5, half)  # P, Q of (1/2, z^2/2)
    tail = 0.5 * q_big                           # Phi(-|z|)
    body = 0.5 + 0.5 * p_small                   # Phi(|z|)
    neg = z < 0
    cdf = np.where(neg, tail, body)
    sf = np.where(neg, body, tail)
    return cdf, sf


def norm_cdf(z):
    """Standard normal cumulative distribution function Phi(z).

    Uses ``Phi(-|z|) = Q(1/2, z^2/2) / 2``, accurate in both tails.

    Examples
    --------
    >>> from profileshift.statistics.distributions import norm_cdf
    >>> round(float(norm_cdf(1.959963984540054)), 12)
    0.975
    >>> float(norm_cdf(0.0))
    0.5
    """
    return _norm_pair(z)[0]


def norm_sf(z):
    """Standard normal survival function 1 - Phi(z) (computed directly).

    Examples
    --------
    >>> from profileshift.statistics.distributions import norm_sf
    >>> round(float(norm_sf(3.0)), 15)
    0.00134989803163
    """
    return _norm_pair(z)[1]


def _norm_pdf(z):
    return np.exp(-0.5 * z * z - _LN_SQRT_2PI)


def _t_pair(t, df):
    t, df = np.broadcast_arrays(np.asarray(t, dtype=float), np.asarray(df, dtype=float))
    cdf = np.full(t.shape, np.nan)
    sf = np.full(t.shape, np.nan)
    inf_df = np.isinf(df) & (df > 0)
    fin = np.isfinite(df) & (df > 0) & ~np.isnan(t)
    if np.any(inf_df):
        c, s = _norm_pair(t[inf_df])
        cdf[inf_df], sf[inf_df] = c, s
    if np.any(fin):
        tt, nu = t[fin], df[fin]
        with np.errstate(over="ignore", invalid="ignore"):
            t2 = tt * tt
            x = np.where(np.isinf(t2), 0.0, nu / (nu + t2))
            y = np.where(np.isinf(t2), 1.0, t2 / (nu + t2))
        # tail = P(T > |t|) = I_x(nu/2, 1/2) / 2
        ix, _ = _betainc_pair(0.5 * nu, 0.5, x, y)
        tail = 0.5 * ix
        body = 1.0 - tail
        # accurate body near t = 0: 1/2 + I_y(1/2, nu/2)/2
        iy, _ = _betainc_pair(0.5, 0.5 * nu, y, x)
        body = np.where(tail > 0.25, 0.5 + 0.5 * iy, body)
        neg = tt < 0
        cdf[fin] = np.where(neg, tail, body)
        sf[fin] = np.where(neg, body, tail)
    return cdf, sf


def t_cdf(t, df):
    """Cumulative distribution function of Student's t with ``df`` degrees of freedom.

    Parameters
    ----------
    t : array_like
        Quantile.
    df : array_like
        Degrees of freedom (> 0, may be non-integer or ``inf``).

    Returns
    -------
    ndarray

    Notes
    -----
    ``P(T > |t|) = I_x(df/2, 1/2) / 2`` with ``x = df / (df + t^2)``.

    Examples
    --------
    >>> from profileshift.statistics.distributions import t_cdf
    >>> round(float(t_cdf(12.706204736174707, 1)), 12)
    0.975
    >>> float(t_cdf(0.0, 5))
    0.5
    """
    return _t_pair(t, df)[0]


def t_sf(t, df):
    """Survival function 1 - F(t) of Student's t (computed directly).

    Examples
    --------
    >>> from profileshift.statistics.distributions import t_sf
    >>> round(float(t_sf(1.0, 1)), 12)   # Cauchy: 1/2 - atan(1)/pi
    0.25
    """
    return _t_pair(t, df)[1]


def _t_pdf(t, df):
    out = np.empty_like(t)
    inf_df = np.isinf(df)
    out[inf_df] = _norm_pdf(t[inf_df])
    f = ~inf_df
    nu, tt = df[f], t[f]
    out[f] = np.exp(-betaln(0.5 * nu, 0.5) - 0.5 * np.log(nu)
                    - 0.5 * (nu + 1.0) * np.log1p(tt * tt / nu))
    return out


def chi2_cdf(x, df):
    """Cumulative distribution function of the chi-square distribution.

    ``P(X <= x) = P(df/2, x/2)`` (regularised lower incomplete gamma).

    Examples
    --------
    >>> from profileshift.statistics.distributions import chi2_cdf
    >>> import math
    >>> abs(float(chi2_cdf(2.0, 2)) - (1 - math.exp(-1))) < 1e-15
    True
    """
    x, df = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(df, dtype=float))
    return gammainc(0.5 * df, 0.5 * np.maximum(x, 0.0)) * np.where(np.isnan(x), np.nan, 1.0)


def chi2_sf(x, df):
    """Survival function of the chi-square distribution, ``Q(df/2, x/2)``.

    Examples
    --------
    >>> from profileshift.statistics.distributions import chi2_sf
    >>> round(float(chi2_sf(5.991464547107979, 2)), 12)
    0.05
    """
    x, df = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(df, dtype=float))
    return gammaincc(0.5 * df, 0.5 * np.maximum(x, 0.0)) * np.where(np.isnan(x), np.nan, 1.0)


def _chi2_pdf(x, df):
    k = 0.5 * df
    with np.errstate(divide="ignore"):
        return np.exp((k - 1.0) * np.log(x) - 0.5 * x - k * math.log(2.0) - gammaln(k))


def _f_pair(x, dfn, dfd):
    x, dfn, dfd = np.broadcast_arrays(np.asarray(x, dtype=float),
                                      np.asarray(dfn, dtype=float),
                                      np.asarray(dfd, dtype=float))
    cdf = np.full(x.shape, np.nan)
    sf = np.full(x.shape, np.nan)
    xx = np.maximum(x, 0.0)
    ok = (dfn > 0) & np.isfinite(dfn) & (dfd > 0) & ~np.isnan(x)
    lim = ok & np.isinf(dfd)
    fin = ok & ~lim
    if np.any(lim):
        c, s = _gammainc_pair(0.5 * dfn[lim], 0.5 * dfn[lim] * xx[lim])
        cdf[lim], sf[lim] = c, s
    if np.any(fin):
        d1, d2, v = dfn[fin], dfd[fin], xx[fin]
        with np.errstate(over="ignore", invalid="ignore"):
            den = d1 * v + d2
            xb = np.where(np.isinf(v), 1.0, d1 * v / den)
            yb = np.where(np.isinf(v), 0.0, d2 / den)
        c, s = _betainc_pair(0.5 * d1, 0.5 * d2, xb, yb)
        cdf[fin], sf[fin] = c, s
    return cdf, sf


def f_cdf(x, dfn, dfd):
    """Cumulative distribution function of Fisher's F(dfn, dfd).

    ``P(F <= x) = I_z(dfn/2, dfd/2)`` with ``z = dfn x / (dfn x + dfd)``;
    ``dfd = inf`` gives the limit ``chi2(dfn) / dfn``.

    Examples
    --------
    >>> from profileshift.statistics.distributions import f_cdf
    >>> round(float(f_cdf(3.7082648190468435, 3, 10)), 12)
    0.95
    """
    return _f_pair(x, dfn, dfd)[0]


def f_sf(x, dfn, dfd):
    """Survival function of Fisher's F(dfn, dfd) (computed directly).

    Examples
    --------
    >>> from profileshift.statistics.distributions import f_sf
    >>> round(float(f_sf(1.0, 2, 2)), 12)   # F(2, 2): sf = 1 / (1 + x)
    0.5
    """
    return _f_pair(x, dfn, dfd)[1]


def _f_pdf(x, dfn, dfd):
    out = np.empty_like(x)
    lim = np.isinf(dfd)
    if np.any(lim):
        d1 = dfn[lim]
        out[lim] = d1 * _chi2_pdf(d1 * x[lim], d1)
    f = ~lim
    if np.any(f):
        d1, d2, v = dfn[f], dfd[f], x[f]
        den = d1 * v + d2
        with np.errstate(divide="ignore"):
            out[f] = np.exp(0.5 * d1 * np.log(d1 * v / den) + 0.5 * d2 * np.log(d2 / den)
                            - np.log(v) - betaln(0.5 * d1, 0.5 * d2))
    return out


# ---------------------------------------------------------------------------
# quantiles
# ---------------------------------------------------------------------------

def _solve_positive(tail, target, pdf, x0, sign):
    """Solve tail(x) = target for x > 0, vectorised (1-d arrays).

    ``tail`` is cdf (``sign = +1``, increasing) or sf (``sign = -1``,
    decreasing); ``pdf`` its derivative up to the sign.  The functions
    take (x, index) so that parameters can be sub-selected.
    """
    n = target.size
    lo = np.zeros(n)
    hi = np.full(n, np.inf)
    x = x0.copy()
    # bracket: expand / shrink geometrically around the initial guess
    active = np.arange(n)
    for _ in range(2200):
        if active.size == 0:
            break
        xa = x[active]
        g = sign * (tail(xa, active) - target[active])
        below = g < 0
        above = ~below
        lo[active[below]] = xa[below]
        hi[active[above]] = xa[above]
        x[active[below]] = xa[below] * 4.0
        x[active[above]] = xa[above] * 0.25
        done = np.isfinite(hi[active]) & (lo[active] > 0)
        tiny = x[active] < 1e-300
        lo[active[tiny & ~done]] = 0.0
        done = done | tiny | (x[active] > 1e300)
        active = active[~done]
    x = np.where(np.isfinite(hi) & (lo > 0), np.sqrt(lo * hi), np.where(np.isfinite(hi), 0.5 * hi, lo))
    active = np.arange(n)
    for _ in range(400):
        if active.size == 0:
            break
        xa = x[active]
        g = sign * (tail(xa, active) - target[active])
        lo_a, hi_a = lo[active], hi[active]
        lo_a = np.where(g <= 0, xa, lo_a)
        hi_a = np.where(g >= 0, xa, hi_a)
        dens = pdf(xa, active)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            xn = xa - g / dens
        bad = ~np.isfinite(xn) | (xn <= lo_a) | (xn >= hi_a)
        with np.errstate(invalid="ignore"):
            mid = np.where((lo_a > 0) & (hi_a > 4.0 * lo_a), np.sqrt(lo_a * hi_a), 0.5 * (lo_a + hi_a))
        xn = np.where(bad, mid, xn)
        lo[active], hi[active] = lo_a, hi_a
        x[active] = xn
        conv = (np.abs(xn - xa) <= 4.0 * _EPS * np.abs(xn)) | (hi_a - lo_a <= 4.0 * _EPS * hi_a) | (g == 0)
        x[active[g == 0]] = xa[g == 0]
        active = active[~conv]
    return x


def _ppf_positive(p, params, cdf_sf, pdf, x0):
    """Quantile of a distribution on (0, inf) given cdf/sf pair function."""
    p = np.asarray(p, dtype=float)
    arrays = np.broadcast_arrays(p, *[np.asarray(v, dtype=float) for v in params])
    shape = arrays[0].shape
    p = arrays[0].ravel()
    prm = [np.array(v, dtype=float).ravel() for v in arrays[1:]]
    out = np.full(p.shape, np.nan)
    valid = (p >= 0) & (p <= 1)
    for v in prm:
        valid &= (v > 0)
    out[valid & (p == 0)] = 0.0
    out[valid & (p == 1)] = np.inf
    inner = np.flatnonzero(valid & (p > 0) & (p < 1))
    for upper in (False, True):
        sel = inner[(p[inner] > 0.5) == upper]
        if sel.size == 0:
            continue
        sub = [v[sel] for v in prm]
        target = (1.0 - p[sel]) if upper else p[sel]
        k = 1 if upper else 0
        sign = -1.0 if upper else 1.0

        def tail(x, idx, sub=sub, k=k):
            return cdf_sf(x, *[v[idx] for v in sub])[k]

        def dens(x, idx, sub=sub):
            return pdf(x, *[v[idx] for v in sub])

        out[sel] = _solve_positive(tail, target, dens, x0(*sub), sign)
    return out.reshape(shape)


def norm_ppf(p):
    """Quantile (inverse cdf) of the standard normal distribution.

    Parameters
    ----------
    p : array_like
        Probabilities in [0, 1]; 0 and 1 give -inf and inf, others nan.

    Examples
    --------
    >>> from profileshift.statistics.distributions import norm_ppf
    >>> round(float(norm_ppf(0.975)), 9)
    1.959963985
    >>> float(norm_ppf(0.5))
    0.0
    """
    return t_ppf(p, np.inf)


def t_ppf(p, df):
    """Quantile of Student's t distribution.

    Parameters
    ----------
    p : array_like
        Probabilities in [0, 1].
    df : array_like
        Degrees of freedom (> 0, ``inf`` gives the normal quantile).

    Returns
    -------
    ndarray
        ``t`` with ``t_cdf(t, df) = p``; by symmetry ``t_ppf(1 - p) =
        -t_ppf(p)``.

    Examples
    --------
    >>> from profileshift.statistics.distributions import t_ppf
    >>> round(float(t_ppf(0.975, 7)), 4)
    2.3646
    >>> round(float(t_ppf(0.95, 10)), 4)
    1.8125
    """
    p, df = np.broadcast_arrays(np.asarray(p, dtype=float), np.asarray(df, dtype=float))
    shape = p.shape
    p = p.ravel()
    df = np.array(df, dtype=float).ravel()
    q = np.where(p < 0.5, p, 1.0 - p)          # lower tail prob of -|t|
    sign = np.where(p < 0.5, -1.0, 1.0)
    out = np.full(p.shape, np.nan)
    valid = (p >= 0) & (p <= 1) & (df > 0)
    out[valid & (p == 0.5)] = 0.0
    out[valid & (p == 0)] = -np.inf
    out[valid & (p == 1)] = np.inf
    sel = np.flatnonzero(valid & (p > 0) & (p < 1) & (p != 0.5))
    if sel.size:
        dsel = df[sel]

        def tail(x, idx):
            return _t_pair(x, dsel[idx])[1]

        def dens(x, idx):
            return _t_pdf(x, dsel[idx])

        x0 = np.ones(sel.size)
        out[sel] = sign[sel] * _solve_positive(tail, q[sel], dens, x0, -1.0)
    return out.reshape(shape)


def chi2_ppf(p, df):
    """Quantile of the chi-square distribution.

    Examples
    --------
    >>> from profileshift.statistics.distributions import chi2_ppf
    >>> round(float(chi2_ppf(0.95, 2)), 4)
    5.9915
    >>> round(float(chi2_ppf(0.95, 10)), 3)
    18.307
    """
    def pair(x, k):
        return _gammainc_pair(0.5 * k, 0.5 * x)

    def x0(k):
        return np.maximum(k, 1.0)

    return _ppf_positive(p, (df,), pair, _chi2_pdf, x0)


def f_ppf(p, dfn, dfd):
    """Quantile of Fisher's F(dfn, dfd) distribution (``dfd`` may be inf).

    Examples
    --------
    >>> from profileshift.statistics.distributions import f_ppf
    >>> round(float(f_ppf(0.95, 3, 10)), 4)
    3.7083
    >>> round(2 * float(f_ppf(0.95, 2, 292)), 3)
    6.053
    """
    def x0(d1, d2):
        return np.ones_like(d1)

    return _ppf_positive(p, (dfn, dfd), _f_pair, _f_pdf, x0)


# ---------------------------------------------------------------------------
# non-central distributions, power
# ---------------------------------------------------------------------------

def _poisson_mixture(lam, x, kernel):
    """sum_j Pois(j; lam/2) kernel(j) for broadcast lam, x (1-d)."""
    mu = 0.5 * lam
    jmax = int(np.ceil(np.max(mu + 12.0 * np.sqrt(mu) + 40.0))) if mu.size else 0
    j = np.arange(jmax + 1, dtype=float)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        logw = np.where(mu > 0, j * np.log(np.where(mu > 0, mu, 1.0)) - mu - gammaln(j + 1.0),
                        np.where(j == 0, 0.0, -np.inf))
    w = np.exp(logw)
    vals = kernel(j, x[None, :])
    return np.sum(w * vals, axis=0)


def ncx2_cdf(x, df, nc):
    """Cumulative distribution function of the non-central chi-square.

    Poisson mixture ``sum_j e^(-nc/2) (nc/2)^j / j! * P(df/2 + j, x/2)``,
    truncated beyond ``nc/2 + 12 sqrt(nc/2) + 40`` terms (non-centralities
    up to a few hundred).

    Parameters
    ----------
    x : array_like
        Quantile.
    df : array_like
        Degrees of freedom.
    nc : array_like
        Non-centrality parameter ``lambda = mu' Q^-1 mu`` (>= 0).

    Examples
    --------
    >>> from profileshift.statistics.distributions import ncx2_cdf, chi2_cdf
    >>> bool(abs(ncx2_cdf(3.0, 2, 0.0) - chi2_cdf(3.0, 2)) < 1e-15)
    True
    """
    x, df, nc = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, df, nc)))
    shape = x.shape
    x, df, nc = (np.array(v).ravel() for v in (x, df, nc))
    dfr = df[None, :]

    def kernel(j, xx):
        return gammainc(0.5 * dfr + j, 0.5 * np.maximum(xx, 0.0))

    out = _poisson_mixture(nc, x, kernel)
    out = np.where((nc >= 0) & (df > 0) & ~np.isnan(x), np.clip(out, 0.0, 1.0), np.nan)
    return out.reshape(shape)


def ncf_cdf(x, dfn, dfd, nc):
    """Cumulative distribution function of the non-central F(dfn, dfd, nc).

    Poisson mixture of ``I_z(dfn/2 + j, dfd/2)``, ``z = dfn x / (dfn x + dfd)``;
    ``dfd = inf`` gives ``ncx2_cdf(dfn x, dfn, nc)``.

    Examples
    --------
    >>> from profileshift.statistics.distributions import ncf_cdf, f_cdf
    >>> bool(abs(ncf_cdf(2.0, 3, 20, 0.0) - f_cdf(2.0, 3, 20)) < 1e-14)
    True
    """
    x, dfn, dfd, nc = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, dfn, dfd, nc)))
    shape = x.shape
    x, dfn, dfd, nc = (np.array(v).ravel() for v in (x, dfn, dfd, nc))
    out = np.full(x.shape, np.nan)
    lim = np.isinf(dfd)
    if np.any(lim):
        out[lim] = ncx2_cdf(dfn[lim] * x[lim], dfn[lim], nc[lim])
    fin = ~lim
    if np.any(fin):
        d1, d2, v = dfn[fin][None, :], dfd[fin][None, :], np.maximum(x[fin], 0.0)

        def kernel(j, xx):
            den = d1 * xx + d2
            return _betainc_pair(0.5 * d1 + j, 0.5 * d2, d1 * xx / den, d2 / den)[0]

        out[fin] = _poisson_mixture(nc[fin], v, kernel)
    ok = (nc >= 0) & (dfn > 0) & (dfd > 0) & ~np.isnan(x)
    out = np.where(ok, np.clip(out, 0.0, 1.0), np.nan)
    return out.reshape(shape)


def noncentrality(p, alpha=0.05, beta=0.20, dof=np.inf):
    """Non-centrality parameter lambda0 of Baarda's method; see :func:`_noncentrality`.

    Scalar arguments (the usual case: one test design for a whole layer) are
    solved once and remembered.
    """
    if all(np.ndim(v) == 0 for v in (p, alpha, beta, dof)):
        return _noncentrality_scalar(float(p), float(alpha), float(beta), float(dof))
    # arrays (e.g. one dof per benchmark) hold few distinct designs: solve each once
    args = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (p, alpha, beta, dof)))
    shape = args[0].shape
    flat = np.stack([a.ravel() for a in args], axis=1)
    if flat.shape[0] == 0:
        return np.zeros(shape)
    uniq, inv = np.unique(flat, axis=0, return_inverse=True)
    return _noncentrality(*uniq.T)[np.asarray(inv).ravel()].reshape(shape)


@functools.lru_cache(maxsize=64)
def _noncentrality_scalar(p, alpha, beta, dof):
    return _noncentrality(p, alpha, beta, dof)


def _noncentrality(p, alpha=0.05, beta=0.20, dof=np.inf):
    """Non-centrality parameter lambda0 of Baarda's method (power of the test).

    The smallest ``lambda0`` such that a test of ``T = d' Q^-1 d`` at
    significance level ``alpha`` rejects with probability ``1 - beta`` when
    ``d`` has the non-centrality ``lambda0``: with known variance
    ``P(chi2'(p, lambda0) > chi2_{1-alpha}(p)) = 1 - beta``; with the
    variance estimated on ``dof`` degrees of freedom the non-central F is
    used, ``P(F'(p, dof, lambda0) > F_{1-alpha}(p, dof)) = 1 - beta``.

    Parameters
    ----------
    p : int or array_like
        Dimension of the tested vector (degrees of freedom of the numerator).
    alpha : float or array_like
        Significance level (type I error).
    beta : float or array_like
        Type II error; the power is ``1 - beta``.
    dof : float or array_like
        Degrees of freedom of the variance estimate; ``inf`` (default) for a
        known variance (chi-square).

    Returns
    -------
    ndarray
        ``lambda0``.  The minimal detectable bias of a quantity with standard
        deviation ``sigma`` is ``sqrt(lambda0) * sigma``.

    Examples
    --------
    >>> from profileshift.statistics.distributions import noncentrality
    >>> round(float(noncentrality(1, 0.001, 0.20)), 2)   # Baarda: 17.07
    17.07
    >>> round(float(noncentrality(1, 0.05, 0.20)), 2)
    7.85
    """
    p, alpha, beta, dof = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (p, alpha, beta, dof)))
    shape = p.shape
    p, alpha, beta, dof = (np.array(v).ravel() for v in (p, alpha, beta, dof))
    out = np.full(p.shape, np.nan)
    ok = (p > 0) & (alpha > 0) & (alpha < 1) & (beta > 0) & (beta < 1) & (dof > 0)
    ok &= (1.0 - beta) > alpha
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return out.reshape(shape)
    p, alpha, beta, dof = p[idx], alpha[idx], beta[idx], dof[idx]
    crit = f_ppf(1.0 - alpha, p, dof)   # in F units; dof = inf -> chi2 / p

    def miss(lam):   # probability of not rejecting, decreasing in lam
        return ncf_cdf(crit, p, dof, lam)

    # bracket, then bisection on lambda (monotone); Newton-free for robustness
    lo = np.zeros(idx.size)
    z = norm_ppf(1.0 - alpha) + norm_ppf(1.0 - beta)
    hi = np.maximum(2.0 * (z * z + p), 1.0)
    for _ in range(60):
        need = miss(hi) > beta
        if not np.any(need):
            break
        lo = np.where(need, hi, lo)
        hi = np.where(need, 2.0 * hi, hi)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        m = miss(mid)
        gt = m > beta
        lo = np.where(gt, mid, lo)
        hi = np.where(gt, hi, mid)
        if np.all(hi - lo <= 1e-13 * hi):
            break
    out[idx] = 0.5 * (lo + hi)
    return out.reshape(shape)


# ---------------------------------------------------------------------------
# helpers for survey series
# ---------------------------------------------------------------------------

def t_halfwidth(s, n, prob=0.683):
    """Half-width of the Student-t confidence interval of a mean.

    ``t_{(1+prob)/2, n-1} * s / sqrt(n)``: the mean of ``n`` measurements
    with (Bessel) standard deviation ``s`` lies within +/- this value of the
    true value with probability ``prob``.

    Parameters
    ----------
    s : array_like
        Standard deviation of one measurement (Bessel's formula, n - 1).
    n : array_like
        Number of measurements (>= 2).
    prob : float or array_like, optional
        Confidence probability; default 0.683, the probability the seeds use
        for their confidence intervals.

    Returns
    -------
    ndarray

    Examples
    --------
    >>> from profileshift.statistics.distributions import t_halfwidth
    >>> round(float(t_halfwidth(2.0, 8)), 4)   # t_{0.8415, 7} * 2 / sqrt(8)
    0.7619
    >>> round(float(t_halfwidth(1.0, 8, 0.95)), 4)
    0.836
    """
    s = np.asarray(s, dtype=float)
    n = np.asarray(n, dtype=float)
    prob = np.asarray(prob, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = t_ppf(0.5 * (1.0 + prob), n - 1.0)
        return t * s / np.sqrt(n)


def bessel_std(values, axis=-1):
    """Standard deviation by Bessel's formula, ``sqrt(sum (x - mean)^2 / (n - 1))``.

    Parameters
    ----------
    values : array_like
        Measurements; nan values are ignored (each slice counts its own n).
    axis : int or None, optional
        Axis along which the measurements lie; ``None`` flattens.

    Returns
    -------
    ndarray or float
        nan where fewer than two values are available.

    Examples
    --------
    >>> from profileshift.statistics.distributions import bessel_std
    >>> round(float(bessel_std([2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0])), 6)
    2.13809
    """
    v = np.asarray(values, dtype=float)
    if axis is None:
        v = v.ravel()
        axis = 0
    good = ~np.isnan(v)
    n = np.sum(good, axis=axis)
    vz = np.where(good, v, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.sum(vz, axis=axis, keepdims=True) / np.expand_dims(n, axis)
        dev = np.where(good, v - mean, 0.0)
        var = np.sum(dev * dev, axis=axis) / (n - 1.0)
        out = np.where(n >= 2, np.sqrt(var), np.nan)
    return out[()] if np.ndim(out) == 0 else out
