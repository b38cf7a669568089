"""Significance of displacements against their covariance (numpy only).

A displacement ``d`` (current epoch minus reference epoch) of a point with
``p`` coordinates and the covariance ``Q`` of ``d`` give the quadratic form

.. math:: T = d^T Q^{-1} d .

Two cases are distinguished (see ``docs/significance.md``):

* **variance known** (``dof = inf``): ``Q`` is the true covariance and, under
  the null hypothesis "the point did not move", ``T ~ chi2(p)``; the critical
  value is ``chi2_{1-alpha}(p)``;
* **variance estimated** (finite ``dof``): ``Q = s0^2 Q_cof`` with the
  variance of unit weight ``s0^2`` estimated on ``dof`` degrees of freedom;
  then ``T / p ~ F(p, dof)`` and the critical value of ``T`` is
  ``p * F_{1-alpha}(p, dof)``.

Every result carries ``T`` itself and the critical value in the units of
``T``; divide both by ``p`` for the F-ratio form that many programs print.

Also here: the minimal detectable displacement (Baarda's power analysis,
along the worst direction), error ellipses with azimuths, the two-epoch
congruence test (pointwise and global) and the datum (S-) transformation with
its iteratively weighted variant (IWST) that deformation programs such as
DefAn apply before testing single points.
"""

from dataclasses import dataclass

import numpy as np

from .distributions import chi2_ppf, chi2_sf, f_ppf, f_sf, noncentrality

__all__ = ["largest_eigenvalue", 
    "SignificanceResult",
    "CongruenceResult",
    "quadratic_form",
    "displacement_test",
    "minimal_detectable_displacement",
    "error_ellipse",
    "pooled_variance",
    "congruence_test",
    "translation_datum",
    "s_transformation",
    "iwst",
]


@dataclass(frozen=True)
class SignificanceResult:
    """Outcome of the test of displacement vectors against their covariance.

    Attributes
    ----------
    statistic : ndarray, shape (n,)
        ``T = d' Q^-1 d``.
    critical : ndarray or float
        Critical value of ``T``: ``chi2_{1-alpha}(p)`` (known variance) or
        ``p * F_{1-alpha}(p, dof)`` (estimated variance).
    p_value : ndarray, shape (n,)
        Probability of a statistic at least as large under the null
        hypothesis (no movement).
    moving : ndarray of bool, shape (n,)
        ``statistic > critical``: the displacement is significant at level
        ``alpha``.
    p : int
        Dimension of the displacement vectors.
    dof : float
        Degrees of freedom of the variance estimate (``inf``: known).
    alpha : float
        Significance level.
    distribution : str
        ``"chi2"`` or ``"F"``.
    """

    statistic: np.ndarray
    critical: np.ndarray
    p_value: np.ndarray
    moving: np.ndarray
    p: int
    dof: float
    alpha: float
    distribution: str

    @property
    def ratio(self):
        """``T / p``: the F-ratio form (compare with ``critical / p``)."""
        return self.statistic / self.p


@dataclass(frozen=True)
class CongruenceResult:
    """Outcome of the two-epoch congruence test.

    Attributes
    ----------
    d : ndarray, shape (n, p)
        Coordinate differences, epoch 2 minus epoch 1 (units of the input).
    points : SignificanceResult
        Pointwise tests ``T_i = d_i' C_ii^-1 d_i`` against
        ``p F_{1-alpha}(p, f1 + f2)``.
    global_statistic : float
        ``Omega = d' C^+ d`` over all points.
    global_rank : int
        Rank ``h`` of ``C`` (number of independent differences).
    global_critical : float
        ``h F_{1-alpha}(h, f1 + f2)``.
    global_p_value : float
    global_moving : bool
    dof : float
        ``f1 + f2``.
    """

    d: np.ndarray
    points: SignificanceResult
    global_statistic: float
    global_rank: int
    global_critical: float
    global_p_value: float
    global_moving: bool
    dof: float


def _sym(q):
    q = np.asarray(q, dtype=float)
    return 0.5 * (q + np.swapaxes(q, -1, -2))


