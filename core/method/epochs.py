"""Many survey series: format ``profileshift/2``, cumulative shifts, velocities.

A version 2 survey lists its series (epochs) and gives every table row the epoch
it belongs to.  It is reduced by SPLITTING it into epoch pairs, each an ordinary
version 1 survey (metadata dict + :class:`profileshift.input.tables.RawTable`
objects; :mod:`profileshift.input.epoch_survey` splits it) that goes through
:func:`profileshift.input.survey.build_survey` and :func:`.dispatch.reduce_survey`
unchanged:

* the reference epoch against every later epoch i (*direct* pairs: the
  cumulative shifts), and
* the previous epoch against epoch i (*previous* pairs: the increments), where
  the stereocomparator record holds pointings of that pair of plates (rows whose
  ``reference_epoch`` is the previous epoch), and always for a geodetic-only
  survey (the increments are then differences of the geodetic shifts).

Where no direct pair exists for an epoch but a previous pair does, the
cumulative shift is chained: cumulative(i-1) + increment(i-1 -> i).

Per benchmark and component, :func:`trend` fits the cumulative series on time
(decimal years) by generalised least squares: velocity (straight line) and
acceleration (parabola, 3+ epochs) with standard errors, the a-posteriori
variance factor and a Student t test of the velocity.  docs/epochs.md states the
format and the statistics.

Outputs are column arrays: :attr:`EpochResults.series` (one row per benchmark
and epoch, with its ISO ``date``, for temporal layers) and
:attr:`EpochResults.velocities` (one row per benchmark).
"""

import csv
import io
import math

import numpy as np

from .dispatch import reduce_survey
from ..input.epoch_survey import decimal_year, label_pair_error
from ..input.errors import SurveyError

__all__ = ["EpochResults", "reduce_epochs", "trend", "SERIES_COMPONENTS",
           "VELOCITY_COMPONENTS"]

VAR_FLOOR_MM2 = 1e-8          # (0.1 micrometre)^2: a zero standard error still gets a finite weight

# component name -> (results column of the value, how its standard error is found)
SERIES_COMPONENTS = {
    "dE": ("dE_mm", "cov_EE"), "dN": ("dN_mm", "cov_NN"), "dH": ("dH_mm", "m_dH_mm"),
    "dX": ("dX_mm", "mp_dX_mm"), "d_along": ("d_along_mm", "m_along_mm"),
    "dZ": ("dZ_mm", "mp_dZ_mm"),
    "d_across_common": ("d_across_common_mm", "common_across"),
    "d_along_common": ("d_along_common_mm", "common_along"),
}
VELOCITY_COMPONENTS = ("dE", "dN", "dH", "d_across_common", "d_along_common")
_VNAME = {"dE": "E", "dN": "N", "dH": "H", "d_across_common": "across_common",
          "d_along_common": "along_common", "dX": "X", "d_along": "along", "dZ": "Z"}



# ---------------------------------------------------------------------------
# statistics

