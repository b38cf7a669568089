"""One result structure for the CSV, the layers, the pictures and the plugin.

:class:`Results` holds ordered columns (numpy arrays, one row per benchmark)
and a ``meta`` dict with the lineage: survey, epochs, CRS, method, and per
alignment its station, target, controls, orientation status, pointing
precision and end points; per profile its common line.  Writers (CSV here,
layers in :mod:`.layers`) only read it.
"""

import numpy as np

from . import frames
from .geometry import Geometry
from .table_text import csv_bytes, csv_text
from ..input.model import ROLE_BENCHMARK, ROLE_CONTROL, ROLE_TARGET
from ..input.tables import lookup_codes

__all__ = ["Results", "RESULT_COLUMNS", "COVARIANCE_COLUMNS"]

RESULT_COLUMNS = [
    "id", "profile", "alignment", "role", "E_m", "N_m", "H_m", "chainage_m", "offset_m",
    "dX_mm", "d_along_mm", "dZ_mm", "m_dX_mm", "m_dZ_mm", "ci_dX_mm", "ci_dZ_mm",
    "mp_dX_mm", "mp_dZ_mm", "m_along_mm",
    "d_across_common_mm", "d_along_common_mm", "dE_mm", "dN_mm", "dH_mm",
    "d_horizontal_mm", "azimuth_deg", "cov_EE_mm2", "cov_EN_mm2", "cov_NN_mm2", "m_dH_mm",
    "n_plates", "n_rejected", "orientation", "method",
]
INT_COLUMNS = {"n_plates", "n_rejected"}
STR_COLUMNS = {"id", "profile", "alignment", "role", "orientation", "method"}


class Results:
    """Benchmark displacements with their precision, in three frames.

    Attributes
    ----------
    columns : dict of str -> ndarray
        In :data:`RESULT_COLUMNS` order, then the survey's extra columns.
    meta : dict
        Lineage; see the module docstring.
    plates : dict
        Per-plate detail for diagnostics: ``dX``, ``dZ`` (mm) and ``used`` per
        alignment point and plate ``[G, P]``, ``rows`` (the alignment points
        that are photographed benchmarks, in row order of the benchmark
        results), per alignment and plate ``kappa``/``omega`` (rad).
    """

    def __init__(self, columns, meta, plates=None):
        self.columns = columns
        self.meta = meta
        self.plates = plates or {}

    def __len__(self):
        return len(self.columns["id"])

    def __getitem__(self, name):
        return self.columns[name]

    @property
    def names(self):
        """Column order for writers: results first, the survey's extra columns last."""
        extra = [n for n in self.meta.get("extra_columns", []) if n in self.columns]
        return [n for n in self.columns if n not in extra] + extra

    def row(self, bid):
        """The row of benchmark ``bid`` as a dict."""
        i = int(np.flatnonzero(self.columns["id"] == bid)[0])
        return {k: v[i] for k, v in self.columns.items()}

    # ---- writing ---------------------------------------------------------
    def to_csv_text(self, decimals=4):
        """results.csv: a header row, then a row per benchmark; floats with
        ``decimals`` decimals (empty where not finite), written a column at a
        time (:func:`.table_text.csv_text`)."""
        names = self.names
        return csv_text(names, [self.columns[n] for n in names], decimals, INT_COLUMNS)

    def to_csv_bytes(self, decimals=4):
        """:meth:`to_csv_text` as UTF-8 bytes, what results.csv receives."""
        names = self.names
        return csv_bytes(names, [self.columns[n] for n in names], decimals, INT_COLUMNS)

    # ---- construction ----------------------------------------------------
    @classmethod
    def assemble(cls, survey, geo, *, method, gb, dX, dZ, m_dX, m_dZ, ci_dX, ci_dZ, mp_dX,
                 mp_dZ, n_plates, n_rejected, corrected, sigma_pointing, alpha, plates,
                 warnings, d_along=None, m_along=None, cov=None, alignment_meta=None):
        """Rows for every benchmark of the survey (see dispatch.reduce_survey).

        Optional (the adjusted method): ``d_along``, ``m_along`` replace the taped
        along-line shift and its error; ``cov`` (``[n, 3, 3]``, ground mm^2, order
        across, along, up) is the full covariance of each benchmark's shift, which
        then sets the map covariances and adds the columns of
        :data:`COVARIANCE_COLUMNS`; ``alignment_meta`` (one dict per alignment) is
        merged into ``meta["alignments"]``.
        """
        bm = survey.benchmarks
        out = _empty(len(bm))
        out["id"][:] = bm.id
        out["profile"][:] = bm.profile
        out["E_m"][:], out["N_m"][:], out["H_m"][:] = bm.E, bm.N, bm.H
        out["method"][:] = method
        frame_a = _frames_and_roles(survey, out)
        k_row, az_row = _row_factors(geo, frame_a)
        grows = _geodetic_rows(survey, out, frame_a, k_row, az_row)
        shot = _photographed_rows(survey, geo, out, gb, dict(
            dX=dX, dZ=dZ, m_dX=m_dX, m_dZ=m_dZ, ci_dX=ci_dX, ci_dZ=ci_dZ, mp_dX=mp_dX,
            mp_dZ=mp_dZ, n_plates=n_plates, n_rejected=n_rejected, d_along=d_along,
            m_along=m_along), corrected, cov is None)
        p_row, common = _common_lines(survey)
        _common_and_magnitudes(survey, out, k_row, p_row, common)
        if cov is not None:
            _covariance_columns(out, shot, np.asarray(cov, float), grows, k_row, p_row, common)
        meta = _meta(survey, geo, method, corrected, sigma_pointing, alpha, warnings)
        for j, extra in enumerate(alignment_meta or []):
            meta["alignments"][j].update(extra)
        meta["extra_columns"] = _carry_extra_columns(out, bm.extra, meta["warnings"])
        return cls(out, meta, plates)


