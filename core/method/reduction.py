"""The rigorous and paper methods: pointings to benchmark displacements, vectorised.

Pipeline (docs/method.md derives every step)::

    pointings --(pass means, pass differences, tolerance)--> per point and plate
      --(relative to the target O: eq. 1, 1a)--> image shifts dx, dz
      --(orientation from the controls)--> per-plate orientation changes
      --(rigorous ray cut | paper linearised formulas)--> dX, dZ per plate
      --(plate mean, Bessel, Student t)--> displacement and precision
      --(a-priori propagation)--> mp_dX, mp_dZ
      --(frames)--> common line and map

All arrays are dense ``[alignment point g, plate k]`` (NaN where absent); the
only Python loops run over alignments' plate lists, never over benchmarks.
Distances inside are millimetres so that image and object quantities mix
without factors.  :func:`.dispatch.reduce_survey` chooses the method.
"""

import numpy as np

from .accuracy import apriori
from .camera import OBS_SIGMA_MM, PRIOR_SIGMA_RAD, image_basis, project, rotation
from .geometry import (current_camera as _current_camera, geometry, reference_image,
                       target_points)
from .passes import pass_means, plate_mean, pooled_pass_precision, student_factor, usable_plates
from .results import Results
from ..input.errors import SurveyError
from ..input.model import ROLE_BENCHMARK, ROLE_CONTROL

__all__ = ["reduce_photogrammetric", "METHODS"]

METHODS = ("rigorous", "paper")


def reduce_photogrammetric(survey, method, grid_scale=1.0, progress=None):
    """Reduce a survey with alignments by the rigorous or the paper method.

    Parameters
    ----------
    survey : Survey
        With at least one alignment.
    method : {"rigorous", "paper"}
    grid_scale : float or array_like (per alignment)
        Combined grid factor k of the CRS at the site; ground = grid / k.
    progress : callable, optional
        Called with a fraction 0..1 as the work advances.

    Returns
    -------
    Results

    Raises
    ------
    SurveyError
        For input that only the reduction can judge (all pointings of a
        benchmark rejected, a point behind the camera, ...).
    """
    if method not in METHODS:
        raise SurveyError(f"method must be 'rigorous' or 'paper', got {method!r}")
    tick = progress or (lambda fr: None)
    geo = geometry(survey, grid_scale)
    tick(0.1)
    pm = pass_means(survey)
    tick(0.3)
    tg = target_points(survey)
    plate_exists, plate_ok, warnings = usable_plates(survey, pm, tg)
    img = _reference_image(survey, geo, pm, tg)
    cam = _current_camera(geo)
    ctl = np.flatnonzero(survey.ap_role == ROLE_CONTROL)
    warnings += _taped_controls_check(survey, geo, ctl)
    kappa, omega, has_ctl = _orient_plates(survey, geo, method, pm, plate_exists, plate_ok,
                                           img, cam, ctl, tg, warnings)
    tick(0.6)
    gb = np.flatnonzero(survey.ap_role == ROLE_BENCHMARK)
    dX_k, dZ_k = _plate_displacements(survey, geo, method, img, cam, kappa, omega)
    use, n_used_all = _plates_used(survey, pm, plate_ok, gb)
    n_used = n_used_all[gb]
    n_rej = np.count_nonzero(pm["rejected"], axis=1)[gb]
    tick(0.8)
    comb = _combine_plates(survey, dX_k, dZ_k, use, n_used_all, gb, warnings)
    sig, mp_dX, mp_dZ = _apriori_errors(survey, geo, pm, img, gb, ctl, n_used, comb, warnings)
    tick(0.9)
    # per-plate detail per alignment point ([G, P]; `rows` selects the benchmarks)
    plate_detail = dict(dX=np.where(use, dX_k, np.nan), dZ=np.where(use, dZ_k, np.nan),
                        used=use, rows=gb, kappa=kappa, omega=omega, plate_ok=plate_ok,
                        pass_diff_px=pm["dpx"], pass_diff_pz=pm["dpz"])
    res = Results.assemble(
        survey, geo, method=method, gb=gb, dX=comb["dX"], dZ=comb["dZ"], m_dX=comb["m_dX"],
        m_dZ=comb["m_dZ"], ci_dX=comb["ci_dX"], ci_dZ=comb["ci_dZ"], mp_dX=mp_dX,
        mp_dZ=mp_dZ, n_plates=n_used, n_rejected=n_rej, corrected=has_ctl,
        sigma_pointing=sig, alpha=cam["alpha"], plates=plate_detail, warnings=warnings)
    tick(1.0)
    return res


