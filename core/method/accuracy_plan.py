"""Accuracy planning: a-priori errors of a planned alignment (numpy only).

Before a survey the analyst knows the geometry (station S, target O, the
benchmarks to photograph), the camera (f, plates per series), the expected
pointing precision of the stereocomparator and the precision of the geodetic
and taped measurements.  :func:`plan` answers "what m_dX, m_dZ will each
benchmark get" by building the survey that geometry describes (zero shifts,
forward and backward pointings with no pass difference, the pointing
precision given as ``options.parallax_sigma_mm``) and reducing it with
:func:`.dispatch.reduce_survey`: the a-priori errors are exactly the
``mp_dX_mm``/``mp_dZ_mm`` the reduction reports for a real survey of that
geometry -- one formula, in :mod:`.accuracy`.

:func:`plan_controls` repeats it with each candidate benchmark taken as the
control point, to pick the control (the seeds: the benchmark nearest to S).
Units: metres for positions, millimetres for errors; grid positions in the
survey's projected CRS, ``grid_scale`` as in ``reduce_survey``.
"""

import numpy as np

from .dispatch import reduce_survey
from ..input.survey import build_survey
from ..input.tables import RawTable

__all__ = ["plan", "plan_controls", "points_along", "plan_alignments", "PLAN_POINT_COLUMNS",
           "PLAN_CONTROL_COLUMNS"]


def points_along(station, target, step_m, start_m=None, end_m=None):
    """Candidate benchmark positions every ``step_m`` (grid) from S toward O.

    ``station``, ``target``: (E, N, H).  Heights are interpolated linearly.
    The first point is at ``start_m`` (default: one step), the last before
    ``end_m`` (default: the target, excluded).  Returns (E, N, H, distance_m).
    """
    S, O = np.asarray(station, float), np.asarray(target, float)
    length = float(np.hypot(*(O[:2] - S[:2])))
    if not step_m > 0:
        raise ValueError(f"the step must be positive, got {step_m!r}")
    start = step_m if start_m is None else float(start_m)
    end = length if end_m is None else min(float(end_m), length)
    d = np.arange(start, end - 1e-9, step_m)
    t = d / length
    return (S[0] + t * (O[0] - S[0]), S[1] + t * (O[1] - S[1]), S[2] + t * (O[2] - S[2]), d)


def plan(focal_length_mm, station, target, E, N, H, *, instrument_height_m=1.5,
         sigma_parallax_mm=0.005, n_plates=8, m_plan_mm=0.5, m_H_mm=0.5, m_control_mm=None,
         taping_ratio=10000.0, control=None, grid_scale=1.0, method="rigorous"):
    """A-priori standard errors of planned benchmarks.

    Parameters
    ----------
    focal_length_mm : float
    station, target : (E, N, H)
        S and O, metres (grid E, N of the survey CRS).
    E, N, H : array_like
        Planned benchmarks, metres.
    instrument_height_m : float
        Projection centre above S.
    sigma_parallax_mm : float
        Precision of a pointing (pass mean) in px and pz, mm.
    n_plates : int
        Plate pairs measured (>= 2).
    m_plan_mm, m_H_mm : float
        Geodetic standard errors of the shifts of S and O (plan per axis,
        height); they include the centring of the instrument over S.
    m_control_mm : float, optional
        The same for the control point (default ``m_plan_mm``).
    taping_ratio : float
        Taped along-line shifts to 1 : ``taping_ratio`` of the distance from S.
    control : int, optional
        Index (into E, N, H) of the benchmark taken as control point.

    Returns
    -------
    dict of ndarray
        ``mp_dX_mm``, ``mp_dZ_mm`` (NaN for the control itself), ``m_along_mm``
        (the taping error used), ``distance_m`` (ground, from S),
        ``offset_m`` (ground, right of S->O positive).
    """
    E, N, H = (np.atleast_1d(np.asarray(v, float)) for v in (E, N, H))
    ids = [f"B{i + 1}" for i in range(len(E))]
    controls = [] if control is None else [ids[int(control)]]
    mc = m_plan_mm if m_control_mm is None else m_control_mm
    along, offset = _along_and_offset(station, target, E, N, grid_scale)
    m_along = np.abs(along) * 1000.0 / float(taping_ratio)
    tables = _planned_tables(station, target, E, N, H, ids, controls,
                             (m_plan_mm, m_H_mm, mc), m_along, n_plates)
    meta = _planned_metadata(focal_length_mm, controls, instrument_height_m, method,
                             sigma_parallax_mm)
    survey = build_survey(meta, tables, source="accuracy plan",
                          exact=True)   # a plan may assume exact geodesy
    res = reduce_survey(survey, grid_scale=grid_scale)
    mp_dX = np.array(res.columns["mp_dX_mm"][2:], dtype=float)
    mp_dZ = np.array(res.columns["mp_dZ_mm"][2:], dtype=float)
    if control is not None:
        mp_dX[int(control)] = mp_dZ[int(control)] = np.nan
    return dict(mp_dX_mm=mp_dX, mp_dZ_mm=mp_dZ, m_along_mm=m_along, distance_m=along,
                offset_m=offset)