#: Field names a GeoPackage layer keeps for itself (its feature id and geometry).
RESERVED_FIELDS = ("fid", "geom")


def _carry_extra_columns(out, extra, warnings):
    """The survey's extra benchmark columns into the results ``out`` (FORMAT.md: carried
    to the outputs): the names carried.  A name that is a result column's is left out,
    and, with a warning, one that is a result column's or a reserved field's but for
    case (a GeoPackage, a shapefile cannot hold both: it was a traceback)."""
    taken = {n.lower(): n for n in out}
    taken.update((r, r) for r in RESERVED_FIELDS)
    carried = []
    for name, col in extra.items():
        if name in out:
            continue
        other = taken.get(name.lower())
        if other is not None:
            warnings.append(f"benchmarks column '{name}' is not carried to the outputs: "
                            f"'{other}' is a field of the results already (names differing "
                            "only in case are one field in a GeoPackage); rename it")
            continue
        out[name] = col
        taken[name.lower()] = name
        carried.append(name)
    return carried


def _empty(n):
    out = {}
    for c in RESULT_COLUMNS:
        if c in STR_COLUMNS:
            out[c] = np.full(n, "", dtype=object)
        elif c in INT_COLUMNS:
            out[c] = np.zeros(n, dtype=np.int64)
        else:
            out[c] = np.full(n, np.nan)
    return out


def _frames_and_roles(survey, out):
    """The alignment whose frame each row is given in (-1: none) and its role.

    A photographed benchmark or control is in its alignment's frame; a station or
    a target in that of the first alignment it is the station (else the target)
    of; any other benchmark with a geodetic shift has no frame."""
    bm = survey.benchmarks
    nb = len(bm)
    ga, gbm, role = survey.ap_alignment, survey.ap_benchmark, survey.ap_role
    bi = survey.benchmark_index()
    frame_a = np.full(nb, -1)
    rolename = np.full(nb, "geodetic", dtype=object)
    for which, name in (("target", "target"), ("station", "station")):
        b = [bi[getattr(a, which)] for a in survey.alignments]
        u, first = np.unique(np.asarray(b, dtype=np.int64), return_index=True)
        frame_a[u] = first
        rolename[u] = name
    photographed = role != ROLE_TARGET
    frame_a[gbm[photographed]] = ga[photographed]
    rolename[gbm[role == ROLE_CONTROL]] = "control"
    rolename[gbm[role == ROLE_BENCHMARK]] = "benchmark"
    out["role"][:] = rolename
    aids = [a.id for a in survey.alignments]
    out["alignment"][:] = np.array(aids + [""], dtype=object)[frame_a]
    return frame_a