def trend(t, y, s, s_ref=None, t_ref=None, min_dof_scale=3, alpha=0.05):
    """Velocity and acceleration of cumulative shifts, vectorised over rows.

    Parameters
    ----------
    t : (T,) array
        Epoch times in decimal years, the reference epoch excluded.
    y : (B, T) array
        Cumulative shifts (current minus reference), mm; NaN where missing.
    s : (B, T) array
        Their standard errors, mm.
    s_ref : (B,) array, optional
        Standard error of the reference epoch itself, the part common to all
        cumulative shifts of a row.  Default (NaN): half the smallest variance
        of the row (epochs of equal precision).  0: shifts independent.
    t_ref : float
        Time of the reference epoch (decimal years).

    The model is that of independent epoch positions p_j = c + v tau_j
    (+ a tau_j^2 / 2), tau = t - t_ref; eliminating c leaves the cumulative
    shifts y_i = v tau_i (+ a tau_i^2 / 2) with covariance
    diag(s_i^2 - s_ref^2) + s_ref^2 (generalised least squares, inverted in
    closed form).

    Returns
    -------
    dict of arrays (B,)
        ``v`` mm/yr, ``m_v`` (scaled by ``sigma0`` when ``dof_v >=
        min_dof_scale``, else formal), ``m_v_formal``, ``sigma0_v``, ``dof_v``,
        ``scaled_v``, ``t_v``, ``p_v`` (two-sided; Student t with ``dof_v``
        when scaled, normal otherwise), ``significant_v`` (p < alpha);
        likewise ``a`` (mm/yr^2), ``m_a``, ``m_a_formal``, ``sigma0_a``,
        ``dof_a``, ``scaled_a``, ``v0`` (velocity at the reference epoch from
        the parabola); ``n`` epochs used (the reference included).
    """
    t = np.asarray(t, dtype=float)
    y = np.atleast_2d(np.asarray(y, dtype=float))
    s = np.atleast_2d(np.asarray(s, dtype=float))
    B, T = y.shape
    t_ref = 0.0 if t_ref is None else float(t_ref)
    tau = t - t_ref
    ok = np.isfinite(y) & np.isfinite(s)
    var = np.where(ok, np.maximum(s, 0.0) ** 2, np.nan)
    vr = _reference_variance(ok, var, s_ref, B, T)
    w = np.where(ok, 1.0 / np.maximum(np.where(ok, var, 1.0) - vr[:, None], VAR_FLOOR_MM2),
                 0.0)
    y0 = np.where(ok, y, 0.0)
    n = ok.sum(axis=1)
    out = {"n": n + 1}
    line = _gls_fit(tau[:, None], w, vr, y0, ok, n, min_dof_scale)
    out.update(_fit_columns("v", line))
    out.update(_velocity_test(out["v"], out["m_v"], line, alpha))
    parabola = _gls_fit(np.stack([tau, 0.5 * tau ** 2], axis=1), w, vr, y0, ok, n,
                        min_dof_scale)
    out.update(_fit_columns("a", parabola))
    out["v0"] = np.where(parabola["usable"], parabola["x"][:, 0], np.nan)
    return out


def _reference_variance(ok, var, s_ref, B, T):
    """Variance (mm^2, ``(B,)``) of the reference epoch common to a row's shifts:
    ``s_ref^2``, by default half the row's smallest variance; kept below that
    smallest variance by :data:`VAR_FLOOR_MM2` and not negative."""
    if s_ref is None:
        s_ref = np.full(B, np.nan)
    vr = np.asarray(s_ref, dtype=float) ** 2
    with np.errstate(invalid="ignore"):
        half_min = 0.5 * np.nanmin(np.where(ok, var, np.inf), axis=1)
    vr = np.where(np.isnan(vr), np.where(np.isfinite(half_min), half_min, 0.0), vr)
    vr = np.minimum(vr, np.nanmin(np.where(ok, var, np.inf), axis=1) - VAR_FLOOR_MM2
                    if T else vr)
    return np.maximum(vr, 0.0)