def _pinv_rank(q, rtol=1e-10):
    """Pseudo-inverse and rank of symmetric (..., m, m) matrices."""
    w, v = np.linalg.eigh(_sym(q))
    tol = rtol * np.max(np.abs(w), axis=-1, keepdims=True)
    keep = w > tol
    inv_w = np.where(keep, 1.0 / np.where(keep, w, 1.0), 0.0)
    pinv = np.einsum("...ik,...k,...jk->...ij", v, inv_w, v)
    return pinv, np.sum(keep, axis=-1)


def quadratic_form(d, Q, pinv=False):
    """Quadratic form ``T = d' Q^-1 d`` for stacks of vectors and matrices.

    Parameters
    ----------
    d : array_like, shape (..., p)
        Displacement vectors.
    Q : array_like, shape (..., p, p)
        Their covariance (or cofactor) matrices, broadcast against ``d``.
    pinv : bool, optional
        Use the pseudo-inverse (for singular matrices, e.g. after a datum
        transformation); default False (linear solve).

    Returns
    -------
    ndarray, shape (...)

    Examples
    --------
    >>> import numpy as np
    >>> from profileshift.statistics.significance import quadratic_form
    >>> float(quadratic_form([3.0, 4.0], np.diag([1.0, 4.0])))
    13.0
    """
    d = np.asarray(d, dtype=float)
    Q = np.asarray(Q, dtype=float)
    if pinv:
        qi, _ = _pinv_rank(Q)
        return np.einsum("...i,...ij,...j->...", d, qi, d)
    shape = np.broadcast_shapes(d.shape, Q.shape[:-1])
    dd = np.broadcast_to(d, shape)
    QQ = np.broadcast_to(Q, shape + (Q.shape[-1],))
    if QQ.shape[-1] <= 3:
        return _quadratic_form_ldl(dd, QQ)
    x = np.linalg.solve(QQ, dd[..., None])[..., 0]
    return np.einsum("...i,...i->...", dd, x)


