"""Georeferenced layers of the results: GeoPackage, GeoJSON, shapefile.

Geometries come from :mod:`.layers` (numpy); this module only wraps them in
shapely arrays and writes them with geopandas/pyogrio, imported lazily.

Layers (see :func:`layer_tables`):

* ``benchmarks`` - points at the reference positions, every result column and
  the lineage (survey, epochs, controls of the alignment, method, focal
  length, grid factor; ``n_plates``/``n_rejected`` are result columns);
* ``vectors`` - lines from the reference position to the position plus
  ``exaggeration`` x the horizontal shift; the exaggeration on every feature,
  the true shift in the attributes;
* ``ellipses`` - standard-error ellipses of (dE, dN) at the vector tips, at the
  same exaggeration, with their semi-axes (mm) and major-axis azimuth;
* ``alignments`` (S -> O) and ``profiles`` (common lines): ids, ground and
  grid lengths, grid azimuths (and true azimuths with the meridian convergence).

The GeoPackage also carries the QGIS styles (:mod:`.styles`) in
``layer_styles`` and the lineage in the attribute table ``lineage`` (key,
value; ``meta_json`` holds the whole ``Results.meta``).
"""

import json
import math

import numpy as np

from . import layers as L
from ..input.errors import SurveyError

__all__ = ["layer_tables", "geodataframes", "write_gpkg", "write_layer_file",
           "GEOMETRY_TYPES", "DRIVERS", "need_libraries", "expected_files",
           "shapefile_names", "read_lineage"]

GEOMETRY_TYPES = {"benchmarks": "Point", "vectors": "LineString", "ellipses": "Polygon",
                  "alignments": "LineString", "profiles": "LineString"}
DRIVERS = {"gpkg": "GPKG", "geojson": "GeoJSON", "shp": "ESRI Shapefile"}
GEOMETRY_COLUMN = "geom"


def need_libraries():
    try:
        import geopandas  # noqa: F401
        import pyogrio  # noqa: F401
        import shapely  # noqa: F401
    except ImportError as e:
        raise SurveyError(f"writing layers needs geopandas, pyogrio and shapely ({e.name} "
                          "is missing): pip install profileshift") from None


def _const(n, v, dtype=object):
    a = np.empty(n, dtype=dtype)
    a[:] = v
    return a


def _per_alignment(meta, alignment_col, key, fill, dtype=object):
    """Map each row's alignment id to ``meta['alignments'][j][key]`` (vectorised)."""
    table = {a["id"]: a.get(key, fill) for a in meta.get("alignments", [])}
    ids, inv = np.unique(np.asarray(alignment_col, dtype=object).astype(str),
                         return_inverse=True)
    vals = np.empty(len(ids), dtype=dtype)
    for i, a in enumerate(ids):
        v = table.get(a, fill)
        vals[i] = ";".join(v) if isinstance(v, (list, tuple)) else v
    return vals[inv.ravel()]


def layer_tables(results, layers=L.LAYER_NAMES, exaggeration=None, confidence=None,
                 n_vertices=64):
    """Attribute columns and coordinate arrays of the layers (numpy, no shapely).

    Returns
    -------
    dict name -> (columns: dict of ndarray, coords: ndarray), plus the key
    ``"exaggeration"`` (float).  ``coords`` is (n, 2) for points, (n, 2, 2) for
    lines, (n, m, 2) rings for polygons.
    """
    c, meta = results.columns, results.meta
    E, N = np.asarray(c["E_m"], float), np.asarray(c["N_m"], float)
    dE, dN = np.asarray(c["dE_mm"], float), np.asarray(c["dN_mm"], float)
    if exaggeration is None:
        exaggeration = L.choose_exaggeration(E, N, c["d_horizontal_mm"])
    x = float(exaggeration)
    out = {"exaggeration": x}
    if "benchmarks" in layers:
        out["benchmarks"] = (_benchmark_columns(c, meta, len(results)), np.column_stack([E, N]))
    keep = _vector_columns(c, meta)
    if "vectors" in layers or "ellipses" in layers:
        cov = tuple(np.asarray(c[k], float) for k in ("cov_EE_mm2", "cov_EN_mm2", "cov_NN_mm2"))
        drawn = L.shift_vectors(E, N, dE, dN, cov, x, confidence, n_vertices,
                                ellipses="ellipses" in layers)
    if "vectors" in layers:
        idx, new, lines = drawn["vectors"]
        cols = {k: np.asarray(c[k])[idx] for k in keep}
        cols["exaggeration"], cols["drawn_length_m"] = new["exaggeration"], new["drawn_length_m"]
        out["vectors"] = (cols, lines)
    if "ellipses" in layers:
        out["ellipses"] = _ellipses(c, keep, drawn["ellipses"])
    for name, fn in (("alignments", L.alignment_lines), ("profiles", L.profile_lines)):
        if name in layers:
            coords, attrs = fn(meta)
            out[name] = ({k: np.asarray(v, dtype=_LINE_TYPES.get(k, float))
                          for k, v in attrs.items()}, coords)
    return out


