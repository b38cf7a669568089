"""CRS and grid facts from QGIS: the CLI's CRS rules and grid factors, asked of QGIS.

No numbers are computed here beyond unit conversions of QGIS's answers: the
factors combine through ``core.input.gridscale`` as the CLI's do through pyproj.
"""

import numpy as np
from qgis.core import (
    QgsCoordinateReferenceSystem,
    QgsCoordinateTransform,
    QgsPoint,
    QgsPointXY,
    QgsProcessingException,
    QgsProject,
    QgsUnitTypes,
)

from ...core.input import gridscale

__all__ = ["crs_label", "check_projected_metres", "transform_to", "qgis_factors",
           "survey_grid_scale"]


def crs_label(crs):
    return crs.authid() or crs.toWkt()


def check_projected_metres(crs, what="benchmark coordinates"):
    """QgsProcessingException unless ``crs`` is projected with metre units
    (the CLI's rule; its message)."""
    label = crs_label(crs) if crs.isValid() else ""
    if not crs.isValid():
        raise QgsProcessingException(f"unknown CRS {label!r}: expected a projected CRS in "
                                     "metres such as EPSG:32635")
    if crs.isGeographic():
        raise QgsProcessingException(f"CRS {label!r} ({crs.description()}) is not projected: "
                                     f"{what} must be in a projected CRS in metres (e.g. the "
                                     "UTM zone of the site)")
    if crs.mapUnits() != QgsUnitTypes.DistanceMeters:
        raise QgsProcessingException(
            f"CRS {label!r} ({crs.description()}) has axis units "
            f"{QgsUnitTypes.toString(crs.mapUnits())}: expected metres")


def transform_to(source_crs, dest_crs, context):
    """QgsCoordinateTransform, or None when the CRSs are the same."""
    if not source_crs.isValid() or not dest_crs.isValid() or source_crs == dest_crs:
        return None
    return QgsCoordinateTransform(source_crs, dest_crs, context.transformContext())


def qgis_factors(crs, E, N, H=None, context=None):
    """QGIS's projection factors at grid points: dict of arrays like
    ``core.crs.site_factors`` (combined, scale, height_factor, convergence_deg,
    lon, lat), combined with ``core.gridscale.combined_factor``."""
    geo_id = crs.geographicCrsAuthId() or "EPSG:4326"
    geographic = QgsCoordinateReferenceSystem(geo_id)
    tc = context.transformContext() if context is not None else QgsProject.instance().transformContext()
    tr = QgsCoordinateTransform(crs, geographic, tc)
    E, N = np.atleast_1d(np.asarray(E, float)), np.atleast_1d(np.asarray(N, float))
    lon, lat, mer, par, conv = (np.empty(len(E)) for _ in range(5))
    for i in range(len(E)):
        p = tr.transform(QgsPointXY(float(E[i]), float(N[i])))
        f = crs.factors(QgsPoint(p.x(), p.y()))
        if not f.isValid():
            raise QgsProcessingException(
                f"CRS {crs_label(crs)!r}: QGIS cannot compute its scale factors at E {E[i]:.3f}, "
                f"N {N[i]:.3f} (coordinates outside the projection?)")
        lon[i], lat[i] = p.x(), p.y()
        mer[i], par[i], conv[i] = f.meridionalScale(), f.parallelScale(), f.meridianConvergence()
    combined, scale, hf = gridscale.combined_factor(mer, par, H)
    return dict(combined=combined, scale=scale, height_factor=hf, convergence_deg=conv,
                lon=lon, lat=lat)


def survey_grid_scale(survey, crs, context):
    """Combined grid factor per alignment (as the CLI) and the CRS lineage
    function to apply to the results: (k, add_lineage(results))."""
    if survey.options.get("grid_scale") is not None:
        k = float(survey.options["grid_scale"])
    else:
        E, N, H = gridscale.alignment_sites(survey)
        k = qgis_factors(crs, E, N, H, context)["combined"]
        if not survey.alignments:
            k = float(k[0])

    def add_lineage(results):
        bm = survey.benchmarks
        c = gridscale.site_centre(bm.E, bm.N, bm.H)
        f = qgis_factors(crs, c[0], c[1], c[2], context)
        site = dict(crs=survey.crs, crs_name=crs.description(), lon=float(f["lon"][0]),
                    lat=float(f["lat"][0]), scale=float(f["scale"][0]),
                    height_factor=float(f["height_factor"][0]),
                    combined=float(f["combined"][0]), convergence_deg=float(f["convergence_deg"][0]))
        al = results.meta.get("alignments", [])
        conv = []
        if al:
            mE = [sum(a["E"]) / 2 for a in al]
            mN = [sum(a["N"]) / 2 for a in al]
            conv = qgis_factors(crs, mE, mN, None, context)["convergence_deg"]
        gridscale.add_crs_lineage(results.meta, site, conv)
        return results

    return k, add_lineage
