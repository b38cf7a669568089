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
    # reference image coordinates: measured or predicted, never NaN on existing plates
    with np.errstate(invalid="ignore"):
        xb, zb = plate_mean(x0b), plate_mean(z0b)
        xc = plate_mean(x0c) if len(ctl) else np.zeros(0)
        zc = plate_mean(z0c) if len(ctl) else np.zeros(0)
    yi_, DX, DZ = _point_sensitivities(geo, gb, a_b, xb, zb)
    t = _Terms(DX, DZ, yi_ / geo.f, sigma[a_b, 0] ** 2, sigma[a_b, 1] ** 2)
    if len(ctl):
        _through_the_controls(geo, survey, t, a_b, xb, zb, ctl, xc, zc, zO_raw0)
    else:
        t.img_x += t.d0
        t.img_z += t.d1
    return _standard_errors(geo, gb, a_b, t, DX, DZ, n_plates)


def _point_sensitivities(geo, g, a, x, z):
    """``y'`` (mm, along the line from S) and :func:`sensitivities` of the
    alignment points ``g`` of alignments ``a`` at image coordinates ``x, z``."""
    S, O = geo.S, geo.O
    ZC = S[:, 2] + geo.dh
    y0_ = geo.O0[:, 1] + O[:, 1] - S[:, 1]
    yi_ = geo.Y[g] + np.nan_to_num(geo.shift[g, 1]) - S[a, 1]
    DX, DZ = sensitivities(geo.f, x, z, yi_, y0_[a], geo.O0[a, 2], S[a, 0], O[a, 0],
                           ZC[a], O[a, 2])
    return yi_, DX, DZ


class _Terms:
    """The sums of :func:`apriori`, per benchmark: the sensitivities ``sens_X``,
    ``sens_Z`` to the base shifts (orientation correction included), the
    variance factors of the image errors ``img_x``, ``img_z`` (the benchmark's
    own pointing, the controls', the target's; mm^2 per image px/pz variance
    ``d0``, ``d1``) and the variances from the controls' own shifts
    ``own_var_X``, ``own_var_Z``; ``r`` is object mm per image mm."""

    def __init__(self, DX, DZ, r, d0, d1):
        self.r, self.d0, self.d1 = r, d0, d1
        self.sens_X = {u: DX.get(u, 0.0) for u in _BASE}
        self.sens_Z = {u: DZ.get(u, 0.0) for u in _BASE}
        self.img_x, self.img_z = d0.copy(), d1.copy()         # the benchmark's own pointing
        self.own_var_X = np.zeros(len(r))
        self.own_var_Z = np.zeros(len(r))


def _orientation_normals(Bc, a_c, A):
    """Normal matrices ``[A, 2, 2]`` of the orientation per alignment from its
    controls' image bases: N = sum_c Bc^T Bc + lam I."""
    lam = (OBS_SIGMA_MM / PRIOR_SIGMA_RAD) ** 2
    N = np.zeros((A, 2, 2))
    for i, j in ((0, 0), (0, 1), (1, 1)):
        N[:, i, j] = np.bincount(a_c, Bc[0][i] * Bc[0][j] + Bc[1][i] * Bc[1][j], A)
    N[:, 1, 0] = N[:, 0, 1]
    N[:, 0, 0] += lam
    N[:, 1, 1] += lam
    return N