def _quadratic_form_ldl(d, Q):
    """d' Q^-1 d for p <= 3 by an explicit LDL' factorisation (stable for SPD Q).

    Elementwise over the stack, many times faster than batched ``solve``; a
    non-positive pivot gives inf or NaN where ``solve`` would give nonsense.
    """
    p = Q.shape[-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        D0 = Q[..., 0, 0]
        y0 = d[..., 0]
        T = y0 * y0 / D0
        if p == 1:
            return T
        L10 = Q[..., 1, 0] / D0
        D1 = Q[..., 1, 1] - L10 * Q[..., 1, 0]
        y1 = d[..., 1] - L10 * y0
        T = T + y1 * y1 / D1
        if p == 2:
            return T
        L20 = Q[..., 2, 0] / D0
        L21 = (Q[..., 2, 1] - L20 * Q[..., 1, 0]) / D1
        D2 = Q[..., 2, 2] - L20 * Q[..., 2, 0] - L21 * L21 * D1
        y2 = d[..., 2] - L20 * y0 - L21 * y1
        return T + y2 * y2 / D2


def _critical(p, alpha, dof):
    if np.isinf(dof):
        return chi2_ppf(1.0 - alpha, p)
    return p * f_ppf(1.0 - alpha, p, dof)


def _pvalue(t, p, dof):
    if np.isinf(dof):
        return chi2_sf(t, p)
    return f_sf(t / p, p, dof)


def displacement_test(d, Q, alpha=0.05, dof=np.inf, pinv=False):
    """Test displacement vectors against their covariance.

    Parameters
    ----------
    d : array_like, shape (n, p) or (p,)
        Displacement vectors (current minus reference epoch).
    Q : array_like, shape (n, p, p) or (p, p)
        Covariance matrices of ``d``, in the squared unit of ``d``.
    alpha : float, optional
        Significance level (probability of calling a fixed point moving).
    dof : float, optional
        ``inf`` (default): the covariance is known, ``T ~ chi2(p)``.
        Finite: ``Q`` contains a variance of unit weight estimated on
        ``dof`` degrees of freedom, ``T / p ~ F(p, dof)``.
    pinv : bool, optional
        Pseudo-inverse for singular ``Q``.

    Returns
    -------
    SignificanceResult

    Examples
    --------
    >>> import numpy as np
    >>> from profileshift.statistics.significance import displacement_test
    >>> r = displacement_test([[3.0, 0.0], [1.0, 1.0]], np.eye(2))
    >>> r.statistic.tolist(), round(float(r.critical), 4), r.moving.tolist()
    ([9.0, 2.0], 5.9915, [True, False])
    >>> r = displacement_test([3.0, 0.0], np.eye(2), dof=10)
    >>> round(float(r.critical), 4), bool(r.moving[0])
    (8.2056, True)
    """
    d = np.atleast_2d(np.asarray(d, dtype=float))
    Q = np.asarray(Q, dtype=float)
    if Q.ndim == 2:
        Q = Q[None]
    p = d.shape[-1]
    dof = float(dof)
    t = quadratic_form(d, Q, pinv=pinv)
    crit = _critical(p, alpha, dof)
    pv = _pvalue(t, p, dof)
    return SignificanceResult(
        statistic=t,
        critical=crit,
        p_value=pv,
        moving=t > crit,
        p=p,
        dof=dof,
        alpha=float(alpha),
        distribution="chi2" if np.isinf(dof) else "F",
    )


def minimal_detectable_displacement(Q, alpha=0.05, beta=0.20, dof=np.inf,
                                    return_direction=False):
    """Minimal detectable displacement (MDD) along the worst direction.

    A displacement ``d = m u`` (``|u| = 1``) is detected by the test of
    :func:`displacement_test` with probability ``1 - beta`` when its
    non-centrality ``m^2 u' Q^-1 u`` reaches Baarda's ``lambda0(p, alpha,
    beta)`` (:func:`profileshift.stats.noncentrality`).  The worst direction
    is the eigenvector of the largest eigenvalue ``lmax`` of ``Q``, so

    .. math:: \\mathrm{MDD} = \\sqrt{\\lambda_0 \\, l_{max}} .

    Parameters
    ----------
    Q : array_like, shape (..., p, p)
        Covariance of the displacement.
    alpha, beta : float, optional
        Significance level and type II error (power ``1 - beta``).
    dof : float, optional
        ``inf``: known variance (non-central chi-square); finite: the
        non-central F with ``dof`` denominator degrees of freedom, treating
        ``Q`` as if it were exact.
    return_direction : bool, optional
        Also return the unit vector of the worst direction.

    Returns
    -------
    mdd : ndarray, shape (...)
        In the unit of ``d``.
    direction : ndarray, shape (..., p), optional

    Examples
    --------
    >>> import numpy as np
    >>> from profileshift.statistics.significance import minimal_detectable_displacement
    >>> round(float(minimal_detectable_displacement(np.eye(1), 0.001, 0.2)), 3)
    4.132
    """
    Q = _sym(Q)
    p = Q.shape[-1]
    lam0 = noncentrality(p, alpha, beta, dof)
    if return_direction or p > 3:
        w, v = np.linalg.eigh(Q)
        lmax = w[..., -1]
    else:
        lmax = largest_eigenvalue(Q)
    mdd = np.sqrt(lam0 * np.maximum(lmax, 0.0))
    if return_direction:
        return mdd, v[..., :, -1]
    return mdd


def largest_eigenvalue(Q):
    """Largest eigenvalue of symmetric 1x1, 2x2 or 3x3 matrices, closed form.

    Vectorised over leading axes; for 3x3 the trigonometric solution of the
    characteristic cubic (O. K. Smith, Comm. ACM 4, 1961), which batched
    ``eigh`` needs many times longer for.  Relative precision: rounding for
    distinct eigenvalues; about sqrt(eps) (1e-8) when the two largest
    coincide, where the cubic's root is double — ample for an MDD.

    Examples
    --------
    >>> import numpy as np
    >>> float(largest_eigenvalue(np.diag([1.0, 5.0, 2.0])))
    5.0
    >>> round(float(largest_eigenvalue(np.array([[2.0, 1.0], [1.0, 2.0]]))), 12)
    3.0
    """
    Q = np.asarray(Q, dtype=float)
    p = Q.shape[-1]
    if p == 1:
        return Q[..., 0, 0]
    if p == 2:
        a, b, c = Q[..., 0, 0], Q[..., 1, 1], Q[..., 0, 1]
        return 0.5 * (a + b) + np.hypot(0.5 * (a - b), c)
    if p != 3:
        return np.linalg.eigvalsh(Q)[..., -1]
    a00, a11, a22 = Q[..., 0, 0], Q[..., 1, 1], Q[..., 2, 2]
    a01, a02, a12 = Q[..., 0, 1], Q[..., 0, 2], Q[..., 1, 2]
    off = a01 * a01 + a02 * a02 + a12 * a12
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    s = np.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * off) / 6.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        det = (b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02)
               + a02 * (a01 * a12 - b11 * a02))
        r = np.clip(det / (2.0 * s ** 3), -1.0, 1.0)
        lmax = q + 2.0 * s * np.cos(np.arccos(r) / 3.0)
    return np.where(s > 0, lmax, q)


