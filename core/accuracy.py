"""A-priori standard errors of the displacements (Burak's eqs. 11-14, re-derived).

The linearised working formulas (docs/method.md, eqs. M5 and M9) are
differentiated with respect to every error source, the orientation correction
from the controls included, and the squares summed:

* image errors of the pass means of O, the controls and the benchmark on each
  plate (px and pz precision from the pass differences), averaged over the
  plates used;
* the geodetic shifts of the station S, the target O and each control
  (``m_plan_mm`` per plan axis, ``m_H_mm``), common to all plates;
* the taped along-line shift of the benchmark.

With no control the result reduces to the corrected form of the printed
(12) and (11): ``m_dX^2 = (y'/f m_dx)^2 + (k m_XO)^2 + ((1-k) m_XS)^2 +
(x/f)^2 (m_dy^2 + m_dyS^2)`` with k = y'/y0' (the print has k+1 for 1-k).
"""

import numpy as np

__all__ = ["apriori", "direct_sensitivities"]


def direct_sensitivities(f, x, z, Y, yi_, y0_, ZO, SX, OX, ZC, OZ):
    """Partial derivatives of dX, dZ (working formulas, no correction).

    Columns: S_X, S_Y, S_Z, O_X, O_Y, O_Z, dy (the point's own along shift).
    All lengths in mm.  Returns two arrays ``[..., 7]``.
    """
    k = yi_ / y0_
    dk_dy = 1.0 / y0_
    dk_dSY = -(1.0 - k) / y0_
    dk_dOY = -k / y0_
    zero = np.zeros(np.broadcast(x, k).shape)
    one = np.ones_like(zero)
    DX = np.stack([one * (1 - k), -x / f + (OX - SX) * dk_dSY, zero,
                   one * k, (OX - SX) * dk_dOY, zero,
                   x / f + (OX - SX) * dk_dy], -1)
    DZ = np.stack([zero, -z / f + (OZ - ZC + ZO) * dk_dSY, one * (1 - k),
                   zero, (OZ - ZC + ZO) * dk_dOY, one * k,
                   z / f + (OZ - ZC + ZO) * dk_dy], -1)
    return DX, DZ


def _plate_mean(v):
    m = v.mean(axis=1)
    bad = np.isnan(m)
    if bad.any():
        m[bad] = np.nanmean(v[bad], axis=1)
    return m


def _mat(b):
    """2x2 basis matrices as elements: ((m00, m01), (m10, m11)) from _basis output."""
    return (b[0], b[1]), (b[2], b[3])


def _mm(A, B):
    """Elementwise product of 2x2 matrices given as nested element tuples."""
    return ((A[0][0] * B[0][0] + A[0][1] * B[1][0], A[0][0] * B[0][1] + A[0][1] * B[1][1]),
            (A[1][0] * B[0][0] + A[1][1] * B[1][0], A[1][0] * B[0][1] + A[1][1] * B[1][1]))


def _mmT(A, B):
    """A @ B.T for element-tuple 2x2 matrices."""
    return ((A[0][0] * B[0][0] + A[0][1] * B[0][1], A[0][0] * B[1][0] + A[0][1] * B[1][1]),
            (A[1][0] * B[0][0] + A[1][1] * B[0][1], A[1][0] * B[1][0] + A[1][1] * B[1][1]))


