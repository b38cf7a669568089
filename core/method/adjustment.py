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
from .geometry import geometry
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
    G, P = pm["px"].shape
    ga, gbm, role = survey.ap_alignment, survey.ap_benchmark, survey.ap_role
    bid = survey.benchmarks.id
    tg = np.flatnonzero(role == ROLE_TARGET)
    plate_exists, plate_ok, warnings = usable_plates(survey, pm, tg)
    f = geo.f
    zO_raw0 = f * geo.Z[tg] / geo.Y[tg]
    x0 = np.where(np.isnan(pm["x"]), (f * geo.X / geo.Y)[:, None], pm["x"])
    z0 = np.where(np.isnan(pm["z"]), (f * geo.Z / geo.Y - zO_raw0[ga])[:, None], pm["z"])
    x0[tg] = 0.0
    z0[tg] = 0.0
    sig = pooled_pass_precision(survey, pm, ga, A)
    for a in np.flatnonzero(~np.isfinite(sig).all(axis=1)):
        warnings.append(f"{survey.alignments[a].id}: no pass differences; pointing "
                        f"precision taken as {OBS_SIGMA_MM} mm")
    sig = np.where(np.isfinite(sig), sig, OBS_SIGMA_MM)

    gb_all = np.flatnonzero(role == ROLE_BENCHMARK)
    nball = len(gb_all)
    dX = np.full(nball, np.nan)
    dY = np.full(nball, np.nan)
    dZ = np.full(nball, np.nan)
    cov = np.full((nball, 3, 3), np.nan)
    s0_b = np.full(nball, np.nan)
    dof_b = np.full(nball, np.nan)
    n_used = np.zeros(nball, dtype=np.int64)
    n_rej = pm["rejected"][gb_all].sum(axis=1)
    kappa = np.zeros((A, P))
    omega = np.zeros((A, P))
    eps = np.zeros((A, P))
    used_plates = np.zeros((A, P), dtype=bool)
    corrected = np.zeros(A, dtype=bool)
    alpha_cur = np.zeros(A)
    vx_b = np.full((nball, P), np.nan)
    vz_b = np.full((nball, P), np.nan)
    ameta = []
    crit = _norm_quantile(1 - ALPHA_SNOOPING / 2)
    for a in range(A):
        al = survey.alignments[a]
        in_a = ga == a
        g_c_all = np.flatnonzero(in_a & (role == ROLE_CONTROL))
        g_c = np.array([g for g in g_c_all if bid[gbm[g]] not in excl], dtype=np.int64)
        for g in g_c_all:
            if bid[gbm[g]] in excl:
                warnings.append(f"{al.id}: control '{bid[gbm[g]]}' excluded from the "
                                "adjustment")
        ib = np.flatnonzero(ga[gb_all] == a)
        g_b = gb_all[ib]
        r = _adjust_alignment(geo, a, tg[a], g_c, g_b, x0, z0, pm, plate_ok[a], sig[a],
                              zO_raw0[a], crit)
        for k in r["dropped"]:
            warnings.append(f"{al.id}: plate {survey.plates[a][k]} dropped: no control "
                            "usable on it")
        n_used[ib] = r["n_plates"]
        dead = np.flatnonzero(r["n_plates"] == 0)
        if dead.size:
            g = g_b[dead[0]]
            raise SurveyError(
                f"every plate of benchmark '{bid[gbm[g]]}' in {al.id} is rejected "
                f"({int(n_rej[ib[dead[0]]])} pass differences above the tolerance "
                f"{survey.pass_tolerance_mm} mm, or plates dropped): remeasure it or widen "
                "pass_tolerance_mm", survey.table_names.get("parallaxes"), None, "px_mm")
        dX[ib], dY[ib], dZ[ib] = r["d"][:, 0], r["d"][:, 1], r["d"][:, 2]
        cov[ib] = r["cov"]
        s0_b[ib] = r["sigma0"]
        dof_b[ib] = r["redundancy"]
        kappa[a], omega[a], eps[a] = r["kappa"], r["omega"], r["eps"]
        used_plates[a] = r["used"]
        corrected[a] = len(g_c) > 0
        alpha_cur[a] = r["alpha"]
        vx_b[ib], vz_b[ib] = r["vx_b"], r["vz_b"]
        info = r["meta"]
        info["controls_used"] = [str(bid[gbm[g]]) for g in g_c]
        w_names = ["station", "target"] + info["controls_used"]
        info["w_test"] = {n: w for n, w in zip(w_names, r["w"])}
        worst = r["worst"]
        if worst is not None:
            name = w_names[worst]
            pid = (al.station if name == "station" else al.target if name == "target"
                   else name)
            info["snooping_rejects"] = pid
            hint = (f"; rerun with exclude_controls=('{pid}',)" if worst >= 2 else "")
            warnings.append(f"{al.id}: the geodetic shift of {name} '{pid}' does not fit "
                            f"(w = {r['wmax']:.2f} > {info['w_critical']:.2f}){hint}")
        else:
            info["snooping_rejects"] = None
        ameta.append(dict(adjustment=info))
        tick(0.1 + 0.8 * (a + 1) / A)
    _global_tests(survey, ameta, alpha, warnings)

    mp_dX = np.sqrt(cov[:, 0, 0])
    mp_dZ = np.sqrt(cov[:, 2, 2])
    m_dX = s0_b * mp_dX
    m_dZ = s0_b * mp_dZ
    tq = _norm_quantile(0.5 * (1 + 0.683))      # known (a-priori) covariance: normal
    plate_detail = dict(kappa=kappa, omega=omega, eps=eps, plate_ok=used_plates,
                        used=pm["valid"][gb_all] & used_plates[ga[gb_all]],
                        residual_x=vx_b, residual_z=vz_b,
                        pass_diff_px=pm["dpx"], pass_diff_pz=pm["dpz"])
    res = Results.assemble(
        survey, geo, method="adjusted", gb=gb_all, dX=dX, dZ=dZ, m_dX=m_dX, m_dZ=m_dZ,
        ci_dX=tq * mp_dX, ci_dZ=tq * mp_dZ, mp_dX=mp_dX, mp_dZ=mp_dZ, n_plates=n_used,
        n_rejected=n_rej, corrected=corrected, sigma_pointing=sig, alpha=alpha_cur,
        plates=plate_detail, warnings=warnings, d_along=dY, m_along=np.sqrt(cov[:, 1, 1]),
        cov=cov, alignment_meta=ameta)
    res.meta["adjustment"] = dict(alpha=alpha, alpha_snooping=ALPHA_SNOOPING,
                                  eps_prior_rad=EPS_PRIOR_RAD, df_prior_mm=DF_PRIOR_MM,
                                  excluded_controls=sorted(excl))
    tick(1.0)
    return res


