"""``profileshift run``, ``demo`` and ``check``: one survey file to results.csv,
the styled GeoPackage and the pictures.

Bad input raises :class:`..input.errors.SurveyError`; :func:`.main.main` prints
its one line and exits 2, and nothing is written then.
"""

import os

from .measure import add_measure_arguments, measure_loaded
from .options import (add_common_arguments, add_output_arguments, output_request, progress_bar,
                      significance_level)

__all__ = ["add_commands", "load_and_reduce", "run_survey", "add_picture_arguments",
           "picture_request"]


def add_commands(sub):
    """Register run, demo and check."""
    r = sub.add_parser("run", help="reduce a survey file", description="Reduce a survey "
                       "(format profileshift/1) and write OUTDIR/results.csv.")
    r.add_argument("survey", metavar="SURVEY.toml")
    add_common_arguments(r)
    add_output_arguments(r)
    add_picture_arguments(r)
    add_measure_arguments(r)
    r.set_defaults(handler=lambda args: run_survey(args, args.survey))
    d = sub.add_parser("demo", help="run the bundled example survey",
                       description="Reduce the example survey shipped with profileshift.")
    add_common_arguments(d)
    add_output_arguments(d)
    add_picture_arguments(d)
    d.set_defaults(handler=run_demo)
    c = sub.add_parser("check", help="validate a survey file without reducing it")
    c.add_argument("survey", metavar="SURVEY.toml")
    c.set_defaults(handler=check_survey)


def add_picture_arguments(sp):
    """--all-profiles and --dem (the pictures' options besides --no-pictures)."""
    from ..outputs.writing import PROFILE_PICTURE_LIMIT
    g = sp.add_argument_group("pictures")
    g.add_argument("--all-profiles", action="store_true",
                   help="write profile_<id>.png for every profile also past "
                        f"{PROFILE_PICTURE_LIMIT} profiles (default: the site map only then)")
    g.add_argument("--dem", metavar="DEM.tif",
                   help="a terrain model (any GDAL raster, any CRS): a hillshade under the "
                        "map and the terrain line in each profile section")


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


def load_and_reduce(path, method=None, progress=None, check_crs=True, args=None, alpha=0.05,
                    watch=None):
    """Read, check and reduce a survey file: (survey, results).  A survey naming
    images is measured first (the options in ``args``, see commands/measure.py;
    ``watch`` a chips callback called for every point); ``alpha`` is the level of
    the significance tests."""
    from ..input.crs import add_survey_crs_lineage, survey_grid_scale
    from ..input.survey import read_survey
    from ..method.dispatch import reduce_survey
    survey = read_survey(path)
    grid_scale = survey_grid_scale(survey) if check_crs else 1.0
    if survey.options.get("images") is not None:
        survey, _ = measure_loaded(survey, args, [os.path.abspath(path)] + list(
            survey.options.get("table_paths", {}).values()), watch=watch)
    res = reduce_survey(survey, method=method, grid_scale=grid_scale, progress=progress,
                        alpha=alpha)
    if "measurement" in survey.options:
        from ..measurement.measure import add_quality_columns
        add_quality_columns(res, survey.options["measurement"])
    if check_crs:
        add_survey_crs_lineage(survey, res)
    return survey, res


def run_survey(args, path):
    """Reduce the survey at ``path`` and write the requested outputs."""
    from ..outputs.writing import pictures_note, write_outputs
    request = picture_request(args)
    alpha = significance_level(args)
    bar = progress_bar(args)
    survey, res = load_and_reduce(path, args.method, bar, args=args, alpha=alpha)
    inputs = [os.path.abspath(path)] + list(survey.options.get("table_paths", {}).values())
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
    """The example survey into OUTDIR, then the four-series demo into OUTDIR/epochs."""
    from ..data import demo_survey_path
    from .epochs import run_demo_epochs
    rc = run_survey(args, demo_survey_path())
    return rc if rc else run_demo_epochs(args)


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
