"""The adjusted method: one least-squares estimate per alignment (docs/adjustment.md).

Per partial alignment, all plates and all controls at once, by Gauss-Newton on
the exact collinearity model of :mod:`.camera` (``rotation``, ``project``,
``cut_ray``).  Unknowns:

* per plate ``k``: the image offsets ``u_x, u_z`` of the comparator and the
  target (nuisance), swing ``kappa`` and tilt ``omega`` (with one control or
  more on the plate), the residual azimuth ``eps`` (two or more controls, with a
  prior ``0 +- EPS_PRIOR_RAD``);
* the change of the focal length beyond the declared one ``df`` (two or more
  controls, prior ``0 +- DF_PRIOR_MM``);
* the shifts of the station S, the target O and every control (3 each), with
  their geodetic values as observations (``m_plan_mm``, ``m_H_mm``);
* the shift ``(dX, d_along, dZ)`` of every photographed benchmark, its taped
  along-line shift an observation (``m_along_mm``, default 1:10 000).

Observations of the images: the pass means ``x0 + px`` and ``z0 + pz`` of every
point (the target included) on every plate, weighted by the pointing
precision from the pass differences (``passes.pooled_pass_precision``).

The benchmarks are eliminated from the normal equations block by block (3x3),
so the cost grows linearly with their number.  Outputs: the shifts, their full
covariance (a priori, sigma0 = 1) and, per alignment, the variance factor with
its chi-square test and the standardised residuals (Baarda's w) of the
geodetic shifts of S, O and the controls.
"""

import numpy as np

from .camera import OBS_SIGMA_MM, PRIOR_SIGMA_RAD, cut_ray, project, rotation
from .geometry import geometry, reference_image
from .passes import pass_means, pooled_pass_precision, usable_plates
from .results import Results, geodetic_only_results
from ..input.errors import SurveyError
from ..input.model import ROLE_BENCHMARK, ROLE_CONTROL, ROLE_TARGET
from ..statistics.distributions import chi2_sf, norm_ppf

__all__ = ["reduce_adjusted", "EPS_PRIOR_RAD", "DF_PRIOR_MM"]

EPS_PRIOR_RAD = 1e-3        # residual azimuth of a plate after aiming at O (prior, 1 sigma)
DF_PRIOR_MM = 0.1           # focal-length change beyond the declared one (prior, 1 sigma)
SIGMA_FLOOR_MM = 1e-4       # floor of the pointing precision (noise-free data)
GEO_FLOOR_MM = 1e-4         # floor of geodetic / taping standard errors
ALPHA_SNOOPING = 0.001      # Baarda's alpha_0 of the w-test (critical 3.29)
MAX_ITER = 12
_H = 1e-6                   # step of the numerical derivatives of R (rad)

# parameter layout per plate
_UX, _UZ, _KAPPA, _OMEGA, _EPS = range(5)


def reduce_adjusted(survey, grid_scale=1.0, progress=None, alpha=0.05, exclude_controls=()):
    """Reduce a survey by the adjustment with the errors of the initial data.

    Parameters
    ----------
    survey : Survey
    grid_scale : float or array_like (per alignment)
        As for :func:`.dispatch.reduce_survey`.
    progress : callable, optional
        Called with a fraction 0..1.
    alpha : float
        Level of the global (variance factor) test, two-sided.
    exclude_controls : iterable of str
        Benchmark ids whose control role is dropped (e.g. after the data
        snooping named them): neither their images nor their geodetic shift
        enter the adjustment.

    Returns
    -------
    Results
        The common columns, with ``mp_dX_mm``/``mp_dZ_mm`` the a-priori and
        ``m_dX_mm``/``m_dZ_mm`` the a-posteriori (times sigma0 hat) standard
        errors of the adjustment, ``d_along_mm``/``m_along_mm`` adjusted, the
        covariance columns (``results.COVARIANCE_COLUMNS``) and per alignment in
        ``meta["alignments"][j]["adjustment"]``: variance factor, redundancy,
        chi-square test, w-tests, orientation, adjusted base shifts.
    """
    tick = progress or (lambda fr: None)
    A = len(survey.alignments)
    if A == 0:
        return geodetic_only_results(survey, grid_scale)
    excl = set(exclude_controls or ())
    geo = geometry(survey, grid_scale)
    pm = pass_means(survey)
    tick(0.1)
    ga, role = survey.ap_alignment, survey.ap_role
    tg = np.flatnonzero(role == ROLE_TARGET)
    plate_exists, plate_ok, warnings = usable_plates(survey, pm, tg)
    img = reference_image(geo, pm, ga, tg)
    sig = _pointing_precision(survey, pm, ga, A, warnings)
    gb_all = np.flatnonzero(role == ROLE_BENCHMARK)
    n_rej = pm["rejected"][gb_all].sum(axis=1)
    sol = _Solution(len(gb_all), A, pm["px"].shape[1])
    ameta = []
    crit = _norm_quantile(1 - ALPHA_SNOOPING / 2)
    g_ctl = np.flatnonzero(role == ROLE_CONTROL)
    for a, (ic, ib) in enumerate(zip(_by_alignment(ga[g_ctl], A),
                                     _by_alignment(ga[gb_all], A))):
        g_c = _controls_used(survey, a, g_ctl[ic], excl, warnings)
        g_b = gb_all[ib]
        r = _adjust_alignment(geo, a, tg[a], g_c, g_b, img["x0"], img["z0"], pm, plate_ok[a],
                              sig[a], img["zO_raw0"][a], crit)
        _check_plates(survey, a, r, g_b, n_rej[ib], sol, ib, warnings)
        sol.store(a, ib, r, len(g_c) > 0)
        ameta.append(dict(adjustment=_alignment_info(survey, a, r, g_c, warnings)))
        tick(0.1 + 0.8 * (a + 1) / A)
    _global_tests(survey, ameta, alpha, warnings)
    res = _assemble(survey, geo, pm, gb_all, sol, n_rej, sig, warnings, ameta)
    res.meta["adjustment"] = dict(alpha=alpha, alpha_snooping=ALPHA_SNOOPING,
                                  eps_prior_rad=EPS_PRIOR_RAD, df_prior_mm=DF_PRIOR_MM,
                                  excluded_controls=sorted(excl))
    tick(1.0)
    return res


