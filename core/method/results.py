"""One result structure for the CSV, the layers, the pictures and the plugin.

:class:`Results` holds ordered columns (numpy arrays, one row per benchmark)
and a ``meta`` dict with the lineage: survey, epochs, CRS, method, and per
alignment its station, target, controls, orientation status, pointing
precision and end points; per profile its common line.  Writers (CSV here,
layers in :mod:`.layers`) only read it.
"""

import csv
import io
import math

import numpy as np

from . import frames
from .geometry import Geometry
from ..input.model import ROLE_BENCHMARK, ROLE_CONTROL, ROLE_TARGET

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
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        names = self.names
        w.writerow(names)
        cols = [self.columns[n] for n in names]
        fmt = []
        for n, c in zip(names, cols):
            if n in INT_COLUMNS:
                fmt.append(lambda v: str(int(v)))
            elif c.dtype.kind == "f":
                fmt.append(lambda v, d=decimals: _fmt_float(v, d))
            else:
                fmt.append(str)
        for i in range(len(self)):
            w.writerow([fm(c[i]) for fm, c in zip(fmt, cols)])
        return buf.getvalue()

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
        nb = len(bm)
        ga, gbm, role = survey.ap_alignment, survey.ap_benchmark, survey.ap_role
        aids = [a.id for a in survey.alignments]
        out = _empty(nb)
        out["id"][:] = bm.id
        out["profile"][:] = bm.profile
        out["E_m"][:], out["N_m"][:], out["H_m"][:] = bm.E, bm.N, bm.H
        out["method"][:] = method

        # frame of each benchmark row: photographed -> its alignment; else first where
        # it is station or target
        frame_a = np.full(nb, -1)
        rolename = np.full(nb, "geodetic", dtype=object)
        bi = survey.benchmark_index()
        for j, a in reversed(list(enumerate(survey.alignments))):
            frame_a[bi[a.target]] = j
            rolename[bi[a.target]] = "target"
        for j, a in reversed(list(enumerate(survey.alignments))):
            frame_a[bi[a.station]] = j
            rolename[bi[a.station]] = "station"
        photographed = role != ROLE_TARGET
        frame_a[gbm[photographed]] = ga[photographed]
        rolename[gbm[role == ROLE_CONTROL]] = "control"
        rolename[gbm[role == ROLE_BENCHMARK]] = "benchmark"
        out["role"][:] = rolename
        out["alignment"][:] = np.array(aids + [""], dtype=object)[frame_a]
        k_all = np.append(geo.grid_scale, geo.grid_scale[0] if len(geo.grid_scale) else 1.0)
        k_row = k_all[np.where(frame_a >= 0, frame_a, -1)]
        az_row = np.append(geo.azimuth, np.nan)[np.where(frame_a >= 0, frame_a, -1)]

        # geodetic rows: stations, targets, controls (and any other benchmark with a shift)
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
        # geodetic rows: their errors are a-priori ones (m_* is for plates and passes)
        for c in ("mp_dX_mm", "m_along_mm"):
            out[c][rows] = g.m_plan[gi] / kk
        for c in ("mp_dZ_mm", "m_dH_mm"):
            out[c][rows] = g.m_H[gi]
        out["cov_EE_mm2"][rows] = g.m_plan[gi] ** 2
        out["cov_NN_mm2"][rows] = g.m_plan[gi] ** 2
        out["cov_EN_mm2"][rows] = 0.0
        out["orientation"][rows] = "geodetic"

        # photographed benchmarks
        b = gbm[gb]
        a_b = ga[gb]
        along = geo.shift[gb, 1] if d_along is None else np.asarray(d_along, float)
        m_al = geo.shift_m[gb, 1] if m_along is None else np.asarray(m_along, float)
        out["dX_mm"][b], out["dZ_mm"][b] = dX, dZ
        out["d_along_mm"][b] = along
        out["m_dX_mm"][b], out["m_dZ_mm"][b] = m_dX, m_dZ
        out["ci_dX_mm"][b], out["ci_dZ_mm"][b] = ci_dX, ci_dZ
        out["mp_dX_mm"][b], out["mp_dZ_mm"][b] = mp_dX, mp_dZ
        out["m_along_mm"][b] = m_al
        out["m_dH_mm"][b] = mp_dZ
        out["n_plates"][b] = n_plates
        out["n_rejected"][b] = n_rejected
        out["orientation"][b] = np.array(["uncorrected", "corrected"], dtype=object)[
            corrected[a_b].astype(np.intp)]
        dE, dN, dH = frames.shift_alignment2map(dX, along, dZ, geo.azimuth[a_b],
                                                geo.grid_scale[a_b])
        out["dE_mm"][b], out["dN_mm"][b], out["dH_mm"][b] = dE, dN, dH
        # horizontal covariance: across mp_dX, along m_along, rotated into the map (grid)
        aE, aN, rE, rN = frames.axes_from_azimuth(geo.azimuth[a_b])
        kb = geo.grid_scale[a_b]
        if cov is None:
            vX, vY = mp_dX ** 2, geo.shift_m[gb, 1] ** 2
            out["cov_EE_mm2"][b] = kb ** 2 * (vX * rE * rE + vY * aE * aE)
            out["cov_NN_mm2"][b] = kb ** 2 * (vX * rN * rN + vY * aN * aN)
            out["cov_EN_mm2"][b] = kb ** 2 * (vX * rE * rN + vY * aE * aN)

        _common_and_magnitudes(survey, out, k_row)
        if cov is not None:
            _covariance_columns(survey, out, b, np.asarray(cov, float), geo.azimuth[a_b], kb,
                                rows, g, gi, kk, k_row)
        meta = _meta(survey, geo, method, corrected, sigma_pointing, alpha, plates, warnings)
        for j, extra in enumerate(alignment_meta or []):
            meta["alignments"][j].update(extra)
        for name, col in bm.extra.items():
            if name not in out:
                out[name] = col
        meta["extra_columns"] = [n for n in bm.extra if n in out]
        return cls(out, meta, plates)


