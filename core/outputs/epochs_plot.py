"""History pictures: cumulative shifts against time, one picture per profile line.

matplotlib is imported lazily (by :mod:`.pictures`, whose figure and file-name
helpers these pictures share).
"""

import datetime as _dt

import numpy as np

from ..input.tables import groups

__all__ = ["history_figure", "history_rows", "picture_name"]

PANELS = (("d_along_common", "along the common line\n(mm)"),
          ("d_across_common", "across the common line\nright + (mm)"),
          ("dH", "vertical (mm)"))


def picture_name(profile):
    """File name of the history picture of ``profile``: ``history_<profile>.png``, every
    character of the id other than a letter, a digit, ``-``, ``_`` or ``.`` as ``_``."""
    from .pictures import safe_name
    return f"history_{safe_name(profile)}.png"


def history_rows(res):
    """{profile id: its rows of ``res.series``}, the series grouped once for the
    pictures of every profile (see :func:`history_figure`)."""
    return dict(groups(res.series["profile"]))


def history_figure(res, profile, path, dpi=150, rows=None):
    """Write the history picture of ``profile`` of ``res`` (an
    :class:`~..method.epochs.EpochResults`) to ``path`` (PNG).

    Three panels share the time axis: the cumulative shift along and across the
    profile's common line and the vertical shift, one line per benchmark with
    1-sigma error bars; the reference epoch is the zero line.  ``rows``: the
    profile's rows of the series (:func:`history_rows`; found here when omitted).
    """
    import matplotlib
    from .pictures import _figure, profile_title

    s = res.series
    if rows is None:
        rows = np.flatnonzero(s["profile"] == profile)
    keep = _benchmarks_to_draw(s, rows)
    fig = _figure(10.5, 8.2, dpi, constrained_layout=True)
    axes = fig.subplots(len(PANELS), 1, sharex=True)
    n = max(len(keep), 1)
    colours = _colours(matplotlib, n)
    epochs = res.meta["epochs"]
    dates_all = [_dt.date.fromisoformat(e["date"]) for e in epochs]
    span = (max(dates_all) - min(dates_all)).days or 1
    jitter = _dt.timedelta(days=span * min(0.002, 0.02 / n))
    for ax, (comp, label) in zip(axes, PANELS):
        _draw_panel(ax, s, comp, label, keep, colours, jitter, epochs)
    _label_time_axis(axes, epochs)
    ref = res.meta["reference"]
    refdate = next(e["date"] for e in epochs if e["id"] == ref)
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


def _benchmarks_to_draw(s, rows):
    """(id, series rows) of the benchmarks among ``rows`` (one profile's) with any
    value after the reference epoch, ordered by chainage."""
    rows = np.asarray(rows, dtype=np.int64)
    keep = []
    for bid, idx in groups(s["id"][rows]):
        idx = rows[idx]
        if np.isfinite(s["dE_mm"][idx][1:]).any():
            keep.append((np.nan_to_num(s["chainage_m"][idx][0], nan=1e99), bid, idx))
    return [(bid, idx) for _, bid, idx in sorted(keep, key=lambda k: k[:2])]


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
