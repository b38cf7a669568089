"""Time-aware layers of a many-epoch result: ``OUT/epochs.gpkg``.

Layers (attribute columns and coordinates from numpy, :func:`epoch_layer_tables`;
written by :func:`write_epochs_gpkg` through :mod:`.gpkg` and styled by
``core/data/styles/<layer>.qml``):

* ``series`` - one point per benchmark and epoch at its reference position:
  every column of :attr:`..method.epochs.EpochResults.series` (cumulative shifts with
  their standard errors, increments), ``date`` and ``next_date`` as date-time
  fields (the epoch's date and the next epoch's; empty for the last epoch), the
  horizontal shift and its azimuth, and the exaggerated displacement (the
  ``exaggeration``, the vector tip ``E_tip_m``, ``N_tip_m``, ``drawn_length_m``);
* ``series_vectors`` - lines from the reference position to position +
  exaggeration x cumulative horizontal shift, one per benchmark and epoch after
  the reference epoch (where the shift is known), with the dates;
* ``velocities`` - points at the reference positions: every column of
  :attr:`..method.epochs.EpochResults.velocities` (velocity components with standard
  errors, t tests, accelerations), ``first_date``/``last_date`` as date-time
  fields, ``moving`` (the velocity is significant at the level alpha) and
  ``status`` (``moving``, ``not significant``, ``no data``).

One exaggeration for the whole file (:func:`.layers.choose_exaggeration` over
all epochs), on every feature.  The styles of ``series`` and
``series_vectors`` set the QGIS temporal properties (start field ``date``, end
field ``next_date``), so the temporal controller animates the cumulative
shifts; ``velocities`` is not temporal.  numpy only; geopandas/pyogrio are
imported by :mod:`.gpkg` when writing.
"""

import numpy as np

from . import layers as L
from ..method.frames import grid_azimuth

__all__ = ["EPOCH_LAYER_NAMES", "EPOCH_GEOMETRY_TYPES", "GPKG_NAME", "epoch_layer_tables",
           "write_epochs_gpkg", "epoch_styles", "lineage_rows"]

#: layer names, in drawing order (bottom first; ``series`` is the default layer)
EPOCH_LAYER_NAMES = ("velocities", "series_vectors", "series")
EPOCH_GEOMETRY_TYPES = {"series": "Point", "series_vectors": "LineString",
                        "velocities": "Point"}
GPKG_NAME = "epochs.gpkg"

_VECTOR_KEEP = ("id", "profile", "alignment", "role", "epoch", "date", "next_date",
                "decimal_year", "source", "dE_mm", "se_dE_mm", "dN_mm", "se_dN_mm", "dH_mm",
                "se_dH_mm", "d_across_common_mm", "se_d_across_common_mm",
                "d_along_common_mm", "se_d_along_common_mm", "d_horizontal_mm",
                "azimuth_deg")


def _dates(iso):
    """ISO dates (empty: missing) as datetime64[ms] (NaT where missing)."""
    return np.array([s if s else "NaT" for s in iso], dtype="datetime64[ms]")


def epoch_layer_tables(res, exaggeration=None):
    """Attribute columns and coordinates of the epoch layers.

    Parameters
    ----------
    res : :class:`..method.epochs.EpochResults`
    exaggeration : float, optional
        Drawing factor of the vectors; default
        :func:`.layers.choose_exaggeration` of all epochs' horizontal shifts.

    Returns
    -------
    dict name -> (columns: dict of ndarray, coords: ndarray) for the names of
    :data:`EPOCH_LAYER_NAMES`, plus ``"exaggeration"`` (float).  ``coords`` is
    (n, 2) for points, (n, 2, 2) for lines.
    """
    s = res.series
    E, N = np.asarray(s["E_m"], float), np.asarray(s["N_m"], float)
    dE, dN = np.asarray(s["dE_mm"], float), np.asarray(s["dN_mm"], float)
    dh = np.hypot(dE, dN)
    if exaggeration is None:
        exaggeration = L.choose_exaggeration(E, N, dh)
    x = float(exaggeration)
    cols = _series_columns(res, E, N, dE, dN, dh, x)
    return {"exaggeration": x,
            "series": (cols, np.column_stack([E, N])),
            "series_vectors": _series_vectors(cols, E, N, dE, dN, x),
            "velocities": _velocities(res)}


