"""CRS checks and grid factors at the site (pyproj, imported lazily).

This module is an edge: the numerical core never needs it, and inside QGIS
the plugin asks QGIS for the same facts (``QgsCoordinateReferenceSystem``).

Accepted: any definition pyproj reads (``EPSG:n``, a PROJ string, WKT) of a
projected CRS in metres, or of a local engineering grid in metres (an
``ENGCRS`` / ``LOCAL_CS``: a site grid with no geographic base), which is a
ground grid: k = 1 (:func:`.gridscale.local_grid_factors`).
"""

import os

import numpy as np

from .errors import SurveyError
from .gridscale import (add_crs_lineage, alignment_sites, combined_factor,
                        eccentricity_squared, grid_scale_source, local_grid_factors,
                        numeric_factors, site_facts)

__all__ = ["check_projected_metres", "check_survey_crs", "check_area_of_use", "site_factors",
           "site_report", "site_lonlat", "survey_grid_scale", "add_survey_crs_lineage",
           "is_local_grid", "crs_where"]


def _pyproj():
    try:
        import pyproj
    except ImportError:  # pragma: no cover - the CLI installs it
        raise SurveyError("pyproj is needed to check the survey CRS: pip install pyproj")
    return pyproj


def _suggest_utm(lon, lat):
    zone = int((lon + 180) // 6) + 1
    return f"EPSG:{32600 + zone if lat >= 0 else 32700 + zone} (WGS 84 / UTM zone " \
           f"{zone}{'N' if lat >= 0 else 'S'})"


def check_projected_metres(crs, where=None, lonlat=None):
    """Return the pyproj CRS for ``crs`` or raise SurveyError.

    Parameters
    ----------
    crs : str
        Any pyproj-readable definition (``EPSG:32635``, WKT, PROJ string).
    where : tuple, optional
        (file, line, key) for the error message.
    lonlat : (float, float), optional
        A site position, to name a suitable UTM zone in the message.
    """
    pyproj = _pyproj()
    file, line, key = where or (None, None, "crs")
    try:
        c = pyproj.CRS.from_user_input(crs)
    except pyproj.exceptions.CRSError:
        raise SurveyError(f"unknown CRS {crs!r}: expected a projected CRS in metres such as "
                          "EPSG:32635", file, line, key) from None
    hint = f" such as {_suggest_utm(*lonlat)}" if lonlat else " (e.g. the UTM zone of the site)"
    if not c.is_projected and not is_local_grid(c):
        raise SurveyError(f"CRS {crs!r} ({c.name}) is not projected: benchmark coordinates "
                          f"must be in a projected CRS in metres{hint}", file, line, key)
    units = {ax.unit_name for ax in c.axis_info[:2]}
    if is_local_grid(c):   # a site grid has no UTM zone to offer: its axes must change
        hint = " (define the local grid with metre axes, or convert its coordinates to metres)"
    if not units <= {"metre", "meter", "m"}:
        raise SurveyError(f"CRS {crs!r} ({c.name}) has axis units {', '.join(sorted(units))}: "
                          f"expected metres{hint}", file, line, key)
    return c


def is_local_grid(c):
    """True for a pyproj CRS that is a local engineering grid (no geographic base)."""
    return bool(getattr(c, "is_engineering", False)) or c.type_name == "Engineering CRS"


def site_factors(crs, E, N, H=None):
    """Grid scale, meridian convergence and combined factor at points.

    The projection's factors from its forward transform
    (:func:`.gridscale.numeric_factors`, the plugin's formula too), at the
    position in the CRS's own geographic CRS.

    Returns
    -------
    dict with arrays ``scale`` (point scale factor of the projection),
    ``convergence_deg`` (meridian convergence, degrees, grid north minus
    true north convention of PROJ), ``height_factor`` (R / (R + H), 1 where
    H is None) and ``combined`` (scale * height_factor): ground distance =
    grid distance / combined.
    """
    pyproj = _pyproj()
    c = pyproj.CRS.from_user_input(crs)
    if is_local_grid(c):
        return local_grid_factors(E, N, H)
    inverse = pyproj.Transformer.from_crs(c, c.geodetic_crs, always_xy=True)
    forward = pyproj.Transformer.from_crs(c.geodetic_crs, c, always_xy=True)
    lon, lat = inverse.transform(np.asarray(E, float), np.asarray(N, float))
    el = c.ellipsoid
    fac = numeric_factors(forward.transform, lon, lat, el.semi_major_metre,
                          eccentricity_squared(el.inverse_flattening))
    combined, scale, hf = combined_factor(fac["meridional_scale"], fac["parallel_scale"], H)
    return dict(scale=scale, convergence_deg=fac["convergence_deg"], height_factor=hf,
                combined=combined, lon=np.atleast_1d(lon), lat=np.atleast_1d(lat))


def site_lonlat(crs, E, N):
    """Longitude and latitude (degrees) of the centre of ``E, N``, or None.

    Works for any CRS pyproj reads, geographic ones included (``E`` is then
    taken as the longitude, ``always_xy``); None when the centre does not
    transform to a valid position (e.g. coordinates that do not fit the CRS).
    """
    pyproj = _pyproj()
    try:
        c = pyproj.CRS.from_user_input(crs)
        e, n = float(np.nanmean(np.asarray(E, float))), float(np.nanmean(np.asarray(N, float)))
        tr = pyproj.Transformer.from_crs(c, "EPSG:4326", always_xy=True)
        lon, lat = tr.transform(e, n)
    except Exception:  # noqa: BLE001 - any failure just means "no hint"
        return None
    if not (np.isfinite(lon) and np.isfinite(lat) and -180 <= lon <= 180 and -90 <= lat <= 90):
        return None
    return float(lon), float(lat)


def check_survey_crs(crs, E, N, where=None):
    """:func:`check_projected_metres` whose error names the UTM zone of the site."""
    try:
        return check_projected_metres(crs, where)
    except SurveyError as e:
        if "unknown CRS" in e.message:
            raise
        ll = site_lonlat(crs, E, N)
        if ll is None:
            raise
    return check_projected_metres(crs, where, ll)


def check_area_of_use(crs, E, N, table=None, rows=None):
    """Every point (E, N) near the CRS's area of use, or SurveyError at the first not.

    "Near": within half the area's extent of it (1 to 5 degrees), so that a
    survey across a UTM zone's edge stays in one zone; coordinates beyond that,
    or that map to no place on Earth, can only be a typing error or the wrong CRS.

    Parameters
    ----------
    crs : str
    E, N : array_like
        Grid coordinates, m.
    table : str, optional
        The benchmarks table's name for the message.
    rows : array_like of int, optional
        The row numbers of the points in it.
    """
    pyproj = _pyproj()
    c = pyproj.CRS.from_user_input(crs)
    area = c.area_of_use
    E, N = np.asarray(E, float), np.asarray(N, float)
    if area is None or not E.size or is_local_grid(c) or c.geodetic_crs is None:
        return           # a local grid has no place on Earth to check against
    w, s, e, n = area.bounds
    width = (e - w) % 360.0 or 360.0
    mx, my = min(max(1.0, 0.5 * width), 5.0), min(max(1.0, 0.5 * (n - s)), 5.0)
    tr = pyproj.Transformer.from_crs(c, c.geodetic_crs, always_xy=True)
    with np.errstate(invalid="ignore", over="ignore"):
        lon, lat = (np.asarray(v, float) for v in tr.transform(E, N))
        off_lon = ~(((lon - (w - mx)) % 360.0) <= width + 2 * mx) & (width + 2 * mx < 360.0)
        off_lon |= ~np.isfinite(lon)
        off_lat = ~((lat >= s - my) & (lat <= n + my))
    bad = np.flatnonzero(off_lon | off_lat)
    if not bad.size:
        return
    i = int(bad[0])
    where = (f"lon {lon[i]:.2f}, lat {lat[i]:.2f}" if np.isfinite(lon[i]) and np.isfinite(lat[i])
             else "no place on Earth")
    raise SurveyError(
        f"{E[i]:g}, {N[i]:g} ({where}) is outside the area of use of {crs} ({c.name}: "
        f"{w:g} to {e:g} deg E, {s:g} to {n:g} deg N): expected the site's coordinates in "
        "that CRS", table, None if rows is None else int(np.asarray(rows)[i]),
        "E_m" if off_lon[i] else "N_m")


def site_report(crs, E, N, H=None):
    """CRS facts at the centre of the site, for the lineage and ``--verbose``.

    Returns
    -------
    dict
        ``crs`` (as given), ``crs_name``, ``lon``/``lat`` (degrees) of the
        centre, ``scale`` (point scale factor), ``height_factor``
        (R / (R + H) at the mean height), ``combined`` (their product: ground =
        grid / combined), ``convergence_deg`` (meridian convergence: the angle
        from true north to grid north, clockwise positive, so that true
        azimuth = grid azimuth + convergence).
    """
    pyproj = _pyproj()
    E, N = np.asarray(E, float), np.asarray(N, float)
    Hm = None if H is None else [float(np.nanmean(np.asarray(H, float)))]
    f = site_factors(crs, [float(np.nanmean(E))], [float(np.nanmean(N))], Hm)
    c = pyproj.CRS.from_user_input(crs)
    return site_facts(crs, c.name, f, is_local_grid(c))


def _crs_line(survey):
    """The line of ``crs =`` in the survey file, or None."""
    try:
        with open(survey.source, encoding="utf-8") as fh:
            for i, line in enumerate(fh, 1):
                if line.strip().startswith("crs"):
                    return i
    except OSError:
        pass
    return None


def crs_where(survey):
    """(file, line, key) of the survey's ``crs`` for messages."""
    return (os.path.basename(survey.source), _crs_line(survey), "crs")


def survey_grid_scale(survey):
    """Check the survey CRS (pyproj) and return the combined factor per alignment.

    ``[options] grid_scale`` overrides it; a survey without alignments gets the
    factor at the centre of its benchmarks (a float).
    """
    bm = survey.benchmarks
    check_survey_crs(survey.crs, bm.E, bm.N, crs_where(survey))
    check_area_of_use(survey.crs, bm.E, bm.N, survey.table_names.get("benchmarks"), bm.rows)
    if survey.options.get("grid_scale") is not None:
        return float(survey.options["grid_scale"])
    k = site_factors(survey.crs, *alignment_sites(survey))["combined"]
    kk = np.atleast_1d(np.asarray(k, dtype=float))
    bad = np.flatnonzero(~(kk > 0) | ~np.isfinite(kk))
    if bad.size:   # the site inside the area of use, yet no factor: say so
        raise SurveyError(f"the combined grid factor of {survey.crs} at the site is "
                          f"{float(kk[bad[0]]):g}: expected a positive number; give "
                          "[options] grid_scale or a CRS made for the site",
                          *crs_where(survey))
    return k if survey.alignments else float(k[0])


def add_survey_crs_lineage(survey, results):
    """Meridian convergence and factors at the site (and per alignment) into
    ``results.meta`` (see :func:`.gridscale.add_crs_lineage`)."""
    bm = survey.benchmarks
    conv = []
    if survey.alignments:
        conv = site_factors(survey.crs, *alignment_sites(survey)[:2])["convergence_deg"]
    site = site_report(survey.crs, bm.E, bm.N, bm.H)
    if survey.options.get("grid_scale") is not None:
        site["grid_scale_source"] = grid_scale_source(given=True)
    add_crs_lineage(results.meta, site, conv)