# ---------------------------------------------------------------------------
# the survey around the alignments' adjustments

def _pointing_precision(survey, pm, ga, A, warnings):
    """Pointing precision ``[A, 2]`` (px, pz; mm) from the pass differences;
    :data:`.camera.OBS_SIGMA_MM` (with a warning) where an alignment has none."""
    sig = pooled_pass_precision(survey, pm, ga, A)
    for a in np.flatnonzero(~np.isfinite(sig).all(axis=1)):
        warnings.append(f"{survey.alignments[a].id}: no pass differences; pointing "
                        f"precision taken as {OBS_SIGMA_MM} mm")
    return np.where(np.isfinite(sig), sig, OBS_SIGMA_MM)


def _by_alignment(labels, A):
    """Positions of ``labels`` (alignment indices) per alignment, ascending:
    one stable sort for all alignments."""
    order = np.argsort(labels, kind="stable")
    bounds = np.cumsum(np.bincount(labels, minlength=A))
    return np.split(order, bounds[:-1])


def _controls_used(survey, a, g_c_all, excl, warnings):
    """The alignment points of alignment ``a``'s controls that enter the
    adjustment: all but the excluded ones (with a warning each)."""
    bid, gbm = survey.benchmarks.id, survey.ap_benchmark
    al = survey.alignments[a]
    g_c = np.array([g for g in g_c_all if bid[gbm[g]] not in excl], dtype=np.int64)
    for g in g_c_all:
        if bid[gbm[g]] in excl:
            warnings.append(f"{al.id}: control '{bid[gbm[g]]}' excluded from the adjustment")
    return g_c


def _check_plates(survey, a, r, g_b, n_rej_b, sol, ib, warnings):
    """Warn of the plates dropped in alignment ``a``, record the plates used per
    benchmark and raise :class:`SurveyError` for a benchmark left without one."""
    al = survey.alignments[a]
    for k in r["dropped"]:
        warnings.append(f"{al.id}: plate {survey.plates[a][k]} dropped: no control "
                        "usable on it")
    sol.n_used[ib] = r["n_plates"]
    dead = np.flatnonzero(r["n_plates"] == 0)
    if dead.size:
        g = g_b[dead[0]]
        raise SurveyError(
            f"every plate of benchmark '{survey.benchmarks.id[survey.ap_benchmark[g]]}' in "
            f"{al.id} is rejected ({int(n_rej_b[dead[0]])} pass differences above the "
            f"tolerance {survey.pass_tolerance_mm} mm, or plates dropped): remeasure it or "
            "widen pass_tolerance_mm", survey.table_names.get("parallaxes"), None, "px_mm")


