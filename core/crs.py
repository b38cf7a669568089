"""CRS checks and grid factors at the site (pyproj, imported lazily).

This module is an edge: the numerical core never needs it, and inside QGIS
the plugin asks QGIS for the same facts (``QgsCoordinateReferenceSystem``).
"""

import numpy as np

from .errors import SurveyError

__all__ = ["check_projected_metres", "site_factors", "EARTH_RADIUS_M"]

EARTH_RADIUS_M = 6371000.0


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
    if not c.is_projected:
        raise SurveyError(f"CRS {crs!r} ({c.name}) is not projected: benchmark coordinates "
                          f"must be in a projected CRS in metres{hint}", file, line, key)
    units = {ax.unit_name for ax in c.axis_info[:2]}
    if not units <= {"metre", "meter", "m"}:
        raise SurveyError(f"CRS {crs!r} ({c.name}) has axis units {', '.join(sorted(units))}: "
                          f"expected metres{hint}", file, line, key)
    return c


def site_factors(crs, E, N, H=None):
    """Grid scale, meridian convergence and combined factor at points.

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
    proj = pyproj.Proj(c)
    tr = pyproj.Transformer.from_crs(c, c.geodetic_crs, always_xy=True)
    lon, lat = tr.transform(np.asarray(E, float), np.asarray(N, float))
    fac = proj.get_factors(lon, lat)
    scale = np.sqrt(np.asarray(fac.meridional_scale) * np.asarray(fac.parallel_scale))
    hf = np.ones_like(scale) if H is None else EARTH_RADIUS_M / (EARTH_RADIUS_M
                                                                 + np.asarray(H, float))
    return dict(scale=scale, convergence_deg=np.asarray(fac.meridian_convergence),
                height_factor=hf, combined=scale * hf, lon=lon, lat=lat)