def _reference_image(survey, geo, pm, tg):
    """Image shifts relative to the target O on each plate (eq. 1, 1a) and the reference
    image coordinates, origin at the image of O: measured, else predicted."""
    ga = survey.ap_alignment
    og = tg[ga]                                # target of each point's alignment [G]
    img = reference_image(geo, pm, ga, tg)
    img["dx"] = pm["px"] - pm["px"][og]
    img["dz"] = pm["pz"] - pm["pz"][og]
    return img


def _orient_plates(survey, geo, method, pm, plate_exists, plate_ok, img, cam, ctl, tg,
                   warnings):
    """Swing and tilt per alignment and plate from the controls; drops (in
    ``plate_ok``) the plates of an alignment with controls where none is usable.

    Returns ``kappa``, ``omega`` ``[A, P]`` and ``has_ctl`` ``[A]``.
    """
    ga = survey.ap_alignment
    A = len(survey.alignments)
    ok_pt = pm["valid"] & plate_ok[ga]
    x0, z0, dx, dz, zO_raw0 = (img[k] for k in ("x0", "z0", "dx", "dz", "zO_raw0"))
    if method == "rigorous":
        kappa, omega, corrected = _orientation_rigorous(
            geo, ga, ctl, ok_pt, x0, z0, dx, dz, cam["C1"], cam["O1"], cam["alpha"],
            zO_raw0, tg)
    else:
        kappa, omega, corrected = _orientation_paper(
            geo, ga, ctl, ok_pt, x0, z0, dx, dz, zO_raw0)
    has_ctl = np.bincount(ga[ctl], minlength=A) > 0
    plate_ok &= corrected | ~has_ctl[:, None]
    for a in np.flatnonzero(has_ctl & (plate_exists & ~corrected).any(axis=1)):
        ks = np.flatnonzero(plate_exists[a] & ~corrected[a] & pm["valid"][tg[a]])
        if ks.size:
            warnings.append(f"{survey.alignments[a].id}: plate(s) "
                            f"{', '.join(str(survey.plates[a][k]) for k in ks)} dropped: no "
                            "control usable on them")
    return kappa, omega, has_ctl


def _plate_displacements(survey, geo, method, img, cam, kappa, omega):
    """dX, dZ ``[G, P]`` of every alignment point on every plate.

    Targets and controls are computed too (dropped later): the ``[point, plate]``
    arrays are used in place instead of copied out for the benchmarks.
    """
    ga = survey.ap_alignment
    G_all = np.arange(len(ga))
    x0, z0, dx, dz, zO_raw0 = (img[k] for k in ("x0", "z0", "dx", "dz", "zO_raw0"))
    if method == "rigorous":
        return _displacement_rigorous(geo, G_all, ga, x0, z0, dx, dz, cam["C1"], cam["alpha"],
                                      kappa, omega, cam["O1"], zO_raw0)
    return _displacement_paper(geo, G_all, ga, x0, z0, dx, dz, kappa, omega, zO_raw0)


