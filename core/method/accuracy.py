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

from .camera import OBS_SIGMA_MM, PRIOR_SIGMA_RAD, image_basis
from .passes import plate_mean

__all__ = ["apriori", "sensitivities"]


def _mat(b):
    """2x2 basis matrices as elements: ((m00, m01), (m10, m11)) from image_basis output."""
    return (b[0], b[1]), (b[2], b[3])


def _mm(A, B):
    """Elementwise product of 2x2 matrices given as nested element tuples."""
    return ((A[0][0] * B[0][0] + A[0][1] * B[1][0], A[0][0] * B[0][1] + A[0][1] * B[1][1]),
            (A[1][0] * B[0][0] + A[1][1] * B[1][0], A[1][0] * B[0][1] + A[1][1] * B[1][1]))


def _mmT(A, B):
    """A @ B.T for element-tuple 2x2 matrices."""
    return ((A[0][0] * B[0][0] + A[0][1] * B[0][1], A[0][0] * B[1][0] + A[0][1] * B[1][1]),
            (A[1][0] * B[0][0] + A[1][1] * B[0][1], A[1][0] * B[1][0] + A[1][1] * B[1][1]))


def sensitivities(f, x, z, yi_, y0_, ZO, SX, OX, ZC, OZ):
    """Non-zero partial derivatives of dX and dZ (the working formulas M5, M9).

    Returns two dicts of arrays keyed by the input they differentiate: ``SX,
    SY, SZ`` (station shift), ``OX, OY, OZ`` (target shift) and ``dy`` (the
    point's own along-line shift).  All lengths in mm.
    """
    k = yi_ / y0_
    dk_dSY = -(1.0 - k) / y0_
    dk_dOY = -k / y0_
    gx, gz = OX - SX, OZ - ZC + ZO
    DX = {"SX": 1.0 - k, "SY": -x / f + gx * dk_dSY, "OX": k, "OY": gx * dk_dOY,
          "dy": x / f + gx / y0_}
    DZ = {"SY": -z / f + gz * dk_dSY, "SZ": 1.0 - k, "OY": gz * dk_dOY, "OZ": k,
          "dy": z / f + gz / y0_}
    return DX, DZ


_BASE = ("SX", "SY", "SZ", "OX", "OY", "OZ")