def error_ellipse(Q, conf=0.95, dof=np.inf):
    """Error ellipse of a 2x2 covariance matrix in (E, N).

    Parameters
    ----------
    Q : array_like, shape (..., 2, 2)
        Covariance in the order (E, N).
    conf : float or None, optional
        Confidence probability of the ellipse; the semi-axes of the standard
        ellipse are scaled by ``k = sqrt(chi2_conf(2))`` (known variance) or
        ``k = sqrt(2 F_conf(2, dof))``.  ``None`` gives the standard ellipse
        (``k = 1``, probability 0.3935 for known variance).
    dof : float, optional
        Degrees of freedom of the variance estimate (``inf``: known).

    Returns
    -------
    a, b : ndarray, shape (...)
        Semi-major and semi-minor axes (unit of ``sqrt(Q)``).
    azimuth : ndarray, shape (...)
        Grid azimuth of the major axis, degrees clockwise from north, in
        [0, 180).

    Examples
    --------
    >>> import numpy as np
    >>> from profileshift.statistics.significance import error_ellipse
    >>> a, b, az = error_ellipse(np.diag([4.0, 1.0]), conf=None)
    >>> float(a), float(b), float(az)
    (2.0, 1.0, 90.0)
    >>> a, b, az = error_ellipse([[2.0, 1.0], [1.0, 2.0]], conf=None)
    >>> round(float(a) ** 2, 12), round(float(b) ** 2, 12), float(az)
    (3.0, 1.0, 45.0)
    """
    Q = _sym(Q)
    qee = Q[..., 0, 0]
    qnn = Q[..., 1, 1]
    qen = Q[..., 0, 1]
    mean = 0.5 * (qee + qnn)
    rad = np.hypot(0.5 * (qee - qnn), qen)
    l1 = mean + rad
    l2 = np.maximum(mean - rad, 0.0)
    if conf is None:
        k = 1.0
    elif np.isinf(dof):
        k = np.sqrt(chi2_ppf(conf, 2))
    else:
        k = np.sqrt(2.0 * f_ppf(conf, 2, dof))
    az = np.degrees(0.5 * np.arctan2(2.0 * qen, qnn - qee)) % 180.0
    az = np.where(az >= 180.0, 0.0, az)     # -tiny % 180 rounds up to 180.0 in floats
    return k * np.sqrt(l1), k * np.sqrt(l2), az


def pooled_variance(s01, f1, s02, f2):
    """Pooled variance of unit weight ``(f1 s01^2 + f2 s02^2) / (f1 + f2)``.

    Examples
    --------
    >>> from profileshift.statistics.significance import pooled_variance
    >>> round(float(pooled_variance(1.08, 146, 1.01, 146)), 6)
    1.09325
    """
    return (f1 * np.square(s01) + f2 * np.square(s02)) / (f1 + f2)