# the line layers' fields that are not floats
_LINE_TYPES = dict.fromkeys(("id", "profile", "station", "target", "controls", "orientation",
                             "first", "last", "w_max_point", "snooping_rejects"), object)
_LINE_TYPES.update(chi2_passed=bool, redundancy=np.int64, iterations=np.int64)


def _benchmark_columns(c, meta, n):
    """``benchmarks``: every result column and the lineage of each row (survey,
    epochs, controls of its alignment, focal length, grid factor, CRS)."""
    ep = list(meta.get("epochs", ["", ""]))
    cols = dict(c)
    cols["survey"] = _const(n, meta.get("survey", ""))
    cols["reference_epoch"] = _const(n, ep[0])
    cols["current_epoch"] = _const(n, ep[1])
    cols["controls"] = _per_alignment(meta, c["alignment"], "controls", "")
    cols["focal_length_mm"] = _const(n, float(meta.get("focal_length_mm") or np.nan), float)
    cols["grid_scale"] = _per_alignment(meta, c["alignment"], "grid_scale", np.nan, float)
    cols["crs"] = _const(n, meta.get("crs", ""))
    return cols


def _vector_columns(c, meta):
    """The result columns the vectors and ellipses carry: the shift, its
    covariance, the significance verdict (to select moving benchmarks) and
    the survey's own extra columns (FORMAT.md: carried to the outputs)."""
    keep = ["id", "profile", "alignment", "role", "dE_mm", "dN_mm", "dH_mm",
            "d_horizontal_mm", "azimuth_deg", "cov_EE_mm2", "cov_EN_mm2", "cov_NN_mm2"]
    keep += [k for k in ("moving", "p_3d", "moving_h", "p_h") if k in c]
    keep += [k for k in meta.get("extra_columns", []) if k in c and k not in keep]
    return keep


def _ellipses(c, keep, drawn):
    """``ellipses``: the standard-error ellipses of (dE, dN) at the vector tips
    (:func:`.layers.shift_vectors`), with their semi-axes (mm), major-axis
    azimuth, probability (1-sigma: 0.3935 in 2D, unless chosen), exaggeration."""
    idx, new, rings = drawn
    cols = {k: np.asarray(c[k])[idx] for k in keep}
    cols.update((k, new[k]) for k in ("semi_major_mm", "semi_minor_mm", "major_azimuth_deg",
                                      "confidence", "exaggeration"))
    return cols, rings


def _geometry(kind, coords):
    import shapely
    if kind == "Point":
        return shapely.points(coords)
    if kind == "LineString":
        return shapely.linestrings(coords)
    return shapely.polygons(coords)


def geodataframes(tables, crs, geometry_types=None):
    """GeoDataFrames of :func:`layer_tables` output, in the survey CRS.

    ``geometry_types`` ({layer: 'Point' | 'LineString' | 'Polygon'}) names other
    layers than :data:`GEOMETRY_TYPES` (the epochs' layers, :mod:`.epochs_layers`).
    """
    need_libraries()
    import geopandas as gpd
    out = {}
    for name, kind in (geometry_types or GEOMETRY_TYPES).items():
        if name not in tables:
            continue
        cols, coords = tables[name]
        geom = _geometry(kind, coords) if len(coords) else gpd.GeoSeries([], crs=crs).values
        out[name] = gpd.GeoDataFrame(cols, geometry=gpd.GeoSeries(geom, crs=crs),
                                     crs=crs)
    return out


