"""Pictures for a monitoring report: ``map.png`` and ``profile.png`` (matplotlib, Agg).

* :func:`map_picture` - plan of the site: profile common lines, alignments
  S -> O, benchmarks by role with ids, exaggerated shift vectors coloured by
  the horizontal shift, standard-error ellipses at the tips (same
  exaggeration), a scale bar, a vector key, a grid-north arrow with the
  meridian convergence, a legend and a title with the epochs.
* :func:`profile_picture` - per profile line, the shift components in the
  common-line frame (across, along) and the height change against the
  chainage, with 1-sigma error bars; stations, targets and controls marked.

The geometry is :mod:`.layers`'s (the same as the GeoPackage's).
"""

import math

import numpy as np

from . import layers as L
from ..input.errors import SurveyError

__all__ = ["map_picture", "profile_picture", "need_matplotlib"]

ROLE_STYLE = {  # role -> (marker, face colour, size, legend label)
    "station": ("^", "#222222", 70, "station S"),
    "target": ("s", "#222222", 55, "target O"),
    "control": ("D", "#2e8b57", 45, "control point"),
    "benchmark": ("o", "white", 40, "benchmark"),
    "geodetic": ("o", "#888888", 30, "geodetic point"),
}


def need_matplotlib():
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise SurveyError("the pictures need matplotlib: pip install 'profileshift[maps]' "
                          "or pass --no-pictures") from None


def _plt():
    need_matplotlib()
    import matplotlib
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    return plt


def _title(meta):
    ep = meta.get("epochs", ["?", "?"])
    return meta.get("survey", ""), f"epochs {ep[0]} \u2192 {ep[1]}, method {meta.get('method')}"


def _roles(c):
    return np.asarray(c["role"], dtype=object).astype(str)


