"""``profileshift report``: one survey file (format 1 or 2) to report.html and report.pdf.

Registered by :mod:`.main` through :func:`add_command`.  Bad input (the
survey, the DEM) prints one line and exits 2; no partial report is written.
"""

import os
import shlex

from .options import add_common_arguments, progress_bar

__all__ = ["add_command", "run_report"]


def add_command(sub):
    r = sub.add_parser(
        "report", help="write the monitoring report (report.html, report.pdf)",
        description="Reduce a survey (format profileshift/1, or profileshift/2 for many "
                    "series) and write OUTDIR/report.html (one self-contained page: no "
                    "network reference, figures embedded, printable) and OUTDIR/report.pdf: "
                    "title block, summary, site map, per profile its section and a table "
                    "of its benchmarks, the history and velocities of many series, the "
                    "diagnostics and the lineage (inputs with their SHA-256).")
    r.add_argument("survey", metavar="SURVEY.toml")
    add_common_arguments(r)
    r.add_argument("--dem", metavar="DEM.tif",
                   help="a terrain model (any GDAL raster, any CRS): a hillshade under the "
                        "site map and the terrain line in each profile section")
    r.add_argument("--format", action="append", metavar="FMT",
                   help="html, pdf or both (repeatable or comma separated; default both)")
    r.set_defaults(handler=run_report)


def _formats(args):
    out = []
    for v in getattr(args, "format", None) or []:
        out += [x.strip().lower() for x in str(v).split(",") if x.strip()]
    return list(dict.fromkeys(out)) or ["html", "pdf"]


def _is_many_series(path):
    from ..input.survey_file import load_toml
    data, _ = load_toml(path)
    return str(data.get("format", "")).strip() == "profileshift/2"


def _reduce_series(path, method):
    """Many series: (the reference-to-last pair's results and survey, series, inputs)."""
    from ..input.crs import add_survey_crs_lineage, survey_grid_scale
    from ..input.epoch_survey import read_epoch_survey
    from ..method.epochs import reduce_epochs
    es = read_epoch_survey(path)
    for p in es.pairs:
        survey_grid_scale(p.survey)
    res = reduce_epochs(es, method=method, grid_scale=survey_grid_scale)
    last = res.meta["epochs"][-1]["id"]
    pick = [(p, r) for p, r in res.pairs if p.kind == "direct" and p.current == last] \
        or res.pairs[-1:]
    pair, results = pick[0]
    add_survey_crs_lineage(pair.survey, results)
    return results, pair.survey, res, [os.path.abspath(path)] + list(es.table_paths.values())


def run_report(args):
    """Reduce the survey and write the report."""
    from ..outputs.report import ReportRequest, write_report
    from .run import load_and_reduce
    request = ReportRequest(formats=_formats(args), dem=args.dem, overwrite=args.overwrite)
    bar = progress_bar(args)
    if _is_many_series(args.survey):
        results, survey, epochs, inputs = _reduce_series(args.survey, args.method)
    else:
        survey, results = load_and_reduce(args.survey, args.method, bar, args=args)
        epochs = None
        inputs = [os.path.abspath(args.survey)] + list(
            survey.options.get("table_paths", {}).values())
    argv = getattr(args, "argv", None)
    command = "profileshift " + shlex.join(argv) if argv is not None else "profileshift report"
    options = dict(method=results.meta.get("method"), formats=",".join(request.formats),
                   dem=args.dem or "none",
                   **{f"survey {k}": v for k, v in (survey.options or {}).items()
                      if k != "table_paths"})
    from .. import __version__
    written = write_report(results, survey, args.output, request, inputs, command, options,
                           epochs=epochs, progress=bar, software=f"profileshift {__version__}")
    if not args.quiet:
        for w in results.meta.get("warnings", []):
            print(f"warning: {w}")
        npf = len(results.meta.get("profiles", []))
        print(f"{results.meta.get('survey')}: report of {len(results)} benchmarks in {npf} "
              f"profile{'s' * (npf != 1)}")
        for w in written:
            print(f"wrote {w}")
    return 0