def _fmt_float(v, decimals):
    if not math.isfinite(v):
        return ""
    s = f"{v:.{decimals}f}"
    return s[1:] if s.startswith("-") and float(s) == 0.0 else s    # no "-0.0000"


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


def _common_and_magnitudes(survey, out, k_row):
    bm = survey.benchmarks
    bi = survey.benchmark_index()
    for p in survey.profiles:
        sel = bm.profile == p.id
        i0, i1 = bi[p.common_line[0]], bi[p.common_line[1]]
        az = frames.grid_azimuth(bm.E[i1] - bm.E[i0], bm.N[i1] - bm.N[i0])
        k = k_row[sel]
        X, Y, _ = frames.map2alignment(bm.E[sel], bm.N[sel], bm.H[sel], bm.E[i0], bm.N[i0],
                                       bm.H[i0], az, k)
        out["chainage_m"][sel], out["offset_m"][sel] = Y, X
        dXc, dYc, _ = frames.shift_map2alignment(out["dE_mm"][sel], out["dN_mm"][sel],
                                                 out["dH_mm"][sel], az, k)
        out["d_across_common_mm"][sel] = dXc
        out["d_along_common_mm"][sel] = dYc
    out["d_horizontal_mm"][:] = np.hypot(out["dE_mm"], out["dN_mm"])
    out["azimuth_deg"][:] = frames.grid_azimuth(out["dE_mm"], out["dN_mm"])


COVARIANCE_COLUMNS = [
    "c_XX_mm2", "c_XY_mm2", "c_XZ_mm2", "c_YY_mm2", "c_YZ_mm2", "c_ZZ_mm2",
    "cov_HH_mm2", "cov_EH_mm2", "cov_NH_mm2",
    "c_across_common_mm2", "c_across_along_common_mm2", "c_along_common_mm2",
]