def map_picture(results, path, exaggeration=None, dpi=150):
    """Write the plan of the site with the exaggerated shift vectors to ``path`` (PNG)."""
    plt = _plt()
    from matplotlib import colors, cm
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import FancyArrowPatch, Polygon

    c, meta = results.columns, results.meta
    E, N = np.asarray(c["E_m"], float), np.asarray(c["N_m"], float)
    dE, dN = np.asarray(c["dE_mm"], float), np.asarray(c["dN_mm"], float)
    dh = np.asarray(c["d_horizontal_mm"], float)
    ex = exaggeration or L.choose_exaggeration(E, N, dh)
    role = _roles(c)
    ids = np.asarray(c["id"], dtype=object).astype(str)
    ok = np.isfinite(dE) & np.isfinite(dN)
    extent = max(np.ptp(E), np.ptp(N), 10.0)

    fig, ax = plt.subplots(figsize=(11.0, 8.5), dpi=dpi)
    fig.subplots_adjust(left=0.08, right=0.76, top=0.90, bottom=0.08)
    handles = []

    # profiles and alignments
    pc, pa = L.profile_lines(meta)
    if len(pc):
        ax.add_collection(LineCollection(pc, colors="#b7d0ea", linewidths=9, alpha=0.7,
                                         capstyle="round", zorder=1))
        for (p0, p1), pid in zip(pc, pa["id"]):
            _line_label(ax, p0, p1, f"profile {pid}", 0.5, -14, dict(
                fontsize=9, color="#2a5a8a", weight="bold", zorder=6))
        handles.append(Line2D([], [], color="#b7d0ea", lw=8, alpha=0.7,
                              label="profile common line"))
    ac, aa = L.alignment_lines(meta)
    if len(ac):
        ax.add_collection(LineCollection(ac, colors="#555555", linewidths=1.0,
                                         linestyles=(0, (6, 4)), zorder=2))
        alig = np.asarray(c["alignment"], dtype=object).astype(str)
        for (p0, p1), aid, ln, az in zip(ac, aa["id"], aa["length_m"], aa["azimuth_deg"]):
            # label on the side away from the shifts of the alignment's benchmarks
            t = math.radians(az)
            sel = (alig == aid) & ok & (role == "benchmark")
            across = np.nanmean(dE[sel] * math.cos(t) - dN[sel] * math.sin(t)) if sel.any() \
                else 1.0
            # ... in the largest gap between the benchmarks along the line
            dv = p1 - p0
            fr = ((E - p0[0]) * dv[0] + (N - p0[1]) * dv[1]) / max(float(dv @ dv), 1e-12)
            dist = np.abs((E - p0[0]) * dv[1] - (N - p0[1]) * dv[0]) / max(
                float(np.hypot(*dv)), 1e-12)
            fr = np.sort(np.concatenate([[0.0, 1.0], fr[(fr > 0) & (fr < 1)
                                                       & (dist < 0.05 * extent)]]))
            g = int(np.argmax(np.diff(fr)))
            at = 0.5 * (fr[g] + fr[g + 1])
            _line_label(ax, p0, p1, f"{aid}  {ln:.1f} m", at, 11 if across > 0 else -11, dict(
                fontsize=8, color="#444444", style="italic", zorder=6,
                bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8)))
        handles.append(Line2D([], [], color="#555555", lw=1.0, ls=(0, (6, 4)),
                              label="partial alignment S\u2192O"))

    # vectors coloured by the horizontal shift, ellipses at the tips
    vmax = float(np.nanmax(dh[ok])) if ok.any() else 1.0
    norm = colors.Normalize(vmin=0.0, vmax=vmax if vmax > 0 else 1.0)
    cmap = plt.get_cmap("YlOrRd")
    tipE, tipN = L.vector_tips(E, N, np.where(ok, dE, 0), np.where(ok, dN, 0), ex)
    for i in np.flatnonzero(ok):
        if dh[i] * ex / 1000.0 < 1e-4 * extent:
            continue
        col = cmap(0.25 + 0.75 * norm(dh[i]))
        ax.add_patch(FancyArrowPatch((E[i], N[i]), (tipE[i], tipN[i]), arrowstyle="-|>",
                                     mutation_scale=13, lw=2.0, color=col,
                                     shrinkA=0, shrinkB=0, zorder=4))
    rings, a_mm, b_mm, _ = L.error_ellipses(tipE[ok], tipN[ok], np.asarray(c["cov_EE_mm2"])[ok],
                                            np.asarray(c["cov_EN_mm2"])[ok],
                                            np.asarray(c["cov_NN_mm2"])[ok], ex)
    for r in rings:
        if np.isfinite(r).all():
            ax.add_patch(Polygon(r, closed=True, fill=False, ec="#1f5ab4", lw=0.9, zorder=5))
    handles.append(Line2D([], [], color=cmap(0.8), lw=2, marker=">", markersize=6,
                          label=f"shift \u00d7 {ex:g}"))
    amax = float(np.nanmax(a_mm)) if np.isfinite(a_mm).any() else float("nan")
    handles.append(Line2D([], [], color="#1f5ab4", lw=0.9, marker="o", mfc="none",
                          markersize=7, ls="none",
                          label=f"1\u03c3 ellipse \u00d7 {ex:g}"
                                + (f" (a \u2264 {amax:.1f} mm)" if math.isfinite(amax) else "")))

    # benchmarks by role, labels
    for r, (mk, fc, sz, lab) in ROLE_STYLE.items():
        sel = role == r
        if sel.any():
            ax.scatter(E[sel], N[sel], marker=mk, s=sz, c=fc, edgecolors="#111111",
                       linewidths=0.8, zorder=7)
            handles.append(Line2D([], [], marker=mk, ls="none", mfc=fc, mec="#111111",
                                  markersize=7, label=lab))
    for i in range(len(ids)):
        txt = ids[i] + (f"\n{dh[i]:.1f} mm" if np.isfinite(dh[i]) else "")
        # label on the side away from the vector
        ang = math.atan2(dN[i], dE[i]) if ok[i] and dh[i] > 0 else math.pi / 4
        ox, oy = -math.cos(ang), -math.sin(ang)
        ax.annotate(txt, (E[i], N[i]), xytext=(9 * ox, 9 * oy), textcoords="offset points",
                    ha="left" if ox >= 0 else "right", va="bottom" if oy >= 0 else "top",
                    fontsize=7.5, zorder=8, linespacing=1.0,
                    bbox=dict(boxstyle="round,pad=0.12", fc="white", ec="none", alpha=0.75))

    # extent with room for the vectors and labels
    allE = np.concatenate([E, tipE[ok]])
    allN = np.concatenate([N, tipN[ok]])
    ax.set_aspect("equal")
    cx, cy = (allE.min() + allE.max()) / 2, (allN.min() + allN.max()) / 2
    half = 0.5 * max(np.ptp(allE), np.ptp(allN), 10.0) * 1.18
    ax.set_xlim(cx - half * 1.1, cx + half * 1.1)
    ax.set_ylim(cy - half, cy + half)
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.set_xlabel("E (m, grid)")
    ax.set_ylabel("N (m, grid)")
    ax.tick_params(labelsize=8)
    ax.grid(True, color="#e6e6e6", lw=0.6, zorder=0)
    ax.set_axisbelow(True)
    for lab in ax.get_yticklabels():
        lab.set_rotation(90)
        lab.set_va("center")

    corners = _free_corners(ax, allE, allN)
    _scale_bar(ax, ex, corners[0], float(np.nanmax(dh[ok])) if ok.any() else 0.0)
    _north_arrow(ax, meta, corners[1])
    sm = cm.ScalarMappable(norm=norm, cmap=colors.LinearSegmentedColormap.from_list(
        "ps", [cmap(0.25 + 0.75 * t) for t in np.linspace(0, 1, 64)]))
    cax = fig.add_axes([0.80, 0.56, 0.018, 0.32])
    cb = fig.colorbar(sm, cax=cax)
    cb.set_label("horizontal shift (mm)", fontsize=8)
    cb.ax.tick_params(labelsize=7)
    fig.legend(handles=handles, loc="lower left", bbox_to_anchor=(0.785, 0.08), fontsize=7.5,
               frameon=True, framealpha=0.95, borderaxespad=0.0, labelspacing=0.9)
    t1, t2 = _title(meta)
    fig.suptitle(t1, fontsize=13, weight="bold", y=0.975)
    cs = meta.get("crs_site") or {}
    ax.set_title(f"{t2}   |   {_crs_title(meta.get('crs', ''), cs.get('crs_name'))}",
                 fontsize=9, color="#333333")
    fig.savefig(path, format="png", dpi=dpi)
    plt.close(fig)