class _Solution:
    """What the alignments' adjustments give, gathered for the whole survey:
    per benchmark (the shift ``dX, dY, dZ`` in mm, its covariance ``cov``
    ``[n, 3, 3]`` mm^2, ``s0``, ``dof``, ``n_used`` plates, image residuals
    ``vx, vz`` ``[n, P]``) and per alignment and plate (``kappa``, ``omega``,
    ``eps`` in rad, ``used_plates``; ``corrected``, ``alpha`` per alignment)."""

    def __init__(self, nb, A, P):
        self.dX, self.dY, self.dZ = (np.full(nb, np.nan) for _ in range(3))
        self.cov = np.full((nb, 3, 3), np.nan)
        self.s0 = np.full(nb, np.nan)
        self.dof = np.full(nb, np.nan)
        self.n_used = np.zeros(nb, dtype=np.int64)
        self.kappa, self.omega, self.eps = (np.zeros((A, P)) for _ in range(3))
        self.used_plates = np.zeros((A, P), dtype=bool)
        self.corrected = np.zeros(A, dtype=bool)
        self.alpha = np.zeros(A)
        self.vx = np.full((nb, P), np.nan)
        self.vz = np.full((nb, P), np.nan)

    def store(self, a, ib, r, corrected):
        """Keep the result ``r`` of alignment ``a`` (its benchmarks at ``ib``)."""
        self.dX[ib], self.dY[ib], self.dZ[ib] = r["d"][:, 0], r["d"][:, 1], r["d"][:, 2]
        self.cov[ib] = r["cov"]
        self.s0[ib] = r["sigma0"]
        self.dof[ib] = r["redundancy"]
        self.kappa[a], self.omega[a], self.eps[a] = r["kappa"], r["omega"], r["eps"]
        self.used_plates[a] = r["used"]
        self.corrected[a] = corrected
        self.alpha[a] = r["alpha"]
        self.vx[ib], self.vz[ib] = r["vx_b"], r["vz_b"]


def _alignment_info(survey, a, r, g_c, warnings):
    """``meta["alignments"][a]["adjustment"]``: the adjustment's facts with the
    controls used, the w-tests by point name and the point the snooping rejects
    (with a warning naming it)."""
    al = survey.alignments[a]
    bid, gbm = survey.benchmarks.id, survey.ap_benchmark
    info = r["meta"]
    info["controls_used"] = [str(bid[gbm[g]]) for g in g_c]
    w_names = ["station", "target"] + info["controls_used"]
    info["w_test"] = {n: w for n, w in zip(w_names, r["w"])}
    worst = r["worst"]
    if worst is None:
        info["snooping_rejects"] = None
        return info
    name = w_names[worst]
    pid = al.station if name == "station" else al.target if name == "target" else name
    info["snooping_rejects"] = pid
    hint = f"; rerun with exclude_controls=('{pid}',)" if worst >= 2 else ""
    warnings.append(f"{al.id}: the geodetic shift of {name} '{pid}' does not fit "
                    f"(w = {r['wmax']:.2f} > {info['w_critical']:.2f}){hint}")
    return info


def _assemble(survey, geo, pm, gb_all, sol, n_rej, sig, warnings, ameta):
    """The :class:`Results` of the adjusted method: a-priori standard errors from
    the covariance, a-posteriori ones times sigma0 hat, the per-plate detail."""
    ga = survey.ap_alignment
    cov = sol.cov
    mp_dX = np.sqrt(cov[:, 0, 0])
    mp_dZ = np.sqrt(cov[:, 2, 2])
    m_dX = sol.s0 * mp_dX
    m_dZ = sol.s0 * mp_dZ
    tq = _norm_quantile(0.5 * (1 + 0.683))      # known (a-priori) covariance: normal
    plate_detail = dict(kappa=sol.kappa, omega=sol.omega, eps=sol.eps,
                        plate_ok=sol.used_plates,
                        used=pm["valid"][gb_all] & sol.used_plates[ga[gb_all]],
                        residual_x=sol.vx, residual_z=sol.vz,
                        pass_diff_px=pm["dpx"], pass_diff_pz=pm["dpz"])
    return Results.assemble(
        survey, geo, method="adjusted", gb=gb_all, dX=sol.dX, dZ=sol.dZ, m_dX=m_dX, m_dZ=m_dZ,
        ci_dX=tq * mp_dX, ci_dZ=tq * mp_dZ, mp_dX=mp_dX, mp_dZ=mp_dZ, n_plates=sol.n_used,
        n_rejected=n_rej, corrected=sol.corrected, sigma_pointing=sig, alpha=sol.alpha,
        plates=plate_detail, warnings=warnings, d_along=sol.dY,
        m_along=np.sqrt(cov[:, 1, 1]), cov=cov, alignment_meta=ameta)


_QUANTILES = {}


def _norm_quantile(p):
    """Normal quantile, memoised (the iterative solver costs ~20 ms a call)."""
    if p not in _QUANTILES:
        _QUANTILES[p] = float(norm_ppf(p))
    return _QUANTILES[p]


