"""Where the grid scale is evaluated and how the factors combine (numpy only).

One formula for both front ends: :func:`numeric_factors` takes the
projection's meridional and parallel scale and the meridian convergence from
its forward transform alone (central differences, Richardson-extrapolated,
and the ellipsoid's radii of curvature).  The CLI feeds it pyproj's
transforms (:mod:`.crs`), the QGIS plugin QGIS's (``QgsCoordinateTransform``),
both PROJ underneath, so the two reduce with the same k for any projected CRS
(EPSG code, PROJ string, WKT), to PROJ's transform rounding.  The factors are
evaluated at the points :func:`alignment_sites` gives and combined by
:func:`combined_factor`:

* point scale = sqrt(meridional * parallel) (conformal projections: equal);
* height factor = R / (R + H) with R = :data:`EARTH_RADIUS_M`;
* combined k = point scale * height factor; ground distance = grid / k.

A local engineering grid (an ``ENGCRS``: no geographic base) is a ground grid:
:func:`local_grid_factors` gives k = 1 (no point scale, no height factor) and
no meridian convergence.  :func:`grid_scale_source` says in the lineage which
of these gave k.
"""

import numpy as np

__all__ = ["alignment_sites", "site_centre", "combined_factor", "add_crs_lineage",
           "EARTH_RADIUS_M", "local_grid_factors", "numeric_factors", "grid_scale_source",
           "FACTOR_STEP_RAD", "site_facts", "eccentricity_squared"]

EARTH_RADIUS_M = 6371000.0    # mean radius for the height factor R / (R + H)
FACTOR_STEP_RAD = 1e-4        # step h of the differences (2h for the extrapolation)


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


def local_grid_factors(E, N, H=None):
    """The factors of a local engineering grid in metres: grid = ground.

    A site grid with no geographic base has no projection to reduce for:
    point scale, height factor and combined factor are 1, the meridian
    convergence and the longitude/latitude are unknown (NaN).  Same keys as
    :func:`.crs.site_factors`.
    """
    n = np.atleast_1d(np.asarray(E, float)).shape[0]
    return dict(scale=np.ones(n), height_factor=np.ones(n), combined=np.ones(n),
                convergence_deg=np.full(n, np.nan), lon=np.full(n, np.nan),
                lat=np.full(n, np.nan))


def eccentricity_squared(inverse_flattening):
    """e^2 = f (2 - f) of an ellipsoid from its inverse flattening 1/f (0: a sphere)."""
    rf = float(inverse_flattening or 0.0)
    f = 1.0 / rf if rf > 0 else 0.0
    return f * (2.0 - f)


def _derivatives(forward, lon, lat, a, h):
    """x_lambda, y_lambda, x_phi, y_phi (per radian, in units of ``a``): central
    differences over the four corners (lon +- h, lat +- h), as PROJ's pj_deriv."""
    hd = np.degrees(h)
    corners = [(+1, +1), (+1, -1), (-1, -1), (-1, +1)]
    x, y = zip(*(forward(lon + sl * hd, lat + sp * hd) for sl, sp in corners))
    x = [np.asarray(v, float) / a for v in x]
    y = [np.asarray(v, float) / a for v in y]
    return ((x[0] + x[1] - x[2] - x[3]) / (4 * h), (y[0] + y[1] - y[2] - y[3]) / (4 * h),
            (x[0] - x[1] - x[2] + x[3]) / (4 * h), (y[0] - y[1] - y[2] + y[3]) / (4 * h))