def _through_the_controls(geo, survey, t, a_b, xb, zb, ctl, xc, zc, zO_raw0):
    """Add to ``t`` what the orientation correction from the controls ``ctl``
    brings: their pointings, their base sensitivities, their own shifts, the
    target's pointing; slot by slot (the j-th control of every alignment)."""
    f = geo.f
    A = len(geo.E0)
    n = len(a_b)
    a_c = survey.ap_alignment[ctl]
    Bc = _mat(image_basis(xc, zc, zO_raw0[a_c], f))
    Ni = np.linalg.inv(_orientation_normals(Bc, a_c, A))[a_b]
    Bi = _mat(image_basis(xb, zb, zO_raw0[a_b], f))
    BiN = _mm(Bi, ((Ni[:, 0, 0], Ni[:, 0, 1]), (Ni[:, 1, 0], Ni[:, 1, 1])))
    yc_, DXc, DZc = _point_sensitivities(geo, ctl, a_c, xc, zc)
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
        t.img_x += M[0][0] ** 2 * t.d0 + M[0][1] ** 2 * t.d1
        t.img_z += M[1][0] ** 2 * t.d0 + M[1][1] ** 2 * t.d1
        _control_slot(t, M, kc[ci], {u: v[ci] for u, v in DXc.items()},
                      {u: v[ci] for u, v in DZc.items()}, var_c[ci], w)
    # the target's pointing enters through every control: (I - sum M)
    I_M = ((1 - msum[0][0], -msum[0][1]), (-msum[1][0], 1 - msum[1][1]))
    t.img_x += I_M[0][0] ** 2 * t.d0 + I_M[0][1] ** 2 * t.d1
    t.img_z += I_M[1][0] ** 2 * t.d0 + I_M[1][1] ** 2 * t.d1


def _control_slot(t, M, k, DXc, DZc, vc, w):
    """Add to ``t`` the base sensitivities and the own shift (variances ``vc``
    ``[n, 3]``) of one control per benchmark (weight ``w``: 0 where the
    alignment has no control in this slot); ``M`` = B_i N^-1 B_c^T, ``k`` image
    mm per object mm at the control."""
    r = t.r
    # the correction subtracts B_i theta; theta follows the control's predicted
    # image shift, whose derivative is -(f/y_c') times the control's sensitivities
    for u in _BASE:
        cx = DXc[u] if u in DXc else 0.0
        cz = DZc[u] if u in DZc else 0.0
        t.sens_X[u] = t.sens_X[u] - r * k * (M[0][0] * cx + M[0][1] * cz)
        t.sens_Z[u] = t.sens_Z[u] - r * k * (M[1][0] * cx + M[1][1] * cz)
    # the control's own shift: across (x), along (both), up (z)
    cy_x = M[0][0] * DXc["dy"] + M[0][1] * DZc["dy"]
    cy_z = M[1][0] * DXc["dy"] + M[1][1] * DZc["dy"]
    t.own_var_X += w * (r * k) ** 2 * (M[0][0] ** 2 * vc[:, 0] + cy_x ** 2 * vc[:, 1]
                                       + M[0][1] ** 2 * vc[:, 2])
    t.own_var_Z += w * (r * k) ** 2 * (M[1][0] ** 2 * vc[:, 0] + cy_z ** 2 * vc[:, 1]
                                       + M[1][1] ** 2 * vc[:, 2])


def _standard_errors(geo, gb, a_b, t, DX, DZ, n_plates):
    """mp_dX, mp_dZ (mm): the squares of ``t`` summed with the variances of the
    base shifts and of the taped shift; the image part over the plates used."""
    vS, vO = geo.S_m[a_b] ** 2, geo.O_m[a_b] ** 2
    var_u = {"SX": vS[:, 0], "SY": vS[:, 1], "SZ": vS[:, 2],
             "OX": vO[:, 0], "OY": vO[:, 1], "OZ": vO[:, 2]}
    var_dy = geo.shift_m[gb, 1] ** 2
    var_X = (sum(t.sens_X[u] ** 2 * var_u[u] for u in _BASE) + DX["dy"] ** 2 * var_dy
             + t.own_var_X)
    var_Z = (sum(t.sens_Z[u] ** 2 * var_u[u] for u in _BASE) + DZ["dy"] ** 2 * var_dy
             + t.own_var_Z)
    m = np.maximum(n_plates, 1)
    var_X = var_X + t.r ** 2 * t.img_x / m
    var_Z = var_Z + t.r ** 2 * t.img_z / m
    return np.sqrt(var_X), np.sqrt(var_Z)
