"""Many survey series, the input side: format ``profileshift/2`` read, checked and split.

A version 2 survey lists its series (epochs) and gives every table row the
epoch it belongs to.  :func:`build_epoch_survey` validates it and SPLITS it
into epoch pairs, each an ordinary version 1 survey (metadata dict +
:class:`~.tables.RawTable` objects) that goes through
:func:`.survey.build_survey` unchanged: the reference epoch against every later
epoch (*direct* pairs) and the previous epoch against each epoch (*previous*
pairs) where the record holds such plates.  docs/epochs.md states the format.
The reduction of the pairs is :mod:`..method.epochs`.
"""

import datetime as _dt
import math
import os
from dataclasses import dataclass, field

import numpy as np

from .errors import SurveyError
from .survey import build_survey, read_survey
from .survey_file import Meta, TomlText, get_value, load_toml
from .tables import RawTable, groups, read_csv_table

__all__ = ["FORMAT", "EpochSurvey", "Pair", "read_epoch_survey", "build_epoch_survey",
           "decimal_year", "label_pair_error"]

FORMAT = "profileshift/2"
V2_TABLES = ("benchmarks", "geodetic", "taping", "parallaxes")
PER_EPOCH_KEYS = ("instrument_height_change_mm", "focal_length_change_mm")


@dataclass
class Pair:
    """One epoch pair, reduced as a version 1 survey."""
    reference: str            # epoch id of the reference plates / shifts
    current: str
    kind: str                 # "direct" (survey reference -> current) or "previous"
    survey: object            # survey.Survey


@dataclass
class EpochSurvey:
    """A validated ``profileshift/2`` survey, split into epoch pairs.

    ``epochs`` are ``(id, ISO date)`` in date order; ``reference`` is the id of
    the reference epoch; ``pairs`` the buildable pairs; ``ref_sigma`` maps a
    benchmark id to the standard errors ``(plan, height)`` of its reference
    epoch (from geodetic rows of the reference epoch, see docs/epochs.md).
    """
    name: str
    crs: str
    epochs: tuple
    reference: str
    pairs: list
    benchmarks: object        # survey.Benchmarks of the reference epoch
    profiles: tuple
    source: str = ""
    ref_sigma: dict = field(default_factory=dict)
    options: dict = field(default_factory=dict)
    table_paths: dict = field(default_factory=dict)

    @property
    def dates(self):
        return {e: d for e, d in self.epochs}

    def pair(self, reference, current):
        for p in self.pairs:
            if p.reference == reference and p.current == current:
                return p
        return None


def decimal_year(iso):
    """Decimal year of ISO date(s): year + elapsed days / days in that year."""
    def one(s):
        d = _dt.date.fromisoformat(str(s)[:10])
        y0 = _dt.date(d.year, 1, 1)
        n = (_dt.date(d.year + 1, 1, 1) - y0).days
        return d.year + (d - y0).days / n
    if isinstance(iso, (list, tuple, np.ndarray)):
        return np.array([one(s) for s in iso], dtype=float)
    return one(iso)


def read_epoch_survey(path):
    """Read a survey file of either format as an :class:`EpochSurvey`.

    A ``profileshift/1`` file becomes a two-epoch series (one direct pair),
    read by :func:`.survey.read_survey` unchanged.
    """
    path = os.fspath(path)
    data, text = load_toml(path)
    fmt = data.get("format", "profileshift/1")
    if fmt != FORMAT:
        s = read_survey(path)
        ep = (("reference", s.epochs[0]), ("current", s.epochs[1]))
        es = EpochSurvey(s.name, s.crs, ep, "reference", [Pair("reference", "current",
                         "direct", s)], s.benchmarks, s.profiles, source=path,
                         options=dict(s.options),
                         table_paths=dict(s.options.get("table_paths", {})))
        return es
    meta = Meta(data, os.path.basename(path), TomlText(path, text))
    base = os.path.dirname(os.path.abspath(path))
    tables_d = data.get("tables")
    if not isinstance(tables_d, dict):
        raise meta.error("missing section [tables] naming benchmarks, geodetic, taping "
                         "and parallaxes", None, label="tables")
    tables, paths = {}, {}
    photogrammetric = bool(data.get("alignment"))
    for key in V2_TABLES:
        if key not in tables_d and not photogrammetric and key in ("taping", "parallaxes"):
            continue
        rel = get_value(meta, tables_d, key, str, "tables")
        p = os.path.normpath(os.path.join(base, rel))
        if not os.path.isfile(p):
            raise meta.error(f"table file '{rel}' not found (looked in {base})", key, "tables")
        paths[key] = p
        tables[key] = read_csv_table(p, rel)
    es = build_epoch_survey(data, tables, source=path, meta=meta)
    es.table_paths = paths
    return es