def _global_tests(survey, ameta, alpha, warnings):
    """Two-sided chi-square test of vTPv on the redundancy, all alignments at once."""
    red = np.array([m["adjustment"]["redundancy"] for m in ameta], dtype=float)
    vtpv = np.array([m["adjustment"]["vtpv"] for m in ameta])
    ok = red > 0
    pv = np.where(ok, chi2_sf(vtpv, np.where(ok, red, 1.0)), np.nan)
    for j, m in enumerate(ameta):
        info = m["adjustment"]
        # two-sided: vTPv outside [chi2_{alpha/2}, chi2_{1-alpha/2}] <=> p outside [a/2, 1-a/2]
        passed = bool(not ok[j] or alpha / 2 <= pv[j] <= 1 - alpha / 2)
        info.update(global_test_p_value=float(pv[j]), global_test_passed=passed,
                    global_test_alpha=float(alpha))
        if not passed:
            warnings.append(f"{survey.alignments[j].id}: variance factor "
                            f"{info['variance_factor']:.3f} on {info['redundancy']} degrees "
                            f"of freedom fails the chi-square test at {alpha}")


# ---------------------------------------------------------------------------
# one alignment

def _adjust_alignment(geo, a, g_t, g_c, g_b, x0, z0, pm, plate_ok, sig, zO_raw0, crit):
    """Gauss-Newton adjustment of one alignment; see the module docstring.

    ``g_t``, ``g_c``, ``g_b``: alignment points of its target, controls and
    benchmarks; ``x0, z0`` the reference image coordinates of all points,
    ``plate_ok`` (``[P]``), ``sig`` (``[2]``, mm) and ``zO_raw0`` its own;
    ``crit`` the critical value of the w-test.  Returns a dict (per benchmark
    ``d`` mm, ``cov`` mm^2, ``n_plates``, ``vx_b``, ``vz_b``; per plate
    ``kappa``, ``omega``, ``eps``, ``used``; ``sigma0``, ``redundancy``,
    ``alpha``, ``dropped``, the w-tests and ``meta``); only ``n_plates`` and
    ``dropped`` when a benchmark has no plate left.
    """
    pb = _observations(geo, g_t, g_c, g_b, x0, z0, pm, plate_ok, sig, zO_raw0)
    _parameter_layout(pb)
    _base_observations(pb, geo, a, g_c, g_b)
    theta, d = _starting_values(pb)
    n_plates_b = pb.vb.sum(axis=1)
    if pb.nb and (n_plates_b == 0).any():
        return dict(n_plates=n_plates_b, dropped=pb.dropped)
    theta, d, iterations, lin = _gauss_newton(pb, theta, d)
    # covariance (a priori, sigma0 = 1), from the last linearisation
    Qgg = np.linalg.inv(lin["Nred"])
    if pb.nb:
        Qll = lin["Nll_inv"] + np.einsum("nik,njk->nij", lin["K"] @ Qgg, lin["K"])
    else:
        Qll = np.zeros((0, 3, 3))
    pp, al, v = _residuals(pb, theta, d)
    v_base = theta[pb.iS:] - pb.base_obs
    vtpv, red = _weighted_square_sum(pb, theta, d, v, v_base)
    vf = vtpv / red if red > 0 else np.nan
    s0 = np.sqrt(vf) if red > 0 else np.nan
    wlist, worst, wmax_pt = _w_tests(pb, Qgg, v_base, crit)
    info = _adjustment_facts(pb, theta, Qgg, v, vf, s0, red, vtpv, iterations, crit)
    return dict(d=d, cov=Qll, sigma0=s0, redundancy=red, n_plates=n_plates_b,
                kappa=pp[:, _KAPPA], omega=pp[:, _OMEGA], eps=pp[:, _EPS], used=pb.used,
                dropped=pb.dropped, alpha=float(al),
                vx_b=np.where(pb.vb, v[pb.ng:, :, 0], np.nan),
                vz_b=np.where(pb.vb, v[pb.ng:, :, 1], np.nan), w=wlist, worst=worst,
                wmax=float(wmax_pt.max()) if wmax_pt.size else np.nan, meta=info)


class _Alignment:
    """The fixed data of one alignment's adjustment, filled step by step.

    Points ``pts`` (target, ``nc`` controls, ``nb`` benchmarks; the first
    ``ng = 1 + nc`` have shifts that are global parameters), their reference
    positions ``P0`` ``[n, P, 3]`` (mm), the image observations ``obs`` and
    weights ``w`` ``[n, P, 2]``, ``valid`` ``[n, P]``, the plates ``used``
    and ``dropped``; the parameter layout (:func:`_parameter_layout`); the
    observations of the base (:func:`_base_observations`).
    """