def _row_factors(geo, frame_a):
    """Grid factor and alignment azimuth of each row's frame (rows without a frame:
    the first alignment's factor, or 1; no azimuth)."""
    k_all = np.append(geo.grid_scale, geo.grid_scale[0] if len(geo.grid_scale) else 1.0)
    where = np.where(frame_a >= 0, frame_a, -1)
    return k_all[where], np.append(geo.azimuth, np.nan)[where]


def _geodetic_rows(survey, out, frame_a, k_row, az_row):
    """Stations, targets, controls (and any other benchmark with a geodetic shift):
    their geodetic shifts in every frame and their a-priori errors.  Returns
    (rows, index of each in the geodetic table)."""
    nb = len(out["id"])
    gbm, role = survey.ap_benchmark, survey.ap_role
    g = survey.geodetic
    is_geo = np.zeros(nb, dtype=bool)
    is_geo[g.b] = True
    is_geo[gbm[role == ROLE_BENCHMARK]] = False
    rows = g.b[is_geo[g.b]]
    gi = np.flatnonzero(is_geo[g.b])
    kk = k_row[rows]
    out["dE_mm"][rows], out["dN_mm"][rows], out["dH_mm"][rows] = g.dE[gi], g.dN[gi], g.dH[gi]
    has_frame = frame_a[rows] >= 0
    dXg, dYg, dZg = frames.shift_map2alignment(g.dE[gi], g.dN[gi], g.dH[gi], az_row[rows], kk)
    out["dX_mm"][rows] = np.where(has_frame, dXg, np.nan)
    out["d_along_mm"][rows] = np.where(has_frame, dYg, np.nan)
    out["dZ_mm"][rows] = np.where(has_frame, dZg, np.nan)
    # their errors are a-priori ones (m_* is for plates and passes)
    for c in ("mp_dX_mm", "m_along_mm"):
        out[c][rows] = g.m_plan[gi] / kk
    for c in ("mp_dZ_mm", "m_dH_mm"):
        out[c][rows] = g.m_H[gi]
    out["cov_EE_mm2"][rows] = g.m_plan[gi] ** 2
    out["cov_NN_mm2"][rows] = g.m_plan[gi] ** 2
    out["cov_EN_mm2"][rows] = 0.0
    out["orientation"][rows] = "geodetic"
    return dict(rows=rows, gi=gi, kk=kk, has_frame=has_frame, m_plan=g.m_plan[gi],
                m_H=g.m_H[gi])