# ---------------------------------------------------------------------------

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


def _adjust_alignment(geo, a, g_t, g_c, g_b, x0, z0, pm, plate_ok, sig, zO_raw0, crit):
    """Gauss-Newton adjustment of one alignment; see the module docstring."""
    P = x0.shape[1]
    f = geo.f
    pts = np.concatenate([[g_t], g_c, g_b]).astype(np.int64)
    nc, nb = len(g_c), len(g_b)
    npt = len(pts)
    ng = 1 + nc                                    # points whose shift is global
    # reference positions from the reference rays, per plate (as the rigorous method)
    Yp = geo.Y[pts][:, None]
    P0 = np.stack([Yp * x0[pts] / f, np.broadcast_to(Yp, (npt, P)),
                   Yp * (z0[pts] + zO_raw0) / f], -1)                        # [n, P, 3]
    valid = pm["valid"][pts] & plate_ok[None, :]
    # plates: a control is needed when the alignment has controls
    nctl_k = valid[1:ng].sum(axis=0) if nc else np.zeros(P, dtype=int)
    used = plate_ok.copy()
    dropped = []
    if nc:
        dropped = list(np.flatnonzero(plate_ok & (nctl_k == 0)))
        used &= nctl_k > 0
    valid &= used[None, :]
    ox = np.where(valid, x0[pts] + pm["px"][pts], 0.0)
    oz = np.where(valid, z0[pts] + pm["pz"][pts], 0.0)
    sx, sz = np.maximum(sig, SIGMA_FLOOR_MM)
    w = np.stack([valid / sx ** 2, valid / sz ** 2], -1)                     # [n, P, 2]
    obs = np.stack([ox, oz], -1)

    # parameters: 5 per plate, df, S(3), O(3), controls (3 each)
    iDF = 5 * P
    iS = iDF + 1
    iO = iS + 3
    iC = iO + 3
    m = iC + 3 * nc
    free = np.zeros(m, dtype=bool)
    pl = np.zeros((P, 5), dtype=bool)
    pl[used, _UX] = pl[used, _UZ] = True
    if nc:
        pl[used, _KAPPA] = pl[used, _OMEGA] = True
        pl[used & (nctl_k >= 2), _EPS] = nc >= 2
    free[:5 * P] = pl.ravel()
    free[iDF] = nc >= 2
    free[iS:] = True
    eps_cols = np.flatnonzero(pl[:, _EPS]) * 5 + _EPS
    ko_cols = np.concatenate([np.flatnonzero(pl[:, _KAPPA]) * 5 + _KAPPA,
                              np.flatnonzero(pl[:, _OMEGA]) * 5 + _OMEGA])

    # observations of the base: S, O, controls (alignment frame, ground mm)
    base_obs = np.concatenate([geo.S[a], geo.O[a], geo.shift[g_c].ravel()])
    base_sig = np.maximum(np.concatenate([geo.S_m[a], geo.O_m[a], geo.shift_m[g_c].ravel()]),
                          GEO_FLOOR_MM)
    tap = geo.shift[g_b, 1]
    tap_sig = np.maximum(geo.shift_m[g_b, 1], GEO_FLOOR_MM)

    theta = np.zeros(m)
    theta[iS:] = base_obs
    dh = geo.dh[a]
    O0 = geo.O0[a]
    f1_decl = geo.f1[a]

    def state(theta):
        pp = theta[:5 * P].reshape(P, 5)
        C1 = theta[iS:iS + 3] + np.array([0.0, 0.0, dh])
        O1 = O0 + theta[iO:iO + 3]
        D = O1 - C1
        al = np.arctan2(D[0], D[1])
        return pp, C1, O1, D, al, f1_decl + theta[iDF]

    def shifts(theta, d):
        return np.concatenate([theta[iO:iO + 3][None], theta[iC:].reshape(nc, 3), d])

    # starting values: offsets from the target, benchmarks by cutting the rays
    pp, C1, O1, D, al, f1 = state(theta)
    R = rotation(al + pp[:, _EPS], pp[:, _KAPPA], pp[:, _OMEGA])
    xo, zo = project(O1, C1, R, f1)
    theta[_UX:5 * P:5] = np.where(used, ox[0] - xo, 0.0)
    theta[_UZ:5 * P:5] = np.where(used, oz[0] - zo, 0.0)
    vb = valid[ng:]
    Yplane = geo.Y[g_b][:, None] + tap[:, None]
    Xc, Zc = cut_ray(ox[ng:] - theta[_UX:5 * P:5], oz[ng:] - theta[_UZ:5 * P:5], f1, C1, R,
                     Yplane)
    with np.errstate(invalid="ignore"):
        d = np.stack([np.nanmean(np.where(vb, Xc - P0[ng:, :, 0], np.nan), axis=1), tap,
                      np.nanmean(np.where(vb, Zc - P0[ng:, :, 2], np.nan), axis=1)], -1)
    d = np.nan_to_num(d)
    n_plates_b = vb.sum(axis=1)
    if nb and (n_plates_b == 0).any():
        return dict(n_plates=n_plates_b, dropped=dropped)

    lam_ko = 1.0 / PRIOR_SIGMA_RAD ** 2
    kk = np.arange(P)
    for it in range(MAX_ITER):
        pp, C1, O1, D, al, f1 = state(theta)
        R = rotation(al + pp[:, _EPS], pp[:, _KAPPA], pp[:, _OMEGA])          # [P, 3, 3]
        Pc = P0 + shifts(theta, d)[:, None, :]
        dv = Pc - C1
        q = np.einsum("kji,nkj->nki", R, dv)                                  # [n, P, 3]
        xr, zr = f1 * q[..., 0] / q[..., 1], f1 * q[..., 2] / q[..., 1]
        pred = np.stack([xr + pp[:, _UX], zr + pp[:, _UZ]], -1)
        res = np.where(valid[..., None], obs - pred, 0.0)                     # [n, P, 2]
        # d image / d point position
        Jp = np.stack([(f1 * R[None, :, :, 0] - xr[..., None] * R[None, :, :, 1]),
                       (f1 * R[None, :, :, 2] - zr[..., None] * R[None, :, :, 1])],
                      -2) / q[..., 1, None, None]                             # [n, P, 2, 3]

        def dang(dR):
            dq = np.einsum("kji,nkj->nki", dR, dv)
            return np.stack([(f1 * dq[..., 0] - xr * dq[..., 1]),
                             (f1 * dq[..., 2] - zr * dq[..., 1])], -1) / q[..., 1, None]
        ang = [al + pp[:, _EPS], pp[:, _KAPPA], pp[:, _OMEGA]]
        Jang = []
        for j in range(3):
            up = list(ang)
            dn = list(ang)
            up[j] = up[j] + _H
            dn[j] = dn[j] - _H
            Jang.append(dang((rotation(*up) - rotation(*dn)) / (2 * _H)))    # [n, P, 2]
        Jal = Jang[0]
        r2 = D[0] ** 2 + D[1] ** 2
        dal_dO = np.array([D[1], -D[0], 0.0]) / r2
        Jg = np.zeros((npt, P, 2, m))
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
        for c in range(nc):
            Jg[1 + c, ..., iC + 3 * c:iC + 3 * c + 3] = Jp[1 + c]
        Jg[..., ~free] = 0.0
        # normal equations: global-only points
        A1 = Jg[:ng].reshape(-1, m)
        w1 = w[:ng].ravel()
        N = (A1 * w1[:, None]).T @ A1
        bvec = A1.T @ (w1 * res[:ng].ravel())
        # benchmarks: eliminated 3x3 block by block
        if nb:
            Jb = Jg[ng:].reshape(nb, 2 * P, m)
            Lb = Jp[ng:].reshape(nb, 2 * P, 3)
            wb = w[ng:].reshape(nb, 2 * P)
            rb = res[ng:].reshape(nb, 2 * P)
            Lw = Lb * wb[..., None]
            Nll = np.einsum("nri,nrj->nij", Lw, Lb)
            Nll[:, 1, 1] += 1.0 / tap_sig ** 2
            bl = np.einsum("nri,nr->ni", Lw, rb)
            bl[:, 1] += (tap - d[:, 1]) / tap_sig ** 2
            Nlg = np.einsum("nri,nrj->nij", Lw, Jb)                           # [nb, 3, m]
            Jbf = Jb.reshape(-1, m)
            N += (Jbf * wb.ravel()[:, None]).T @ Jbf
            bvec += Jbf.T @ (wb * rb).ravel()
        # base observations, priors, fixed parameters
        ib = np.arange(iS, m)
        N[ib, ib] += 1.0 / base_sig ** 2
        bvec[ib] += (base_obs - theta[iS:]) / base_sig ** 2
        N[eps_cols, eps_cols] += 1.0 / EPS_PRIOR_RAD ** 2
        bvec[eps_cols] -= theta[eps_cols] / EPS_PRIOR_RAD ** 2
        if free[iDF]:
            N[iDF, iDF] += 1.0 / DF_PRIOR_MM ** 2
            bvec[iDF] -= theta[iDF] / DF_PRIOR_MM ** 2
        N[ko_cols, ko_cols] += lam_ko
        bvec[ko_cols] -= lam_ko * theta[ko_cols]
        fix = np.flatnonzero(~free)
        N[fix, fix] += 1.0
        if nb:
            Nll_inv = np.linalg.inv(Nll)
            K = Nll_inv @ Nlg                                                  # [nb, 3, m]
            y = np.einsum("nij,nj->ni", Nll_inv, bl)
            Nred = N - Nlg.reshape(-1, m).T @ K.reshape(-1, m)
            bred = bvec - Nlg.reshape(-1, m).T @ y.ravel()
        else:
            Nred, bred = N, bvec
        dg = np.linalg.solve(Nred, bred)
        theta = theta + dg
        if nb:
            dl = y - K @ dg
            d = d + dl
        else:
            dl = np.zeros((0, 3))
        ang_step = np.abs(dg[:5 * P].reshape(P, 5)[:, 2:]).max()
        mm_step = max(np.abs(dg[iS:]).max(initial=0.0), np.abs(dl).max(initial=0.0),
                      np.abs(dg[:5 * P].reshape(P, 5)[:, :2]).max(), abs(dg[iDF]))

        if ang_step < 1e-9 and mm_step < 1e-5:
            break

    # covariance (a priori, sigma0 = 1), from the last linearisation
    Qgg = np.linalg.inv(Nred)
    if nb:
        Qll = Nll_inv + np.einsum("nik,njk->nij", K @ Qgg, K)
    else:
        Qll = np.zeros((0, 3, 3))
    # residuals at the solution
    pp, C1, O1, D, al, f1 = state(theta)
    R = rotation(al + pp[:, _EPS], pp[:, _KAPPA], pp[:, _OMEGA])
    xr, zr = project(P0 + shifts(theta, d)[:, None, :], C1, R, f1)
    v = np.where(valid[..., None], np.stack([xr + pp[:, _UX], zr + pp[:, _UZ]], -1) - obs,
                 0.0)
    v_base = theta[iS:] - base_obs
    v_tap = d[:, 1] - tap
    vtpv = float((w * v ** 2).sum() + ((v_base / base_sig) ** 2).sum()
                 + ((v_tap / tap_sig) ** 2).sum()
                 + ((theta[eps_cols] / EPS_PRIOR_RAD) ** 2).sum()
                 + (theta[iDF] / DF_PRIOR_MM) ** 2 * free[iDF])
    n_obs = 2 * int(valid.sum()) + len(base_obs) + nb + len(eps_cols) + int(free[iDF])
    n_par = int(free.sum()) + 3 * nb
    red = n_obs - n_par
    vf = vtpv / red if red > 0 else np.nan
    # w-tests of the geodetic shifts of S, O and the controls
    qvv = base_sig ** 2 - np.diag(Qgg)[iS:]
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
    s0 = np.sqrt(vf) if red > 0 else np.nan
    info = dict(
        variance_factor=float(vf), sigma0=float(s0), redundancy=int(red), vtpv=vtpv,
        iterations=it + 1, w_critical=crit,
        focal_length_change_estimated_mm=(float(theta[iDF]) if free[iDF] else None),
        focal_length_change_sigma_mm=(float(np.sqrt(Qgg[iDF, iDF])) if free[iDF] else None),
        residual_azimuth_estimated=bool(len(eps_cols)),
        station_shift_mm=[float(t) for t in theta[iS:iS + 3]],
        target_shift_mm=[float(t) for t in theta[iO:iO + 3]],
        control_shifts_mm=[[float(t) for t in row] for row in theta[iC:].reshape(nc, 3)],
        control_image_rms_sigma=[float(np.sqrt((w[1 + c] * v[1 + c] ** 2).sum()
                                               / max(2 * valid[1 + c].sum(), 1)))
                                 for c in range(nc)])
    return dict(d=d, cov=Qll, sigma0=s0, redundancy=red, n_plates=n_plates_b,
                kappa=pp[:, _KAPPA], omega=pp[:, _OMEGA], eps=pp[:, _EPS], used=used,
                dropped=dropped, alpha=float(al), vx_b=np.where(vb, v[ng:, :, 0], np.nan),
                vz_b=np.where(vb, v[ng:, :, 1], np.nan), w=wlist, worst=worst,
                wmax=float(wmax_pt.max()) if wmax_pt.size else np.nan, meta=info)
