"""Command-line options shared by the commands: common flags, outputs, progress.

Parsing stays here; what the options mean for the writing is
:class:`..outputs.writing.OutputRequest`.  Importing this module imports no
numpy (``profileshift --help`` starts fast).
"""

import math
import os
import sys

from ..input.errors import SurveyError
from ..outputs.layer_names import LAYER_NAMES
from ..outputs.writing import DEFAULT_FORMATS, FORMATS, OutputRequest

__all__ = ["add_common_arguments", "add_output_arguments", "output_request", "progress_bar",
           "significance_level", "split_list", "add_dem_argument", "exaggeration", "survey_inputs", "METHOD_CHOICES"]

METHOD_CHOICES = ("rigorous", "paper", "adjusted")


ALPHA_HELP = ("significance level of the test of every shift (moving or not) and of the "
              "adjusted method's variance-factor test (default 0.05)")


def add_common_arguments(sp, methods=METHOD_CHOICES, alpha_help=ALPHA_HELP):
    """-o, --method, --overwrite, --alpha and -q/-v."""
    sp.add_argument("-o", "--output", required=True, metavar="OUTDIR",
                    help="output folder (created if missing)")
    sp.add_argument("--method", choices=list(methods),
                    help="override the survey's [options] method")
    sp.add_argument("--overwrite", action="store_true", help="replace existing outputs")
    sp.add_argument("--alpha", type=float, default=0.05, metavar="A", help=alpha_help)
    g = sp.add_mutually_exclusive_group()
    g.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    g.add_argument("-v", "--verbose", action="store_true", help="print more detail")


def significance_level(args):
    """The --alpha of the parsed options, checked: 0 < alpha < 1."""
    alpha = getattr(args, "alpha", 0.05)
    if not (math.isfinite(alpha) and 0.0 < alpha < 1.0):
        raise SurveyError(f"--alpha must lie between 0 and 1, got {alpha}")
    return alpha


def survey_inputs(path, survey):
    """The input files of the survey read from ``path``, which no output may replace:
    the survey file, its tables and the images they name (absolute paths)."""
    return [os.path.abspath(path)] + list(survey.options.get("table_paths", {}).values())


def add_dem_argument(sp):
    """--dem: the terrain under the pictures (run, demo, report)."""
    sp.add_argument("--dem", metavar="DEM.tif",
                    help="a terrain model (any GDAL raster, any CRS): a hillshade under the "
                         "site map and the terrain line in each profile section")


def add_output_arguments(sp):
    """Add --format, --layers, --scale and --no-pictures to a subparser."""
    g = sp.add_argument_group("outputs")
    g.add_argument("--format", action="append", metavar="FMT",
                   help="output format, repeatable or comma separated: "
                        f"{', '.join(FORMATS)} (default: csv,gpkg and the pictures)")
    g.add_argument("--layers", metavar="NAMES",
                   help="layers to write, comma separated (default: all of "
                        f"{', '.join(LAYER_NAMES[::-1])})")
    g.add_argument("--scale", metavar="X",
                   help="exaggeration of the shift vectors and ellipses (> 0; default: "
                        "the largest shift drawn at ~7%% of the site, and on map.png no "
                        "longer than ~30%% of the spacing of the profiles)")
    g.add_argument("--no-pictures", action="store_true", help="do not write map.png and the "
                                                              "profile_<id>.png pictures")


def split_list(values):
    """The values of a repeatable, comma-separated option, lower case, in order."""
    out = []
    if isinstance(values, str):
        values = [values]
    for v in values or []:
        out += [x.strip().lower() for x in str(v).split(",") if x.strip()]
    return out


def exaggeration(value):
    """The --scale of the parsed options (None: automatic), checked: a number > 0."""
    if value is None:
        return None
    try:
        scale = float(value)
    except ValueError:
        scale = math.nan
    if not (math.isfinite(scale) and scale > 0):
        raise SurveyError(f"--scale: the exaggeration must be a number > 0, got {value!r}")
    return scale


def output_request(args):
    """The :class:`OutputRequest` of the parsed options.

    Raises SurveyError (one line) on a bad value; called before the reduction.
    """
    fmts = split_list(getattr(args, "format", None)) or list(DEFAULT_FORMATS)
    for f in fmts:
        if f not in FORMATS:
            raise SurveyError(f"--format: unknown output format {f!r}: expected one of "
                              f"{', '.join(FORMATS)}")
    lays = split_list(getattr(args, "layers", None)) or list(LAYER_NAMES[::-1])
    for n in lays:
        if n not in LAYER_NAMES:
            raise SurveyError(f"--layers: unknown layer {n!r}: expected some of "
                              f"{', '.join(LAYER_NAMES[::-1])}")
    return OutputRequest(formats=list(dict.fromkeys(fmts)),
                         layers=[n for n in LAYER_NAMES[::-1] if n in lays],
                         scale=exaggeration(getattr(args, "scale", None)),
                         pictures=not getattr(args, "no_pictures", False),
                         overwrite=getattr(args, "overwrite", False))


def progress_bar(args):
    """A :class:`..outputs.progress.ProgressBar` on stderr when it is a terminal (not
    with --quiet); silent otherwise.  The reduction fills the first half of the bar,
    the writing of the outputs the second."""
    from ..outputs.progress import ProgressBar
    try:
        tty = sys.stderr.isatty()
    except (AttributeError, ValueError):
        tty = False
    bar = ProgressBar(tty and not getattr(args, "quiet", False))
    bar.span = (0.0, 0.5)
    return bar