class _PairMeta(Meta):
    """Errors of a pair's metadata point into the version 2 TOML."""

    def __init__(self, base, al_map, label):
        super().__init__(base.data, base.name, base.text)
        self.al_map = al_map
        self.label = label

    def error(self, message, key=None, section=None, index=0, label=None):
        if section == "alignment" and index < len(self.al_map):
            index = self.al_map[index]
        if section == "epochs":
            return SurveyError(f"{self.label}: {message}", self.name, None, "epoch")
        e = super().error(message, key, section, index, label)
        e.message = f"{self.label}: {e.message}"
        e.args = (str(e),)
        return e


def label_pair_error(e, label):
    """Prefix a SurveyError's message with the epoch pair it arose in (once)."""
    if not e.message.startswith(label):
        e.message = f"{label}: {e.message}"
        e.args = (str(e),)
    return e


def build_epoch_survey(data, tables, source="", meta=None):
    """Validate a ``profileshift/2`` survey (metadata dict + RawTables) and split it.

    Parameters
    ----------
    data : dict
        Metadata with the structure of a version 2 ``survey.toml``.
    tables : dict of RawTable
        ``benchmarks``, ``geodetic`` and (photogrammetric surveys) ``taping``,
        ``parallaxes``, each with an ``epoch`` column (optional in benchmarks).

    Returns
    -------
    EpochSurvey
    """
    meta = meta or Meta(data, os.path.basename(source) or "survey", None)
    if "epochs" in data:
        raise meta.error("a profileshift/2 survey lists its series as [[epoch]] tables "
                         "(id, date) and names reference_epoch; remove [epochs]", None,
                         label="epochs")
    # ---- epochs ------------------------------------------------------------
    ep_list = data.get("epoch")
    if not isinstance(ep_list, list) or len(ep_list) < 2:
        raise meta.error("expected at least two [[epoch]] tables with id and date", None,
                         label="epoch")
    epochs = []
    for j, e in enumerate(ep_list):
        eid = get_value(meta, e, "id", None, "epoch", j)
        if isinstance(eid, bool) or not isinstance(eid, (str, int)) or not str(eid).strip():
            raise meta.error(f"expected an epoch id (text), got {eid!r}", "id", "epoch", j)
        eid = str(eid).strip()
        if eid in [x[0] for x in epochs]:
            raise meta.error(f"duplicate epoch id '{eid}'", "id", "epoch", j)
        d = get_value(meta, e, "date", None, "epoch", j)
        try:
            iso = d.isoformat()[:10] if isinstance(d, _dt.date) else \
                _dt.date.fromisoformat(str(d)).isoformat()
        except ValueError:
            raise meta.error(f"expected an ISO date YYYY-MM-DD, got {d!r}", "date", "epoch",
                             j) from None
        if iso in [x[1] for x in epochs]:
            other = next(x[0] for x in epochs if x[1] == iso)
            raise meta.error(f"epochs '{other}' and '{eid}' have the same date {iso}",
                             "date", "epoch", j)
        epochs.append((eid, iso, j))
    epochs.sort(key=lambda x: x[1])
    ids = [x[0] for x in epochs]
    dates = {x[0]: x[1] for x in epochs}
    ref = data.get("reference_epoch", ids[0])
    ref = str(ref).strip()
    if ref not in dates:
        raise meta.error(f"reference_epoch '{ref}' is not an [[epoch]] id "
                         f"({', '.join(ids)})", "reference_epoch")
    later = [e for e in ids if dates[e] > dates[ref]]
    if not later:
        raise meta.error(f"no epoch is later than the reference epoch '{ref}'",
                         "reference_epoch")
    order = [ref] + later     # epochs before the reference are not used
    dropped = [e for e in ids if dates[e] < dates[ref]]

    # ---- per-epoch alignment values --------------------------------------
    al_list = data.get("alignment", []) or []
    if not isinstance(al_list, list):
        raise meta.error("expected [[alignment]] tables", None, label="alignment")
    per_epoch = []
    for j, a in enumerate(al_list):
        vals = {}
        for key in PER_EPOCH_KEYS:
            v = a.get(key, {}) if isinstance(a, dict) else {}
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                if len(order) != 2:
                    raise meta.error(f"{key} must give a value per epoch, e.g. "
                                     f"{{ {later[0]} = 165.3 }} (current minus reference "
                                     "epoch)", key, "alignment", j)
                v = {later[0]: float(v)}
            if not isinstance(v, dict):
                raise meta.error(f"expected an inline table epoch id -> number, got {v!r}",
                                 key, "alignment", j)
            out = {ref: 0.0}
            for eid, x in v.items():
                if eid not in dates:
                    raise meta.error(f"unknown epoch '{eid}' ({', '.join(ids)})", key,
                                     "alignment", j)
                if isinstance(x, bool) or not isinstance(x, (int, float)):
                    raise meta.error(f"expected a number for epoch '{eid}', got {x!r}", key,
                                     "alignment", j)
                if eid == ref and x != 0:
                    raise meta.error(f"the change at the reference epoch '{ref}' must be 0",
                                     key, "alignment", j)
                out[eid] = float(x)
            vals[key] = out
        per_epoch.append(vals)

    # ---- tables, split by epoch ------------------------------------------
    bt = tables["benchmarks"]
    if bt.has("epoch"):
        be = bt.strings("epoch", required=False)
        bad = np.flatnonzero((be != "") & (be != ref))
        if bad.size:
            raise bt.error(f"benchmark coordinates are those of the reference epoch '{ref}'; "
                           f"got '{be[bad[0]]}'", bad[0], "epoch")
    gt = tables["geodetic"]
    tt = tables.get("taping")
    pt = tables.get("parallaxes")
    photogrammetric = bool(al_list)
    if photogrammetric and (tt is None or pt is None):
        raise meta.error("a survey with [[alignment]] needs the taping and parallaxes "
                         "tables", None, label="tables")
    g_ep = _epoch_column(gt, dates)
    g_id = gt.strings("id") if gt.has("id") else gt.require("id")
    t_ep = _epoch_column(tt, dates) if tt is not None else None
    if pt is not None:
        p_ep = _epoch_column(pt, dates)
        p_ref = (pt.strings("reference_epoch", required=False) if pt.has("reference_epoch")
                 else np.array([""] * len(pt), dtype=object))
        p_ref = np.where(p_ref == "", ref, p_ref).astype(object)
        for i in range(len(pt)):
            r, c = p_ref[i], p_ep[i]
            if r not in dates:
                raise pt.error(f"unknown epoch '{r}' ({', '.join(ids)})", i, "reference_epoch")
            if dates[r] >= dates[c]:
                raise pt.error(f"the reference epoch '{r}' of a pointing must be earlier than "
                               f"its epoch '{c}'", i, "epoch")
        p_al = pt.strings("alignment")
    if tt is not None:
        t_id = tt.strings("id")
        bad = np.flatnonzero(t_ep == ref)
        if bad.size:
            raise tt.error(f"the reference epoch '{ref}' has no along-line shift: remove the "
                           "row", bad[0], "epoch")

    # reference-epoch geodetic rows: zero shift, their standard errors = the reference
    # epoch's own precision (the part common to every cumulative shift)
    ref_sigma = {}
    refrows = np.flatnonzero(g_ep == ref)
    if refrows.size:
        sub = _subset(gt, refrows)
        gE, gN, gH = sub.floats("dE_mm"), sub.floats("dN_mm"), sub.floats("dH_mm")
        mP, mH = sub.floats("m_plan_mm"), sub.floats("m_H_mm")
        for k, i in enumerate(refrows):
            if gE[k] != 0 or gN[k] != 0 or gH[k] != 0:
                raise gt.error(f"a row of the reference epoch '{ref}' states the reference "
                               "epoch's own standard errors; its shifts must be 0", i,
                               "dE_mm" if gE[k] else ("dN_mm" if gN[k] else "dH_mm"))
            if g_id[i] in ref_sigma:
                raise gt.error(f"duplicate row for benchmark '{g_id[i]}' at epoch '{ref}'", i,
                               "id")
            ref_sigma[g_id[i]] = (float(mP[k]), float(mH[k]))

    base_meta = meta
    pairs = []
    for cur_i, cur in enumerate(later):
        prev = order[cur_i]
        cands = [(ref, "direct")]
        if prev != ref:
            cands.append((prev, "previous"))
        for r, kind in cands:
            label = f"epoch {cur} against {r}"
            if pt is not None:
                prow = np.flatnonzero((p_ep == cur) & (p_ref == r))
                al_used = list(dict.fromkeys(p_al[prow]))
            else:
                prow, al_used = np.zeros(0, dtype=np.int64), []
            grow_cur = np.flatnonzero(g_ep == cur)
            if kind == "previous" and photogrammetric and not prow.size:
                continue
            if kind == "direct" and not prow.size and not grow_cur.size:
                continue
            if kind == "previous" and not photogrammetric and not grow_cur.size:
                continue
            # alignments of this pair: those with pointings of this pair of plates
            al_names = [str(a.get("id", "")) for a in al_list]
            for i in prow:
                if p_al[i] not in al_names:
                    raise pt.error(f"unknown alignment '{p_al[i]}' (declared: "
                                   f"{', '.join(al_names)})", i, "alignment")
            al_map = [al_names.index(a) for a in al_used]
            d = _pair_metadata(data, al_list, per_epoch, al_map, r, cur, dates)
            btab = _pair_benchmarks(bt, set(al_used))
            tabs = {"benchmarks": btab}
            if kind == "direct":
                tabs["geodetic"] = _subset(gt, grow_cur)
                if tt is not None:
                    tabs["taping"] = _subset(tt, np.flatnonzero(t_ep == cur))
            else:
                tabs["geodetic"] = _difference(gt, g_id, g_ep, r, cur, ref, ref_sigma, True)
                if tt is not None:
                    tabs["taping"] = _difference(tt, t_id, t_ep, r, cur, ref, {}, False)
            if pt is not None:
                tabs["parallaxes"] = _subset(pt, prow)
            pmeta = _PairMeta(base_meta, al_map, label)
            try:
                s = build_survey(d, tabs, source=source, meta=pmeta)
            except SurveyError as e:
                raise label_pair_error(e, label) from None
            s.table_names = {k: t.name for k, t in tabs.items()}
            pairs.append(Pair(r, cur, kind, s))
    if not pairs:
        raise meta.error("no epoch has data: give geodetic rows or pointings with an epoch "
                         "column", None, label="epoch")
    # the structure of the survey from any pair (all share the benchmarks and profiles)
    s0 = pairs[0].survey
    es = EpochSurvey(s0.name, s0.crs, tuple((e, dates[e]) for e in order), ref, pairs,
                     s0.benchmarks, s0.profiles, source=str(source), ref_sigma=ref_sigma,
                     options=dict(data.get("options", {}) or {}))
    es.options["dropped_epochs"] = dropped
    return es