def _plates_used(survey, pm, plate_ok, gb):
    """Which plates each point uses, and how many; SurveyError for a benchmark
    whose every plate is rejected."""
    ga = survey.ap_alignment
    use = pm["valid"] & plate_ok[ga]
    n_used_all = np.count_nonzero(use, axis=1)
    n_used = n_used_all[gb]
    dead = np.flatnonzero(n_used == 0)
    if dead.size:
        n_rej = np.count_nonzero(pm["rejected"], axis=1)[gb]
        g = gb[dead[0]]
        b = survey.ap_benchmark[g]
        rows = survey.pointings.rows[survey.pointings.g == g]
        raise SurveyError(
            f"every plate of benchmark '{survey.benchmarks.id[b]}' in "
            f"{survey.alignments[ga[g]].id} is rejected ({int(n_rej[dead[0]])} pass "
            f"differences above the tolerance {survey.pass_tolerance_mm} mm, or plates "
            "dropped): remeasure it or widen pass_tolerance_mm",
            survey.table_names.get("parallaxes"), int(rows.min()) if rows.size else None,
            "px_mm")
    return use, n_used_all


def _combine_plates(survey, dX_k, dZ_k, use, n_used_all, gb, warnings):
    """Plate combination: mean, Bessel, Student t at 0.683, for the benchmarks."""
    n_used = n_used_all[gb]
    with np.errstate(invalid="ignore", divide="ignore"):
        # sums over the plates as matrix-vector products (BLAS; a strided axis-1 sum
        # over 8 plates is several times slower)
        ones = np.ones(dX_k.shape[1])
        vX = np.where(use, dX_k, 0.0)
        vZ = np.where(use, dZ_k, 0.0)
        mXa = (vX @ ones) / n_used_all
        mZa = (vZ @ ones) / n_used_all
        sX = np.sqrt((np.where(use, vX - mXa[:, None], 0.0) ** 2 @ ones)[gb] / (n_used - 1))
        sZ = np.sqrt((np.where(use, vZ - mZa[:, None], 0.0) ** 2 @ ones)[gb] / (n_used - 1))
        mX, mZ = mXa[gb], mZa[gb]
    sX = np.where(n_used > 1, sX, np.nan)
    sZ = np.where(n_used > 1, sZ, np.nan)
    for i in np.flatnonzero(n_used == 1):
        warnings.append(f"{survey.benchmarks.id[survey.ap_benchmark[gb[i]]]}: one plate "
                        "only, no internal precision")
    # the Student factor depends on n only: invert t once per distinct plate count
    n_distinct, n_inv = np.unique(np.maximum(n_used, 2), return_inverse=True)
    t_fac = np.array([student_factor(int(n)) for n in n_distinct])[n_inv]
    return dict(dX=mX, dZ=mZ, m_dX=sX / np.sqrt(n_used), m_dZ=sZ / np.sqrt(n_used),
                ci_dX=np.where(n_used > 1, t_fac * np.nan_to_num(sX), np.nan),
                ci_dZ=np.where(n_used > 1, t_fac * np.nan_to_num(sZ), np.nan))


def _apriori_errors(survey, geo, pm, img, gb, ctl, n_used, comb, warnings):
    """Pointing precision per alignment and the a-priori errors mp_dX, mp_dZ."""
    ga = survey.ap_alignment
    A = len(survey.alignments)
    # pointing precision from the pass differences, pooled per alignment: m = 1/2 sqrt([dd]/n)
    sig = pooled_pass_precision(survey, pm, ga, A)
    # without forward/backward pairs there is no pass precision: the photogrammetric
    # term then comes from the plate scatter (Bessel), as in Burak's (13)-(14)
    no_pairs = np.isnan(sig).any(axis=1)
    for a in np.flatnonzero(no_pairs):
        warnings.append(f"{survey.alignments[a].id}: no pointing has both a forward and a "
                        "backward pass: the pass tolerance was not checked, and the image "
                        "precision in mp_dX_mm, mp_dZ_mm comes from the plate scatter "
                        "(Bessel) instead of the pass differences (set [options] "
                        "parallax_sigma_mm to give it)")
    # the a-priori errors need the plate means of the reference image coordinates only
    xm, zm = plate_mean(img["x0"])[:, None], plate_mean(img["z0"])[:, None]
    a_b = ga[gb]
    mp_dX, mp_dZ = apriori(geo, survey, gb, a_b, xm[gb], zm[gb], ctl, xm[ctl], zm[ctl],
                           img["zO_raw0"], np.where(np.isnan(sig), 0.0, sig), n_used)
    fb = no_pairs[a_b]
    mp_dX = np.where(fb, np.hypot(mp_dX, comb["m_dX"]), mp_dX)
    mp_dZ = np.where(fb, np.hypot(mp_dZ, comb["m_dZ"]), mp_dZ)
    return sig, mp_dX, mp_dZ


