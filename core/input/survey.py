"""The survey model: one validated structure for the CLI, the layers and the plugin.

A survey is built once, from a ``survey.toml`` with its CSV tables
(:func:`read_survey`) or from a metadata dict and :class:`~.tables.RawTable`
objects made from QGIS layers (:func:`build_survey`).  Validation happens here
and nowhere else; the reduction then works on integer codes and float arrays
only.

Index conventions used throughout the package
---------------------------------------------
* ``benchmarks``: row ``b`` of the benchmarks table.
* *alignment point* ``g``: a (partial alignment, point) pair for every point
  pointed on that alignment's plates: its target O first, then its controls,
  then its photographed benchmarks.  ``survey.ap_*`` arrays are indexed by g.
* *plate index* ``k``: position of a plate number in the sorted plate list of
  its alignment, ``0 .. n_plates - 1``.
"""

import os

import numpy as np

from .model import (ROLE_BENCHMARK, ROLE_CONTROL, ROLE_TARGET, FORMATS, METHODS, Alignment,
                    Benchmarks, Geodetic, Pointings, Profile, Survey, Taping)
from .survey_file import Meta, TomlText, get_value, iso_date, load_toml
from .tables import groups, groups_of, read_csv_table

__all__ = ["read_survey", "build_survey"]


def read_survey(path):
    """Read and validate a ``profileshift/1`` survey.

    Parameters
    ----------
    path : str or path-like
        The ``survey.toml``; table paths in it are relative to its folder.

    Returns
    -------
    Survey

    Raises
    ------
    SurveyError
        On any bad input, with file, row/line and column/key.
    """
    path = os.fspath(path)
    name = os.path.basename(path)
    data, text = load_toml(path)
    meta = Meta(data, name, TomlText(path, text))
    base = os.path.dirname(os.path.abspath(path))
    tables_d = data.get("tables")
    if not isinstance(tables_d, dict):
        raise meta.error("missing section [tables] naming benchmarks, geodetic, taping "
                         "and parallaxes", None, label="tables")
    tables, table_paths = {}, {}
    photogrammetric = bool(data.get("alignment"))
    images = None
    for key in ("benchmarks", "geodetic", "taping", "parallaxes"):
        if key == "parallaxes" and key not in tables_d and "images" in tables_d:
            from .images import read_image_tables   # the plates as images: measured later
            images = read_image_tables(meta, data, base, tables_d, tables)
            table_paths.update(images.paths)
            continue
        if key not in tables_d and not photogrammetric and key in ("taping", "parallaxes"):
            continue   # a geodetic-only survey needs no taping or parallaxes
        rel = get_value(meta, tables_d, key, str, "tables")
        p = os.path.normpath(os.path.join(base, rel))
        table_paths[key] = p
        if not os.path.isfile(p):
            raise meta.error(f"table file '{rel}' not found (looked in {base})", key, "tables")
        tables[key] = read_csv_table(p, rel)
    survey = build_survey(data, tables, source=path, meta=meta)
    survey.table_names = {k: t.name for k, t in tables.items()}
    survey.options["table_paths"] = table_paths
    if images is not None:
        survey.options["images"] = images
    return survey


