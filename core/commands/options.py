"""Command-line options shared by the commands: common flags, outputs, progress.

Parsing stays here; what the options mean for the writing is
:class:`..outputs.writing.OutputRequest`.  Importing this module imports no
numpy (``profileshift --help`` starts fast).
"""

import math
import sys

from ..input.errors import SurveyError
from ..outputs.layer_names import LAYER_NAMES
from ..outputs.writing import DEFAULT_FORMATS, FORMATS, OutputRequest

__all__ = ["add_common_arguments", "add_output_arguments", "output_request", "progress_bar",
           "METHOD_CHOICES"]

METHOD_CHOICES = ("rigorous", "paper", "adjusted")


def add_common_arguments(sp, methods=METHOD_CHOICES):
    """-o, --method, --overwrite and -q/-v."""
    sp.add_argument("-o", "--output", required=True, metavar="OUTDIR",
                    help="output folder (created if missing)")
    sp.add_argument("--method", choices=list(methods),
                    help="override the survey's [options] method")
    sp.add_argument("--overwrite", action="store_true", help="replace existing outputs")
    g = sp.add_mutually_exclusive_group()
    g.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    g.add_argument("-v", "--verbose", action="store_true", help="print more detail")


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
                        "chosen so that the largest shift is drawn at ~7%% of the site)")
    g.add_argument("--no-pictures", action="store_true", help="do not write map.png and the "
                                                              "profile_<id>.png pictures")


def _split(values):
    out = []
    if isinstance(values, str):
        values = [values]
    for v in values or []:
        out += [x.strip().lower() for x in str(v).split(",") if x.strip()]
    return out


def _scale(value):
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
    fmts = _split(getattr(args, "format", None)) or list(DEFAULT_FORMATS)
    for f in fmts:
        if f not in FORMATS:
            raise SurveyError(f"--format: unknown output format {f!r}: expected one of "
                              f"{', '.join(FORMATS)}")
    lays = _split(getattr(args, "layers", None)) or list(LAYER_NAMES[::-1])
    for n in lays:
        if n not in LAYER_NAMES:
            raise SurveyError(f"--layers: unknown layer {n!r}: expected some of "
                              f"{', '.join(LAYER_NAMES[::-1])}")
    return OutputRequest(formats=list(dict.fromkeys(fmts)),
                         layers=[n for n in LAYER_NAMES[::-1] if n in lays],
                         scale=_scale(getattr(args, "scale", None)),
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