def _observations(geo, g_t, g_c, g_b, x0, z0, pm, plate_ok, sig, zO_raw0):
    """The points, their reference positions and their image observations; the
    plates used (with controls, only those with a control on them)."""
    pb = _Alignment()
    P = pb.P = x0.shape[1]
    f = pb.f = geo.f
    pts = pb.pts = np.concatenate([[g_t], g_c, g_b]).astype(np.int64)
    nc = pb.nc = len(g_c)
    pb.nb = len(g_b)
    npt = pb.npt = len(pts)
    ng = pb.ng = 1 + nc                                # points whose shift is global
    # reference positions from the reference rays, per plate (as the rigorous method)
    Yp = geo.Y[pts][:, None]
    pb.P0 = np.stack([Yp * x0[pts] / f, np.broadcast_to(Yp, (npt, P)),
                      Yp * (z0[pts] + zO_raw0) / f], -1)                     # [n, P, 3]
    valid = pm["valid"][pts] & plate_ok[None, :]
    # plates: a control is needed when the alignment has controls
    nctl_k = pb.nctl_k = valid[1:ng].sum(axis=0) if nc else np.zeros(P, dtype=int)
    used = pb.used = plate_ok.copy()
    pb.dropped = []
    if nc:
        pb.dropped = list(np.flatnonzero(plate_ok & (nctl_k == 0)))
        used &= nctl_k > 0
    valid &= used[None, :]
    pb.valid = valid
    pb.vb = valid[ng:]
    pb.ox = np.where(valid, x0[pts] + pm["px"][pts], 0.0)
    pb.oz = np.where(valid, z0[pts] + pm["pz"][pts], 0.0)
    sx, sz = np.maximum(sig, SIGMA_FLOOR_MM)
    pb.w = np.stack([valid / sx ** 2, valid / sz ** 2], -1)                  # [n, P, 2]
    pb.obs = np.stack([pb.ox, pb.oz], -1)
    return pb


def _parameter_layout(pb):
    """Columns of the parameters: 5 per plate, df, S(3), O(3), controls (3 each);
    which are free, and the columns of the priors on eps and on kappa, omega."""
    P, nc, used, nctl_k = pb.P, pb.nc, pb.used, pb.nctl_k
    pb.iDF = 5 * P
    pb.iS = pb.iDF + 1
    pb.iO = pb.iS + 3
    pb.iC = pb.iO + 3
    pb.m = pb.iC + 3 * nc
    free = pb.free = np.zeros(pb.m, dtype=bool)
    pl = np.zeros((P, 5), dtype=bool)
    pl[used, _UX] = pl[used, _UZ] = True
    if nc:
        pl[used, _KAPPA] = pl[used, _OMEGA] = True
        pl[used & (nctl_k >= 2), _EPS] = nc >= 2
    free[:5 * P] = pl.ravel()
    free[pb.iDF] = nc >= 2
    free[pb.iS:] = True
    pb.eps_cols = np.flatnonzero(pl[:, _EPS]) * 5 + _EPS
    pb.ko_cols = np.concatenate([np.flatnonzero(pl[:, _KAPPA]) * 5 + _KAPPA,
                                 np.flatnonzero(pl[:, _OMEGA]) * 5 + _OMEGA])


def _base_observations(pb, geo, a, g_c, g_b):
    """Observations of the base: the geodetic shifts of S, O and the controls and
    the taped along-line shifts of the benchmarks (alignment frame, ground mm),
    with their standard errors; the declared camera of the alignment."""
    pb.base_obs = np.concatenate([geo.S[a], geo.O[a], geo.shift[g_c].ravel()])
    pb.base_sig = np.maximum(np.concatenate([geo.S_m[a], geo.O_m[a],
                                             geo.shift_m[g_c].ravel()]), GEO_FLOOR_MM)
    pb.tap = geo.shift[g_b, 1]
    pb.tap_sig = np.maximum(geo.shift_m[g_b, 1], GEO_FLOOR_MM)
    pb.dh = geo.dh[a]
    pb.O0 = geo.O0[a]
    pb.f1_decl = geo.f1[a]
    pb.Yb = geo.Y[g_b]


def _state(pb, theta):
    """Plate parameters ``[P, 5]``, current centre C1 and target O1 (mm), C1 -> O1,
    its azimuth and the current focal length of the parameters ``theta``."""
    pp = theta[:5 * pb.P].reshape(pb.P, 5)
    C1 = theta[pb.iS:pb.iS + 3] + np.array([0.0, 0.0, pb.dh])
    O1 = pb.O0 + theta[pb.iO:pb.iO + 3]
    D = O1 - C1
    al = np.arctan2(D[0], D[1])
    return pp, C1, O1, D, al, pb.f1_decl + theta[pb.iDF]


def _shifts(pb, theta, d):
    """Shifts ``[n, 3]`` (mm) of the points: target, controls, benchmarks ``d``."""
    return np.concatenate([theta[pb.iO:pb.iO + 3][None], theta[pb.iC:].reshape(pb.nc, 3), d])