def _epoch_column(table, dates):
    table.require("epoch")
    ep = table.strings("epoch")
    for val, where in groups(ep):
        if val not in dates:
            raise table.error(f"unknown epoch '{val}' (the [[epoch]] ids are "
                              f"{', '.join(dates)})", where[0], "epoch")
    return ep


def _subset(table, rows):
    rows = np.asarray(rows, dtype=np.int64)
    return RawTable(table.name, table.header, [table.rows[i] for i in rows],
                    table.row_numbers[rows])


def _pair_benchmarks(bt, al_used):
    """The benchmarks table with the alignment column emptied for alignments not in the pair."""
    if not bt.has("alignment"):
        return bt
    j = bt.header.index("alignment")
    rows = []
    for r in bt.rows:
        r = list(r)
        if j < len(r) and r[j] is not None and str(r[j]).strip() not in al_used:
            r[j] = ""
        rows.append(r)
    return RawTable(bt.name, bt.header, rows, bt.row_numbers)


def _pair_metadata(data, al_list, per_epoch, al_map, r, cur, dates):
    d = {k: v for k, v in data.items() if k not in ("epoch", "reference_epoch", "alignment",
                                                      "format", "tables")}
    d["format"] = "profileshift/1"
    d["epochs"] = {"reference": dates[r], "current": dates[cur]}
    als = []
    for j in al_map:
        a = dict(al_list[j])
        hc = per_epoch[j]["instrument_height_change_mm"]
        fc = per_epoch[j]["focal_length_change_mm"]
        h0 = a.get("instrument_height_m")
        if isinstance(h0, (int, float)) and not isinstance(h0, bool):
            a["instrument_height_m"] = float(h0) + hc.get(r, 0.0) / 1000.0
        a["instrument_height_change_mm"] = hc.get(cur, 0.0) - hc.get(r, 0.0)
        a["focal_length_change_mm"] = fc.get(cur, 0.0) - fc.get(r, 0.0)
        als.append(a)
    d["alignment"] = als
    return d