def _photographed_rows(survey, geo, out, gb, v, corrected, map_covariance):
    """The photographed benchmarks: the method's shifts and errors (``v``), in every
    frame.  Returns their rows, alignment azimuths and grid factors."""
    ga, gbm = survey.ap_alignment, survey.ap_benchmark
    b = gbm[gb]
    a_b = ga[gb]
    along = geo.shift[gb, 1] if v["d_along"] is None else np.asarray(v["d_along"], float)
    m_al = geo.shift_m[gb, 1] if v["m_along"] is None else np.asarray(v["m_along"], float)
    out["dX_mm"][b], out["dZ_mm"][b] = v["dX"], v["dZ"]
    out["d_along_mm"][b] = along
    out["m_dX_mm"][b], out["m_dZ_mm"][b] = v["m_dX"], v["m_dZ"]
    out["ci_dX_mm"][b], out["ci_dZ_mm"][b] = v["ci_dX"], v["ci_dZ"]
    out["mp_dX_mm"][b], out["mp_dZ_mm"][b] = v["mp_dX"], v["mp_dZ"]
    out["m_along_mm"][b] = m_al
    out["m_dH_mm"][b] = v["mp_dZ"]
    out["n_plates"][b] = v["n_plates"]
    out["n_rejected"][b] = v["n_rejected"]
    out["orientation"][b] = np.array(["uncorrected", "corrected"], dtype=object)[
        corrected[a_b].astype(np.intp)]
    az, kb = geo.azimuth[a_b], geo.grid_scale[a_b]
    dE, dN, dH = frames.shift_alignment2map(v["dX"], along, v["dZ"], az, kb)
    out["dE_mm"][b], out["dN_mm"][b], out["dH_mm"][b] = dE, dN, dH
    if map_covariance:
        # horizontal covariance: across mp_dX, along m_along, rotated into the map (grid)
        aE, aN, rE, rN = frames.axes_from_azimuth(az)
        vX, vY = v["mp_dX"] ** 2, geo.shift_m[gb, 1] ** 2
        out["cov_EE_mm2"][b] = kb ** 2 * (vX * rE * rE + vY * aE * aE)
        out["cov_NN_mm2"][b] = kb ** 2 * (vX * rN * rN + vY * aN * aN)
        out["cov_EN_mm2"][b] = kb ** 2 * (vX * rE * rN + vY * aE * aN)
    return dict(rows=b, azimuth=az, k=kb)


def _common_lines(survey):
    """The profile of every row, and per profile its common line: the rows of its
    ends and its grid azimuth."""
    bm = survey.benchmarks
    bi = survey.benchmark_index()
    p_index = {p.id: j for j, p in enumerate(survey.profiles)}
    p_row = lookup_codes(bm.profile, p_index)
    i0 = np.array([bi[p.common_line[0]] for p in survey.profiles], dtype=np.int64)
    i1 = np.array([bi[p.common_line[1]] for p in survey.profiles], dtype=np.int64)
    az = frames.grid_azimuth(bm.E[i1] - bm.E[i0], bm.N[i1] - bm.N[i0])
    return p_row, dict(i0=i0, i1=i1, azimuth=az)


def _common_and_magnitudes(survey, out, k_row, p_row, common):
    """Chainage and offset on the common line, the shift in its frame, and the
    horizontal magnitude and azimuth of every row's map shift."""
    bm = survey.benchmarks
    i0 = common["i0"][p_row]
    az = common["azimuth"][p_row]
    X, Y, _ = frames.map2alignment(bm.E, bm.N, bm.H, bm.E[i0], bm.N[i0], bm.H[i0], az, k_row)
    out["chainage_m"][:], out["offset_m"][:] = Y, X
    dXc, dYc, _ = frames.shift_map2alignment(out["dE_mm"], out["dN_mm"], out["dH_mm"], az,
                                             k_row)
    out["d_across_common_mm"][:] = dXc
    out["d_along_common_mm"][:] = dYc
    out["d_horizontal_mm"][:] = np.hypot(out["dE_mm"], out["dN_mm"])
    out["azimuth_deg"][:] = frames.grid_azimuth(out["dE_mm"], out["dN_mm"])


COVARIANCE_COLUMNS = [
    "c_XX_mm2", "c_XY_mm2", "c_XZ_mm2", "c_YY_mm2", "c_YZ_mm2", "c_ZZ_mm2",
    "cov_HH_mm2", "cov_EH_mm2", "cov_NH_mm2",
    "c_across_common_mm2", "c_across_along_common_mm2", "c_along_common_mm2",
]


