"""``profileshift epochs``: many series -> series.csv, velocities.csv, history pictures.

Registered by :mod:`.cli` through :func:`add_command`.  Bad input prints one
line and exits 2 (the caller's handler); nothing is written then.
"""

import os

__all__ = ["add_command", "demo_epochs_path", "run_epochs"]


def demo_epochs_path():
    """Path of the four-series example survey bundled with the package."""
    from . import data
    return os.path.join(os.path.dirname(data.__file__), "demo_epochs", "survey.toml")


def add_command(sub):
    e = sub.add_parser(
        "epochs", help="reduce a many-series survey (profileshift/2): cumulative shifts and "
                       "velocities",
        description="Reduce every epoch of a survey (format profileshift/2; a profileshift/1 "
                    "file is a two-epoch series) against the reference epoch and the "
                    "previous one, and write OUTDIR/series.csv, OUTDIR/velocities.csv and "
                    "OUTDIR/history_<profile>.png.")
    e.add_argument("survey", metavar="SURVEY.toml", nargs="?",
                   help="the survey file (omit with --demo)")
    e.add_argument("--demo", action="store_true",
                   help="use the bundled four-series example survey")
    e.add_argument("-o", "--output", required=True, metavar="OUTDIR",
                   help="output folder (created if missing)")
    e.add_argument("--method", choices=["rigorous", "paper"],
                   help="override the survey's [options] method")
    e.add_argument("--overwrite", action="store_true", help="replace existing outputs")
    e.add_argument("--no-pictures", action="store_true", help="write no history pictures")
    e.add_argument("--alpha", type=float, default=0.05,
                   help="level of the velocity test (default 0.05)")
    g = e.add_mutually_exclusive_group()
    g.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    g.add_argument("-v", "--verbose", action="store_true", help="print more detail")
    e.set_defaults(handler=run_epochs)


def run_epochs(args):
    from .atomic import prepare_outdir, write_atomic
    from .cli import survey_grid_scale
    from .epochs import read_epoch_survey, reduce_epochs
    from .errors import SurveyError
    if args.demo == bool(args.survey):
        raise SurveyError("give either SURVEY.toml or --demo", None, None, None)
    if not 0 < args.alpha < 1:
        raise SurveyError(f"--alpha must lie between 0 and 1, got {args.alpha}")
    path = demo_epochs_path() if args.demo else args.survey
    es = read_epoch_survey(path)
    for p in es.pairs:
        survey_grid_scale(p.survey)            # checks the CRS once per pair layout
    res = reduce_epochs(es, method=args.method, grid_scale=survey_grid_scale,
                        alpha=args.alpha)
    profiles = [p["id"] for p in res.meta["profiles"]]
    pics = [] if args.no_pictures else [f"history_{_safe(p)}.png" for p in profiles]
    names = ["series.csv", "velocities.csv"] + pics
    inputs = [os.path.abspath(path)] + list(es.table_paths.values())
    out = args.output
    prepare_outdir(out, names, args.overwrite, inputs)
    written = []
    for n, text in (("series.csv", res.series_csv_text()),
                    ("velocities.csv", res.velocities_csv_text())):
        write_atomic(os.path.join(out, n), text)
        written.append(os.path.join(out, n))
    if pics:
        from .epochs_plot import history_figure
        for pid, n in zip(profiles, pics):
            target = os.path.join(out, n)
            write_atomic(target, lambda tmp, pid=pid: history_figure(res, pid, tmp))
            written.append(target)
    say = (lambda *m: None) if args.quiet else print
    for w in res.meta["warnings"]:
        say(f"warning: {w}")
    kinds = {}
    for p in res.meta["pairs"]:
        kinds[p["kind"]] = kinds.get(p["kind"], 0) + 1
    say(f"{es.name}: {len(es.benchmarks)} benchmarks, {len(es.epochs)} epochs "
        f"({es.epochs[0][1]} .. {es.epochs[-1][1]}), reference {es.reference}; pairs reduced: "
        + ", ".join(f"{v} {k}" for k, v in kinds.items()))
    if getattr(args, "verbose", False):
        v = res.velocities
        for i in range(len(v["id"])):
            if v["role"][i] in ("benchmark", "control", "station", "target", "geodetic"):
                say(f"  {v['id'][i]:<8} v_E {v['v_E_mm_yr'][i]:9.2f} v_N {v['v_N_mm_yr'][i]:9.2f}"
                    f" v_H {v['v_H_mm_yr'][i]:9.2f} mm/yr  (+-{v['m_v_E_mm_yr'][i]:.2f}, "
                    f"{v['m_v_N_mm_yr'][i]:.2f}, {v['m_v_H_mm_yr'][i]:.2f})"
                    f"{'  significant' if v['significant_v'][i] else ''}")
    for w in written:
        say(f"wrote {w}")
    return 0


def _safe(s):
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in str(s))
