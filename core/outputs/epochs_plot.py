"""History pictures: cumulative shifts against time, one picture per profile line.

matplotlib is imported lazily here only (an edge of the package).
"""

import datetime as _dt

import numpy as np

__all__ = ["history_figure", "picture_name"]

PANELS = (("d_along_common", "along the common line\n(mm)"),
          ("d_across_common", "across the common line\nright + (mm)"),
          ("dH", "vertical (mm)"))


def picture_name(profile):
    """File name of the history picture of ``profile``: ``history_<profile>.png``, every
    character of the id other than a letter, a digit, ``-``, ``_`` or ``.`` as ``_``."""
    return "history_" + "".join(ch if ch.isalnum() or ch in "-_." else "_"
                                for ch in str(profile)) + ".png"


def history_figure(res, profile, path, dpi=150):
    """Write the history picture of ``profile`` (an :class:`~.epochs.EpochResults`) to ``path`` (PNG).

    Three panels share the time axis: the cumulative shift along and across the
    profile's common line and the vertical shift, one line per benchmark with
    1-sigma error bars; the reference epoch is the zero line.
    """
    import matplotlib
    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    s = res.series
    keep = _benchmarks_to_draw(s, profile)
    fig = Figure(figsize=(10.5, 8.2), constrained_layout=True)
    axes = fig.subplots(len(PANELS), 1, sharex=True)
    n = max(len(keep), 1)
    colours = _colours(matplotlib, n)
    dates_all = [_dt.date.fromisoformat(d) for d in dict.fromkeys(s["date"])]
    span = (max(dates_all) - min(dates_all)).days or 1
    jitter = _dt.timedelta(days=span * min(0.002, 0.02 / n))
    epochs = res.meta["epochs"]
    for ax, (comp, label) in zip(axes, PANELS):
        _draw_panel(ax, s, comp, label, keep, colours, jitter, epochs)
    _label_time_axis(axes, epochs)
    ref = res.meta["reference"]
    refdate = next(e["date"] for e in res.meta["epochs"] if e["id"] == ref)
    from .pictures import profile_title
    fig.suptitle(f"{profile_title(res.meta['survey'], profile)}\n"
                 f"cumulative shift since the reference epoch {ref} ({refdate}); "
                 "error bars \u00b11 standard error", fontsize=11)
    if keep:
        handles, labels = axes[0].get_legend_handles_labels()
        style = dict(fontsize=8.5, frameon=False, title="benchmark", title_fontsize=9)
        try:
            fig.legend(handles, labels, loc="outside right upper", **style)
        except ValueError:   # matplotlib < 3.7 (QGIS's Python on Debian 12): beside the top axes
            axes[0].legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                           **style)
    else:
        axes[0].text(0.5, 0.5, "no shifts in this profile", transform=axes[0].transAxes,
                     ha="center")
    fig.savefig(path, dpi=dpi, format="png")


def _benchmarks_to_draw(s, profile):
    """(id, series rows) of the benchmarks of ``profile`` with any value after the
    reference epoch, ordered by chainage; the profile's rows grouped once."""
    rows = np.flatnonzero(s["profile"] == profile)
    groups = {}
    for r, bid in zip(rows.tolist(), s["id"][rows].tolist()):
        groups.setdefault(bid, []).append(r)
    keep = []
    for bid, idx in groups.items():
        if np.isfinite(s["dE_mm"][idx][1:]).any():
            keep.append((np.nan_to_num(s["chainage_m"][idx][0], nan=1e99), bid))
    return [(bid, np.array(groups[bid], dtype=np.int64)) for _, bid in sorted(keep)]


def _colours(matplotlib, n):
    """``n`` distinct line colours: tab10, tab20, else viridis."""
    if n <= 10:
        return [matplotlib.colormaps["tab10"](i) for i in range(n)]
    if n <= 20:
        return [matplotlib.colormaps["tab20"](i) for i in range(n)]
    return [matplotlib.colormaps["viridis"](i / (n - 1)) for i in range(n)]


def _draw_panel(ax, s, comp, label, keep, colours, jitter, epochs):
    """One component against time: the zero line, the epochs, one line with
    error bars per benchmark (dates spread by ``jitter`` so the bars stay apart)."""
    ax.axhline(0.0, color="0.55", lw=0.8, zorder=0)
    for e in epochs:
        ax.axvline(_dt.date.fromisoformat(e["date"]), color="0.8", lw=0.8, ls=":",
                   zorder=0)
    for j, (bid, m) in enumerate(keep):
        y = s[f"{comp}_mm"][m]
        e = s[f"se_{comp}_mm"][m]
        ok = np.isfinite(y)
        if not ok.any():
            continue
        dd = [_dt.date.fromisoformat(d) + (j - (len(keep) - 1) / 2) * jitter
              for d in s["date"][m]]
        x = [d for d, o in zip(dd, ok) if o]
        role = s["role"][m][0]
        mk = "o" if role == "benchmark" else ("s" if role == "control" else "^")
        ax.errorbar(x, y[ok], yerr=np.nan_to_num(e[ok]), color=colours[j], marker=mk,
                    ms=4.5, lw=1.4, elinewidth=1.0, capsize=2.5,
                    label=f"{bid} ({role})" if role else bid)
    ax.set_ylabel(label)
    ax.grid(True, color="0.9", lw=0.6)
    ax.tick_params(labelsize=9)


def _label_time_axis(axes, epochs):
    """Dates below the last panel, the epoch ids above the first."""
    import matplotlib.dates as mdates
    axes[-1].xaxis.set_major_locator(mdates.AutoDateLocator())
    axes[-1].xaxis.set_major_formatter(mdates.ConciseDateFormatter(
        axes[-1].xaxis.get_major_locator()))
    axes[-1].set_xlabel("survey date")
    top = axes[0].secondary_xaxis("top")
    top.set_xticks([_dt.date.fromisoformat(e["date"]) for e in epochs],
                   labels=[e["id"] for e in epochs])
    top.tick_params(labelsize=8.5, length=2)