def _starting_values(pb):
    """Parameters from the base observations, image offsets from the target,
    benchmark shifts by cutting their rays with the taped planes."""
    P = pb.P
    theta = np.zeros(pb.m)
    theta[pb.iS:] = pb.base_obs
    pp, C1, O1, D, al, f1 = _state(pb, theta)
    R = rotation(al + pp[:, _EPS], pp[:, _KAPPA], pp[:, _OMEGA])
    xo, zo = project(O1, C1, R, f1)
    theta[_UX:5 * P:5] = np.where(pb.used, pb.ox[0] - xo, 0.0)
    theta[_UZ:5 * P:5] = np.where(pb.used, pb.oz[0] - zo, 0.0)
    ng, vb, tap = pb.ng, pb.vb, pb.tap
    Yplane = pb.Yb[:, None] + tap[:, None]
    Xc, Zc = cut_ray(pb.ox[ng:] - theta[_UX:5 * P:5], pb.oz[ng:] - theta[_UZ:5 * P:5], f1, C1,
                     R, Yplane)
    with np.errstate(invalid="ignore"):
        d = np.stack([np.nanmean(np.where(vb, Xc - pb.P0[ng:, :, 0], np.nan), axis=1), tap,
                      np.nanmean(np.where(vb, Zc - pb.P0[ng:, :, 2], np.nan), axis=1)], -1)
    return theta, np.nan_to_num(d)


def _gauss_newton(pb, theta, d):
    """Iterate to convergence (at most :data:`MAX_ITER`); returns the parameters,
    the benchmark shifts, the iterations and the last reduced normal equations."""
    for it in range(MAX_ITER):
        res, Jg, Jp = _linearise(pb, theta, d)
        N, bvec, blocks = _normal_equations(pb, Jg, Jp, res, d)
        _add_base_and_priors(pb, N, bvec, theta)
        dg, dl, lin = _solve(pb, N, bvec, blocks)
        theta = theta + dg
        if pb.nb:
            d = d + dl
        if _converged(pb, dg, dl):
            break
    return theta, d, it + 1, lin


def _linearise(pb, theta, d):
    """Image residuals ``[n, P, 2]``, the design matrix ``[n, P, 2, m]`` of the
    global parameters and the derivatives ``[n, P, 2, 3]`` of the images by the
    point positions, at ``theta`` and ``d``."""
    pp, C1, O1, D, al, f1 = _state(pb, theta)
    R = rotation(al + pp[:, _EPS], pp[:, _KAPPA], pp[:, _OMEGA])              # [P, 3, 3]
    Pc = pb.P0 + _shifts(pb, theta, d)[:, None, :]
    dv = Pc - C1
    q = np.einsum("kji,nkj->nki", R, dv)                                      # [n, P, 3]
    xr, zr = f1 * q[..., 0] / q[..., 1], f1 * q[..., 2] / q[..., 1]
    pred = np.stack([xr + pp[:, _UX], zr + pp[:, _UZ]], -1)
    res = np.where(pb.valid[..., None], pb.obs - pred, 0.0)                   # [n, P, 2]
    # d image / d point position
    Jp = np.stack([(f1 * R[None, :, :, 0] - xr[..., None] * R[None, :, :, 1]),
                   (f1 * R[None, :, :, 2] - zr[..., None] * R[None, :, :, 1])],
                  -2) / q[..., 1, None, None]                                 # [n, P, 2, 3]
    Jang = _angle_derivatives([al + pp[:, _EPS], pp[:, _KAPPA], pp[:, _OMEGA]], dv, q, xr,
                              zr, f1)
    return res, _design_matrix(pb, Jp, Jang, D, xr, zr, f1), Jp


def _angle_derivatives(ang, dv, q, xr, zr, f1):
    """d image / d (azimuth + eps, kappa, omega) ``[n, P, 2]`` each, by central
    differences of the rotation matrix (step :data:`_H`)."""
    def dang(dR):
        dq = np.einsum("kji,nkj->nki", dR, dv)
        return np.stack([(f1 * dq[..., 0] - xr * dq[..., 1]),
                         (f1 * dq[..., 2] - zr * dq[..., 1])], -1) / q[..., 1, None]
    Jang = []
    for j in range(3):
        up = list(ang)
        dn = list(ang)
        up[j] = up[j] + _H
        dn[j] = dn[j] - _H
        Jang.append(dang((rotation(*up) - rotation(*dn)) / (2 * _H)))        # [n, P, 2]
    return Jang


