"""``profileshift run``, ``demo`` and ``check``: one survey file to results.csv,
the styled GeoPackage and the pictures.

Bad input raises :class:`..input.errors.SurveyError`; :func:`.main.main` prints
its one line and exits 2, and nothing is written then.
"""

from .measure import add_measure_arguments, measure_loaded, measure_options, staged_chips
from .options import (add_common_arguments, add_dem_argument, add_output_arguments,
                      output_request, progress_bar, significance_level, survey_inputs)

__all__ = ["add_commands", "load_survey", "reduce_loaded", "load_and_reduce", "run_survey",
           "add_picture_arguments", "picture_request"]


def add_commands(sub):
    """Register run, demo and check."""
    r = sub.add_parser("run", help="reduce a survey file", description="Reduce a survey "
                       "(format profileshift/1) and write OUTDIR/results.csv, "
                       "OUTDIR/results.gpkg (styled QGIS layers), the site map "
                       "OUTDIR/map.png and a section picture OUTDIR/profile_<id>.png per "
                       "profile.  A survey naming images.csv is measured first; its "
                       "record goes to OUTDIR/parallaxes.csv.")
    r.add_argument("survey", metavar="SURVEY.toml", help="the survey file")
    add_common_arguments(r)
    add_output_arguments(r)
    add_picture_arguments(r)
    add_measure_arguments(r)
    r.set_defaults(handler=lambda args: run_survey(args, args.survey))
    d = sub.add_parser("demo", help="run the bundled example survey",
                       description="Reduce the example survey shipped with profileshift "
                                   "into OUTDIR (as 'run' does), then its four-series "
                                   "example into OUTDIR/epochs (as 'epochs --demo' does).")
    add_common_arguments(d)
    add_output_arguments(d)
    add_picture_arguments(d)
    d.set_defaults(handler=run_demo)
    c = sub.add_parser("check", help="validate a survey file without reducing it",
                       description="Read and check a survey file (format profileshift/1): "
                                   "its tables and its CRS; write nothing.")
    c.add_argument("survey", metavar="SURVEY.toml", help="the survey file")
    c.set_defaults(handler=check_survey)


def add_picture_arguments(sp):
    """--all-profiles and --dem (the pictures' options besides --no-pictures)."""
    from ..outputs.writing import PROFILE_PICTURE_LIMIT
    g = sp.add_argument_group("pictures")
    g.add_argument("--all-profiles", action="store_true",
                   help="write profile_<id>.png for every profile also past "
                        f"{PROFILE_PICTURE_LIMIT} profiles (default: the site map only then)")
    add_dem_argument(g)


def picture_request(args):
    """The :class:`OutputRequest` of the parsed options, with the picture options.
    ``--dem`` draws under the pictures, so it cannot go with ``--no-pictures``."""
    from ..input.errors import SurveyError
    if getattr(args, "dem", None) and getattr(args, "no_pictures", False):
        raise SurveyError("--dem draws the terrain under map.png and the section pictures: "
                          "it cannot go with --no-pictures (drop one of the two)")
    request = output_request(args)
    request.all_profiles = bool(getattr(args, "all_profiles", False))
    request.dem = getattr(args, "dem", None)
    return request


def _say(args, *msg):
    if not getattr(args, "quiet", False):
        print(*msg)


def load_survey(path, check_crs=True):
    """Read and check a survey file: (survey, grid scale), the CRS checked with it
    (``check_crs`` False: factor 1)."""
    from ..input.crs import survey_grid_scale
    from ..input.survey import read_survey
    survey = read_survey(path)
    return survey, (survey_grid_scale(survey) if check_crs else 1.0)


def reduce_loaded(survey, grid_scale, method=None, progress=None, check_crs=True, args=None,
                  alpha=0.05, chips=None, watch=None):
    """Reduce a survey read by :func:`load_survey`: (survey, results).  A survey naming
    images is measured first (the options in ``args``, the chips to ``chips``, every
    point to ``watch``, see commands/measure.py) and the survey returned is the
    measured one; ``alpha`` is the level of the significance tests."""
    from ..input.crs import add_survey_crs_lineage
    from ..method.dispatch import reduce_survey
    if survey.options.get("images") is not None:
        stage = getattr(progress, "stage", None)      # a ProgressBar: measuring, reducing
        if stage:
            stage("measuring", 0.0, 0.35)
        survey, _ = measure_loaded(survey, args, chips, progress, watch)
        if stage:
            stage("reducing", 0.35, 0.5)
    res = reduce_survey(survey, method=method, grid_scale=grid_scale, progress=progress,
                        alpha=alpha)
    if "measurement" in survey.options:
        from ..measurement.measure import add_quality_columns
        add_quality_columns(res, survey.options["measurement"])
    if check_crs:
        add_survey_crs_lineage(survey, res)
    return survey, res


