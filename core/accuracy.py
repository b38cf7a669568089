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


def apriori(geo, survey, gb, a_b, x0b, z0b, ctl, x0c, z0c, zO_raw0, sigma, n_plates):
    """mp_dX, mp_dZ (mm) of benchmarks ``gb``; see the module docstring.

    ``sigma`` is ``[A, 2]``: precision of a pass mean in px and pz (mm).
    """
    from .reduction import _basis, OBS_SIGMA_MM, PRIOR_SIGMA_RAD
    f = geo.f
    ga = survey.ap_alignment
    mp_dX = np.full(len(gb), np.nan)
    mp_dZ = np.full(len(gb), np.nan)
    with np.errstate(invalid="ignore"):
        xb = np.nanmean(x0b, axis=1)
        zb = np.nanmean(z0b, axis=1)
        xc_all = np.nanmean(x0c, axis=1) if len(ctl) else np.zeros(0)
        zc_all = np.nanmean(z0c, axis=1) if len(ctl) else np.zeros(0)
    lam = (OBS_SIGMA_MM / PRIOR_SIGMA_RAD) ** 2
    for a in np.unique(a_b):
        sel = np.flatnonzero(a_b == a)
        S, O = geo.S[a], geo.O[a]
        ZC = S[2] + geo.dh[a]
        y0 = geo.O0[a, 1]
        ZO = geo.O0[a, 2]
        y0_ = y0 + O[1] - S[1]
        zO = zO_raw0[a]

        def geom(g, x, z):
            Y = geo.Y[g]
            yi_ = Y + np.nan_to_num(geo.shift[g, 1]) - S[1]
            DX, DZ = direct_sensitivities(f, x, z, Y, yi_, y0_, ZO, S[0], O[0], ZC, O[2])
            return yi_, DX, DZ

        g = gb[sel]
        yi_, DX, DZ = geom(g, xb[sel], zb[sel])
        cs = np.flatnonzero(ga[ctl] == a)
        nc = len(cs)
        U = 7 + 3 * nc
        sens_X = np.zeros((len(sel), U))
        sens_Z = np.zeros((len(sel), U))
        sens_X[:, :6], sens_Z[:, :6] = DX[:, :6], DZ[:, :6]
        sens_X[:, U - 1], sens_Z[:, U - 1] = DX[:, 6], DZ[:, 6]
        D = np.diag(sigma[a] ** 2)
        Bi = np.stack([np.stack(_basis(xb[sel], zb[sel], zO, f)[:2], -1),
                       np.stack(_basis(xb[sel], zb[sel], zO, f)[2:], -1)], -2)  # [n,2,2]
        img = np.broadcast_to(D, (len(sel), 2, 2)).copy()
        if nc:
            xc, zc = xc_all[cs], zc_all[cs]
            bc = _basis(xc, zc, zO, f)
            Bc = np.stack([np.stack(bc[:2], -1), np.stack(bc[2:], -1)], -2)      # [nc,2,2]
            N = np.einsum("cji,cjk->ik", Bc, Bc) + lam * np.eye(2)
            Ninv = np.linalg.inv(N)
            M = np.einsum("nij,jk,clk->ncil", Bi, Ninv, Bc)                        # [n,nc,2,2]
            Msum = M.sum(axis=1)
            I = np.eye(2)
            img = (img + np.einsum("ncij,jk,nclk->nil", M, D, M)
                   + np.einsum("nij,jk,nlk->nil", I - Msum, D, I - Msum))
            yc_, DXc, DZc = geom(ctl[cs], xc, zc)
            # d calc_c / d u  (image mm per mm of input), [nc, 2, U]
            dcalc = np.zeros((nc, 2, U))
            for j in range(nc):
                for row, Dc in ((0, DXc[j]), (1, DZc[j])):
                    dcalc[j, row, :6] = -Dc[:6]
                    base = 6 + 3 * j
                    dcalc[j, row, base + 1] = -Dc[6]          # the control's own along shift
                    dcalc[j, row, base + (0 if row == 0 else 2)] += 1.0
                dcalc[j] *= f / yc_[j]
            corr = np.einsum("ncij,cju->niu", M, dcalc)                           # [n,2,U]
            sens_X += (yi_ / f)[:, None] * corr[:, 0, :]
            sens_Z += (yi_ / f)[:, None] * corr[:, 1, :]
        var_u = np.concatenate([geo.S_m[a], geo.O_m[a]]
                               + [geo.shift_m[ctl[c]] for c in cs]) ** 2
        var_u = np.concatenate([var_u, np.zeros(1)])
        var_X = sens_X ** 2 @ var_u + (sens_X[:, -1] * geo.shift_m[g, 1]) ** 2
        var_Z = sens_Z ** 2 @ var_u + (sens_Z[:, -1] * geo.shift_m[g, 1]) ** 2
        n = np.maximum(n_plates[sel], 1)
        var_X += (yi_ / f) ** 2 * img[:, 0, 0] / n
        var_Z += (yi_ / f) ** 2 * img[:, 1, 1] / n
        mp_dX[sel] = np.sqrt(var_X)
        mp_dZ[sel] = np.sqrt(var_Z)
    return mp_dX, mp_dZ