def _design_matrix(pb, Jp, Jang, D, xr, zr, f1):
    """d image / d global parameters ``[n, P, 2, m]``: offsets and angles per plate,
    df, S, O (also through the azimuth of C1 -> O1), the controls; fixed
    parameters zero."""
    P, m, iDF, iS, iO, iC = pb.P, pb.m, pb.iDF, pb.iS, pb.iO, pb.iC
    kk = np.arange(P)
    Jal = Jang[0]
    r2 = D[0] ** 2 + D[1] ** 2
    dal_dO = np.array([D[1], -D[0], 0.0]) / r2
    Jg = np.zeros((pb.npt, P, 2, m))
    Jg[:, kk, 0, 5 * kk + _UX] = 1.0
    Jg[:, kk, 1, 5 * kk + _UZ] = 1.0
    for j, col in ((0, _EPS), (1, _KAPPA), (2, _OMEGA)):
        for o in range(2):
            Jg[:, kk, o, 5 * kk + col] = Jang[j][..., o]
    Jg[..., iDF] = np.stack([xr, zr], -1) / f1
    JalO = Jal[..., None] * dal_dO
    Jg[..., iS:iS + 3] = -Jp - JalO
    Jg[..., iO:iO + 3] = JalO
    Jg[0, ..., iO:iO + 3] += Jp[0]
    for c in range(pb.nc):
        Jg[1 + c, ..., iC + 3 * c:iC + 3 * c + 3] = Jp[1 + c]
    Jg[..., ~pb.free] = 0.0
    return Jg


def _normal_equations(pb, Jg, Jp, res, d):
    """Normal equations of the image observations: global parameters ``N``,
    ``bvec``, and the benchmarks' 3x3 blocks (``Nll``, ``bl``, ``Nlg``, with the
    taped along-line shifts) or None without benchmarks."""
    ng, nb, m, P, w = pb.ng, pb.nb, pb.m, pb.P, pb.w
    # global-only points
    A1 = Jg[:ng].reshape(-1, m)
    w1 = w[:ng].ravel()
    N = (A1 * w1[:, None]).T @ A1
    bvec = A1.T @ (w1 * res[:ng].ravel())
    if not nb:
        return N, bvec, None
    # benchmarks: eliminated 3x3 block by block
    Jb = Jg[ng:].reshape(nb, 2 * P, m)
    Lb = Jp[ng:].reshape(nb, 2 * P, 3)
    wb = w[ng:].reshape(nb, 2 * P)
    rb = res[ng:].reshape(nb, 2 * P)
    Lw = Lb * wb[..., None]
    Nll = np.einsum("nri,nrj->nij", Lw, Lb)
    Nll[:, 1, 1] += 1.0 / pb.tap_sig ** 2
    bl = np.einsum("nri,nr->ni", Lw, rb)
    bl[:, 1] += (pb.tap - d[:, 1]) / pb.tap_sig ** 2
    Nlg = np.einsum("nri,nrj->nij", Lw, Jb)                                   # [nb, 3, m]
    Jbf = Jb.reshape(-1, m)
    N += (Jbf * wb.ravel()[:, None]).T @ Jbf
    bvec += Jbf.T @ (wb * rb).ravel()
    return N, bvec, (Nll, bl, Nlg)


def _add_base_and_priors(pb, N, bvec, theta):
    """Add (in place) the base observations, the priors on eps, df, kappa and
    omega, and a unit diagonal for the fixed parameters."""
    iS, iDF, eps_cols, ko_cols = pb.iS, pb.iDF, pb.eps_cols, pb.ko_cols
    ib = np.arange(iS, pb.m)
    N[ib, ib] += 1.0 / pb.base_sig ** 2
    bvec[ib] += (pb.base_obs - theta[iS:]) / pb.base_sig ** 2
    N[eps_cols, eps_cols] += 1.0 / EPS_PRIOR_RAD ** 2
    bvec[eps_cols] -= theta[eps_cols] / EPS_PRIOR_RAD ** 2
    if pb.free[iDF]:
        N[iDF, iDF] += 1.0 / DF_PRIOR_MM ** 2
        bvec[iDF] -= theta[iDF] / DF_PRIOR_MM ** 2
    lam_ko = 1.0 / PRIOR_SIGMA_RAD ** 2
    N[ko_cols, ko_cols] += lam_ko
    bvec[ko_cols] -= lam_ko * theta[ko_cols]
    fix = np.flatnonzero(~pb.free)
    N[fix, fix] += 1.0


def _solve(pb, N, bvec, blocks):
    """The step of the global parameters (benchmarks eliminated) and of the
    benchmark shifts; the reduced system for the covariance."""
    m = pb.m
    if blocks is None:
        Nred, bred = N, bvec
        dg = np.linalg.solve(Nred, bred)
        return dg, np.zeros((0, 3)), dict(Nred=Nred)
    Nll, bl, Nlg = blocks
    Nll_inv = np.linalg.inv(Nll)
    K = Nll_inv @ Nlg                                                         # [nb, 3, m]
    y = np.einsum("nij,nj->ni", Nll_inv, bl)
    Nred = N - Nlg.reshape(-1, m).T @ K.reshape(-1, m)
    bred = bvec - Nlg.reshape(-1, m).T @ y.ravel()
    dg = np.linalg.solve(Nred, bred)
    return dg, y - K @ dg, dict(Nred=Nred, Nll_inv=Nll_inv, K=K)