def _gls_fit(A, w, vr, y0, ok, n, min_dof_scale):
    """GLS fit of the rows ``y0`` on the columns of ``A`` ``(T, p)``, covariance
    diag(1/w) + vr 11^T (Sherman-Morrison).

    Returns a dict: parameters ``x`` ``(B, p)``, ``usable`` (n >= p), ``dof``,
    ``s0`` (sigma0 hat), ``scaled`` (dof >= min_dof_scale), the formal and the
    reported standard error ``m_formal``, ``m`` of the last parameter.
    """
    p = A.shape[1]
    # normal equations of GLS with C = D + vr 11^T (Sherman-Morrison)
    gam = vr / (1.0 + vr * w.sum(axis=1))                               # (B,)
    Aw1 = w @ A                                                           # (B, p)
    N = np.einsum("bt,tp,tq->bpq", w, A, A) - gam[:, None, None] * \
        Aw1[:, :, None] * Aw1[:, None, :]
    wy = (w * y0).sum(axis=1)
    rhs = np.einsum("bt,tp->bp", w * y0, A) - gam[:, None] * Aw1 * wy[:, None]
    usable = n >= p
    Nn = np.where(usable[:, None, None], N, np.eye(p))
    try:
        Q = np.linalg.inv(Nn)
    except np.linalg.LinAlgError:
        Q = np.linalg.pinv(Nn)
    x = np.einsum("bpq,bq->bp", Q, rhs)
    r = np.where(ok, y0 - x @ A.T, 0.0)
    wr = (w * r).sum(axis=1)
    vpv = (w * r * r).sum(axis=1) - gam * wr * wr
    dof = n - p
    with np.errstate(invalid="ignore", divide="ignore"):
        s0 = np.where(dof > 0, np.sqrt(np.maximum(vpv, 0.0) / np.maximum(dof, 1)), np.nan)
    scaled = dof >= min_dof_scale
    k = p - 1
    m_formal = np.sqrt(np.maximum(Q[:, k, k], 0.0))
    m = np.where(scaled, m_formal * np.nan_to_num(s0), m_formal)
    return dict(x=x, usable=usable, dof=dof, s0=s0, scaled=scaled, m_formal=m_formal, m=m)


def _fit_columns(name, fit):
    """The columns ``name``, ``m_name``, ... of :func:`trend` of one fit (its last
    parameter), NaN where the row has too few epochs."""
    usable = fit["usable"]
    return {name: np.where(usable, fit["x"][:, -1], np.nan),
            f"m_{name}": np.where(usable, fit["m"], np.nan),
            f"m_{name}_formal": np.where(usable, fit["m_formal"], np.nan),
            f"sigma0_{name}": np.where(usable, fit["s0"], np.nan),
            f"dof_{name}": np.maximum(fit["dof"], 0),
            f"scaled_{name}": fit["scaled"] & usable}


def _velocity_test(est, m, line, alpha):
    """Two-sided t test of the velocity ``est`` (standard error ``m``) of the fit
    ``line``: ``t_v``, ``p_v`` (Student t on the degrees of freedom when scaled,
    else normal), ``significant_v``."""
    from ..statistics.distributions import t_sf
    with np.errstate(invalid="ignore", divide="ignore"):
        tv = est / m
    df = np.where(line["scaled"], np.maximum(line["dof"], 1), np.inf).astype(float)
    pv = 2.0 * t_sf(np.abs(np.nan_to_num(tv)), df)
    pv = np.where(np.isfinite(tv), pv, np.nan)
    return {"t_v": tv, "p_v": pv, "significant_v": np.isfinite(pv) & (pv < alpha)}


# ---------------------------------------------------------------------------
# reduction of all pairs

class EpochResults:
    """Cumulative series and velocities of every benchmark.

    Attributes
    ----------
    series : dict of str -> ndarray
        One row per benchmark and epoch (the reference epoch included, with
        zero shifts): ``id, profile, alignment, role, E_m, N_m, H_m,
        chainage_m, epoch, date, decimal_year, source`` (``reference``,
        ``direct``, ``chained`` or ``missing``), per component C of
        :data:`SERIES_COMPONENTS` ``C_mm`` and ``se_C_mm``, and the increment
        against the previous epoch ``inc_C_mm``, ``se_inc_C_mm`` with
        ``previous_epoch``.
    velocities : dict of str -> ndarray
        One row per benchmark; see :func:`trend` and docs/epochs.md.
    pairs : list of (Pair, Results)
    meta : dict
    """

    def __init__(self, series, velocities, pairs, meta):
        self.series = series
        self.velocities = velocities
        self.pairs = pairs
        self.meta = meta

    def pairs_csv_text(self, decimals=4):
        """Every pair's full results (the FORMAT.md columns), one block per pair.

        Columns ``reference_epoch, current_epoch, kind`` then the results
        columns of :class:`.results.Results`, rows of all pairs stacked.
        """
        out, header = [], None
        for pair, res in self.pairs:
            lines = res.to_csv_text(decimals).splitlines()
            if header is None:
                header = lines[0]
                out.append("reference_epoch,current_epoch,kind," + header)
            elif lines[0] != header:     # same survey, same columns; align by name if not
                names = lines[0].split(",")
                want = header.split(",")
                rows = [dict(zip(names, r.split(","))) for r in lines[1:]]
                lines = [lines[0]] + [",".join(r.get(n, "") for n in want) for r in rows]
            prefix = f"{pair.reference},{pair.current},{pair.kind},"
            out.extend(prefix + r for r in lines[1:])
        return "\n".join(out) + "\n"

    def series_csv_text(self, decimals=3):
        return _csv_text(self.series, decimals)

    def velocities_csv_text(self, decimals=3):
        return _csv_text(self.velocities, decimals)