def _taped_controls_check(survey, geo, ctl):
    """Warn where a control's taped along shift contradicts its geodetic one (> 3 sigma).

    The reduction uses the geodetic shift of a control; a taping row for it is
    only a check.
    """
    tap = survey.taping
    row = np.full(len(survey.benchmarks), -1)
    row[tap.b] = np.arange(len(tap.b))
    out = []
    for g in ctl:
        t = row[survey.ap_benchmark[g]]
        if t < 0:
            continue
        m_t = tap.m_along[t] if np.isfinite(tap.m_along[t]) else abs(geo.Y[g]) / 1e4
        diff = tap.d_along[t] - geo.shift[g, 1]
        if abs(diff) > 3 * np.hypot(m_t, geo.shift_m[g, 1]):
            out.append(f"control '{survey.benchmarks.id[survey.ap_benchmark[g]]}': taped along "
                       f"shift {tap.d_along[t]:.2f} mm differs from its geodetic one "
                       f"{geo.shift[g, 1]:.2f} mm by more than 3 sigma (the geodetic one is used)")
    return out


# ---- rigorous ------------------------------------------------------------

def _control_positions(geo, ctl, x0c, z0c, tg, ga):
    """Reference (from the reference ray) and current positions of controls, mm."""
    f = geo.f
    a = ga[ctl]
    zO = f * geo.Z[tg] / geo.Y[tg]
    Yc = geo.Y[ctl][:, None]
    Xr = Yc * x0c / f
    Zr = Yc * (z0c + zO[a][:, None]) / f
    sh = geo.shift[ctl]
    cur = np.stack([Xr + sh[:, 0, None], np.broadcast_to(Yc + sh[:, 1, None], Xr.shape),
                    Zr + sh[:, 2, None]], -1)
    return cur


def _predict_controls(geo, a, Pc, C1, alpha, kappa, omega, O1):
    """Predicted current image coords of controls relative to O, [Gc, P] each."""
    R = rotation(alpha[a][:, None], kappa[a], omega[a])                  # [Gc, P, 3, 3]
    f1 = geo.f1[a][:, None]
    xc, zc = project(Pc, C1[a][:, None, :], R, f1)
    xo, zo = project(O1[a][:, None, :], C1[a][:, None, :], R, f1)
    return xc - xo, zc - zo


def _zero_orientation(A, P):
    """No orientation change on any plate: kappa, omega and an all-False 'corrected'."""
    return np.zeros((A, P)), np.zeros((A, P)), np.zeros((A, P), dtype=bool)


def _orientation_rigorous(geo, ga, ctl, ok_pt, x0, z0, dx, dz, C1, O1, alpha, zO_raw0, tg):
    """Per-plate swing and tilt from the controls by Gauss-Newton, exact model."""
    A, P = len(geo.E0), dx.shape[1]
    kappa, omega, none = _zero_orientation(A, P)
    if ctl.size == 0:
        return kappa, omega, none
    a = ga[ctl]
    Pc = _control_positions(geo, ctl, x0[ctl], z0[ctl], tg, ga)
    mx = x0[ctl] + dx[ctl]
    mz = z0[ctl] + dz[ctl]
    w = ok_pt[ctl].astype(float)
    mx = np.where(w > 0, mx, 0.0)
    mz = np.where(w > 0, mz, 0.0)
    h = 1e-6
    for _ in range(6):
        px0, pz0 = _predict_controls(geo, a, Pc, C1, alpha, kappa, omega, O1)
        rx, rz = mx - px0, mz - pz0
        pk = _predict_controls(geo, a, Pc, C1, alpha, kappa + h, omega, O1)
        po = _predict_controls(geo, a, Pc, C1, alpha, kappa, omega + h, O1)
        J = np.stack([np.stack([(pk[0] - px0) / h, (po[0] - px0) / h], -1),
                      np.stack([(pk[1] - pz0) / h, (po[1] - pz0) / h], -1)], -2)  # [Gc,P,2,2]
        step = _plate_step(a, J, np.stack([rx, rz], -1), w, kappa, omega)
        kappa = kappa + step[..., 0]
        omega = omega + step[..., 1]
        if np.nanmax(np.abs(step)) < 1e-12:
            break
    cnt = np.zeros((A, P))
    np.add.at(cnt, a, w)
    return kappa, omega, cnt > 0