def load_and_reduce(path, method=None, progress=None, check_crs=True, args=None, alpha=0.05,
                    watch=None):
    """Read, check and reduce a survey file: (survey, results); see
    :func:`reduce_loaded`.  The chips of ``args.chips`` are written when the
    measurement ends (the caller writes nothing of its own before)."""
    survey, grid_scale = load_survey(path, check_crs)
    with staged_chips(args, survey_inputs(path, survey)) as chips:
        return reduce_loaded(survey, grid_scale, method, progress, check_crs, args, alpha,
                             chips, watch)


def run_survey(args, path):
    """Reduce the survey at ``path`` and write the requested outputs (and the chips of
    a survey naming images, after the outputs: a run that fails writes none)."""
    from ..outputs.writing import pictures_note, write_outputs
    request = picture_request(args)
    alpha = significance_level(args)
    measure_options(args)               # checked before anything is read
    bar = progress_bar(args)
    survey, grid_scale = load_survey(path)
    inputs = survey_inputs(path, survey)
    with staged_chips(args, inputs) as chips:
        survey, res = reduce_loaded(survey, grid_scale, args.method, bar, args=args,
                                    alpha=alpha, chips=chips)
        if "measurement" in survey.options:     # the measured record beside the results
            request.extra["parallaxes.csv"] = survey.options["measurement"].csv_text()
        written = write_outputs(res, survey, args.output, request, inputs, bar)
    for w in res.meta["warnings"]:
        _say(args, f"warning: {w}")
    note = pictures_note(res, request)
    if note:
        _say(args, f"note: {note}")
    if getattr(args, "verbose", False):
        _print_details(res)
    _say(args, f"{survey.name}: {len(res)} benchmarks, method {res.meta['method']}, epochs "
               f"{survey.epochs[0]} -> {survey.epochs[1]}")
    for w in written:
        _say(args, f"wrote {w}")
    return 0


def _print_details(res):
    """--verbose: the alignments and the CRS facts at the site."""
    for a in res.meta["alignments"]:
        print(f"{a['id']}: {a['station']} -> {a['target']}, {a['length_m']:.2f} m, "
              f"orientation {a['orientation']}, pointing precision "
              f"px {a['sigma_px_mm'] * 1000:.1f} um, pz {a['sigma_pz_mm'] * 1000:.1f} um")
        if "convergence_deg" in a:
            print(f"{a['id']}: grid azimuth {a['azimuth_deg']:.4f} deg, true azimuth "
                  f"{a['true_azimuth_deg']:.4f} deg, combined grid factor "
                  f"{a['grid_scale']:.8f}")
    cs = res.meta.get("crs_site")
    if cs and cs.get("lon") is None:     # a local grid: no geographic base
        print(f"CRS {cs['crs']} ({cs['crs_name']}): {cs['grid_scale_source']}")
    elif cs:
        print(f"CRS {cs['crs']} ({cs['crs_name']}) at lon {cs['lon']:.5f}, lat "
              f"{cs['lat']:.5f}: scale {cs['scale']:.8f}, height factor "
              f"{cs['height_factor']:.8f}, combined {cs['combined']:.8f}, meridian "
              f"convergence {cs['convergence_deg']:+.5f} deg (true = grid + convergence)")


def run_demo(args):
    """The example survey into OUTDIR, then the four-series demo into OUTDIR/epochs;
    the second half is reduced and checked first, so that a failure writes neither."""
    from ..data import demo_survey_path
    from .epochs import demo_epochs
    write_epochs = demo_epochs(args)
    rc = run_survey(args, demo_survey_path())
    return rc if rc else write_epochs()


def check_survey(args):
    """Validate a survey file (tables and CRS) without reducing it."""
    from ..input.crs import survey_grid_scale
    from ..input.survey import read_survey
    s = read_survey(args.survey)
    survey_grid_scale(s)
    images = s.options.get("images")
    record = (f"{len(images.files())} images to measure" if images is not None
              else f"{len(s.pointings)} pointings")
    print(f"{args.survey}: valid ({len(s.benchmarks)} benchmarks, "
          f"{len(s.alignments)} alignments, {record})")
    return 0