def _csv_text(cols, decimals):
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    names = list(cols)
    w.writerow(names)
    fm = []
    for nme in names:
        c = cols[nme]
        if c.dtype.kind == "f":
            d = 6 if nme in ("decimal_year", "p_v") or nme.endswith("_m") else decimals
            if nme.startswith("p_v"):
                fm.append(lambda v: "" if not math.isfinite(v) else f"{v:.3g}")
            else:
                fm.append(lambda v, d=d: "" if not math.isfinite(v) else f"{v:.{d}f}")
        elif c.dtype.kind == "b":
            fm.append(lambda v: "true" if v else "false")
        elif c.dtype.kind in "iu":
            fm.append(lambda v: str(int(v)))
        else:
            fm.append(str)
    n = len(cols[names[0]]) if names else 0
    for i in range(n):
        w.writerow([f(cols[nme][i]) for f, nme in zip(fm, names)])
    return buf.getvalue()


def _components(res):
    """Values and standard errors per component of one pair's Results, (nb,) each."""
    c = res.columns
    az = {p["id"]: p["azimuth_deg"] for p in res.meta["profiles"]}
    a = np.radians(np.array([az.get(p, np.nan) for p in c["profile"]], dtype=float))
    rE, rN = np.cos(a), -np.sin(a)        # across the common line (right)
    aE, aN = np.sin(a), np.cos(a)         # along it
    cEE, cEN, cNN = c["cov_EE_mm2"], c["cov_EN_mm2"], c["cov_NN_mm2"]
    # the common-line components are ground: grid covariances / k^2 (k of the profile)
    kp = {p["id"]: p["grid_length_m"] / p["length_m"] for p in res.meta["profiles"]}
    k = np.array([kp.get(p, 1.0) for p in c["profile"]], dtype=float)
    sig = {
        "cov_EE": np.sqrt(cEE), "cov_NN": np.sqrt(cNN),
        "common_across": np.sqrt(np.maximum(rE * rE * cEE + 2 * rE * rN * cEN + rN * rN * cNN,
                                            0)) / k,
        "common_along": np.sqrt(np.maximum(aE * aE * cEE + 2 * aE * aN * cEN + aN * aN * cNN,
                                           0)) / k,
    }
    out = {}
    for comp, (col, how) in SERIES_COMPONENTS.items():
        v = np.asarray(c[col], dtype=float)
        m = sig[how] if how in sig else np.asarray(c[how], dtype=float)
        out[comp] = (v, np.where(np.isfinite(v), m, np.nan))
    return out


def _moved(survey, dE, dN, dH):
    """``survey`` with benchmark coordinates moved by known cumulative shifts (mm)."""
    import dataclasses
    bm = survey.benchmarks
    nb = dataclasses.replace(bm, E=bm.E + np.nan_to_num(dE) / 1000.0,
                             N=bm.N + np.nan_to_num(dN) / 1000.0,
                             H=bm.H + np.nan_to_num(dH) / 1000.0)
    return dataclasses.replace(survey, benchmarks=nb)


ROLE_RANK = {"benchmark": 4, "control": 3, "station": 2, "target": 2, "geodetic": 1, "": 0}