def _difference(table, ids, ep, prev, cur, ref, ref_sigma, geodetic):
    """Rows of (cur - prev) from two epochs' cumulative rows (shifts against ``ref``)."""
    if geodetic:
        cols = ("dE_mm", "dN_mm", "dH_mm")
        mcols = ("m_plan_mm", "m_plan_mm", "m_H_mm")
        header = ["id", "dE_mm", "dN_mm", "dH_mm", "m_plan_mm", "m_H_mm"]
    else:
        cols, mcols, header = ("d_along_mm",), ("m_along_mm",), ["id", "d_along_mm",
                                                                   "m_along_mm"]
    rc = np.flatnonzero(ep == cur)
    rp = np.flatnonzero(ep == prev)
    sc, sp = _subset(table, rc), _subset(table, rp)
    vc = {c: sc.floats(c) for c in cols}
    vp = {c: sp.floats(c) for c in cols}
    mc = {c: sc.floats(c, required=geodetic, allow_empty=not geodetic) for c in set(mcols)}
    mp = {c: sp.floats(c, required=geodetic, allow_empty=not geodetic) for c in set(mcols)}
    where_p = {}
    for k, i in enumerate(rp):
        where_p.setdefault(ids[i], k)
    rows, numbers = [], []
    for k, i in enumerate(rc):
        bid = ids[i]
        if bid not in where_p:
            continue
        kp = where_p[bid]
        row = [bid] + [vc[c][k] - vp[c][kp] for c in cols]
        ms = []
        for c in (("m_plan_mm", "m_H_mm") if geodetic else ("m_along_mm",)):
            # var(s_cur - s_prev) = var_cur + var_prev - 2 var_ref (common reference error)
            s2c, s2p = mc[c][k] ** 2, mp[c][kp] ** 2
            if geodetic and bid in ref_sigma:
                vr = ref_sigma[bid][0 if c == "m_plan_mm" else 1] ** 2
            else:
                vr = 0.5 * min(s2c, s2p)
            ms.append(math.sqrt(max(s2c + s2p - 2.0 * vr, 0.0)) if math.isfinite(s2c + s2p)
                      else None)
        rows.append(row + ms)
        numbers.append(table.row_numbers[i])
    return RawTable(table.name, header, rows, numbers)