def _covariance_columns(out, shot, cov, grows, k_row, p_row, common):
    """Full covariances: alignment frame (X across, Y along, Z up, ground), map (grid),
    common line (ground).  Geodetic rows (stations, targets, controls) get their
    diagonal geodetic covariance in every frame they have."""
    nb = len(out["id"])
    for c in COVARIANCE_COLUMNS:
        out[c] = np.full(nb, np.nan)
    b = shot["rows"]
    for c, (i, j) in zip(COVARIANCE_COLUMNS[:6], [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2),
                                                  (2, 2)]):
        out[c][b] = cov[:, i, j]
    aE, aN, rE, rN = frames.axes_from_azimuth(shot["azimuth"])
    kb = shot["k"]
    T = np.zeros((len(b), 3, 3))
    T[:, 0, 0], T[:, 0, 1] = kb * rE, kb * aE
    T[:, 1, 0], T[:, 1, 1] = kb * rN, kb * aN
    T[:, 2, 2] = 1.0
    Cm = T @ cov @ np.swapaxes(T, -1, -2)
    out["cov_EE_mm2"][b], out["cov_EN_mm2"][b], out["cov_NN_mm2"][b] = (
        Cm[:, 0, 0], Cm[:, 0, 1], Cm[:, 1, 1])
    out["cov_HH_mm2"][b], out["cov_EH_mm2"][b], out["cov_NH_mm2"][b] = (
        Cm[:, 2, 2], Cm[:, 0, 2], Cm[:, 1, 2])
    out["m_dH_mm"][b] = np.sqrt(Cm[:, 2, 2])
    # geodetic rows (stations, targets, controls): diagonal, plan isotropic; in their
    # alignment frame (ground) the plan variance is divided by k^2 (none without a frame)
    rows = grows["rows"]
    out["cov_HH_mm2"][rows] = grows["m_H"] ** 2
    out["cov_EH_mm2"][rows] = 0.0
    out["cov_NH_mm2"][rows] = 0.0
    framed = rows[grows["has_frame"]]
    plan = (grows["m_plan"] / grows["kk"])[grows["has_frame"]] ** 2
    out["c_XX_mm2"][framed] = plan
    out["c_YY_mm2"][framed] = plan
    out["c_ZZ_mm2"][framed] = grows["m_H"][grows["has_frame"]] ** 2
    for c in ("c_XY_mm2", "c_XZ_mm2", "c_YZ_mm2"):
        out[c][framed] = 0.0
    # common line: map (grid) -> common frame (ground)
    cE, cN, qE, qN = frames.axes_from_azimuth(common["azimuth"][p_row])
    ee, en, nn = out["cov_EE_mm2"], out["cov_EN_mm2"], out["cov_NN_mm2"]
    k = k_row
    # across = (dE qE + dN qN)/k, along = (dE cE + dN cN)/k
    out["c_across_common_mm2"][:] = (qE * qE * ee + 2 * qE * qN * en + qN * qN * nn) / k ** 2
    out["c_along_common_mm2"][:] = (cE * cE * ee + 2 * cE * cN * en + cN * cN * nn) / k ** 2
    out["c_across_along_common_mm2"][:] = (qE * cE * ee + (qE * cN + qN * cE) * en
                                           + qN * cN * nn) / k ** 2


def _profile_scales(survey, geo):
    """Grid factor of each profile: the mean of its alignments' (the first alignment's,
    or 1, for a profile without alignments)."""
    p_index = {p.id: j for j, p in enumerate(survey.profiles)}
    P = len(survey.profiles)
    a_prof = np.array([p_index[a.profile] for a in survey.alignments], dtype=np.int64)
    k = np.asarray(geo.grid_scale, dtype=float)[:len(a_prof)]
    count = np.bincount(a_prof, minlength=P)
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.bincount(a_prof, weights=k, minlength=P) / count
    default = float(np.atleast_1d(geo.grid_scale)[0]) if np.size(geo.grid_scale) else 1.0
    scale[count == 0] = default
    many = np.flatnonzero(count >= 3)   # np.mean adds three and more in its own order
    if many.size:
        groups = np.split(k[np.argsort(a_prof, kind="stable")], np.cumsum(count)[:-1])
        for p in many.tolist():
            scale[p] = float(np.mean(groups[p]))
    return scale


def _meta(survey, geo, method, corrected, sigma, alpha, warnings):
    """The lineage: survey, epochs, CRS, method, and per alignment and profile."""
    bm = survey.benchmarks
    return dict(survey=survey.name, source=survey.source, crs=survey.crs,
                epochs=list(survey.epochs), method=method,
                focal_length_mm=survey.focal_length_mm,
                pass_tolerance_mm=survey.pass_tolerance_mm,
                alignments=_alignment_meta(survey, geo, corrected, sigma, alpha),
                profiles=_profile_meta(survey, geo, bm), warnings=list(warnings))


