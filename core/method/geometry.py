"""Reference geometry of the alignments and the known shifts of their points.

:func:`geometry` puts every alignment point into its alignment frame (origin
at the camera over S, across / along / up, mm) and gathers the shifts known
without photogrammetry: geodetic for S, O and the controls, taped along-line
for the benchmarks.
"""

import numpy as np

from . import frames
from ..input.errors import SurveyError
from ..input.model import ROLE_BENCHMARK, ROLE_TARGET

__all__ = ["Geometry", "geometry", "geodetic_in_frame", "target_points", "predicted_image",
           "reference_image", "current_camera"]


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


def geodetic_in_frame(survey, b, az, k):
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
    geo.S, geo.S_m = geodetic_in_frame(survey, st, geo.azimuth, k)
    geo.O, geo.O_m = geodetic_in_frame(survey, tg, geo.azimuth, k)
    ga, gb, role = survey.ap_alignment, survey.ap_benchmark, survey.ap_role
    X, Y, Z = frames.map2alignment(bm.E[gb], bm.N[gb], bm.H[gb], geo.E0[ga], geo.N0[ga],
                                   geo.H0[ga], geo.azimuth[ga], k[ga])
    geo.X, geo.Y, geo.Z = X * 1e3, Y * 1e3, Z * 1e3
    geo.O0 = np.stack([geo.X, geo.Y, geo.Z], -1)[role == ROLE_TARGET]
    shift, shift_m = geodetic_in_frame(survey, gb, geo.azimuth[ga], k[ga])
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


def target_points(survey):
    """Alignment-point index of each alignment's target (length A)."""
    return np.flatnonzero(survey.ap_role == ROLE_TARGET)


def predicted_image(geo, ga, tg):
    """Image coordinates of every alignment point on an ideal reference plate
    (camera at the frame origin looking along, no rotation), from the reference
    positions.

    Parameters
    ----------
    geo : Geometry
    ga : ndarray of int
        Alignment of each alignment point (``survey.ap_alignment``).
    tg : ndarray of int
        Alignment point of each alignment's target (:func:`target_points`).

    Returns
    -------
    x, z : ndarray ``[G]``
        mm, origin at the image of the target O.
    zO_raw : ndarray ``[A]``
        mm, the image height of O above the principal point.
    """
    f = geo.f
    zO_raw = f * geo.Z[tg] / geo.Y[tg]
    return f * geo.X / geo.Y, f * geo.Z / geo.Y - zO_raw[ga], zO_raw


def reference_image(geo, pm, ga, tg):
    """Reference image coordinates ``x0, z0`` ``[G, P]`` (mm, origin at the image of
    O): the measured plate means of the pass means ``pm``, else
    :func:`predicted_image`; and the raw image height ``zO_raw0`` ``[A]`` of each
    target."""
    x_pred, z_pred, zO_raw0 = predicted_image(geo, ga, tg)
    x0 = np.where(np.isnan(pm["x"]), x_pred[:, None], pm["x"])
    z0 = np.where(np.isnan(pm["z"]), z_pred[:, None], pm["z"])
    x0[tg] = 0.0
    z0[tg] = 0.0
    return dict(x0=x0, z0=z0, zO_raw0=zO_raw0)


def current_camera(geo):
    """The current camera of each alignment (mm, alignment frame): projection centre
    ``C1``, target ``O1`` and the azimuth ``alpha`` of C1 -> O1 from ``along``."""
    C1 = geo.S.copy()
    C1[:, 2] += geo.dh
    O1 = geo.O0 + geo.O
    alpha = np.arctan2(O1[:, 0] - C1[:, 0], O1[:, 1] - C1[:, 1])      # [A]
    return dict(C1=C1, O1=O1, alpha=alpha)