def _crs_title(crs, name):
    """'EPSG:32635 (WGS 84 / UTM zone 35N)'; a WKT or PROJ string is too long for a
    title: its name alone (or the start of a PROJ string without one)."""
    crs = str(crs or "")
    if "[" in crs or len(crs) > 40:
        return name if name and name != "unknown" else crs[:40] + "\u2026"
    return crs + (f" ({name})" if name else "")


def _line_label(ax, p0, p1, text, at, offset_pt, kw):
    """Text along the segment p0-p1 at fraction ``at``, ``offset_pt`` to its left."""
    m = p0 + at * (p1 - p0)
    ang = math.degrees(math.atan2(p1[1] - p0[1], p1[0] - p0[0]))
    if ang > 90:
        ang -= 180
    elif ang < -90:
        ang += 180
    # offset_pt > 0: to the left of p0 -> p1 (map frame, equal aspect)
    d = (p1 - p0) / max(float(np.hypot(*(p1 - p0))), 1e-12)
    ax.annotate(text, m, xytext=(-offset_pt * d[1], offset_pt * d[0]),
                textcoords="offset points", rotation=ang, rotation_mode="anchor",
                ha="center", va="center", **kw)


def _free_corners(ax, E, N):
    """Corners of the axes ("ll", "lr", "ul", "ur") ordered from the emptiest."""
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    u = (np.asarray(E) - x0) / (x1 - x0)
    v = (np.asarray(N) - y0) / (y1 - y0)
    boxes = {"ll": (u < 0.35) & (v < 0.22), "lr": (u > 0.65) & (v < 0.22),
             "ul": (u < 0.35) & (v > 0.78), "ur": (u > 0.65) & (v > 0.78)}
    order = ["ll", "lr", "ur", "ul"]
    return sorted(order, key=lambda k: (int(boxes[k].sum()), order.index(k)))