def _alignment_meta(survey, geo, corrected, sigma, alpha):
    """Per alignment: its points, end coordinates, length, azimuth, factor,
    orientation, pointing precision, plates and camera values."""
    bm = survey.benchmarks
    bi = survey.benchmark_index()
    s = np.array([bi[a.station] for a in survey.alignments], dtype=np.int64)
    t = np.array([bi[a.target] for a in survey.alignments], dtype=np.int64)
    k = np.asarray(geo.grid_scale, dtype=float)[:len(s)]
    length = (np.hypot(bm.E[t] - bm.E[s], bm.N[t] - bm.N[s]) / k).tolist()
    cols = zip(survey.alignments, bm.E[s].tolist(), bm.E[t].tolist(), bm.N[s].tolist(),
               bm.N[t].tolist(), length, np.asarray(geo.azimuth)[:len(s)].tolist(),
               k.tolist(), np.asarray(corrected)[:len(s)].tolist(),
               np.asarray(sigma)[:len(s), 0].tolist(), np.asarray(sigma)[:len(s), 1].tolist(),
               survey.plates, np.asarray(alpha)[:len(s)].tolist())
    return [dict(
        id=a.id, profile=a.profile, station=a.station, target=a.target,
        controls=list(a.controls), E=(es, et), N=(ns, nt), length_m=ln, azimuth_deg=az,
        grid_scale=kk, orientation="corrected" if cor else "uncorrected",
        sigma_px_mm=sx, sigma_pz_mm=sz, plates=pl.tolist(),
        instrument_height_m=a.instrument_height_m,
        instrument_height_change_mm=a.instrument_height_change_mm,
        focal_length_change_mm=a.focal_length_change_mm, current_azimuth_change_rad=al)
        for a, es, et, ns, nt, ln, az, kk, cor, sx, sz, pl, al in cols]


def _profile_meta(survey, geo, bm):
    """Per profile: its common line, its ends, grid azimuth and lengths."""
    bi = survey.benchmark_index()
    i0 = np.array([bi[p.common_line[0]] for p in survey.profiles], dtype=np.int64)
    i1 = np.array([bi[p.common_line[1]] for p in survey.profiles], dtype=np.int64)
    dE, dN = bm.E[i1] - bm.E[i0], bm.N[i1] - bm.N[i0]
    grid = np.hypot(dE, dN)
    cols = zip(survey.profiles, bm.E[i0].tolist(), bm.E[i1].tolist(), bm.N[i0].tolist(),
               bm.N[i1].tolist(), frames.grid_azimuth(dE, dN).tolist(),
               (grid / _profile_scales(survey, geo)).tolist(), grid.tolist())
    return [dict(id=p.id, common_line=list(p.common_line), E=(e0, e1), N=(n0, n1),
                 azimuth_deg=az, length_m=ln, grid_length_m=gl)
            for p, e0, e1, n0, n1, az, ln, gl in cols]


def geodetic_only_results(survey, grid_scale=1.0):
    """Results of a survey without photogrammetry: geodetic shifts in all frames."""
    geo = Geometry()
    geo.grid_scale = np.atleast_1d(np.asarray(grid_scale, dtype=float))
    geo.azimuth = np.zeros(0)
    geo.shift = geo.shift_m = np.zeros((0, 3))
    z = np.zeros(0)
    e = np.zeros(0, dtype=np.int64)
    return Results.assemble(
        survey, geo, method="geodetic", gb=e, dX=z, dZ=z, m_dX=z, m_dZ=z, ci_dX=z, ci_dZ=z,
        mp_dX=z, mp_dZ=z, n_plates=e, n_rejected=e, corrected=np.zeros(0, bool),
        sigma_pointing=np.zeros((0, 2)), alpha=z, plates={}, warnings=[])