def _plate_step(a, J, r, w, kappa, omega):
    """Least-squares step of (kappa, omega) per alignment and plate.

    ``J`` ``[Gc, P, 2, 2]`` (x, z rows; kappa, omega columns) and residuals
    ``r`` ``[Gc, P, 2]`` of the controls, weights ``w`` ``[Gc, P]`` (0 for an
    unusable pointing); normal equations summed over each alignment's
    controls, with the weak prior toward zero (PRIOR_SIGMA_RAD).
    """
    A, P = kappa.shape
    lam = (OBS_SIGMA_MM / PRIOR_SIGMA_RAD) ** 2
    Jw = J * w[..., None, None]
    N = np.zeros((A, P, 2, 2))
    u = np.zeros((A, P, 2))
    np.add.at(N, a, np.einsum("gpoi,gpoj->gpij", Jw, J))
    np.add.at(u, a, np.einsum("gpoi,gpo->gpi", Jw, r * w[..., None]))
    N[..., 0, 0] += lam
    N[..., 1, 1] += lam
    u[..., 0] -= lam * kappa
    u[..., 1] -= lam * omega
    return np.linalg.solve(N, u[..., None])[..., 0]


def _displacement_rigorous(geo, gb, a_b, x0, z0, dx, dz, C1, alpha, kappa, omega, O1,
                           zO_raw0):
    f = geo.f
    Y = geo.Y[gb][:, None]
    # reference: ideal camera at the origin looking along, cut by Y
    X0 = Y * x0 / f
    Z0 = Y * (z0 + zO_raw0[a_b][:, None]) / f
    # current: measured relative coordinates anchored on the computed image of O
    R = rotation(alpha[:, None], kappa, omega)                          # [A, P, 3, 3]
    f1 = geo.f1[:, None]
    xo, zo = project(O1[:, None, :], C1[:, None, :], R, f1)             # [A, P]
    xr = x0 + dx + xo[a_b]
    zr = z0 + dz + zo[a_b]
    Yplane = Y + geo.shift[gb, 1][:, None]
    # the rotation elements gathered as contiguous [n, P] arrays (fast), then the cut
    Rb = [[R[:, :, i, j][a_b] for j in range(3)] for i in range(3)]
    f1b = f1[a_b]
    dxw = Rb[0][0] * xr + Rb[0][1] * f1b + Rb[0][2] * zr
    dyw = Rb[1][0] * xr + Rb[1][1] * f1b + Rb[1][2] * zr
    dzw = Rb[2][0] * xr + Rb[2][1] * f1b + Rb[2][2] * zr
    C = C1[a_b]
    t = (Yplane - C[:, 1, None]) / dyw
    return C[:, 0, None] + t * dxw - X0, C[:, 2, None] + t * dzw - Z0


# ---- paper (linearised working formulas, corrected) -----------------------

def _linear_forward(geo, g, a, x0, z0, zO_raw0):
    """Coefficients of the linearised model for points g: returns dict of [n,1] arrays."""
    S, O = geo.S[a], geo.O[a]
    Y = geo.Y[g][:, None]
    y0 = geo.O0[a, 1][:, None]
    ZO = geo.O0[a, 2][:, None]
    dYi = geo.shift[g, 1][:, None]
    yi_ = Y + dYi - S[:, 1, None]
    y0_ = y0 + O[:, 1, None] - S[:, 1, None]
    k = yi_ / y0_
    ZC = (S[:, 2] + geo.dh[a])[:, None]
    return dict(Y=Y, y0=y0, ZO=ZO, dYi=dYi, yi_=yi_, y0_=y0_, k=k, ZC=ZC,
                SX=S[:, 0, None], SY=S[:, 1, None], OX=O[:, 0, None], OZ=O[:, 2, None])