def _blocks(Q, n, p):
    Q = np.asarray(Q, dtype=float)
    if Q.ndim == 3:
        return Q, None
    full = Q.reshape(n, p, n, p)
    idx = np.arange(n)
    return full[idx, :, idx, :], Q


def congruence_test(x1, Q1, s01, f1, x2, Q2, s02, f2, alpha=0.05, pooled=False):
    """Two-epoch congruence test, pointwise and global.

    Parameters
    ----------
    x1, x2 : array_like, shape (n, p)
        Coordinates of the same ``n`` points in epochs 1 and 2 (same order,
        same datum).
    Q1, Q2 : array_like, shape (n*p, n*p) or (n, p, p)
        Cofactor matrices of the coordinates (point-major order
        ``x_1, y_1, ..., x_n, y_n``), or only their p x p diagonal blocks
        (the global test then ignores the correlations between points).
    s01, s02 : float
        Standard deviations of unit weight of the two adjustments (units of
        the coordinates; the differences are returned in those units).
    f1, f2 : float
        Their degrees of freedom.
    alpha : float, optional
        Significance level.
    pooled : bool, optional
        False (default): covariance of the differences ``C = s01^2 Q1 +
        s02^2 Q2``.  True: the classical pooled form ``C = s0^2 (Q1 + Q2)``
        with ``s0^2 = (f1 s01^2 + f2 s02^2)/(f1 + f2)`` (used, e.g., by
        DefAn).  The two agree when ``s01 = s02``.

    Returns
    -------
    CongruenceResult
        Pointwise ``T_i = d_i' C_ii^-1 d_i`` against ``p F_{1-alpha}(p, f1+f2)``
        and global ``Omega = d' C^+ d`` against ``h F_{1-alpha}(h, f1+f2)``,
        ``h = rank(C)``.

    Examples
    --------
    >>> import numpy as np
    >>> from profileshift.statistics.significance import congruence_test
    >>> x1 = np.zeros((2, 2)); x2 = np.array([[1.0, 0.0], [0.0, 0.5]])
    >>> r = congruence_test(x1, np.eye(4), 1.0, 100, x2, np.eye(4), 1.0, 100)
    >>> r.points.statistic.tolist(), r.global_rank, round(float(r.global_statistic), 3)
    ([0.5, 0.125], 4, 0.625)
    """
    x1 = np.asarray(x1, dtype=float)
    x2 = np.asarray(x2, dtype=float)
    n, p = x1.shape
    d = x2 - x1
    b1, full1 = _blocks(Q1, n, p)
    b2, full2 = _blocks(Q2, n, p)
    if pooled:
        s2 = pooled_variance(s01, f1, s02, f2)
        c1 = c2 = s2
    else:
        c1, c2 = np.square(s01), np.square(s02)
    cblocks = c1 * b1 + c2 * b2
    dof = float(f1 + f2)
    points = displacement_test(d, cblocks, alpha=alpha, dof=dof)
    if full1 is None or full2 is None:
        cfull = np.zeros((n * p, n * p))
        for i in range(n):
            cfull[i * p:(i + 1) * p, i * p:(i + 1) * p] = cblocks[i]
    else:
        cfull = c1 * full1 + c2 * full2
    cinv, h = _pinv_rank(cfull)
    dv = d.ravel()
    omega = float(dv @ cinv @ dv)
    h = int(h)
    gcrit = float(h * f_ppf(1.0 - alpha, h, dof))
    gp = float(f_sf(omega / h, h, dof))
    return CongruenceResult(d=d, points=points, global_statistic=omega, global_rank=h,
                            global_critical=gcrit, global_p_value=gp,
                            global_moving=omega > gcrit, dof=dof)