def reduce_epochs(es, method=None, grid_scale=1.0, progress=None, min_dof_scale=3,
                  alpha=0.05):
    """Reduce every pair of an :class:`EpochSurvey` and fit the time series.

    Parameters
    ----------
    es : EpochSurvey
    method : str, optional
        Passed to :func:`.dispatch.reduce_survey`.
    grid_scale : float, array or callable
        Grid factor(s); a callable gets each pair's Survey and returns them
        (the CLI passes :func:`profileshift.input.crs.survey_grid_scale`).
    min_dof_scale : int
        Degrees of freedom from which the standard errors of the fit are
        scaled by the a-posteriori sigma0.
    alpha : float
        Level of the velocity test.
    """
    tick = progress or (lambda fr: None)
    ep_ids = [e for e, _ in es.epochs]
    dates = [d for _, d in es.epochs]
    runner = _PairRunner(es, method, grid_scale, tick)
    cum = _Cumulative(len(es.benchmarks), len(ep_ids))
    for j in range(1, len(ep_ids)):
        _add_epoch(es, runner, cum, j, ep_ids[j], ep_ids[j - 1])
    ty = decimal_year(dates)
    vel = _velocities(es, runner, cum, dates, ty, min_dof_scale, alpha)
    ser = _series(es.benchmarks, runner, cum, ep_ids, dates, ty)
    first = runner.reduced[0][1] if runner.reduced else None
    meta = dict(survey=es.name, source=es.source, crs=es.crs, reference=es.reference,
                epochs=[dict(id=e, date=d, decimal_year=float(y)) for (e, d), y in
                        zip(es.epochs, ty)],
                pairs=[dict(reference=p.reference, current=p.current, kind=p.kind,
                            method=r.meta["method"]) for p, r in runner.reduced],
                profiles=first.meta["profiles"] if first else [],
                min_dof_scale=min_dof_scale, alpha=alpha, warnings=runner.warnings,
                dropped_epochs=es.options.get("dropped_epochs", []))
    tick(1.0)
    return EpochResults(ser, vel, runner.reduced, meta)


class _PairRunner:
    """Reduces the epoch pairs one by one and gathers what the pairs say of each
    benchmark: its highest ``role`` and its ``alignment`` (``(nb,)``), its
    ``chainage`` (from the first direct pair that gives it), the warnings
    (prefixed with the pair) and the ``reduced`` (Pair, Results)."""

    def __init__(self, es, method, grid_scale, tick):
        nb = len(es.benchmarks)
        self.n_pairs = len(es.pairs)
        self.method, self.grid_scale, self.tick = method, grid_scale, tick
        self.role = np.array([""] * nb, dtype=object)
        self.align = np.array([""] * nb, dtype=object)
        self.chain = np.full(nb, np.nan)
        self.warnings = []
        self.reduced = []

    def run(self, p, moved=None):
        """Reduce pair ``p`` (its reference coordinates ``moved`` by the known
        cumulative shifts dE, dN, dH when given); its :func:`_components`."""
        s = p.survey if moved is None else _moved(p.survey, *moved)
        k = self.grid_scale(s) if callable(self.grid_scale) else self.grid_scale
        try:
            res = reduce_survey(s, method=self.method, grid_scale=k)
        except SurveyError as e:
            raise label_pair_error(e, f"epoch {p.current} against {p.reference}") from None
        self.reduced.append((p, res))
        rr = res.columns["role"]
        better = (np.array([ROLE_RANK.get(x, 0) for x in rr]) >
                  np.array([ROLE_RANK.get(x, 0) for x in self.role])) & \
            np.isfinite(res.columns["dE_mm"])
        self.role[better] = rr[better]
        self.align[better] = res.columns["alignment"][better]
        if moved is None:
            self.chain = np.where(np.isnan(self.chain), res.columns["chainage_m"], self.chain)
        self.warnings.extend(f"epoch {p.current} against {p.reference}: {w}"
                             for w in res.meta["warnings"])
        self.tick(0.9 * len(self.reduced) / self.n_pairs)
        return _components(res)