def _corner_xy(ax, corner, fx, fy):
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    x = x0 + fx * (x1 - x0) if corner[1] == "l" else x1 - fx * (x1 - x0)
    y = y0 + fy * (y1 - y0) if corner[0] == "l" else y1 - fy * (y1 - y0)
    return x, y


def _scale_bar(ax, ex, corner, dmax_mm):
    """Scale bar of the map and a key arrow of a round shift at the exaggeration."""
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    w, hh = x1 - x0, y1 - y0
    length = L.nice_number(w / 6.0)
    mm = L.nice_number(dmax_mm) if dmax_mm > 0 else L.nice_number(length / 2 / ex * 1000.0)
    key = ex * mm / 1000.0
    box_w = max(length, key) + 0.16 * w
    bx, by = _corner_xy(ax, corner, 0.03, 0.04)
    if corner[1] == "r":
        bx -= box_w
    if corner[0] == "u":
        by -= 0.13 * hh
    from matplotlib.patches import FancyBboxPatch
    ax.add_patch(FancyBboxPatch((bx, by), box_w, 0.13 * hh, boxstyle="round,pad=0",
                                fc="white", ec="#bbbbbb", lw=0.6, alpha=0.9, zorder=8.5))
    sx, sy = bx + 0.02 * w, by + 0.025 * hh
    h = 0.008 * hh
    for k in range(2):
        ax.add_patch(_rect(sx + k * length / 2, sy, length / 2, h,
                           "#222222" if k == 0 else "white"))
    for v, t in ((0, "0"), (length / 2, f"{length / 2:g}"), (length, f"{length:g} m")):
        ax.text(sx + v, sy + 1.8 * h, t, ha="center", va="bottom", fontsize=7.5, zorder=9)
    ky = sy + 0.075 * hh
    ax.annotate("", (sx + key, ky), (sx, ky), zorder=9,
                arrowprops=dict(arrowstyle="-|>", color="#c0392b", lw=2.0, mutation_scale=13,
                                shrinkA=0, shrinkB=0))
    ax.text(sx + key + 0.01 * w, ky, f"{mm:g} mm shift (\u00d7{ex:g})", va="center",
            fontsize=7.5, zorder=9)


def _rect(x, y, w, h, fc):
    from matplotlib.patches import Rectangle
    return Rectangle((x, y), w, h, fc=fc, ec="#222222", lw=0.8, zorder=9)


def _north_arrow(ax, meta, corner):
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    hgt = y1 - y0
    cx, top = _corner_xy(ax, corner, 0.06, 0.05)
    if corner[0] == "l":
        top += 0.16 * hgt
    ln = 0.08 * hgt
    cy = top - 0.04 * hgt - ln
    ax.annotate("", (cx, cy + ln), (cx, cy), zorder=9,
                arrowprops=dict(arrowstyle="-|>", color="#111111", lw=1.6, mutation_scale=16))
    ax.text(cx, cy + ln * 1.05, "N", ha="center", va="bottom", fontsize=11, weight="bold",
            zorder=9)
    g = (meta.get("crs_site") or {}).get("convergence_deg")
    note = "grid north"
    if g is not None:
        note += f"\nconvergence\n\u03b3 = {g:+.3f}\u00b0"
    ax.text(cx, cy - 0.01 * hgt, note, ha="center", va="top", fontsize=7, zorder=9,
            linespacing=1.1)