def translation_datum(n, p=3):
    """Datum matrix G (p x n p) of a translation: ``G = [I_p I_p ... I_p]``.

    Examples
    --------
    >>> from profileshift.statistics.significance import translation_datum
    >>> translation_datum(2, 2).tolist()
    [[1.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 1.0]]
    """
    return np.tile(np.eye(p), (1, n))


def s_transformation(d, Q, G, weights=None):
    """Datum (S-) transformation of a displacement vector and its cofactors.

    ``S = I - G' (G W G')^+ G W``; returns ``S d`` and ``S Q S'``: the
    displacements re-expressed in the datum in which the weighted sum of the
    datum parameters of the points with weight ``W`` vanishes (e.g. for a
    translation datum, the weighted mean displacement of the datum points is
    zero).

    Parameters
    ----------
    d : array_like, shape (m,)
    Q : array_like, shape (m, m)
    G : array_like, shape (k, m)
        Datum matrix, e.g. :func:`translation_datum`.
    weights : array_like, shape (m,), optional
        Diagonal of W (1 for datum points, 0 for the others); all ones by
        default.

    Returns
    -------
    d_s : ndarray, shape (m,)
    Q_s : ndarray, shape (m, m)

    Examples
    --------
    >>> import numpy as np
    >>> from profileshift.statistics.significance import s_transformation, translation_datum
    >>> d = np.array([1.0, 2.0, 6.0])
    >>> ds, _ = s_transformation(d, np.eye(3), translation_datum(3, 1), [1, 1, 0])
    >>> ds.tolist()
    [-0.5, 0.5, 4.5]
    """
    d = np.asarray(d, dtype=float)
    Q = np.asarray(Q, dtype=float)
    G = np.asarray(G, dtype=float)
    m = d.size
    w = np.ones(m) if weights is None else np.asarray(weights, dtype=float)
    GW = G * w[None, :]
    inv, _ = _pinv_rank(GW @ G.T)
    S = np.eye(m) - G.T @ inv @ GW
    return S @ d, S @ Q @ S.T


def iwst(d, Q, G, tol, zero, max_iter=20):
    """Iteratively weighted similarity (S-) transformation (IWST).

    Starts with an S-transformation with unit weights, then repeats it with
    the weights ``w_k = 1/|d_k|`` of the current transformed displacements
    (``w_k = 0`` where ``|d_k| < zero``) until no component changes by
    ``tol`` or more, or ``max_iter`` weighted transformations have been made.
    This minimises approximately the L1 norm of the displacements, so the
    datum is defined by the points that did not move.

    Parameters
    ----------
    d : array_like, shape (m,)
        Displacements.
    Q : array_like, shape (m, m)
        Their cofactor (or covariance) matrix.
    G : array_like, shape (k, m)
        Datum matrix.
    tol : float
        Convergence threshold, unit of ``d``.
    zero : float
        Components below this magnitude get weight 0, unit of ``d``.
    max_iter : int, optional

    Returns
    -------
    d_s, Q_s : ndarray
        Transformed displacements and cofactors.
    weights : ndarray, shape (m,)
        The last weights used.
    iterations : int
        Number of weighted transformations.

    Examples
    --------
    >>> import numpy as np
    >>> from profileshift.statistics.significance import iwst, translation_datum
    >>> d = np.array([1.0, 1.1, 0.9, 1.0, 5.0])   # one point moved by 4
    >>> ds, _, w, it = iwst(d, np.eye(5), translation_datum(5, 1), 1e-6, 1e-9)
    >>> np.round(ds, 3).tolist() == [0.0, 0.1, -0.1, 0.0, 4.0]
    True
    """
    d = np.asarray(d, dtype=float)
    Q = np.asarray(Q, dtype=float)
    cur = s_transformation(d, Q, G)[0]
    it = 0
    while True:
        a = np.abs(cur)
        w = np.where(a < zero, 0.0, 1.0 / np.where(a < zero, 1.0, a))
        new, qnew = s_transformation(d, Q, G, w)
        it += 1
        if np.all(np.abs(new - cur) < tol) or it >= max_iter:
            return new, qnew, w, it
        cur = new