class _Cumulative:
    """Per component of :data:`SERIES_COMPONENTS` ``(nb, T)`` arrays: the
    cumulative shift ``cum`` and its standard error ``cum_m`` (zero at the
    reference epoch), the increment ``inc``, ``inc_m`` against the previous
    epoch; ``source`` of each cumulative shift."""

    def __init__(self, nb, T):
        comps = list(SERIES_COMPONENTS)
        self.cum = {c: np.full((nb, T), np.nan) for c in comps}
        self.cum_m = {c: np.full((nb, T), np.nan) for c in comps}
        self.inc = {c: np.full((nb, T), np.nan) for c in comps}
        self.inc_m = {c: np.full((nb, T), np.nan) for c in comps}
        self.source = np.full((nb, T), "missing", dtype=object)
        self.source[:, 0] = "reference"
        for c in comps:
            self.cum[c][:, 0] = 0.0
            self.cum_m[c][:, 0] = 0.0


def _add_epoch(es, runner, cum, j, cur, prev):
    """Epoch ``j``: the direct pair (reference -> ``cur``) gives the cumulative
    shifts, the previous pair (``prev`` -> ``cur``) the increments, which
    chain the cumulative shifts where no direct pair gives them."""
    d = es.pair(es.reference, cur)
    dc = runner.run(d) if d is not None else None
    if prev == es.reference:
        qc = dc
    else:
        q = es.pair(prev, cur)
        # the previous pair's reference coordinates: the positions at the previous epoch
        qc = runner.run(q, (cum.cum["dE"][:, j - 1], cum.cum["dN"][:, j - 1],
                            cum.cum["dH"][:, j - 1])) if q is not None else None
    for c in SERIES_COMPONENTS:
        if qc is not None:
            cum.inc[c][:, j], cum.inc_m[c][:, j] = qc[c]
        if dc is not None:
            cum.cum[c][:, j], cum.cum_m[c][:, j] = dc[c]
    if dc is not None:
        cum.source[np.isfinite(cum.cum["dE"][:, j]), j] = "direct"
    if qc is not None:
        need = ~np.isfinite(cum.cum["dE"][:, j]) & np.isfinite(cum.cum["dE"][:, j - 1]) & \
            np.isfinite(cum.inc["dE"][:, j])
        for c in SERIES_COMPONENTS:
            cum.cum[c][need, j] = cum.cum[c][need, j - 1] + cum.inc[c][need, j]
            cum.cum_m[c][need, j] = np.hypot(cum.cum_m[c][need, j - 1], cum.inc_m[c][need, j])
        cum.source[need, j] = "chained"


def _reference_sigmas(es):
    """Standard errors (mm, ``(nb,)``) of the reference epoch's positions, plan and
    height, where the survey gives them (NaN elsewhere)."""
    nb = len(es.benchmarks)
    sref = np.full(nb, np.nan)
    sref_h = np.full(nb, np.nan)
    bi = {b: i for i, b in enumerate(es.benchmarks.id)}
    for bid, (mp, mh) in es.ref_sigma.items():
        if bid in bi:
            sref[bi[bid]], sref_h[bi[bid]] = mp, mh
    return sref, sref_h