def profile_picture(results, path, dpi=150):
    """Write the shift components against chainage, one column of panels per profile."""
    plt = _plt()
    c, meta = results.columns, results.meta
    profiles = [p["id"] for p in meta.get("profiles", [])] or \
        list(dict.fromkeys(np.asarray(c["profile"], dtype=object).astype(str)))
    npf = max(len(profiles), 1)
    fig, axes = plt.subplots(3, npf, figsize=(11.0 if npf == 1 else 6.0 * npf, 8.5), dpi=dpi,
                             sharex="col", squeeze=False)
    fig.subplots_adjust(left=0.08, right=0.97, top=0.88, bottom=0.12, hspace=0.12,
                        wspace=0.18)
    prof = np.asarray(c["profile"], dtype=object).astype(str)
    role = _roles(c)
    ids = np.asarray(c["id"], dtype=object).astype(str)
    ch = np.asarray(c["chainage_m"], float)
    pinfo = {p["id"]: p for p in meta.get("profiles", [])}
    comps = [("d_across_common_mm", "across (mm)\nright of the line +"),
             ("d_along_common_mm", "along (mm)\ntoward the end +"),
             ("dH_mm", "vertical dH (mm)\nup +")]
    colours = ["#c0392b", "#1f5ab4", "#7d3c98"]
    handles = None
    for j, pid in enumerate(profiles):
        sel = np.flatnonzero(prof == pid)
        sel = sel[np.argsort(ch[sel])]
        az = pinfo.get(pid, {}).get("azimuth_deg", 0.0)
        var_across = L.variance_along(c["cov_EE_mm2"], c["cov_EN_mm2"], c["cov_NN_mm2"],
                                      az + 90.0)
        var_along = L.variance_along(c["cov_EE_mm2"], c["cov_EN_mm2"], c["cov_NN_mm2"], az)
        errs = [np.sqrt(var_across), np.sqrt(var_along), np.asarray(c["m_dH_mm"], float)]
        for r, ((col, lab), err, colour) in enumerate(zip(comps, errs, colours)):
            ax = axes[r, j]
            y = np.asarray(c[col], float)
            x = ch[sel]
            ax.axhline(0.0, color="#999999", lw=0.8, zorder=1)
            ax.plot(x, y[sel], "-", color=colour, lw=1.0, alpha=0.5, zorder=2)
            ax.errorbar(x, y[sel], yerr=err[sel], fmt="none", ecolor=colour, elinewidth=1.2,
                        capsize=3, zorder=3)
            hs = []
            for rr, (mk, fc, sz, rl) in ROLE_STYLE.items():
                s2 = sel[role[sel] == rr]
                if len(s2):
                    hs.append(ax.scatter(ch[s2], y[s2], marker=mk, s=sz * 0.8,
                                         c=colour if rr == "benchmark" else fc,
                                         edgecolors="#111111", linewidths=0.7, zorder=4,
                                         label=rl))
            if handles is None:
                handles = hs
            ax.grid(True, color="#eeeeee", lw=0.6)
            ax.tick_params(labelsize=8)
            if j == 0:
                ax.set_ylabel(lab, fontsize=9)
            ylo, yhi = ax.get_ylim()
            pad = 0.12 * (yhi - ylo)
            ax.set_ylim(ylo - pad, yhi + pad)
            for i in sel:
                if role[i] in ("station", "target"):
                    ax.axvline(ch[i], color="#444444", lw=0.7, ls=":", zorder=0)
            if r == 0:
                for i in sel:
                    ax.annotate(ids[i], (ch[i], 1.0), xycoords=("data", "axes fraction"),
                                xytext=(0, 3), textcoords="offset points", ha="center",
                                va="bottom", fontsize=7, rotation=90 if len(sel) > 25 else 0,
                                weight="bold" if role[i] in ("station", "target") else None)
        p = pinfo.get(pid, {})
        cl = p.get("common_line", ["?", "?"])
        axes[0, j].set_title(f"profile {pid}: common line {cl[0]} \u2192 {cl[1]}, grid "
                             f"azimuth {p.get('azimuth_deg', float('nan')):.2f}\u00b0",
                             fontsize=9, pad=16)
        axes[-1, j].set_xlabel("chainage along the common line (m)")
    t1, t2 = _title(meta)
    fig.suptitle(f"{t1}\nshifts in the common-line frame, {t2}", fontsize=11, weight="bold")
    if handles:
        fig.legend(handles=[h for h in handles], loc="lower center", ncol=len(handles) + 1,
                   fontsize=8, frameon=False, bbox_to_anchor=(0.5, 0.01))
        fig.text(0.97, 0.02, "error bars: \u00b11\u03c3 (a priori / geodetic)", ha="right",
                 fontsize=7.5, color="#444444")
    fig.savefig(path, format="png", dpi=dpi)
    plt.close(fig)