def apriori(geo, survey, gb, a_b, x0b, z0b, ctl, x0c, z0c, zO_raw0, sigma, n_plates):
    """mp_dX, mp_dZ (mm) of benchmarks ``gb``; see the module docstring.

    Vectorised over all benchmarks, one 1-D array per non-zero sensitivity;
    the only loop runs over control slots (the largest number of controls of
    an alignment).  ``sigma`` is ``[A, 2]``: precision of a pass mean in px
    and pz (mm).
    """
    f = geo.f
    ga = survey.ap_alignment
    A = len(geo.E0)
    lam = (OBS_SIGMA_MM / PRIOR_SIGMA_RAD) ** 2
    # reference image coordinates: measured or predicted, never NaN on existing plates
    with np.errstate(invalid="ignore"):
        xb, zb = plate_mean(x0b), plate_mean(z0b)
        xc = plate_mean(x0c) if len(ctl) else np.zeros(0)
        zc = plate_mean(z0c) if len(ctl) else np.zeros(0)
    S, O = geo.S, geo.O
    ZC = S[:, 2] + geo.dh
    y0_ = geo.O0[:, 1] + O[:, 1] - S[:, 1]

    def geom(g, a, x, z):
        yi_ = geo.Y[g] + np.nan_to_num(geo.shift[g, 1]) - S[a, 1]
        DX, DZ = sensitivities(f, x, z, yi_, y0_[a], geo.O0[a, 2], S[a, 0], O[a, 0],
                               ZC[a], O[a, 2])
        return yi_, DX, DZ

    yi_, DX, DZ = geom(gb, a_b, xb, zb)
    n = len(gb)
    r = yi_ / f                                           # object mm per image mm
    d0, d1 = sigma[a_b, 0] ** 2, sigma[a_b, 1] ** 2
    sens_X = {u: DX.get(u, 0.0) for u in _BASE}
    sens_Z = {u: DZ.get(u, 0.0) for u in _BASE}
    img_x, img_z = d0.copy(), d1.copy()                   # the benchmark's own pointing
    own_var_X = np.zeros(n)
    own_var_Z = np.zeros(n)
    if len(ctl):
        a_c = ga[ctl]
        Bc = _mat(image_basis(xc, zc, zO_raw0[a_c], f))
        # normal matrices per alignment: N = sum_c Bc^T Bc + lam I
        N = np.zeros((A, 2, 2))
        for i, j in ((0, 0), (0, 1), (1, 1)):
            N[:, i, j] = np.bincount(a_c, Bc[0][i] * Bc[0][j] + Bc[1][i] * Bc[1][j], A)
        N[:, 1, 0] = N[:, 0, 1]
        N[:, 0, 0] += lam
        N[:, 1, 1] += lam
        Ni = np.linalg.inv(N)[a_b]
        Bi = _mat(image_basis(xb, zb, zO_raw0[a_b], f))
        BiN = _mm(Bi, ((Ni[:, 0, 0], Ni[:, 0, 1]), (Ni[:, 1, 0], Ni[:, 1, 1])))
        yc_, DXc, DZc = geom(ctl, a_c, xc, zc)
        kc = f / yc_                                       # image mm per object mm, control
        var_c = geo.shift_m[ctl] ** 2                      # [nc, 3]: across, along, up
        # control slots: the j-th control of each alignment
        order = np.argsort(a_c, kind="stable")
        first = np.searchsorted(a_c[order], np.arange(A))
        count = np.bincount(a_c, minlength=A)
        msum = [[np.zeros(n), np.zeros(n)], [np.zeros(n), np.zeros(n)]]
        for j in range(int(count.max())):
            w = (count[a_b] > j).astype(float)
            ci = order[np.minimum(first[a_b] + j, len(order) - 1)]          # control row
            Bcj = tuple(tuple(Bc[p][q][ci] * w for q in range(2)) for p in range(2))
            M = _mmT(BiN, Bcj)                                               # B_i N^-1 B_c^T
            for p in range(2):
                for q in range(2):
                    msum[p][q] += M[p][q]
            img_x += M[0][0] ** 2 * d0 + M[0][1] ** 2 * d1
            img_z += M[1][0] ** 2 * d0 + M[1][1] ** 2 * d1
            # the correction subtracts B_i theta; theta follows the control's predicted
            # image shift, whose derivative is -(f/y_c') times the control's sensitivities
            k = kc[ci]
            for u in _BASE:
                cx = DXc[u][ci] if u in DXc else 0.0
                cz = DZc[u][ci] if u in DZc else 0.0
                sens_X[u] = sens_X[u] - r * k * (M[0][0] * cx + M[0][1] * cz)
                sens_Z[u] = sens_Z[u] - r * k * (M[1][0] * cx + M[1][1] * cz)
            # the control's own shift: across (x), along (both), up (z)
            vc = var_c[ci]
            cy_x = M[0][0] * DXc["dy"][ci] + M[0][1] * DZc["dy"][ci]
            cy_z = M[1][0] * DXc["dy"][ci] + M[1][1] * DZc["dy"][ci]
            own_var_X += w * (r * k) ** 2 * (M[0][0] ** 2 * vc[:, 0] + cy_x ** 2 * vc[:, 1]
                                             + M[0][1] ** 2 * vc[:, 2])
            own_var_Z += w * (r * k) ** 2 * (M[1][0] ** 2 * vc[:, 0] + cy_z ** 2 * vc[:, 1]
                                             + M[1][1] ** 2 * vc[:, 2])
        # the target's pointing enters through every control: (I - sum M)
        I_M = ((1 - msum[0][0], -msum[0][1]), (-msum[1][0], 1 - msum[1][1]))
        img_x += I_M[0][0] ** 2 * d0 + I_M[0][1] ** 2 * d1
        img_z += I_M[1][0] ** 2 * d0 + I_M[1][1] ** 2 * d1
    else:
        img_x += d0
        img_z += d1
    vS, vO = geo.S_m[a_b] ** 2, geo.O_m[a_b] ** 2
    var_u = {"SX": vS[:, 0], "SY": vS[:, 1], "SZ": vS[:, 2],
             "OX": vO[:, 0], "OY": vO[:, 1], "OZ": vO[:, 2]}
    var_dy = geo.shift_m[gb, 1] ** 2
    var_X = sum(sens_X[u] ** 2 * var_u[u] for u in _BASE) + DX["dy"] ** 2 * var_dy + own_var_X
    var_Z = sum(sens_Z[u] ** 2 * var_u[u] for u in _BASE) + DZ["dy"] ** 2 * var_dy + own_var_Z
    m = np.maximum(n_plates, 1)
    var_X = var_X + r ** 2 * img_x / m
    var_Z = var_Z + r ** 2 * img_z / m
    return np.sqrt(var_X), np.sqrt(var_Z)
