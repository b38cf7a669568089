"""``profileshift epochs``: many series -> series.csv, velocities.csv, history pictures.

Registered by :mod:`.main` through :func:`add_command`.  Bad input prints one
line and exits 2 (the caller's handler); nothing is written then.
"""

import argparse
import os

from .options import add_common_arguments, exaggeration, output_request, significance_level

__all__ = ["add_command", "run_epochs", "demo_epochs", "DEMO_SUBDIR"]

#: folder of ``profileshift demo -o OUT`` receiving the four-series demo
DEMO_SUBDIR = "epochs"


def add_command(sub):
    e = sub.add_parser(
        "epochs", help="reduce a many-series survey (profileshift/2): cumulative shifts and "
                       "velocities",
        description="Reduce every epoch of a survey (format profileshift/2; a profileshift/1 "
                    "file is a two-epoch series) against the reference epoch and the "
                    "previous one, and write OUTDIR/series.csv, OUTDIR/velocities.csv, "
                    "OUTDIR/pairs.csv (every pair's full results), "
                    "OUTDIR/epochs.gpkg (time-aware QGIS layers series, series_vectors, "
                    "velocities) and OUTDIR/history_<profile>.png.")
    e.add_argument("survey", metavar="SURVEY.toml", nargs="?",
                   help="the survey file (omit with --demo)")
    e.add_argument("--demo", action="store_true",
                   help="use the bundled four-series example survey")
    add_common_arguments(e, alpha_help="significance level of the velocity test and of "
                                       "the test of every pair's shifts (default 0.05)")
    e.add_argument("--no-pictures", action="store_true", help="write no history pictures")
    e.add_argument("--no-layers", action="store_true", help="write no epochs.gpkg")
    e.add_argument("--scale", metavar="X",
                   help="exaggeration of the shift vectors in epochs.gpkg (> 0; default: "
                        "the largest shift of all epochs drawn at ~7%% of the site)")
    e.set_defaults(handler=run_epochs)


def run_epochs(args):
    """``profileshift epochs``: read and reduce the series, write the outputs."""
    path, es, res = _reduce(args)
    _write(args, path, es, res)
    return 0


def _reduce(args):
    """The options checked, the survey read and every pair reduced: (path, survey,
    results)."""
    from ..data import demo_epochs_path
    from ..input.crs import survey_grid_scale
    from ..input.epoch_survey import read_epoch_survey
    from ..input.errors import SurveyError
    from ..method.epochs import reduce_epochs
    if args.demo == bool(args.survey):
        raise SurveyError("give either SURVEY.toml or --demo", None, None, None)
    alpha = significance_level(args)
    exaggeration(getattr(args, "scale", None))
    if not getattr(args, "no_layers", False):
        from ..outputs.gpkg import need_libraries
        need_libraries()
    path = demo_epochs_path() if args.demo else args.survey
    es = read_epoch_survey(path)
    for p in es.pairs:
        survey_grid_scale(p.survey)            # checks the CRS once per pair layout
    res = reduce_epochs(es, method=args.method, grid_scale=survey_grid_scale, alpha=alpha)
    return path, es, res


def _inputs(path, es):
    return [os.path.abspath(path)] + list(es.table_paths.values())


def _write(args, path, es, res):
    """Write the outputs of the reduced series and say what was written."""
    from ..outputs.writing import write_epoch_outputs
    written = write_epoch_outputs(res, args.output, inputs=_inputs(path, es),
                                  overwrite=args.overwrite,
                                  pictures=not args.no_pictures,
                                  layers=not getattr(args, "no_layers", False),
                                  scale=exaggeration(getattr(args, "scale", None)))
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
        _print_velocities(say, res.velocities)
    for w in written:
        say(f"wrote {w}")


def _print_velocities(say, v):
    """--verbose: the velocity of every point with its standard errors."""
    for i in range(len(v["id"])):
        if v["role"][i] in ("benchmark", "control", "station", "target", "geodetic"):
            say(f"  {v['id'][i]:<8} v_E {v['v_E_mm_yr'][i]:9.2f} v_N {v['v_N_mm_yr'][i]:9.2f}"
                f" v_H {v['v_H_mm_yr'][i]:9.2f} mm/yr  (+-{v['m_v_E_mm_yr'][i]:.2f}, "
                f"{v['m_v_N_mm_yr'][i]:.2f}, {v['m_v_H_mm_yr'][i]:.2f})"
                f"{'  significant' if v['significant_v'][i] else ''}")


def demo_epochs(args):
    """The four-series half of ``profileshift demo`` (into ``args.output/epochs``):
    reduced, its outputs checked, and returned as the function that writes them, so
    that the demo writes both halves or neither.  epochs.gpkg when the demo writes a
    GeoPackage, pictures unless --no-pictures, the demo's --method and --alpha."""
    from ..outputs.atomic import check_outputs
    from ..outputs.writing import epoch_output_names
    formats = output_request(args).formats
    ns = argparse.Namespace(
        survey=None, demo=True, output=os.path.join(args.output, DEMO_SUBDIR),
        method=getattr(args, "method", None), overwrite=getattr(args, "overwrite", False),
        no_pictures=getattr(args, "no_pictures", False), no_layers="gpkg" not in formats,
        scale=None, alpha=significance_level(args), quiet=getattr(args, "quiet", False),
        verbose=getattr(args, "verbose", False))
    path, es, res = _reduce(ns)
    check_outputs(ns.output, epoch_output_names(res, not ns.no_pictures, not ns.no_layers),
                  ns.overwrite, _inputs(path, es))

    def write():
        _write(ns, path, es, res)
        return 0
    return write