def _lineage_json(meta, exaggeration):
    def clean(o):
        t = type(o)
        if t is float:                      # the common case first (10^5 of them)
            return o if math.isfinite(o) else None
        if t is str or t is int or t is bool or o is None:
            return o
        if isinstance(o, dict):
            return {str(k): clean(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [clean(v) for v in o]
        if isinstance(o, (np.floating, float)):
            return float(o) if np.isfinite(o) else None
        if isinstance(o, np.integer):
            return int(o)
        if isinstance(o, (str, int, bool)):
            return o
        return str(o)
    d = clean(meta)
    d["exaggeration"] = exaggeration
    return json.dumps(d, sort_keys=True)


def write_gpkg(path, frames, meta, exaggeration, styles=None, layer_names=None,
               geometry_types=None, lineage_rows=None):
    """Write ``frames`` ({layer: GeoDataFrame}) as layers of a new GeoPackage ``path``.

    ``styles`` ({layer: QML}) go into ``layer_styles``; the lineage into the
    table ``lineage``.  ``path`` must not exist (callers write to a staging
    path and rename, see :class:`.atomic.AtomicBatch`).  ``layer_names``
    (drawing order, bottom first; the last is written first, QGIS's default
    layer), ``geometry_types`` and ``lineage_rows`` ((key, value) pairs before
    ``meta_json``) default to those of the results' layers.
    """
    need_libraries()
    import pyogrio
    types = geometry_types or GEOMETRY_TYPES
    first = True
    for name in tuple(layer_names or L.LAYER_NAMES)[::-1]:   # benchmarks first: the default
        if name not in frames:
            continue
        kw = dict(layer=name, driver="GPKG", geometry_type=types[name],
                  layer_options={"GEOMETRY_NAME": GEOMETRY_COLUMN})
        if first:
            # GeoPackage 1.2: read without warnings by the GDAL of older QGIS (3.22)
            kw["dataset_options"] = {"VERSION": "1.2"}
        else:
            kw["append"] = False
        pyogrio.write_dataframe(frames[name], path, **kw)
        first = False
    _write_lineage(path, meta, exaggeration, lineage_rows)
    if styles:
        from .styles import write_layer_styles
        write_layer_styles(path, {k: v for k, v in styles.items() if k in frames},
                           geometry_column=GEOMETRY_COLUMN)


def write_layer_file(path, frame, fmt, name):
    """One layer as GeoJSON (``fmt`` 'geojson') or shapefile ('shp') at ``path``."""
    need_libraries()
    import pyogrio
    kw = {}
    if fmt == "geojson":
        kw["layer_options"] = {"RFC7946": "NO", "WRITE_NAME": "YES"}
    elif fmt == "shp":
        kw["layer_options"] = {"ENCODING": "UTF-8"}
        frame = frame.rename(columns=shapefile_names(list(frame.columns)))
    pyogrio.write_dataframe(frame, path, layer=name, driver=DRIVERS[fmt],
                            geometry_type=GEOMETRY_TYPES[name], **kw)


_SHP_ABBREV = {"d_across_common_mm": "dXcom_mm", "d_along_common_mm": "dYcom_mm",
               "d_horizontal_mm": "dHor_mm", "reference_epoch": "ref_epoch",
               "current_epoch": "cur_epoch", "focal_length_mm": "focal_mm",
               "orientation": "orient", "semi_major_mm": "a_mm", "semi_minor_mm": "b_mm",
               "major_azimuth_deg": "a_az_deg", "exaggeration": "exaggerat",
               "drawn_length_m": "drawn_m", "azimuth_deg": "az_deg",
               "true_azimuth_deg": "true_az", "convergence_deg": "converg",
               "grid_length_m": "grid_len_m", "sigma_px_mm": "sig_px_mm",
               "sigma_pz_mm": "sig_pz_mm", "d_along_mm": "dY_mm", "m_along_mm": "m_dY_mm",
               "chainage_m": "chain_m", "n_rejected": "n_reject", "grid_scale": "grid_k",
               "confidence": "conf", "cov_EE_mm2": "cEE_mm2", "cov_EN_mm2": "cEN_mm2",
               "cov_NN_mm2": "cNN_mm2"}


def shapefile_names(names):
    """Unique field names of at most 10 characters (dBASE) for ``names``."""
    out, used = {}, set()
    for n in names:
        if n == "geometry":
            continue
        s = _SHP_ABBREV.get(n, n)[:10]
        base, i = s, 1
        while s.lower() in used:
            s = f"{base[:8]}{i:02d}"
            i += 1
        used.add(s.lower())
        out[n] = s
    return out


def expected_files(fmt, name):
    """File names that format ``fmt`` writes for layer ``name``."""
    if fmt == "geojson":
        return [f"{name}.geojson"]
    if fmt == "shp":
        return [f"{name}{e}" for e in (".shp", ".shx", ".dbf", ".prj", ".cpg")]
    raise ValueError(fmt)


def _write_lineage(path, meta, exaggeration, rows=None):
    """Table ``lineage`` (key, value): a few facts and the whole meta as JSON.

    ``rows`` replaces the facts of a two-epoch result (survey, epochs, crs,
    method, exaggeration); ``meta_json`` is always added.
    (Not GDAL dataset metadata: reading that back makes GDAL write a
    ``.aux.xml`` file beside the GeoPackage.)
    """
    import sqlite3
    if rows is None:
        ep = list(meta.get("epochs", ["", ""]))
        rows = [("survey", str(meta.get("survey", ""))), ("reference_epoch", str(ep[0])),
                ("current_epoch", str(ep[1])), ("crs", str(meta.get("crs", ""))),
                ("method", str(meta.get("method", ""))),
                ("exaggeration", f"{exaggeration:g}")]
    rows = [(str(k), str(v)) for k, v in rows] + [("meta_json",
                                                   _lineage_json(meta, exaggeration))]
    con = sqlite3.connect(path)
    try:
        with con:
            con.execute("CREATE TABLE lineage (fid INTEGER PRIMARY KEY AUTOINCREMENT, "
                        "key TEXT NOT NULL, value TEXT)")
            con.executemany("INSERT INTO lineage (key, value) VALUES (?, ?)", rows)
            con.execute("INSERT INTO gpkg_contents (table_name, data_type, identifier, "
                        "description, last_change) VALUES ('lineage', 'attributes', "
                        "'lineage', 'profileshift lineage of the results', "
                        "strftime('%Y-%m-%dT%H:%M:%fZ','now'))")
    finally:
        con.close()


def read_lineage(path):
    """The meta (lineage) stored in a GeoPackage written by :func:`write_gpkg`."""
    import sqlite3
    con = sqlite3.connect(path)
    try:
        r = con.execute("SELECT value FROM lineage WHERE key = 'meta_json'").fetchone()
    finally:
        con.close()
    return json.loads(r[0]) if r else None