def _series_columns(res, E, N, dE, dN, dh, x):
    """``series``: every benchmark at every epoch, with the dates as date-times,
    the horizontal shift, its azimuth and the exaggerated vector tip."""
    s = res.series
    epochs = [e["id"] for e in res.meta["epochs"]]
    dates = [e["date"] for e in res.meta["epochs"]]
    following = dict(zip(epochs, dates[1:] + [""]))
    cols = dict(s)
    cols["date"] = _dates(s["date"])
    cols["next_date"] = _dates([following.get(e, "") for e in s["epoch"]])
    cols["d_horizontal_mm"] = dh
    with np.errstate(invalid="ignore"):        # no shift: azimuth 0
        cols["azimuth_deg"] = np.where(dh > 0, grid_azimuth(dE, dN),
                                       np.where(np.isfinite(dh), 0.0, np.nan))
    Et, Nt = L.vector_tips(E, N, dE, dN, x)
    cols["exaggeration"] = np.full(len(E), x)
    cols["E_tip_m"], cols["N_tip_m"] = Et, Nt
    cols["drawn_length_m"] = np.hypot(Et - E, Nt - N)
    return cols


def _series_vectors(cols, E, N, dE, dN, x):
    """``series_vectors``: the epochs after the reference with a known shift."""
    ok = (np.isfinite(E) & np.isfinite(N) & np.isfinite(dE) & np.isfinite(dN)
          & (np.asarray(cols["source"], dtype=object) != "reference"))
    idx = np.flatnonzero(ok)
    lines = L.vector_lines(E[idx], N[idx], dE[idx], dN[idx], x)
    vcols = {k: np.asarray(cols[k])[idx] for k in _VECTOR_KEEP}
    vcols["exaggeration"] = np.full(len(idx), x)
    vcols["drawn_length_m"] = cols["drawn_length_m"][idx]
    return vcols, lines


def _velocities(res):
    """``velocities``: points at the reference positions with the verdict
    (``moving``, ``status``) and the level ``alpha``."""
    v = res.velocities
    vc = dict(v)
    vc["first_date"] = _dates(v["first_date"])
    vc["last_date"] = _dates(v["last_date"])
    known = np.isfinite(np.asarray(v["v_E_mm_yr"], float)) & \
        np.isfinite(np.asarray(v["v_N_mm_yr"], float))
    moving = np.asarray(v["significant_v"], bool) & known
    vc["moving"] = moving
    vc["status"] = np.where(moving, "moving", np.where(known, "not significant",
                                                       "no data")).astype(object)
    vc["alpha"] = np.full(len(moving), float(res.meta.get("alpha", np.nan)))
    return vc, np.column_stack([np.asarray(v["E_m"], float), np.asarray(v["N_m"], float)])


def epoch_styles(tables):
    """QML styles of the epoch layers ({layer: text}), the vector classes fitted."""
    from .styles import qml
    return {n: qml(n, tables["series_vectors"][0]["d_horizontal_mm"]
                   if n == "series_vectors" else None) for n in EPOCH_LAYER_NAMES}


def lineage_rows(meta, exaggeration):
    """(key, value) facts of the ``lineage`` table of ``epochs.gpkg``."""
    ep = meta.get("epochs", [])
    methods = sorted({p.get("method", "") for p in meta.get("pairs", [])})
    return [("survey", meta.get("survey", "")), ("reference_epoch", meta.get("reference", "")),
            ("epochs", ";".join(e["id"] for e in ep)),
            ("dates", ";".join(e["date"] for e in ep)), ("crs", meta.get("crs", "")),
            ("method", ";".join(methods)), ("alpha", f"{meta.get('alpha', '')}"),
            ("exaggeration", f"{exaggeration:g}")]


def write_epochs_gpkg(path, res, tables=None, exaggeration=None):
    """Write the epoch layers with their styles and lineage to a new GeoPackage ``path``.

    ``tables`` from :func:`epoch_layer_tables` (computed when omitted).  ``path``
    must not exist: callers write into an :class:`.atomic.AtomicBatch`.
    """
    from . import gpkg as G
    if tables is None:
        tables = epoch_layer_tables(res, exaggeration)
    x = tables["exaggeration"]
    frames = G.geodataframes(tables, res.meta.get("crs"), geometry_types=EPOCH_GEOMETRY_TYPES)
    G.write_gpkg(path, frames, res.meta, x, epoch_styles(tables),
                 layer_names=EPOCH_LAYER_NAMES, geometry_types=EPOCH_GEOMETRY_TYPES,
                 lineage_rows=lineage_rows(res.meta, x))