def build_survey(data, tables, source="", meta=None):
    """Validate metadata and tables into a :class:`Survey`.

    Parameters
    ----------
    data : dict
        The survey metadata with the structure of ``survey.toml`` (the plugin
        builds it from its parameters and the alignments table).
    tables : dict of RawTable
        Keys ``benchmarks``, ``geodetic``, ``taping``, ``parallaxes``.
    source : str
        Name of the survey used in messages.
    """
    meta = meta or Meta(data, os.path.basename(source) or "survey", None)
    fmt = data.get("format", "profileshift/1")
    if fmt == "profileshift/2":
        raise meta.error("this is a multi-epoch survey (format profileshift/2): reduce it "
                         "with 'profileshift epochs'", "format")
    if fmt not in FORMATS:
        raise meta.error(f"unknown format {fmt!r}: expected one of {', '.join(FORMATS)}",
                         "format")
    name = str(data.get("name", "") or os.path.basename(source))
    crs = get_value(meta, data, "crs", str)
    epochs_d = data.get("epochs")
    if not isinstance(epochs_d, dict):
        raise meta.error("missing section [epochs] with reference and current dates", None,
                         label="epochs")
    epochs = (iso_date(meta, epochs_d, "reference"), iso_date(meta, epochs_d, "current"))
    if epochs[1] <= epochs[0]:
        raise meta.error(f"the current epoch {epochs[1]} must be later than the reference "
                         f"{epochs[0]}", "current", "epochs")
    cam = data.get("camera")
    if not isinstance(cam, dict):
        raise meta.error("missing section [camera] with focal_length_mm", None, label="camera")
    f = get_value(meta, cam, "focal_length_mm", float, "camera")
    if not f > 0:
        raise meta.error(f"focal_length_mm must be positive, got {f}", "focal_length_mm",
                         "camera")
    opts = data.get("options", {}) or {}
    tol = get_value(meta, opts, "pass_tolerance_mm", float, "options", default=0.015)
    if not tol > 0:
        raise meta.error(f"pass_tolerance_mm must be positive, got {tol}",
                         "pass_tolerance_mm", "options")
    method = opts.get("method", "rigorous")
    if method not in METHODS:
        raise meta.error(f"method must be one of {', '.join(METHODS)}, got {method!r}",
                         "method", "options")

    # ---- benchmarks ------------------------------------------------------
    bt = tables["benchmarks"]
    bt.require("id", "profile", "alignment", "E_m", "N_m", "H_m")
    ids = bt.strings("id")
    bindex = _no_dupes(bt, ids, "duplicate benchmark id")
    bm = Benchmarks(ids, bt.strings("profile"), bt.strings("alignment", required=False),
                    bt.floats("E_m"), bt.floats("N_m"), bt.floats("H_m"),
                    bt.extra_columns({"id", "profile", "alignment", "E_m", "N_m", "H_m"}),
                    bt.row_numbers)

    # ---- profiles and alignments ----------------------------------------
    prof_list = data.get("profile", [])
    if not isinstance(prof_list, list) or not prof_list:
        raise meta.error("expected at least one [[profile]]", None, label="profile")
    profiles = []
    for j, p in enumerate(prof_list):
        pid = get_value(meta, p, "id", str, "profile", j)
        members = np.flatnonzero(bm.profile == pid)
        if not members.size:
            raise meta.error(f"profile '{pid}' has no benchmarks in "
                             f"{bt.name}", "id", "profile", j)
        cl = p.get("common_line")
        if cl is None:
            cl = (ids[members[0]], ids[members[-1]])
        else:
            cl = get_value(meta, p, "common_line", list, "profile", j)
            if len(cl) != 2 or cl[0] == cl[1]:
                raise meta.error("common_line must name two different benchmarks",
                                 "common_line", "profile", j)
            for c in cl:
                if c not in bindex:
                    raise meta.error(f"common_line benchmark '{c}' is not in {bt.name}",
                                     "common_line", "profile", j)
        profiles.append(Profile(pid, tuple(cl)))
    prof_ids = [p.id for p in profiles]
    for pid, where in groups(bm.profile):
        if pid not in prof_ids:
            raise bt.error(f"profile '{pid}' is not declared in the survey's [[profile]] "
                           f"list ({', '.join(prof_ids)})", where[0], "profile")

    al_list = data.get("alignment", [])
    if not isinstance(al_list, list):
        raise meta.error("expected [[alignment]] tables", None, label="alignment")
    alignments = []
    for j, a in enumerate(al_list):
        aid = get_value(meta, a, "id", str, "alignment", j)
        if aid in [x.id for x in alignments]:
            raise meta.error(f"duplicate alignment id '{aid}'", "id", "alignment", j)
        prof = get_value(meta, a, "profile", str, "alignment", j)
        if prof not in prof_ids:
            raise meta.error(f"unknown profile '{prof}'", "profile", "alignment", j)
        st = get_value(meta, a, "station", str, "alignment", j)
        tg = get_value(meta, a, "target", str, "alignment", j)
        for key, v in (("station", st), ("target", tg)):
            if v not in bindex:
                raise meta.error(f"{key} '{v}' is not in {bt.name}", key, "alignment", j)
        if st == tg:
            raise meta.error(f"station and target are both '{st}': an alignment needs two "
                             "different benchmarks", "target", "alignment", j)
        ctl = get_value(meta, a, "controls", list, "alignment", j, default=[], required=False)
        for c in ctl:
            if c not in bindex:
                raise meta.error(f"control '{c}' is not in {bt.name}", "controls",
                                 "alignment", j)
            if c in (st, tg):
                raise meta.error(f"control '{c}' is the station or the target of the "
                                 "alignment", "controls", "alignment", j)
        if len(set(ctl)) != len(ctl):
            raise meta.error("a control is listed twice", "controls", "alignment", j)
        h = get_value(meta, a, "instrument_height_m", float, "alignment", j)
        dh = get_value(meta, a, "instrument_height_change_mm", float, "alignment", j, default=0.0)
        df = get_value(meta, a, "focal_length_change_mm", float, "alignment", j, default=0.0,
                  required=False)
        if not 0.0 <= h <= 10.0:
            raise meta.error(f"instrument_height_m must be the height of the projection "
                             f"centre above the station mark, 0 to 10 m; got {h}",
                             "instrument_height_m", "alignment", j)
        if not -2000.0 <= dh <= 2000.0 or h + dh / 1000.0 < 0.0:
            raise meta.error(f"instrument_height_change_mm {dh} would put the current "
                             f"projection centre {h + dh / 1000.0:.3f} m above the mark: "
                             "expected a change of at most 2 m that keeps it above the mark",
                             "instrument_height_change_mm", "alignment", j)
        if not abs(df) <= 0.01 * f:
            raise meta.error(f"focal_length_change_mm {df} is more than 1 % of the focal "
                             f"length {f} mm: a change of f between series is a fraction of a "
                             "millimetre", "focal_length_change_mm", "alignment", j)
        alignments.append(Alignment(aid, prof, st, tg, tuple(ctl), h, dh, df))
    al_index = {a.id: j for j, a in enumerate(alignments)}
    for aid, where in groups(bm.alignment):
        if aid and aid not in al_index:
            raise bt.error(f"alignment '{aid}' is not declared in the survey's "
                           f"[[alignment]] list ({', '.join(al_index)})", where[0], "alignment")
    for j, a in enumerate(alignments):
        for c in a.controls:
            if bm.alignment[bindex[c]] != a.id:
                raise bt.error(f"control '{c}' of alignment {a.id} must be photographed "
                               f"in it: expected '{a.id}' in its alignment column",
                               bindex[c], "alignment")

    # ---- alignment points ------------------------------------------------
    ap_a, ap_b, ap_r = [], [], []
    # benchmarks grouped by their alignment column, once
    b_order = np.argsort(bm.alignment.astype(str), kind="stable")
    b_sorted = bm.alignment[b_order].astype(str)
    for j, a in enumerate(alignments):
        ap_a.append([j]); ap_b.append([bindex[a.target]]); ap_r.append([ROLE_TARGET])
        cb = [bindex[c] for c in a.controls]
        ap_a.append([j] * len(cb)); ap_b.append(cb); ap_r.append([ROLE_CONTROL] * len(cb))
        lo, hi = np.searchsorted(b_sorted, a.id, "left"), np.searchsorted(b_sorted, a.id, "right")
        mine = np.sort(b_order[lo:hi])
        mine = mine[~np.isin(mine, cb)]
        for special in (a.station, a.target):
            hit = np.flatnonzero(mine == bindex[special])
            if hit.size:
                raise bt.error(f"'{special}' is the station or target of {a.id}; leave "
                               "its alignment column empty", int(mine[hit[0]]), "alignment")
        ap_a.append(np.full(mine.size, j)); ap_b.append(mine)
        ap_r.append(np.full(mine.size, ROLE_BENCHMARK))
    ap_a, ap_b, ap_r = (np.concatenate([np.asarray(x, dtype=np.int64) for x in v])
                        if v else np.zeros(0, np.int64) for v in (ap_a, ap_b, ap_r))

    # ---- geodetic --------------------------------------------------------
    gt = tables["geodetic"]
    gt.require("id", "dE_mm", "dN_mm", "dH_mm", "m_plan_mm", "m_H_mm")
    g_ids = gt.strings("id")
    g_b = _lookup(gt, g_ids, bindex, bt.name)
    _no_dupes(gt, g_ids)
    geo = Geodetic(g_b, gt.floats("dE_mm"), gt.floats("dN_mm"), gt.floats("dH_mm"),
                   gt.floats("m_plan_mm"), gt.floats("m_H_mm"))
    for col, arr in (("m_plan_mm", geo.m_plan), ("m_H_mm", geo.m_H)):
        bad = np.flatnonzero(arr < 0)
        if bad.size:
            raise gt.error("a standard error cannot be negative", bad[0], col)
    have_geo = set(g_ids)
    for j, a in enumerate(alignments):
        for key, v in (("station", a.station), ("target", a.target)):
            if v not in have_geo:
                raise meta.error(f"{key} '{v}' of {a.id} has no shift in {gt.name} (give "
                                 "zeros if it is stable)", key, "alignment", j)
        for c in a.controls:
            if c not in have_geo:
                raise meta.error(f"control '{c}' of {a.id} has no shift in {gt.name}",
                                 "controls", "alignment", j)

    if not alignments:
        e = np.zeros(0, dtype=np.int64)
        z = np.zeros(0)
        empty_p = Pointings(e, e, np.zeros(0, bool), z, z, z, z, e)
        return Survey(name, crs, epochs, f, tuple(profiles), (), bm, geo, Taping(e, z, z),
                      empty_p, tol, method, (), e, e, e, source=str(source),
                      table_names={k: t.name for k, t in tables.items()}, options=dict(opts))

    # ---- taping ----------------------------------------------------------
    tt = tables["taping"]
    tt.require("id", "d_along_mm")
    t_ids = tt.strings("id")
    t_b = _lookup(tt, t_ids, bindex, bt.name)
    _no_dupes(tt, t_ids)
    tap = Taping(t_b, tt.floats("d_along_mm"), tt.floats("m_along_mm", required=False,
                                                           allow_empty=True))
    bad = np.flatnonzero(tap.m_along < 0)
    if bad.size:
        raise tt.error("a standard error cannot be negative", bad[0], "m_along_mm")
    tapped = np.zeros(len(ids), dtype=bool)
    tapped[t_b] = True
    untaped = ap_b[(ap_r == ROLE_BENCHMARK) & ~tapped[ap_b]]
    if untaped.size:
        b = int(untaped[0])
        raise bt.error(f"benchmark '{ids[b]}' has no along-line shift in {tt.name}", b, "id")

    # ---- parallaxes ------------------------------------------------------
    pt = tables["parallaxes"]
    pt.require("alignment", "plate", "id", "pass", "px_mm", "pz_mm")
    # codes of the few distinct values (a bulk-read table has them already)
    p_al = pt.factorized("alignment")
    id_uniq, id_code = pt.factorized("id")
    p_pass = pt.factorized("pass")
    plate = pt.ints("plate")
    px, pz = pt.floats("px_mm"), pt.floats("pz_mm")
    x = pt.floats("x_mm", required=False, allow_empty=True)
    z = pt.floats("z_mm", required=False, allow_empty=True)
    n = len(pt)
    a_code = np.empty(n, dtype=np.int64)
    g_code = np.empty(n, dtype=np.int64)
    # codes by dictionary look-up over the distinct values only
    for val, where in groups_of(*p_al):
        if val not in al_index:
            raise pt.error(f"unknown alignment '{val}' (declared: {', '.join(al_index)})",
                           where[0], "alignment")
        a_code[where] = al_index[val]
    upass = {"F": True, "B": False, "f": True, "b": False}
    fwd = np.empty(n, dtype=bool)
    for val, where in groups_of(*p_pass):
        if val not in upass:
            raise pt.error(f"pass must be F (forward) or B (backward), got {val!r}",
                           where[0], "pass")
        fwd[where] = upass[val]
    # (alignment, benchmark) of each pointing -> its alignment point, by codes
    b_of = np.empty(len(id_uniq), dtype=np.int64)
    for u, bid in enumerate(id_uniq):
        b = bindex.get(bid)
        if b is None:
            raise pt.error(f"benchmark '{bid}' is not in {bt.name}",
                           int(np.argmax(id_code == u)), "id")
        b_of[u] = b
    nb = len(ids)
    g_key = ap_a * nb + ap_b
    g_sort = np.argsort(g_key, kind="stable")
    key = a_code * nb + b_of[id_code]
    pos = np.minimum(np.searchsorted(g_key[g_sort], key), max(len(g_key) - 1, 0))
    found = g_key[g_sort][pos] == key if len(g_key) else np.zeros(n, bool)
    if not found.all():
        i = int(np.argmin(found))
        aid, bid = alignments[a_code[i]].id, id_uniq[id_code[i]]
        raise pt.error(f"'{bid}' is neither the target, a control nor a photographed "
                       f"benchmark of {aid} (station {alignments[a_code[i]].station} is not "
                       "pointed)", i, "id")
    g_code[:] = g_sort[pos]
    plates = []
    k_code = np.empty(n, dtype=np.int64)
    for j, a in enumerate(alignments):
        sel = np.flatnonzero(a_code == j)
        pn, inv = np.unique(plate[sel], return_inverse=True)
        k_code[sel] = inv
        if len(pn) < 2:
            raise meta.error(f"alignment {a.id} has {len(pn)} plate(s) in {pt.name}: at least "
                             "two are needed for the precision of the plate mean", "id",
                             "alignment", j)
        plates.append(pn)
        # every plate has the target; every point of the alignment has pointings
        gs = np.flatnonzero(ap_a == j)
        seen_gk = np.zeros((len(gs), len(pn)), dtype=bool)
        local = np.searchsorted(gs, g_code[sel])
        seen_gk[local, inv] = True
        miss_o = np.flatnonzero(~seen_gk[0])
        if miss_o.size:
            first = sel[inv == miss_o[0]][0]
            raise pt.error(f"plate {pn[miss_o[0]]} of {a.id} has no pointing on the target "
                           f"'{a.target}' (the origin of image coordinates)", first, "id")
        for li in np.flatnonzero(~seen_gk.any(axis=1)):
            b = ap_b[gs[li]]
            what = "control" if ap_r[gs[li]] == ROLE_CONTROL else "benchmark"
            raise bt.error(f"{what} '{ids[b]}' is photographed in {a.id} but has no pointings "
                           f"in {pt.name}", b, "alignment")
    P = max(len(p) for p in plates)
    poi = Pointings(g_code, k_code, fwd, x, z, px, pz, pt.row_numbers,
                    (g_code * P + k_code) * 2 + (~fwd))
    return Survey(name, crs, epochs, f, tuple(profiles), tuple(alignments), bm, geo, tap, poi,
                  tol, method, tuple(plates), ap_a, ap_b, ap_r, source=str(source),
                  table_names={k: t.name for k, t in tables.items()}, options=dict(opts))


def _lookup(table, ids, bindex, bname):
    out = np.empty(len(ids), dtype=np.int64)
    for i, v in enumerate(ids):
        if v not in bindex:
            raise table.error(f"benchmark '{v}' is not in {bname}", i, "id")
        out[i] = bindex[v]
    return out


def _no_dupes(table, ids, what="duplicate row for benchmark"):
    """{id: record index}; SurveyError at the second occurrence of an id."""
    values = ids.tolist() if isinstance(ids, np.ndarray) else list(ids)
    seen = dict(zip(values, range(len(values))))   # the last index of each id
    if len(seen) == len(values):
        return seen
    seen = {}
    for i, v in enumerate(values):
        if v in seen:
            raise table.error(f"{what} '{v}' (first at row "
                              f"{table.row_numbers[seen[v]]})", i, "id")
        seen[v] = i
    return seen