def _converged(pb, dg, dl):
    """Steps below 1e-9 rad and 1e-5 mm."""
    P = pb.P
    ang_step = np.abs(dg[:5 * P].reshape(P, 5)[:, 2:]).max()
    mm_step = max(np.abs(dg[pb.iS:]).max(initial=0.0), np.abs(dl).max(initial=0.0),
                  np.abs(dg[:5 * P].reshape(P, 5)[:, :2]).max(), abs(dg[pb.iDF]))
    return ang_step < 1e-9 and mm_step < 1e-5


def _residuals(pb, theta, d):
    """Plate parameters, azimuth and image residuals ``[n, P, 2]`` at the solution."""
    pp, C1, O1, D, al, f1 = _state(pb, theta)
    R = rotation(al + pp[:, _EPS], pp[:, _KAPPA], pp[:, _OMEGA])
    xr, zr = project(pb.P0 + _shifts(pb, theta, d)[:, None, :], C1, R, f1)
    v = np.where(pb.valid[..., None], np.stack([xr + pp[:, _UX], zr + pp[:, _UZ]], -1) - pb.obs,
                 0.0)
    return pp, al, v


def _weighted_square_sum(pb, theta, d, v, v_base):
    """vTPv of all observations and priors, and the redundancy."""
    iDF, free, eps_cols = pb.iDF, pb.free, pb.eps_cols
    v_tap = d[:, 1] - pb.tap
    vtpv = float((pb.w * v ** 2).sum() + ((v_base / pb.base_sig) ** 2).sum()
                 + ((v_tap / pb.tap_sig) ** 2).sum()
                 + ((theta[eps_cols] / EPS_PRIOR_RAD) ** 2).sum()
                 + (theta[iDF] / DF_PRIOR_MM) ** 2 * free[iDF])
    n_obs = 2 * int(pb.valid.sum()) + len(pb.base_obs) + pb.nb + len(eps_cols) + int(free[iDF])
    n_par = int(free.sum()) + 3 * pb.nb
    return vtpv, n_obs - n_par


def _w_tests(pb, Qgg, v_base, crit):
    """Baarda's w-tests of the geodetic shifts of S, O and the controls: per
    point a dict of w per component with the redundancy numbers, the worst
    point above ``crit`` (or None) and the largest |w| per point."""
    base_sig = pb.base_sig
    qvv = base_sig ** 2 - np.diag(Qgg)[pb.iS:]
    rnum = qvv / base_sig ** 2                      # redundancy numbers
    ok = rnum > 1e-3
    wv = np.where(ok, v_base / np.sqrt(np.where(ok, qvv, 1.0)), np.nan)
    wpt = wv.reshape(-1, 3)
    wmax_pt = np.nanmax(np.abs(np.where(np.isnan(wpt), 0.0, wpt)), axis=1)
    worst = int(np.argmax(wmax_pt)) if wmax_pt.size and wmax_pt.max() > crit else None
    comp = ("across", "along", "up")
    wlist = [dict({c: (None if not np.isfinite(x) else float(x)) for c, x in zip(comp, row)},
                  redundancy=[float(t) for t in rnum.reshape(-1, 3)[i]])
             for i, row in enumerate(wpt)]
    return wlist, worst, wmax_pt


def _adjustment_facts(pb, theta, Qgg, v, vf, s0, red, vtpv, iterations, crit):
    """The alignment's facts for ``meta``: variance factor, redundancy, the
    estimated focal-length change, the adjusted base shifts, the image rms of
    each control."""
    iDF, iS, iO, iC, nc, free = pb.iDF, pb.iS, pb.iO, pb.iC, pb.nc, pb.free
    w, valid = pb.w, pb.valid
    return dict(
        variance_factor=float(vf), sigma0=float(s0), redundancy=int(red), vtpv=vtpv,
        iterations=iterations, w_critical=crit,
        focal_length_change_estimated_mm=(float(theta[iDF]) if free[iDF] else None),
        focal_length_change_sigma_mm=(float(np.sqrt(Qgg[iDF, iDF])) if free[iDF] else None),
        residual_azimuth_estimated=bool(len(pb.eps_cols)),
        station_shift_mm=[float(t) for t in theta[iS:iS + 3]],
        target_shift_mm=[float(t) for t in theta[iO:iO + 3]],
        control_shifts_mm=[[float(t) for t in row] for row in theta[iC:].reshape(nc, 3)],
        control_image_rms_sigma=[float(np.sqrt((w[1 + c] * v[1 + c] ** 2).sum()
                                               / max(2 * valid[1 + c].sum(), 1)))
                                 for c in range(nc)])
