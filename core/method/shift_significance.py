"""Is this benchmark moving?  Significance columns for the results of any method.

:func:`add_significance` tests every row's shift (map frame: dE, dN grid mm,
dH mm) against the best covariance the method supplies:

* adjusted method: the full 3x3 covariance (``cov_EE/EN/NN``, ``cov_EH/NH``,
  ``cov_HH`` columns, from the adjustment);
* rigorous and paper methods: the horizontal ``cov_EE/EN/NN`` (a-priori
  across error and taping error) and ``m_dH_mm`` for the height, with no
  correlation between plan and height;
* geodetic rows (stations, targets, controls): their geodetic errors.

The covariances are a-priori ones (known variance), so the statistic
``T = d' Q^-1 d`` is tested against ``chi2(p)`` (p = 3 for the 3D shift, 2 for
the horizontal one).  The quadratic form does not depend on the frame, so the
alignment, common-line and map frames give the same ``T``.
"""

import numpy as np

from ..statistics.significance import displacement_test, error_ellipse, minimal_detectable_displacement

__all__ = ["add_significance", "SIGNIFICANCE_COLUMNS", "covariance_map"]

SIGNIFICANCE_COLUMNS = [
    "T_3d", "p_3d", "moving", "T_h", "p_h", "moving_h", "mdd_3d_mm", "mdd_h_mm",
    "ell95_a_mm", "ell95_b_mm", "ell95_azimuth_deg",
]


def covariance_map(results):
    """Shifts ``[n, 3]`` (dE, dN, dH) and covariances ``[n, 3, 3]`` from the columns."""
    c = results.columns
    n = len(results)
    d = np.stack([c["dE_mm"], c["dN_mm"], c["dH_mm"]], -1).astype(float)
    Q = np.zeros((n, 3, 3))
    Q[:, 0, 0] = c["cov_EE_mm2"]
    Q[:, 1, 1] = c["cov_NN_mm2"]
    Q[:, 0, 1] = Q[:, 1, 0] = c["cov_EN_mm2"]
    if "cov_HH_mm2" in c:
        Q[:, 2, 2] = c["cov_HH_mm2"]
        Q[:, 0, 2] = Q[:, 2, 0] = c["cov_EH_mm2"]
        Q[:, 1, 2] = Q[:, 2, 1] = c["cov_NH_mm2"]
    else:
        Q[:, 2, 2] = np.asarray(c["m_dH_mm"], float) ** 2
    return d, Q


def _positive_definite(Q):
    """Sylvester's criterion for 2x2 or 3x3 symmetric matrices (all leading minors > 0)."""
    m1 = Q[..., 0, 0]
    m2 = Q[..., 0, 0] * Q[..., 1, 1] - Q[..., 0, 1] * Q[..., 1, 0]
    if Q.shape[-1] == 2:
        return (m1 > 0) & (m2 > 0)
    return (m1 > 0) & (m2 > 0) & (np.linalg.det(Q) > 0)


def add_significance(results, alpha=0.05, conf=0.95, beta=0.20):
    """Add the significance columns to ``results`` (in place) and return it.

    Parameters
    ----------
    results : Results
    alpha : float
        Significance level of the tests (probability of calling a stable
        benchmark moving).
    conf : float
        Confidence probability of the error ellipse (``ell_*``).
    beta : float
        Type II error for the minimal detectable displacement (power 1 - beta).

    Columns added (:data:`SIGNIFICANCE_COLUMNS`): ``T_3d``, ``p_3d``,
    ``moving`` (3D test at ``alpha``), ``T_h``, ``p_h``, ``moving_h``
    (horizontal), ``mdd_3d_mm``, ``mdd_h_mm`` (Baarda, worst direction),
    ``ell95_a_mm``, ``ell95_b_mm``, ``ell95_azimuth_deg`` (horizontal ellipse at
    ``conf``, grid mm, azimuth of the major axis).  Rows without a finite shift or
    a positive definite covariance get NaN and ``moving = False``.
    ``results.meta["significance"]`` records the levels and critical values.
    """
    d, Q = covariance_map(results)
    n = len(results)
    ok = np.isfinite(d).all(-1) & np.isfinite(Q).all((-2, -1))
    with np.errstate(invalid="ignore"):
        ok &= _positive_definite(Q)
    okh = np.isfinite(d[:, :2]).all(-1) & np.isfinite(Q[:, :2, :2]).all((-2, -1))
    with np.errstate(invalid="ignore"):
        okh &= _positive_definite(Q[:, :2, :2])
    out = {c: np.full(n, np.nan) for c in SIGNIFICANCE_COLUMNS}
    out["moving"] = np.zeros(n, dtype=bool)
    out["moving_h"] = np.zeros(n, dtype=bool)
    crit3 = crit2 = np.nan
    if ok.any():
        t3 = displacement_test(d[ok], Q[ok], alpha=alpha)
        out["T_3d"][ok], out["p_3d"][ok], out["moving"][ok] = t3.statistic, t3.p_value, t3.moving
        out["mdd_3d_mm"][ok] = minimal_detectable_displacement(Q[ok], alpha, beta)
        crit3 = float(t3.critical)
    if okh.any():
        Qh = Q[okh][:, :2, :2]
        t2 = displacement_test(d[okh, :2], Qh, alpha=alpha)
        out["T_h"][okh], out["p_h"][okh], out["moving_h"][okh] = (t2.statistic, t2.p_value,
                                                                  t2.moving)
        out["mdd_h_mm"][okh] = minimal_detectable_displacement(Qh, alpha, beta)
        a, b, az = error_ellipse(Qh, conf=conf)
        out["ell95_a_mm"][okh], out["ell95_b_mm"][okh], out["ell95_azimuth_deg"][okh] = a, b, az
        crit2 = float(t2.critical)
    for c in SIGNIFICANCE_COLUMNS:
        results.columns[c] = out[c]
    results.meta["significance"] = dict(
        alpha=float(alpha), beta=float(beta), ellipse_confidence=float(conf),
        distribution="chi2", critical_3d=crit3, critical_h=crit2,
        covariance="full 3x3 (adjustment)" if "cov_HH_mm2" in results.columns
        else "horizontal cov_EE/EN/NN and m_dH_mm, plan and height uncorrelated")
    return results