def _covariance_columns(survey, out, b, cov, az_b, kb, rows, g, gi, kk, k_row):
    """Full covariances: alignment frame (X across, Y along, Z up, ground), map (grid),
    common line (ground).  Geodetic rows get their diagonal geodetic covariance."""
    nb = len(out["id"])
    for c in COVARIANCE_COLUMNS:
        out[c] = np.full(nb, np.nan)
    for c, (i, j) in zip(COVARIANCE_COLUMNS[:6], [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2),
                                                  (2, 2)]):
        out[c][b] = cov[:, i, j]
    aE, aN, rE, rN = frames.axes_from_azimuth(az_b)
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
    # geodetic rows (stations, targets, controls): diagonal, plan isotropic
    out["cov_HH_mm2"][rows] = g.m_H[gi] ** 2
    out["cov_EH_mm2"][rows] = 0.0
    out["cov_NH_mm2"][rows] = 0.0
    # common line: map (grid) -> common frame (ground), per profile
    bm = survey.benchmarks
    bi = survey.benchmark_index()
    for p in survey.profiles:
        sel = np.flatnonzero(bm.profile == p.id)
        i0, i1 = bi[p.common_line[0]], bi[p.common_line[1]]
        az = frames.grid_azimuth(bm.E[i1] - bm.E[i0], bm.N[i1] - bm.N[i0])
        cE, cN, qE, qN = frames.axes_from_azimuth(az)
        k = k_row[sel]
        ee, en, nn = (out["cov_EE_mm2"][sel], out["cov_EN_mm2"][sel],
                      out["cov_NN_mm2"][sel])
        # across = (dE qE + dN qN)/k, along = (dE cE + dN cN)/k
        out["c_across_common_mm2"][sel] = (qE * qE * ee + 2 * qE * qN * en + qN * qN * nn) / k ** 2
        out["c_along_common_mm2"][sel] = (cE * cE * ee + 2 * cE * cN * en + cN * cN * nn) / k ** 2
        out["c_across_along_common_mm2"][sel] = (qE * cE * ee + (qE * cN + qN * cE) * en
                                                 + qN * cN * nn) / k ** 2


def _profile_scale(survey, geo, pid):
    """Grid factor of a profile: the mean of its alignments' (1 without alignments)."""
    k = [geo.grid_scale[j] for j, a in enumerate(survey.alignments) if a.profile == pid]
    if not k:
        k = list(np.atleast_1d(geo.grid_scale)[:1]) or [1.0]
    return float(np.mean(k))


def _meta(survey, geo, method, corrected, sigma, alpha, plates, warnings):
    bm = survey.benchmarks
    bi = survey.benchmark_index()
    al = []
    for j, a in enumerate(survey.alignments):
        s, t = bi[a.station], bi[a.target]
        al.append(dict(
            id=a.id, profile=a.profile, station=a.station, target=a.target,
            controls=list(a.controls), E=(float(bm.E[s]), float(bm.E[t])),
            N=(float(bm.N[s]), float(bm.N[t])), length_m=float(np.hypot(
                bm.E[t] - bm.E[s], bm.N[t] - bm.N[s]) / geo.grid_scale[j]),
            azimuth_deg=float(geo.azimuth[j]), grid_scale=float(geo.grid_scale[j]),
            orientation="corrected" if corrected[j] else "uncorrected",
            sigma_px_mm=float(sigma[j, 0]), sigma_pz_mm=float(sigma[j, 1]),
            plates=[int(p) for p in survey.plates[j]],
            instrument_height_m=a.instrument_height_m,
            instrument_height_change_mm=a.instrument_height_change_mm,
            focal_length_change_mm=a.focal_length_change_mm,
            current_azimuth_change_rad=float(alpha[j])))
    pr = []
    for p in survey.profiles:
        i0, i1 = bi[p.common_line[0]], bi[p.common_line[1]]
        pr.append(dict(id=p.id, common_line=list(p.common_line),
                       E=(float(bm.E[i0]), float(bm.E[i1])), N=(float(bm.N[i0]), float(bm.N[i1])),
                       azimuth_deg=float(frames.grid_azimuth(bm.E[i1] - bm.E[i0],
                                                             bm.N[i1] - bm.N[i0])),
                       length_m=float(np.hypot(bm.E[i1] - bm.E[i0], bm.N[i1] - bm.N[i0])
                                      / _profile_scale(survey, geo, p.id)),
                       grid_length_m=float(np.hypot(bm.E[i1] - bm.E[i0],
                                                    bm.N[i1] - bm.N[i0]))))
    return dict(survey=survey.name, source=survey.source, crs=survey.crs,
                epochs=list(survey.epochs), method=method,
                focal_length_mm=survey.focal_length_mm,
                pass_tolerance_mm=survey.pass_tolerance_mm, alignments=al, profiles=pr,
                warnings=list(warnings))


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