def _along_and_offset(station, target, E, N, grid_scale):
    """Ground distances (m) of the planned benchmarks along S -> O from S and
    across it (right positive)."""
    az = np.arctan2(target[0] - station[0], target[1] - station[1])
    k = float(np.atleast_1d(grid_scale)[0])
    along = ((E - station[0]) * np.sin(az) + (N - station[1]) * np.cos(az)) / k
    offset = ((E - station[0]) * np.cos(az) - (N - station[1]) * np.sin(az)) / k
    return along, offset


def _planned_tables(station, target, E, N, H, ids, controls, m_geodetic, m_along, n_plates):
    """The four tables of the planned survey: benchmarks (S, O, ``ids``), zero
    geodetic shifts of S, O and the control with their standard errors
    ``m_geodetic`` (plan, height, control; mm), zero taped shifts (``m_along``,
    mm), zero pointings of O and the benchmarks in both passes on every plate."""
    n = len(ids)
    m_plan_mm, m_H_mm, mc = m_geodetic
    rows = [["S", "P", "", station[0], station[1], station[2]],
            ["O", "P", "", target[0], target[1], target[2]]]
    rows += [[ids[i], "P", "A", E[i], N[i], H[i]] for i in range(n)]
    bench = RawTable.from_rows("planned benchmarks", ["id", "profile", "alignment", "E_m",
                                                      "N_m", "H_m"], rows)
    geo_rows = [["S", 0.0, 0.0, 0.0, m_plan_mm, m_H_mm], ["O", 0.0, 0.0, 0.0, m_plan_mm, m_H_mm]]
    geo_rows += [[c, 0.0, 0.0, 0.0, mc, mc] for c in controls]
    geod = RawTable.from_rows("planned geodetic", ["id", "dE_mm", "dN_mm", "dH_mm",
                                                   "m_plan_mm", "m_H_mm"], geo_rows)
    tap = RawTable.from_rows("planned taping", ["id", "d_along_mm", "m_along_mm"],
                             [[ids[i], 0.0, m_along[i]] for i in range(n)])
    points = ["O"] + ids
    par = [["A", p, pid, ps, None, None, 0.0, 0.0]
           for p in range(1, int(n_plates) + 1) for pid in points for ps in ("F", "B")]
    parallaxes = RawTable.from_rows("planned pointings", ["alignment", "plate", "id", "pass",
                                                          "x_mm", "z_mm", "px_mm", "pz_mm"], par)
    return {"benchmarks": bench, "geodetic": geod, "taping": tap, "parallaxes": parallaxes}


def _planned_metadata(focal_length_mm, controls, instrument_height_m, method,
                      sigma_parallax_mm):
    """The ``survey.toml`` metadata of the planned survey: one profile, one
    alignment S -> O, the pointing precision as ``options.parallax_sigma_mm``."""
    return {"format": "profileshift/1", "name": "accuracy plan", "crs": "planned",
            "epochs": {"reference": "2000-01-01", "current": "2000-01-02"},
            "camera": {"focal_length_mm": float(focal_length_mm)},
            "profile": [{"id": "P", "common_line": ["S", "O"]}],
            "alignment": [{"id": "A", "profile": "P", "station": "S", "target": "O",
                           "controls": controls,
                           "instrument_height_m": float(instrument_height_m),
                           "instrument_height_change_mm": 0.0}],
            "options": {"pass_tolerance_mm": 1.0, "method": method,
                        "parallax_sigma_mm": float(sigma_parallax_mm)}}


def plan_controls(focal_length_mm, station, target, E, N, H, progress=None, **kw):
    """:func:`plan` with each planned benchmark in turn as the control point.

    Returns a dict of arrays, one entry per candidate control: ``max_mp_dX_mm``,
    ``max_mp_dZ_mm``, ``rms_mp_dX_mm``, ``rms_mp_dZ_mm`` over the other benchmarks.
    ``progress(fraction)`` is called after each candidate; it may raise to stop.
    """
    n = len(np.atleast_1d(E))
    out = {k: np.full(n, np.nan) for k in ("max_mp_dX_mm", "max_mp_dZ_mm", "rms_mp_dX_mm",
                                           "rms_mp_dZ_mm")}
    for c in range(n):
        p = plan(focal_length_mm, station, target, E, N, H, control=c, **kw)
        for comp in ("dX", "dZ"):
            v = p[f"mp_{comp}_mm"]
            if np.isfinite(v).any():
                out[f"max_mp_{comp}_mm"][c] = np.nanmax(v)
                out[f"rms_mp_{comp}_mm"][c] = np.sqrt(np.nanmean(v ** 2))
        if progress is not None:
            progress((c + 1) / n)
    return out


