"""The ``profileshift`` command.

Bad input prints one line naming the file, row and column and exits with
status 2; nothing is written then.  Heavy modules are imported only by the
subcommands that need them, so ``profileshift --help`` starts fast.
"""

import argparse
import os
import sys

from .errors import SurveyError

__all__ = ["main", "demo_survey_path"]


def demo_survey_path():
    """Path of the example survey bundled with the package."""
    from . import data
    return os.path.join(os.path.dirname(data.__file__), "demo", "survey.toml")


def _parser():
    p = argparse.ArgumentParser(
        prog="profileshift",
        description="Displacements of landslide profile-line benchmarks from phototheodolite "
                    "pseudo-parallaxes, taped distances and geodetic shifts.")
    from . import __version__
    p.add_argument("--version", action="version", version=f"profileshift {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    def common(sp):
        sp.add_argument("-o", "--output", required=True, metavar="OUTDIR",
                        help="output folder (created if missing)")
        sp.add_argument("--method", choices=["rigorous", "paper", "adjusted"],
                        help="override the survey's [options] method")
        sp.add_argument("--overwrite", action="store_true",
                        help="replace existing outputs")
        g = sp.add_mutually_exclusive_group()
        g.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
        g.add_argument("-v", "--verbose", action="store_true", help="print more detail")
        try:
            from .outputs import add_output_arguments
        except ImportError:
            return
        add_output_arguments(sp)

    r = sub.add_parser("run", help="reduce a survey file", description="Reduce a survey "
                       "(format profileshift/1) and write OUTDIR/results.csv.")
    r.add_argument("survey", metavar="SURVEY.toml")
    common(r)
    d = sub.add_parser("demo", help="run the bundled example survey",
                       description="Reduce the example survey shipped with profileshift.")
    common(d)
    c = sub.add_parser("check", help="validate a survey file without reducing it")
    c.add_argument("survey", metavar="SURVEY.toml")
    for hook in _extra_commands():
        hook(sub)
    return p


def _extra_commands():
    hooks = []
    for mod in ("stereo_cli", "epochs_cli"):
        try:
            m = __import__(f"{__package__}.{mod}", fromlist=["add_command"])
        except ImportError:
            continue
        hooks.append(m.add_command)
    return hooks


def _say(args, *msg):
    if not getattr(args, "quiet", False):
        print(*msg)


def load_and_reduce(path, method=None, progress=None, check_crs=True):
    """Read, check and reduce a survey file: (survey, results)."""
    from .survey import read_survey
    from .reduction import reduce_survey
    survey = read_survey(path)
    grid_scale = 1.0
    if check_crs:
        grid_scale = survey_grid_scale(survey)
    res = reduce_survey(survey, method=method, grid_scale=grid_scale, progress=progress)
    if check_crs:
        _crs_lineage(survey, res)
    return survey, res


def _crs_lineage(survey, res):
    """Meridian convergence and factors at the site (and per alignment) into the meta."""
    from .crs import site_factors, site_report
    from .gridscale import add_crs_lineage, alignment_sites
    bm = survey.benchmarks
    conv = []
    if survey.alignments:
        conv = site_factors(survey.crs, *alignment_sites(survey)[:2])["convergence_deg"]
    add_crs_lineage(res.meta, site_report(survey.crs, bm.E, bm.N, bm.H), conv)


def survey_grid_scale(survey):
    """Check the survey CRS (pyproj) and return the combined factor per alignment."""
    from .crs import check_survey_crs, site_factors
    bm = survey.benchmarks
    line = None
    text_path = survey.source
    try:
        with open(text_path, encoding="utf-8") as fh:
            for i, l in enumerate(fh, 1):
                if l.strip().startswith("crs"):
                    line = i
                    break
    except OSError:
        pass
    check_survey_crs(survey.crs, bm.E, bm.N, (os.path.basename(survey.source), line, "crs"))
    if survey.options.get("grid_scale") is not None:
        return float(survey.options["grid_scale"])
    from .gridscale import alignment_sites
    k = site_factors(survey.crs, *alignment_sites(survey))["combined"]
    return k if survey.alignments else float(k[0])


def _run(args, path):
    from .atomic import prepare_outdir, write_atomic
    progress = None
    try:
        from .outputs import check_output_arguments, progress_bar
    except ImportError:
        pass
    else:
        check_output_arguments(args)
        progress = progress_bar(args)
    survey, res = load_and_reduce(path, args.method, progress)
    outdir = args.output
    inputs = [os.path.abspath(path)] + list(survey.options.get("table_paths", {}).values())
    try:
        from .outputs import write_outputs
    except ImportError:
        write_outputs = None
    if write_outputs is not None:
        written = write_outputs(res, survey, outdir, args, inputs)
    else:
        prepare_outdir(outdir, ["results.csv"], args.overwrite, inputs)
        write_atomic(os.path.join(outdir, "results.csv"), res.to_csv_text())
        written = [os.path.join(outdir, "results.csv")]
    for w in res.meta["warnings"]:
        _say(args, f"warning: {w}")
    if getattr(args, "verbose", False):
        for a in res.meta["alignments"]:
            print(f"{a['id']}: {a['station']} -> {a['target']}, {a['length_m']:.2f} m, "
                  f"orientation {a['orientation']}, pointing precision "
                  f"px {a['sigma_px_mm'] * 1000:.1f} um, pz {a['sigma_pz_mm'] * 1000:.1f} um")
            if "convergence_deg" in a:
                print(f"{a['id']}: grid azimuth {a['azimuth_deg']:.4f} deg, true azimuth "
                      f"{a['true_azimuth_deg']:.4f} deg, combined grid factor "
                      f"{a['grid_scale']:.8f}")
        cs = res.meta.get("crs_site")
        if cs:
            print(f"CRS {cs['crs']} ({cs['crs_name']}) at lon {cs['lon']:.5f}, lat "
                  f"{cs['lat']:.5f}: scale {cs['scale']:.8f}, height factor "
                  f"{cs['height_factor']:.8f}, combined {cs['combined']:.8f}, meridian "
                  f"convergence {cs['convergence_deg']:+.5f} deg (true = grid + convergence)")
    _say(args, f"{survey.name}: {len(res)} benchmarks, method {res.meta['method']}, epochs "
               f"{survey.epochs[0]} -> {survey.epochs[1]}")
    for w in written:
        _say(args, f"wrote {w}")
    return 0


def main(argv=None):
    """Entry point; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "run":
            return _run(args, args.survey)
        if args.command == "demo":
            rc = _run(args, demo_survey_path())
            if rc == 0:                       # and the four-series demo into OUT/epochs
                from .epochs_cli import run_demo_epochs
                rc = run_demo_epochs(args)
            return rc
        if args.command == "check":
            from .survey import read_survey
            s = read_survey(args.survey)
            survey_grid_scale(s)
            print(f"{args.survey}: valid ({len(s.benchmarks)} benchmarks, "
                  f"{len(s.alignments)} alignments, {len(s.pointings)} pointings)")
            return 0
        if hasattr(args, "handler"):
            return args.handler(args)
        _parser().print_help()
        return 2
    except SurveyError as e:
        print(f"profileshift: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("profileshift: interrupted; outputs left as they were", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