def _velocities(es, runner, cum, dates, ty, min_dof_scale, alpha):
    """:attr:`EpochResults.velocities`: the :func:`trend` of every component, the
    epochs used, the horizontal velocity and its azimuth, the verdict."""
    bm = es.benchmarks
    nb = len(bm)
    sref, sref_h = _reference_sigmas(es)
    vel = {"id": bm.id.copy(), "profile": bm.profile.copy(), "alignment": runner.align,
           "role": runner.role, "E_m": bm.E.copy(), "N_m": bm.N.copy(), "H_m": bm.H.copy(),
           "chainage_m": runner.chain}
    fits = {}
    for c in SERIES_COMPONENTS:
        sr = sref_h if c in ("dH", "dZ") else sref
        fits[c] = trend(ty[1:], cum.cum[c][:, 1:], cum.cum_m[c][:, 1:], s_ref=sr,
                        t_ref=ty[0], min_dof_scale=min_dof_scale, alpha=alpha)
    fE = fits["dE"]
    vel["n_epochs"] = fE["n"].astype(np.int64)
    vel["first_date"] = np.array([dates[0]] * nb, dtype=object)
    # the last epoch with a shift (the reference epoch's zero at the least)
    known = np.isfinite(cum.cum["dE"])
    last = np.array(dates, dtype=object)[known.shape[1] - 1 - np.argmax(known[:, ::-1], axis=1)]
    vel["last_date"] = last
    vel["span_yr"] = decimal_year(list(last)) - ty[0]
    vel["dof_v"] = fE["dof_v"].astype(np.int64)
    vel["scaled_v"] = fE["scaled_v"]
    for c in VELOCITY_COMPONENTS:
        f, nme = fits[c], _VNAME[c]
        vel[f"v_{nme}_mm_yr"] = f["v"]
        vel[f"m_v_{nme}_mm_yr"] = f["m_v"]
        vel[f"sigma0_v_{nme}"] = f["sigma0_v"]
        vel[f"t_v_{nme}"] = f["t_v"]
        vel[f"p_v_{nme}"] = f["p_v"]
    vel.update(_horizontal_velocity(fE, fits["dN"]))
    # significance of the velocity: horizontal (either plan axis) or vertical, at alpha
    sig = np.zeros(nb, dtype=bool)
    for c in ("dE", "dN", "dH"):
        sig |= fits[c]["significant_v"]
    vel["significant_v"] = sig
    vel["dof_a"] = fE["dof_a"].astype(np.int64)
    vel["scaled_a"] = fE["scaled_a"]
    for c in VELOCITY_COMPONENTS:
        f, nme = fits[c], _VNAME[c]
        vel[f"a_{nme}_mm_yr2"] = f["a"]
        vel[f"m_a_{nme}_mm_yr2"] = f["m_a"]
    return vel


def _horizontal_velocity(fE, fN):
    """Horizontal velocity (mm/yr), its standard error and azimuth (deg) from the
    fits of dE and dN."""
    vE, vN = fE["v"], fN["v"]
    vh = np.hypot(vE, vN)
    with np.errstate(invalid="ignore", divide="ignore"):
        mvh = np.sqrt((vE * fE["m_v"]) ** 2 + (vN * fN["m_v"]) ** 2) / vh
    return {"v_horizontal_mm_yr": vh, "m_v_horizontal_mm_yr": mvh,
            "azimuth_v_deg": np.where(np.isfinite(vh),
                                      np.degrees(np.arctan2(vE, vN)) % 360.0, np.nan)}


def _series(bm, runner, cum, ep_ids, dates, ty):
    """:attr:`EpochResults.series`: one row per benchmark and epoch (long format)."""
    nb, T = len(bm), len(ep_ids)
    rep = lambda a: np.repeat(np.asarray(a), T)  # noqa: E731
    tile = lambda a: np.tile(np.asarray(a, dtype=object), nb)  # noqa: E731
    ser = {"id": rep(bm.id).astype(object), "profile": rep(bm.profile).astype(object),
           "alignment": rep(runner.align).astype(object),
           "role": rep(runner.role).astype(object),
           "E_m": rep(bm.E), "N_m": rep(bm.N), "H_m": rep(bm.H),
           "chainage_m": rep(runner.chain), "epoch": tile(ep_ids), "date": tile(dates),
           "decimal_year": np.tile(ty, nb), "source": cum.source.reshape(-1)}
    for c in SERIES_COMPONENTS:
        ser[f"{c}_mm"] = cum.cum[c].reshape(-1)
        ser[f"se_{c}_mm"] = cum.cum_m[c].reshape(-1)
    ser["previous_epoch"] = tile([""] + ep_ids[:-1])
    for c in SERIES_COMPONENTS:
        ser[f"inc_{c}_mm"] = cum.inc[c].reshape(-1)
        ser[f"se_inc_{c}_mm"] = cum.inc_m[c].reshape(-1)
    return ser
