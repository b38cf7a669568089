"""The reduction: pointings to benchmark displacements, vectorised.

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
without factors.
"""

import functools

import numpy as np

from . import frames
from .accuracy import apriori
from .errors import SurveyError
from .results import Results
from .survey import ROLE_BENCHMARK, ROLE_CONTROL, ROLE_TARGET

__all__ = ["reduce_survey", "pass_means", "Geometry", "geometry"]

PRIOR_SIGMA_RAD = 0.05       # weak prior on orientation changes (keeps 2x2 systems regular)
OBS_SIGMA_MM = 0.002         # nominal image precision used only to weight that prior


# ---------------------------------------------------------------------------
# 1. pointings -> pass means

def pass_means(survey):
    """Means of the forward and backward passes per point and plate.

    Returns
    -------
    dict of ndarray, each ``[G, P]``
        ``px``, ``pz`` (mean of the pass means, mm), ``dpx``, ``dpz`` (pass
        differences F - B, NaN where a pass is missing), ``x``, ``z`` (mean
        reference image coordinates, NaN where not measured), ``present``,
        ``rejected``, ``valid`` (bool).
    """
    po = survey.pointings
    G, P = len(survey.ap_role), survey.n_plates_max
    n = G * P
    # one bincount per quantity over a doubled key: even = forward, odd = backward
    key2 = po.key2 if po.key2 is not None else (po.g * P + po.k) * 2 + (~po.forward)
    c2 = np.bincount(key2, minlength=2 * n).reshape(n, 2).astype(float)
    sx2 = np.bincount(key2, po.px, 2 * n).reshape(n, 2)
    sz2 = np.bincount(key2, po.pz, 2 * n).reshape(n, 2)
    cf, cb = c2[:, 0], c2[:, 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        pxf, pxb = sx2[:, 0] / cf, sx2[:, 1] / cb
        pzf, pzb = sz2[:, 0] / cf, sz2[:, 1] / cb
        both = (cf > 0) & (cb > 0)
        present = (cf + cb) > 0
        if np.array_equal(both, present):      # the usual record: every point in both passes
            px, pz = 0.5 * (pxf + pxb), 0.5 * (pzf + pzb)
            dpx, dpz = pxf - pxb, pzf - pzb
        else:
            px = np.where(both, 0.5 * (pxf + pxb), np.where(cf > 0, pxf, pxb))
            pz = np.where(both, 0.5 * (pzf + pzb), np.where(cf > 0, pzf, pzb))
            dpx = np.where(both, pxf - pxb, np.nan)
            dpz = np.where(both, pzf - pzb, np.nan)
        coords = {}
        key = key2 >> 1
        for name, v in (("x", po.x), ("z", po.z)):
            ok = ~np.isnan(v)
            if ok.all():
                coords[name] = np.bincount(key, v, n) / (cf + cb)
            else:
                coords[name] = (np.bincount(key[ok], v[ok], n)
                                / np.bincount(key[ok], minlength=n))
    tol = survey.pass_tolerance_mm
    rejected = both & ((np.abs(dpx) > tol) | (np.abs(dpz) > tol))
    valid = present & ~rejected
    out = dict(px=px, pz=pz, dpx=dpx, dpz=dpz, x=coords["x"], z=coords["z"],
               present=present, rejected=rejected, valid=valid)
    return {k: v.reshape(G, P) for k, v in out.items()}


# ---------------------------------------------------------------------------
# 2. geometry of the alignments

class Geometry:
    """Reference geometry and known shifts, per alignment and alignment point.

    Per alignment ``a`` (arrays of length A): camera origin ``E0, N0, H0``
    (m), ``azimuth`` (deg), ``grid_scale``, station shift ``S`` and target
    shift ``O`` in the alignment frame (mm, ``[A, 3]``: across, along, up),
    ``dh`` instrument height change (mm), ``f1`` current focal length (mm),
    target reference position ``O0`` (mm, ``[A, 3]``).  Per alignment point
    ``g``: reference position ``X, Y, Z`` (mm), known shift ``shift``
    (``[G, 3]`` mm: geodetic for targets and controls, taped along-line for
    benchmarks with NaN across/up) and its standard errors ``shift_m``.
    """


def _geodetic_in_frame(survey, b, az, k):
    """Geodetic shifts and sigmas of benchmarks ``b`` in frames of azimuth ``az``."""
    geo = survey.geodetic
    row = np.full(len(survey.benchmarks), -1)
    row[geo.b] = np.arange(len(geo.b))
    r = row[b]
    dX, dY, dZ = frames.shift_map2alignment(geo.dE[r], geo.dN[r], geo.dH[r], az, k)
    m = np.stack([geo.m_plan[r] / k, geo.m_plan[r] / k, geo.m_H[r]], axis=-1)
    return np.stack([dX, dY, dZ], axis=-1), m


def geometry(survey, grid_scale=1.0):
    """Build the :class:`Geometry` of every alignment of ``survey``."""
    bm = survey.benchmarks
    bi = survey.benchmark_index()
    A = len(survey.alignments)
    k = np.broadcast_to(np.asarray(grid_scale, dtype=float), (A,)).copy()
    st = np.array([bi[a.station] for a in survey.alignments], dtype=np.int64)
    tg = np.array([bi[a.target] for a in survey.alignments], dtype=np.int64)
    h = np.array([a.instrument_height_m for a in survey.alignments])
    geo = Geometry()
    geo.A = A
    geo.station, geo.target = st, tg
    geo.grid_scale = k
    geo.E0, geo.N0, geo.H0 = bm.E[st], bm.N[st], bm.H[st] + h
    short = np.flatnonzero(np.hypot(bm.E[tg] - bm.E[st], bm.N[tg] - bm.N[st]) < 1.0)
    if short.size:
        a = survey.alignments[short[0]]
        raise SurveyError(f"station '{a.station}' and target '{a.target}' of {a.id} are less "
                          "than 1 m apart in plan", survey.table_names.get("benchmarks"),
                          int(bm.rows[tg[short[0]]]), "E_m")
    geo.azimuth = frames.grid_azimuth(bm.E[tg] - bm.E[st], bm.N[tg] - bm.N[st])
    geo.dh = np.array([a.instrument_height_change_mm for a in survey.alignments])
    geo.f = survey.focal_length_mm
    geo.f1 = geo.f + np.array([a.focal_length_change_mm for a in survey.alignments])
    geo.S, geo.S_m = _geodetic_in_frame(survey, st, geo.azimuth, k)
    geo.O, geo.O_m = _geodetic_in_frame(survey, tg, geo.azimuth, k)
    ga, gb, role = survey.ap_alignment, survey.ap_benchmark, survey.ap_role
    X, Y, Z = frames.map2alignment(bm.E[gb], bm.N[gb], bm.H[gb], geo.E0[ga], geo.N0[ga],
                                   geo.H0[ga], geo.azimuth[ga], k[ga])
    geo.X, geo.Y, geo.Z = X * 1e3, Y * 1e3, Z * 1e3
    geo.O0 = np.stack([geo.X, geo.Y, geo.Z], -1)[role == ROLE_TARGET]
    shift, shift_m = _geodetic_in_frame(survey, gb, geo.azimuth[ga], k[ga])
    tap = survey.taping
    trow = np.full(len(bm), -1)
    trow[tap.b] = np.arange(len(tap.b))
    isb = role == ROLE_BENCHMARK
    t = trow[gb[isb]]
    shift[isb] = np.nan
    shift_m[isb] = np.nan
    shift[isb, 1] = tap.d_along[t]
    m_al = tap.m_along[t]
    # taping to 1:10 000 of the distance from the station where no error is given
    m_al = np.where(np.isnan(m_al), np.abs(geo.Y[isb]) / 1e4, m_al)
    shift_m[isb, 1] = m_al
    geo.shift, geo.shift_m = shift, shift_m
    bad = np.flatnonzero(geo.Y <= 1000.0)   # less than 1 m in front of the camera
    if bad.size:
        g = bad[0]
        raise SurveyError(f"'{bm.id[gb[g]]}' lies behind or too close to the camera of "
                          f"{survey.alignments[ga[g]].id} (along-line distance "
                          f"{geo.Y[g] / 1e3:.2f} m): it cannot be photographed",
                          survey.table_names.get("benchmarks"), int(bm.rows[gb[g]]), "E_m")
    return geo


def _target_g(survey):
    """Alignment-point index of each alignment's target (length A)."""
    return np.flatnonzero(survey.ap_role == ROLE_TARGET)


# ---------------------------------------------------------------------------
# 3. the camera: collinearity with full rotation matrices (rigorous method)

def rotation(alpha, kappa, omega):
    """Camera-to-frame rotation R = R_azimuth(alpha) @ R_x(omega) @ R_y(kappa).

    Columns of R are the camera axes (x right, y optical axis, z up) in the
    alignment frame.  ``alpha`` turns the optical axis from ``along`` toward
    ``across`` (right); ``omega`` (tilt) about the camera x axis; ``kappa``
    (swing) about the optical axis.  Broadcasts; result ``[..., 3, 3]``.
    """
    alpha, kappa, omega = np.broadcast_arrays(np.asarray(alpha, float),
                                              np.asarray(kappa, float),
                                              np.asarray(omega, float))
    ca, sa = np.cos(alpha), np.sin(alpha)
    ck, sk = np.cos(kappa), np.sin(kappa)
    co, so = np.cos(omega), np.sin(omega)
    one, zero = np.ones_like(ca), np.zeros_like(ca)
    Ra = np.stack([np.stack([ca, sa, zero], -1), np.stack([-sa, ca, zero], -1),
                   np.stack([zero, zero, one], -1)], -2)
    Rx = np.stack([np.stack([one, zero, zero], -1), np.stack([zero, co, -so], -1),
                   np.stack([zero, so, co], -1)], -2)
    Ry = np.stack([np.stack([ck, zero, sk], -1), np.stack([zero, one, zero], -1),
                   np.stack([-sk, zero, ck], -1)], -2)
    return Ra @ Rx @ Ry


def project(P, C, R, f):
    """Image coordinates (x, z) in mm of frame points ``P`` (``[..., 3]``, mm)."""
    d = P - C
    q0 = R[..., 0, 0] * d[..., 0] + R[..., 1, 0] * d[..., 1] + R[..., 2, 0] * d[..., 2]
    q1 = R[..., 0, 1] * d[..., 0] + R[..., 1, 1] * d[..., 1] + R[..., 2, 1] * d[..., 2]
    q2 = R[..., 0, 2] * d[..., 0] + R[..., 1, 2] * d[..., 1] + R[..., 2, 2] * d[..., 2]
    return f * q0 / q1, f * q2 / q1


def cut_ray(xr, zr, f, C, R, Yplane):
    """Cut the ray of raw image point (xr, zr) from camera (C, R, f) by Y = Yplane.

    Returns X, Z of the intersection (mm).  ``C`` and ``R`` broadcast
    against the image arrays as ``[..., 3]`` and ``[..., 3, 3]``.
    """
    dx = R[..., 0, 0] * xr + R[..., 0, 1] * f + R[..., 0, 2] * zr
    dy = R[..., 1, 0] * xr + R[..., 1, 1] * f + R[..., 1, 2] * zr
    dz = R[..., 2, 0] * xr + R[..., 2, 1] * f + R[..., 2, 2] * zr
    t = (Yplane - C[..., 1]) / dy
    return C[..., 0] + t * dx, C[..., 2] + t * dz


# ---------------------------------------------------------------------------
# 4. the reduction

def reduce_survey(survey, method=None, grid_scale=1.0, progress=None, alpha=0.05,
                  significance=True):
    """Reduce a survey to benchmark displacements, with their significance.

    With ``significance`` (the default) every method's results get the
    columns of :func:`.shift_significance.add_significance` (test of each
    shift against its covariance at level ``alpha``, minimal detectable
    displacement, 95 % ellipse); see :func:`_reduce` for the other parameters.
    """
    res = _reduce(survey, method, grid_scale, progress)
    if not significance:
        return res
    from .shift_significance import add_significance
    return add_significance(res, alpha=alpha)


def _reduce(survey, method=None, grid_scale=1.0, progress=None):
    """Reduce a survey to benchmark displacements.

    Parameters
    ----------
    survey : Survey
    method : {"rigorous", "paper"}, optional
        Default: the survey's ``[options] method``.
    grid_scale : float or array_like (per alignment)
        Grid scale factor k of the CRS at the site (combined with the height
        reduction where wanted); ground = grid / k.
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
    method = method or survey.method
    if method == "adjusted":
        from .adjustment import reduce_adjusted
        return reduce_adjusted(survey, grid_scale=grid_scale, progress=progress)
    if method not in ("rigorous", "paper"):
        raise SurveyError(f"method must be 'rigorous' or 'paper', got {method!r}")
    tick = progress or (lambda fr: None)
    A = len(survey.alignments)
    if A == 0:
        from .results import geodetic_only_results
        return geodetic_only_results(survey, grid_scale)
    geo = geometry(survey, grid_scale)
    tick(0.1)
    pm = pass_means(survey)
    tick(0.3)
    G, P = pm["px"].shape
    ga, role = survey.ap_alignment, survey.ap_role
    tg = _target_g(survey)                     # [A]
    og = tg[ga]                                # target of each point's alignment [G]
    plate_exists, plate_ok, warnings = usable_plates(survey, pm, tg)

    # image shifts relative to the target O on each plate (eq. 1, 1a)
    dx = pm["px"] - pm["px"][og]
    dz = pm["pz"] - pm["pz"][og]
    f = geo.f
    # reference image coordinates, origin at the image of O: measured, else predicted
    zO_raw0 = f * geo.Z[tg] / geo.Y[tg]                                # [A]
    x_pred = f * geo.X / geo.Y
    z_pred = f * geo.Z / geo.Y - zO_raw0[ga]
    x0 = np.where(np.isnan(pm["x"]), x_pred[:, None], pm["x"])
    z0 = np.where(np.isnan(pm["z"]), z_pred[:, None], pm["z"])
    x0[tg] = 0.0
    z0[tg] = 0.0

    # the current camera of each alignment (mm, alignment frame)
    C1 = geo.S.copy()
    C1[:, 2] += geo.dh
    O1 = geo.O0 + geo.O
    alpha = np.arctan2(O1[:, 0] - C1[:, 0], O1[:, 1] - C1[:, 1])      # [A]

    ctl = np.flatnonzero(role == ROLE_CONTROL)
    warnings += _taped_controls_check(survey, geo, ctl)
    ok_pt = pm["valid"] & plate_ok[ga]
    if method == "rigorous":
        kappa, omega, corrected = _orientation_rigorous(
            geo, ga, ctl, ok_pt, x0, z0, dx, dz, C1, O1, alpha, zO_raw0, tg)
    else:
        kappa, omega, corrected = _orientation_paper(
            geo, ga, ctl, ok_pt, x0, z0, dx, dz, zO_raw0)
    tick(0.6)
    has_ctl = np.bincount(ga[ctl], minlength=A) > 0
    plate_ok &= corrected | ~has_ctl[:, None]
    for a in np.flatnonzero(has_ctl & (plate_exists & ~corrected).any(axis=1)):
        ks = np.flatnonzero(plate_exists[a] & ~corrected[a] & pm["valid"][tg[a]])
        if ks.size:
            warnings.append(f"{survey.alignments[a].id}: plate(s) "
                            f"{', '.join(str(survey.plates[a][k]) for k in ks)} dropped: no "
                            "control usable on them")

    gb = np.flatnonzero(role == ROLE_BENCHMARK)
    a_b = ga[gb]
    # every alignment point at once (targets and controls too, dropped below): the
    # [point, plate] arrays are used in place instead of copied out for the benchmarks
    G_all = np.arange(G)
    if method == "rigorous":
        dX_k, dZ_k = _displacement_rigorous(geo, G_all, ga, x0, z0, dx, dz,
                                            C1, alpha, kappa, omega, O1, zO_raw0)
    else:
        dX_k, dZ_k = _displacement_paper(geo, G_all, ga, x0, z0, dx, dz,
                                         kappa, omega, zO_raw0)
    use = pm["valid"] & plate_ok[ga]
    n_used_all = np.count_nonzero(use, axis=1)
    n_used = n_used_all[gb]
    n_rej = np.count_nonzero(pm["rejected"], axis=1)[gb]
    dead = np.flatnonzero(n_used == 0)
    if dead.size:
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
    tick(0.8)

    # plate combination: mean, Bessel, Student t at 0.683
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
    m_dX = sX / np.sqrt(n_used)
    m_dZ = sZ / np.sqrt(n_used)
    # the Student factor depends on n only: invert t once per distinct plate count
    n_distinct, n_inv = np.unique(np.maximum(n_used, 2), return_inverse=True)
    t_fac = np.array([_student_factor(int(n)) for n in n_distinct])[n_inv]
    ci_dX = np.where(n_used > 1, t_fac * np.nan_to_num(sX), np.nan)
    ci_dZ = np.where(n_used > 1, t_fac * np.nan_to_num(sZ), np.nan)

    # pointing precision from the pass differences, pooled per alignment: m = 1/2 sqrt([dd]/n)
    sig = _pooled_pass_precision(survey, pm, ga, A)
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
    from .accuracy import _plate_mean
    xm, zm = _plate_mean(x0)[:, None], _plate_mean(z0)[:, None]
    mp_dX, mp_dZ = apriori(geo, survey, gb, a_b, xm[gb], zm[gb], ctl, xm[ctl], zm[ctl],
                           zO_raw0, np.where(np.isnan(sig), 0.0, sig), n_used)
    fb = no_pairs[a_b]
    mp_dX = np.where(fb, np.hypot(mp_dX, m_dX), mp_dX)
    mp_dZ = np.where(fb, np.hypot(mp_dZ, m_dZ), mp_dZ)
    tick(0.9)
    # per-plate detail per alignment point ([G, P]; `rows` selects the benchmarks)
    plate_detail = dict(dX=np.where(use, dX_k, np.nan), dZ=np.where(use, dZ_k, np.nan),
                        used=use, rows=gb, kappa=kappa, omega=omega, plate_ok=plate_ok,
                        pass_diff_px=pm["dpx"], pass_diff_pz=pm["dpz"])
    res = Results.assemble(
        survey, geo, method=method, gb=gb, dX=mX, dZ=mZ, m_dX=m_dX, m_dZ=m_dZ,
        ci_dX=ci_dX, ci_dZ=ci_dZ, mp_dX=mp_dX, mp_dZ=mp_dZ, n_plates=n_used,
        n_rejected=n_rej, corrected=has_ctl, sigma_pointing=sig, alpha=alpha,
        plates=plate_detail, warnings=warnings)
    tick(1.0)
    return res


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


@functools.lru_cache(maxsize=128)
def _student_factor(n, prob=0.683):
    """t_{(1+prob)/2, n-1} / sqrt(n): the 0.683 half-width of a plate mean per unit s."""
    from .stats import t_halfwidth
    return float(t_halfwidth(1.0, n, prob))


def usable_plates(survey, pm, tg):
    """Plates that exist and whose target pointing passed the tolerance.

    Returns ``plate_exists``, ``plate_ok`` (bool ``[A, P]``) and the warnings
    naming every plate dropped because of its target.
    """
    P = pm["valid"].shape[1]
    nplates = np.array([len(p) for p in survey.plates])
    plate_exists = np.arange(P)[None, :] < nplates[:, None]
    plate_ok = plate_exists & pm["valid"][tg]
    warnings = []
    for a in np.flatnonzero((plate_exists & ~pm["valid"][tg]).any(axis=1)):
        ks = np.flatnonzero(plate_exists[a] & ~pm["valid"][tg[a]])
        warnings.append(f"{survey.alignments[a].id}: plate(s) "
                        f"{', '.join(str(survey.plates[a][k]) for k in ks)} dropped: the "
                        f"target's pass difference exceeds the tolerance")
    return plate_exists, plate_ok, warnings


def _pooled_pass_precision(survey, pm, ga, A):
    """m = 1/2 sqrt([d^2]/n) from accepted pass differences, per alignment, [A, 2]."""
    ok = pm["valid"] & ~np.isnan(pm["dpx"])
    ones = np.ones(ok.shape[1])
    n = np.bincount(ga, ok @ ones, A)
    sx = np.bincount(ga, np.where(ok, pm["dpx"], 0.0) ** 2 @ ones, A)
    sz = np.bincount(ga, np.where(ok, pm["dpz"], 0.0) ** 2 @ ones, A)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = 0.5 * np.sqrt(np.stack([sx, sz], -1) / n[:, None])
    override = survey.options.get("parallax_sigma_mm")
    if override is not None:
        out[:] = float(override)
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

def _basis(x, z, zO_raw, f):
    """First-order image effects of swing and tilt on coordinates relative to O.

    Returns (bx_kappa, bx_omega, bz_kappa, bz_omega) such that
    dx_rel = bx_kappa*kappa + bx_omega*omega, dz_rel = bz_kappa*kappa + bz_omega*omega.
    """
    zr = z + zO_raw
    return -z, -x * zr / f, x, -(zr * zr - zO_raw * zO_raw) / f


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
    bxk, bxo, bzk, bzo = _basis(xc + dx[ctl], zc + dz[ctl], zO1, f)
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
    bxk, bxo, bzk, bzo = _basis(x0 + dx, z0 + dz, _current_target_z(geo, a_b), f)
    K, W = kappa[a_b], omega[a_b]
    dxc = dxf - (bxk * K + bxo * W)
    dzc = dzf - (bzk * K + bzo * W)
    dX = (c["SX"] * (1 - c["k"]) + c["k"] * c["OX"] + c["yi_"] * dxc / f
          + x0 * (c["dYi"] - c["SY"]) / f)
    dZ = (c["ZC"] * (1 - c["k"]) + c["k"] * c["OZ"] + c["yi_"] * dzc / f
          + z0 * (c["dYi"] - c["SY"]) / f + c["ZO"] * (c["k"] - c["Y"] / c["y0"]))
    return dX, dZ
