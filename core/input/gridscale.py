"""Where the grid scale is evaluated and how the factors combine (numpy only).

The CLI asks pyproj (:mod:`.crs`) and the QGIS plugin asks QGIS
(``QgsCoordinateReferenceSystem.factors``) for the projection's meridional
and parallel scale and the meridian convergence; both evaluate them at the
points :func:`alignment_sites` gives and combine them with
:func:`combined_factor`, so the two front ends reduce with the same k.

* point scale = sqrt(meridional * parallel) (conformal projections: equal);
* height factor = R / (R + H) with R = :data:`EARTH_RADIUS_M`;
* combined k = point scale * height factor; ground distance = grid / k.
"""

import numpy as np

__all__ = ["alignment_sites", "site_centre", "combined_factor", "add_crs_lineage",
           "EARTH_RADIUS_M"]

EARTH_RADIUS_M = 6371000.0    # mean radius for the height factor R / (R + H)


def alignment_sites(survey):
    """Mid-points (E, N, H) of every alignment's station and target, metres.

    A survey without alignments gives one point: the centre of its benchmarks
    (as the CLI's ``survey_grid_scale``).
    """
    bm = survey.benchmarks
    if not survey.alignments:
        return site_centre(bm.E, bm.N, bm.H)
    bi = survey.benchmark_index()
    s = np.array([bi[a.station] for a in survey.alignments])
    t = np.array([bi[a.target] for a in survey.alignments])
    return ((bm.E[s] + bm.E[t]) / 2, (bm.N[s] + bm.N[t]) / 2, (bm.H[s] + bm.H[t]) / 2)


def site_centre(E, N, H=None):
    """Mean position of a set of points, as one-element arrays (NaN ignored)."""
    c = [np.array([float(np.nanmean(np.asarray(v, float)))]) for v in (E, N)]
    if H is not None:
        c.append(np.array([float(np.nanmean(np.asarray(H, float)))]))
    return tuple(c)


def combined_factor(meridional_scale, parallel_scale, H=None):
    """Combined grid factor k: point scale times height factor (arrays).

    Returns ``(combined, scale, height_factor)``.
    """
    scale = np.sqrt(np.asarray(meridional_scale, float) * np.asarray(parallel_scale, float))
    hf = (np.ones_like(scale) if H is None
          else EARTH_RADIUS_M / (EARTH_RADIUS_M + np.asarray(H, float)))
    return scale * hf, scale, hf


def add_crs_lineage(meta, site, alignment_convergence_deg):
    """Put the CRS facts into ``Results.meta`` (what the CLI's lineage carries).

    ``site``: dict with ``crs``, ``crs_name``, ``lon``, ``lat``, ``scale``,
    ``height_factor``, ``combined``, ``convergence_deg`` at the site centre;
    ``alignment_convergence_deg``: meridian convergence at each alignment's
    mid-point.  True azimuth = grid azimuth + convergence.
    """
    meta["crs_site"] = dict(site)
    for a, g in zip(meta.get("alignments", []), alignment_convergence_deg):
        a["convergence_deg"] = float(g)
        a["true_azimuth_deg"] = (a["azimuth_deg"] + float(g)) % 360.0
    return meta