#: columns of :func:`plan_alignments`' planned benchmarks and control choice
PLAN_POINT_COLUMNS = ("alignment", "distance_m", "offset_m", "mp_dX_mm", "mp_dZ_mm",
                      "m_along_mm", "mp_dX_control_mm", "mp_dZ_control_mm",
                      "control_distance_m", "relative_dX")
PLAN_CONTROL_COLUMNS = ("alignment", "control_distance_m", "max_mp_dX_mm", "max_mp_dZ_mm",
                        "rms_mp_dX_mm", "rms_mp_dZ_mm")


def _plan_one(aid, S, O, E, N, H, focal_length_mm, k, control_distance_m, kw):
    """The planned-benchmark columns of one alignment (lists)."""
    p = plan(focal_length_mm, S, O, E, N, H, grid_scale=k, **kw)
    n = len(E)
    if control_distance_m and control_distance_m > 0:
        c = int(np.argmin(np.abs(p["distance_m"] - control_distance_m)))
        pc = plan(focal_length_mm, S, O, E, N, H, grid_scale=k, control=c, **kw)
        cd = float(p["distance_m"][c])
    else:
        pc = {"mp_dX_mm": np.full(n, np.nan), "mp_dZ_mm": np.full(n, np.nan)}
        cd = np.nan
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = p["distance_m"] * 1000.0 / p["mp_dX_mm"]
    return dict(alignment=[aid] * n, distance_m=p["distance_m"], offset_m=p["offset_m"],
                mp_dX_mm=p["mp_dX_mm"], mp_dZ_mm=p["mp_dZ_mm"], m_along_mm=p["m_along_mm"],
                mp_dX_control_mm=pc["mp_dX_mm"], mp_dZ_control_mm=pc["mp_dZ_mm"],
                control_distance_m=[cd] * n, relative_dX=rel)


def plan_alignments(lines, step_m, focal_length_mm, grid_scales, *, start_m=None,
                    control_distance_m=0.0, evaluate_controls=False, progress=None, **kw):
    """:func:`plan` (and :func:`plan_controls`) over planned alignments.

    Parameters
    ----------
    lines : sequence of (id, station, target)
        Each alignment's id and its S and O as (E, N, H), metres.
    step_m, start_m : float
        Candidate benchmarks every ``step_m`` from S (:func:`points_along`).
    focal_length_mm : float
    grid_scales : sequence of float
        The combined grid factor of each alignment.
    control_distance_m : float
        The candidate nearest to this distance from S is the control of the
        ``mp_*_control_mm`` columns (0: none, NaN columns).
    evaluate_controls : bool
        Also return :func:`plan_controls` for every candidate.
    progress : callable(fraction), optional
    **kw
        Passed to :func:`plan` (instrument height, precisions, plates, taping).

    Returns
    -------
    points : dict
        :data:`PLAN_POINT_COLUMNS` and ``E_m``, ``N_m`` (arrays, one row per
        candidate benchmark of every alignment).
    controls : dict or None
        :data:`PLAN_CONTROL_COLUMNS` and ``E_m``, ``N_m``, with ``evaluate_controls``.
    empty : list of str
        Ids of the alignments without a candidate between S and O.
    """
    tick = progress or (lambda fr: None)
    pts = {c: [] for c in PLAN_POINT_COLUMNS + ("E_m", "N_m")}
    ctl = {c: [] for c in PLAN_CONTROL_COLUMNS + ("E_m", "N_m")}
    empty = []
    A = max(len(lines), 1)
    for j, ((aid, S, O), k) in enumerate(zip(lines, grid_scales)):
        E, N, H, _ = points_along(S, O, step_m, start_m)
        if not len(E):
            empty.append(aid)
            continue
        for c, v in _plan_one(aid, S, O, E, N, H, focal_length_mm, k, control_distance_m,
                              kw).items():
            pts[c].extend(v)
        pts["E_m"].extend(E)
        pts["N_m"].extend(N)
        tick((j + 0.2) / A)
        if evaluate_controls:
            cc = plan_controls(focal_length_mm, S, O, E, N, H, grid_scale=k,
                               progress=lambda f, j=j: tick((j + 0.2 + 0.8 * f) / A), **kw)
            ctl["alignment"].extend([aid] * len(E))
            ctl["control_distance_m"].extend(pts["distance_m"][-len(E):])
            for c in PLAN_CONTROL_COLUMNS[2:]:
                ctl[c].extend(cc[c])
            ctl["E_m"].extend(E)
            ctl["N_m"].extend(N)
        tick((j + 1) / A)
    as_arrays = (lambda d: {c: np.asarray(v, dtype=object if c == "alignment" else float)
                            for c, v in d.items()})
    return as_arrays(pts), (as_arrays(ctl) if evaluate_controls else None), empty