def _current_target_z(geo, a):
    """Raw image z of the target O on the current plate (ideal camera), [n, 1] mm."""
    S, O = geo.S[a], geo.O[a]
    y0_ = geo.O0[a, 1] + O[:, 1] - S[:, 1]
    return (geo.f * (geo.O0[a, 2] + O[:, 2] - S[:, 2] - geo.dh[a]) / y0_)[:, None]


def _focal(geo, a, x0, z0, dx, dz):
    """Remove a known focal-length change from the image shifts (scale f1/f)."""
    r = (geo.f1[a] - geo.f)[:, None] / geo.f1[a][:, None]
    return dx - (x0 + dx) * r, dz - (z0 + dz) * r


def _orientation_paper(geo, ga, ctl, ok_pt, x0, z0, dx, dz, zO_raw0):
    A, P = len(geo.E0), dx.shape[1]
    kappa, omega, none = _zero_orientation(A, P)
    if ctl.size == 0:
        return kappa, omega, none
    a = ga[ctl]
    c = _linear_forward(geo, ctl, a, x0[ctl], z0[ctl], zO_raw0)
    f = geo.f
    sh = geo.shift[ctl]
    xc, zc = x0[ctl], z0[ctl]
    # inverse working formulas: image shifts the control's geodetic shift predicts
    dx_calc = (f / c["yi_"]) * (sh[:, 0, None] - c["SX"] * (1 - c["k"]) - c["k"] * c["OX"]
                                - xc * (c["dYi"] - c["SY"]) / f)
    dz_calc = (f / c["yi_"]) * (sh[:, 2, None] - c["ZC"] * (1 - c["k"]) - c["k"] * c["OZ"]
                                - zc * (c["dYi"] - c["SY"]) / f
                                - c["ZO"] * (c["k"] - c["Y"] / c["y0"]))
    dxf, dzf = _focal(geo, a, xc, zc, dx[ctl], dz[ctl])
    rx, rz = dxf - dx_calc, dzf - dz_calc
    zO1 = _current_target_z(geo, a)
    bxk, bxo, bzk, bzo = image_basis(xc + dx[ctl], zc + dz[ctl], zO1, f)
    w = ok_pt[ctl].astype(float)
    J = np.stack([np.stack([bxk, bxo], -1), np.stack([bzk, bzo], -1)], -2)   # [Gc,P,2,2]
    r = np.stack([np.where(w > 0, rx, 0), np.where(w > 0, rz, 0)], -1)
    sol = _plate_step(a, J, r, w, kappa, omega)      # linear model: one step from zero
    cnt = np.zeros((A, P))
    np.add.at(cnt, a, w)
    return sol[..., 0], sol[..., 1], cnt > 0


def _displacement_paper(geo, gb, a_b, x0, z0, dx, dz, kappa, omega, zO_raw0):
    f = geo.f
    c = _linear_forward(geo, gb, a_b, x0, z0, zO_raw0)
    dxf, dzf = _focal(geo, a_b, x0, z0, dx, dz)
    bxk, bxo, bzk, bzo = image_basis(x0 + dx, z0 + dz, _current_target_z(geo, a_b), f)
    K, W = kappa[a_b], omega[a_b]
    dxc = dxf - (bxk * K + bxo * W)
    dzc = dzf - (bzk * K + bzo * W)
    dX = (c["SX"] * (1 - c["k"]) + c["k"] * c["OX"] + c["yi_"] * dxc / f
          + x0 * (c["dYi"] - c["SY"]) / f)
    dZ = (c["ZC"] * (1 - c["k"]) + c["k"] * c["OZ"] + c["yi_"] * dzc / f
          + z0 * (c["dYi"] - c["SY"]) / f + c["ZO"] * (c["k"] - c["Y"] / c["y0"]))
    return dX, dZ