def apriori(geo, survey, gb, a_b, x0b, z0b, ctl, x0c, z0c, zO_raw0, sigma, n_plates):
    """mp_dX, mp_dZ (mm) of benchmarks ``gb``; see the module docstring.

    Vectorised over all benchmarks at once; the only loop runs over control
    slots (the largest number of controls of an alignment).  ``sigma`` is
    ``[A, 2]``: precision of a pass mean in px and pz (mm).
    """
    from .reduction import _basis, OBS_SIGMA_MM, PRIOR_SIGMA_RAD
    f = geo.f
    ga = survey.ap_alignment
    A = len(geo.E0)
    lam = (OBS_SIGMA_MM / PRIOR_SIGMA_RAD) ** 2
    # reference image coordinates: measured or predicted, never NaN on existing plates
    with np.errstate(invalid="ignore"):
        xb, zb = _plate_mean(x0b), _plate_mean(z0b)
        xc = _plate_mean(x0c) if len(ctl) else np.zeros(0)
        zc = _plate_mean(z0c) if len(ctl) else np.zeros(0)
    S, O = geo.S, geo.O
    ZC = S[:, 2] + geo.dh
    y0_ = geo.O0[:, 1] + O[:, 1] - S[:, 1]

    def geom(g, a, x, z):
        yi_ = geo.Y[g] + np.nan_to_num(geo.shift[g, 1]) - S[a, 1]
        DX, DZ = direct_sensitivities(f, x, z, geo.Y[g], yi_, y0_[a], geo.O0[a, 2],
                                      S[a, 0], O[a, 0], ZC[a], O[a, 2])
        return yi_, DX, DZ

    yi_, DX, DZ = geom(gb, a_b, xb, zb)
    n = len(gb)
    d0, d1 = sigma[a_b, 0] ** 2, sigma[a_b, 1] ** 2
    # variances of the epoch-common inputs
    var_S, var_O = geo.S_m[a_b] ** 2, geo.O_m[a_b] ** 2
    var_dy = geo.shift_m[gb, 1] ** 2
    sens_X_SO = DX[:, :6].copy()
    sens_Z_SO = DZ[:, :6].copy()
    sens_X_dy, sens_Z_dy = DX[:, 6].copy(), DZ[:, 6].copy()
    img_x, img_z = d0.copy(), d1.copy()                        # the benchmark's own pointing
    slot_var_X = np.zeros(n)
    slot_var_Z = np.zeros(n)
    if len(ctl):
        a_c = ga[ctl]
        Bc = _mat(_basis(xc, zc, zO_raw0[a_c], f))
        # normal matrices per alignment: N = sum_c Bc^T Bc + lam I
        N = np.zeros((A, 2, 2))
        for i, j in ((0, 0), (0, 1), (1, 1)):
            N[:, i, j] = np.bincount(a_c, Bc[0][i] * Bc[0][j] + Bc[1][i] * Bc[1][j], A)
        N[:, 1, 0] = N[:, 0, 1]
        N[:, 0, 0] += lam
        N[:, 1, 1] += lam
        Ni = np.linalg.inv(N)[a_b]
        Bi = _mat(_basis(xb, zb, zO_raw0[a_b], f))
        BiN = _mm(Bi, ((Ni[:, 0, 0], Ni[:, 0, 1]), (Ni[:, 1, 0], Ni[:, 1, 1])))
        yc_, DXc, DZc = geom(ctl, a_c, xc, zc)
        # control slots: the j-th control of each alignment
        order = np.argsort(a_c, kind="stable")
        first = np.searchsorted(a_c[order], np.arange(A))
        count = np.bincount(a_c, minlength=A)
        msum = [[np.zeros(n), np.zeros(n)], [np.zeros(n), np.zeros(n)]]
        corr_X_SO = np.zeros((n, 6))
        corr_Z_SO = np.zeros((n, 6))
        for j in range(int(count.max())):
            has = count[a_b] > j
            ci = order[np.minimum(first[a_b] + j, len(order) - 1)]          # control row
            w = has.astype(float)
            Bcj = ((Bc[0][0][ci] * w, Bc[0][1][ci] * w), (Bc[1][0][ci] * w, Bc[1][1][ci] * w))
            M = _mmT(BiN, Bcj)                                               # B_i N^-1 B_c^T
            for r in range(2):
                for c in range(2):
                    msum[r][c] += M[r][c]
            img_x += M[0][0] ** 2 * d0 + M[0][1] ** 2 * d1
            img_z += M[1][0] ** 2 * d0 + M[1][1] ** 2 * d1
            # d(calc_c)/du (image mm per mm), rows x and z; columns S,O (6) and own (3)
            k = (f / yc_[ci])[:, None]
            dcx_SO, dcz_SO = -DXc[ci, :6] * k, -DZc[ci, :6] * k
            dcx_own = np.stack([k[:, 0], -DXc[ci, 6] * k[:, 0], np.zeros(n)], -1)
            dcz_own = np.stack([np.zeros(n), -DZc[ci, 6] * k[:, 0], k[:, 0]], -1)
            corr_X_SO += M[0][0][:, None] * dcx_SO + M[0][1][:, None] * dcz_SO
            corr_Z_SO += M[1][0][:, None] * dcx_SO + M[1][1][:, None] * dcz_SO
            own_X = (M[0][0][:, None] * dcx_own + M[0][1][:, None] * dcz_own) * (yi_ / f)[:, None]
            own_Z = (M[1][0][:, None] * dcx_own + M[1][1][:, None] * dcz_own) * (yi_ / f)[:, None]
            var_c = geo.shift_m[ctl[ci]] ** 2
            slot_var_X += np.sum(own_X ** 2 * var_c, axis=1) * w
            slot_var_Z += np.sum(own_Z ** 2 * var_c, axis=1) * w
        # the target's pointing enters through every control: (I - sum M)
        I_M = ((1 - msum[0][0], -msum[0][1]), (-msum[1][0], 1 - msum[1][1]))
        img_x += I_M[0][0] ** 2 * d0 + I_M[0][1] ** 2 * d1
        img_z += I_M[1][0] ** 2 * d0 + I_M[1][1] ** 2 * d1
        sens_X_SO += (yi_ / f)[:, None] * corr_X_SO
        sens_Z_SO += (yi_ / f)[:, None] * corr_Z_SO
    else:
        img_x += d0
        img_z += d1
    var_SO = np.concatenate([var_S, var_O], axis=1)
    var_X = np.sum(sens_X_SO ** 2 * var_SO, axis=1) + sens_X_dy ** 2 * var_dy + slot_var_X
    var_Z = np.sum(sens_Z_SO ** 2 * var_SO, axis=1) + sens_Z_dy ** 2 * var_dy + slot_var_Z
    m = np.maximum(n_plates, 1)
    var_X += (yi_ / f) ** 2 * img_x / m
    var_Z += (yi_ / f) ** 2 * img_z / m
    return np.sqrt(var_X), np.sqrt(var_Z)
