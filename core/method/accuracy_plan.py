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

__all__ = ["plan", "plan_controls", "points_along"]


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
    n = len(E)
    ids = [f"B{i + 1}" for i in range(n)]
    mc = m_plan_mm if m_control_mm is None else m_control_mm
    rows = [["S", "P", "", station[0], station[1], station[2]],
            ["O", "P", "", target[0], target[1], target[2]]]
    rows += [[ids[i], "P", "A", E[i], N[i], H[i]] for i in range(n)]
    bench = RawTable.from_rows("planned benchmarks", ["id", "profile", "alignment", "E_m",
                                                      "N_m", "H_m"], rows)
    geo_rows = [["S", 0.0, 0.0, 0.0, m_plan_mm, m_H_mm], ["O", 0.0, 0.0, 0.0, m_plan_mm, m_H_mm]]
    controls = []
    if control is not None:
        controls = [ids[int(control)]]
        geo_rows.append([controls[0], 0.0, 0.0, 0.0, mc, mc])
    geod = RawTable.from_rows("planned geodetic", ["id", "dE_mm", "dN_mm", "dH_mm",
                                                   "m_plan_mm", "m_H_mm"], geo_rows)
    # along-line distance from S (ground) for the taping error
    az = np.arctan2(target[0] - station[0], target[1] - station[1])
    k = float(np.atleast_1d(grid_scale)[0])
    along = ((E - station[0]) * np.sin(az) + (N - station[1]) * np.cos(az)) / k
    offset = ((E - station[0]) * np.cos(az) - (N - station[1]) * np.sin(az)) / k
    m_along = np.abs(along) * 1000.0 / float(taping_ratio)
    tap = RawTable.from_rows("planned taping", ["id", "d_along_mm", "m_along_mm"],
                             [[ids[i], 0.0, m_along[i]] for i in range(n)])
    points = ["O"] + ids
    par = [["A", p, pid, ps, None, None, 0.0, 0.0]
           for p in range(1, int(n_plates) + 1) for pid in points for ps in ("F", "B")]
    parallaxes = RawTable.from_rows("planned pointings", ["alignment", "plate", "id", "pass",
                                                          "x_mm", "z_mm", "px_mm", "pz_mm"], par)
    meta = {"format": "profileshift/1", "name": "accuracy plan", "crs": "planned",
            "epochs": {"reference": "2000-01-01", "current": "2000-01-02"},
            "camera": {"focal_length_mm": float(focal_length_mm)},
            "profile": [{"id": "P", "common_line": ["S", "O"]}],
            "alignment": [{"id": "A", "profile": "P", "station": "S", "target": "O",
                           "controls": controls,
                           "instrument_height_m": float(instrument_height_m),
                           "instrument_height_change_mm": 0.0}],
            "options": {"pass_tolerance_mm": 1.0, "method": method,
                        "parallax_sigma_mm": float(sigma_parallax_mm)}}
    survey = build_survey(meta, {"benchmarks": bench, "geodetic": geod, "taping": tap,
                                 "parallaxes": parallaxes}, source="accuracy plan",
                          exact=True)   # a plan may assume exact geodesy
    res = reduce_survey(survey, grid_scale=grid_scale)
    mp_dX = np.array(res.columns["mp_dX_mm"][2:], dtype=float)
    mp_dZ = np.array(res.columns["mp_dZ_mm"][2:], dtype=float)
    if control is not None:
        mp_dX[int(control)] = mp_dZ[int(control)] = np.nan
    return dict(mp_dX_mm=mp_dX, mp_dZ_mm=mp_dZ, m_along_mm=m_along, distance_m=along,
                offset_m=offset)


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