def numeric_factors(forward, lon_deg, lat_deg, a, es, h=FACTOR_STEP_RAD):
    """Meridional and parallel scale and meridian convergence of any projection.

    What PROJ's ``pj_factors`` returns (pyproj's ``get_factors``, QGIS's
    ``QgsCoordinateReferenceSystem.factors``), from the forward projection
    alone: the derivatives of x, y by longitude and latitude from central
    differences over the four corners (lon +- h, lat +- h), extrapolated from
    the steps h and 2h (Richardson: the h^2 error cancels), and the radii of
    curvature of the ellipsoid to turn them into scales.  PROJ differences
    once with h = 1e-5 rad: its meridional and parallel scales of a conformal
    projection differ by ~3e-11; here by ~1e-12, the rounding of metre
    coordinates over the step.

    Parameters
    ----------
    forward : callable
        ``forward(lon_deg, lat_deg) -> (E, N)``: arrays of the CRS's own
        longitude/latitude (its datum, degrees) to its map coordinates (m).
    lon_deg, lat_deg : array_like
        Where, degrees.
    a : float
        Semi-major axis of the CRS's ellipsoid, m.
    es : float
        Its first eccentricity squared (0 for a sphere).
    h : float
        Step, radians.

    Returns
    -------
    dict of arrays ``meridional_scale``, ``parallel_scale``, ``convergence_deg``
    (the angle from true north to grid north, clockwise positive: true
    azimuth = grid azimuth + convergence, PROJ's sign).  The convergence is
    brought into (-90, 90] degrees: PROJ reports it for the projection before
    any axis flip, so a south-oriented grid (westing, southing) gets PROJ's
    value, not that plus 180.
    """
    lon = np.atleast_1d(np.asarray(lon_deg, float))
    lat = np.atleast_1d(np.asarray(lat_deg, float))
    d1 = _derivatives(forward, lon, lat, a, h)
    d2 = _derivatives(forward, lon, lat, a, 2 * h)
    x_l, y_l, x_p, y_p = ((4 * u - v) / 3 for u, v in zip(d1, d2))
    phi = np.radians(lat)
    t = 1.0 - es * np.sin(phi) ** 2
    meridional = np.hypot(x_p, y_p) * t * np.sqrt(t) / (1.0 - es)   # / (M / a)
    parallel = np.hypot(x_l, y_l) * np.sqrt(t) / np.cos(phi)         # / (N cos(phi) / a)
    conv = np.degrees(-np.arctan2(x_p, y_p))
    conv = np.where(conv > 90.0, conv - 180.0, np.where(conv <= -90.0, conv + 180.0, conv))
    return dict(meridional_scale=meridional, parallel_scale=parallel, convergence_deg=conv)


def grid_scale_source(given=False, local=False):
    """What gave the grid factor k, in words (the lineage's ``grid_scale_source``)."""
    if given:
        return "given (the grid scale of the survey or the algorithm), not from the CRS"
    if local:
        return ("local engineering CRS without a geographic base: grid = ground, k = 1 "
                "(no point scale, no height factor)")
    return ("the CRS: point scale x height factor R/(R+H) at each alignment's mid-point "
            "(ground = grid / k)")


def site_facts(crs, crs_name, factors, local=False):
    """The site facts of the lineage (``crs_site``) from factors at one point.

    ``factors``: dict of one-element arrays (``lon``, ``lat``, ``scale``,
    ``height_factor``, ``combined``, ``convergence_deg``); a local grid has no
    longitude, latitude or convergence (None).
    """
    known = (lambda v: None if local else float(v[0]))
    return dict(crs=str(crs), crs_name=crs_name, lon=known(factors["lon"]),
                lat=known(factors["lat"]), scale=float(factors["scale"][0]),
                height_factor=float(factors["height_factor"][0]),
                combined=float(factors["combined"][0]),
                convergence_deg=known(factors["convergence_deg"]),
                grid_scale_source=grid_scale_source(local=local))


def add_crs_lineage(meta, site, alignment_convergence_deg):
    """Put the CRS facts into ``Results.meta`` (what the CLI's lineage carries).

    ``site``: dict with ``crs``, ``crs_name``, ``lon``, ``lat``, ``scale``,
    ``height_factor``, ``combined``, ``convergence_deg`` at the site centre;
    ``alignment_convergence_deg``: meridian convergence at each alignment's
    mid-point.  True azimuth = grid azimuth + convergence.
    """
    meta["crs_site"] = dict(site)
    for a, g in zip(meta.get("alignments", []), alignment_convergence_deg):
        if g is None or not np.isfinite(g):
            continue     # a local grid: no meridian, no true azimuth
        a["convergence_deg"] = float(g)
        a["true_azimuth_deg"] = (a["azimuth_deg"] + float(g)) % 360.0
    return meta
