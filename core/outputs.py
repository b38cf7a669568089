"""Output options of ``profileshift run``/``demo`` and the writing of all outputs.

``OUTDIR`` receives, by default, ``results.csv``, ``results.gpkg`` (styled
layers) and the pictures ``map.png`` and ``profile.png``; ``--format`` picks
among csv, gpkg, geojson (one file per layer) and shp (one shapefile per
layer), ``--layers`` the layers, ``--scale`` the vector exaggeration and
``--no-pictures`` drops the pictures.

Writing is all or nothing: every option, name and dependency is checked
first; then every output is written into a hidden staging folder in
``OUTDIR`` and only when all are complete are they renamed into place
(:class:`.atomic.AtomicBatch`).  A full disk, an error or an interrupt leaves
the previous outputs as they were.
"""

import math
import os
import signal
import sys
import time

from .errors import SurveyError

__all__ = ["add_output_arguments", "check_output_arguments", "progress_bar", "write_outputs",
           "output_names", "FORMATS", "DEFAULT_FORMATS"]

FORMATS = ("csv", "gpkg", "geojson", "shp")
DEFAULT_FORMATS = ("csv", "gpkg")
PICTURES = ("map.png", "profile.png")


def add_output_arguments(sp):
    """Add --format, --layers, --scale and --no-pictures to a subparser."""
    from .layer_names import LAYER_NAMES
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
    g.add_argument("--no-pictures", action="store_true", help="do not write map.png and "
                                                              "profile.png")


def _split(values):
    out = []
    if isinstance(values, str):
        values = [values]
    for v in values or []:
        out += [x.strip().lower() for x in str(v).split(",") if x.strip()]
    return out


def check_output_arguments(args):
    """Validate the output options; store ``args._formats``, ``_layers``, ``_scale``.

    Raises SurveyError (one line) on a bad value; called before the reduction.
    """
    from .layer_names import LAYER_NAMES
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
    scale = getattr(args, "scale", None)
    if scale is not None:
        try:
            scale = float(scale)
        except ValueError:
            raise SurveyError(f"--scale: the exaggeration must be a number > 0, got "
                              f"{args.scale!r}") from None
        if not (math.isfinite(scale) and scale > 0):
            raise SurveyError(f"--scale: the exaggeration must be a number > 0, got "
                              f"{args.scale!r}")
    args._formats = list(dict.fromkeys(fmts))
    args._layers = [n for n in LAYER_NAMES[::-1] if n in lays]
    args._scale = scale
    return args


# ---------------------------------------------------------------------------
# progress

class _Bar:
    """Progress bar on stderr, drawn only on a terminal and after a moment."""

    def __init__(self, enabled, stream=None, delay=0.4, width=30):
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.delay, self.width = delay, width
        self.t0 = time.monotonic()
        self.span = (0.0, 1.0)
        self.label = "reducing"
        self.drawn = False
        self.last = -1

    def stage(self, label, lo, hi):
        self.label, self.span = label, (lo, hi)
        self(0.0)

    def __call__(self, fraction):
        if not self.enabled:
            return
        lo, hi = self.span
        f = min(max(lo + (hi - lo) * float(fraction), 0.0), 1.0)
        if not self.drawn and time.monotonic() - self.t0 < self.delay:
            return
        pct = int(round(100 * f))
        if pct == self.last and self.drawn:
            return
        self.last = pct
        n = int(round(self.width * f))
        self.stream.write(f"\r{self.label:<9} [{'#' * n}{'.' * (self.width - n)}] {pct:3d}%")
        self.stream.flush()
        self.drawn = True

    def close(self):
        if self.enabled and self.drawn:
            self.stream.write("\r" + " " * (self.width + 18) + "\r")
            self.stream.flush()


def progress_bar(args):
    """A callable(fraction) drawing a bar on stderr when it is a terminal (not with
    --quiet); silent otherwise.  The reduction fills the first half, the writing
    of the outputs (same bar, kept on ``args``) the second."""
    try:
        tty = sys.stderr.isatty()
    except (AttributeError, ValueError):
        tty = False
    bar = _Bar(tty and not getattr(args, "quiet", False))
    bar.span = (0.0, 0.5)
    args._progress_bar = bar
    return bar


# ---------------------------------------------------------------------------
# writing

def output_names(formats, layers, pictures):
    """File names written into OUTDIR for these options."""
    from .gpkg import expected_files
    names = []
    for f in formats:
        if f == "csv":
            names.append("results.csv")
        elif f == "gpkg":
            names.append("results.gpkg")
        else:
            for n in layers:
                names += expected_files(f, n)
    if pictures:
        names += list(PICTURES)
    return names


class _TermAsInterrupt:
    """Turn SIGTERM into KeyboardInterrupt while writing, so staging is cleaned up."""

    def __enter__(self):
        self.old = None
        try:
            self.old = signal.signal(signal.SIGTERM, self._raise)
        except (ValueError, OSError):  # not the main thread
            self.old = None
        return self

    @staticmethod
    def _raise(signum, frame):
        raise KeyboardInterrupt

    def __exit__(self, *exc):
        if self.old is not None:
            signal.signal(signal.SIGTERM, self.old)
        return False


def write_outputs(results, survey, outdir, args, inputs):
    """Write every requested output of ``results`` into ``outdir``; return the paths.

    Everything is validated first (options, file names, --overwrite, outputs
    equal to inputs, CRS, libraries); then all outputs are staged and renamed
    together.  Errors are :class:`SurveyError`.
    """
    from .atomic import AtomicBatch, prepare_outdir
    if not hasattr(args, "_formats"):
        check_output_arguments(args)
    formats, layers, scale = args._formats, args._layers, args._scale
    pictures = not getattr(args, "no_pictures", False)
    bar = getattr(args, "_progress_bar", None) or _Bar(False)
    names = output_names(formats, layers, pictures)
    prepare_outdir(outdir, names, getattr(args, "overwrite", False), inputs)

    geo = [f for f in formats if f in ("gpkg", "geojson", "shp")]
    crs = results.meta.get("crs")
    if geo or pictures:
        from .crs import check_projected_metres
        check_projected_metres(crs, (os.path.basename(survey.source) if survey is not None
                                     and getattr(survey, "source", None) else None,
                                     None, "crs"))
    if geo:
        from .gpkg import need_libraries
        need_libraries()
    if pictures:
        from .pictures import need_matplotlib
        need_matplotlib()

    # ---- compute everything in memory --------------------------------------
    from . import gpkg as G
    tables = frames = None
    ex = scale
    if geo or pictures:
        tables = G.layer_tables(results, layers if geo else ("vectors",), exaggeration=scale)
        ex = tables["exaggeration"]
    if geo:
        frames = G.geodataframes(tables, crs)
    results.meta["exaggeration"] = ex

    steps = len(names)
    done = [0]

    def tick():
        done[0] += 1
        bar(done[0] / max(steps, 1))

    bar.stage("writing", 0.5, 1.0)
    written = []
    with _TermAsInterrupt():
        with AtomicBatch(outdir) as batch:
            for f in formats:
                if f == "csv":
                    batch.write("results.csv", results.to_csv_text())
                    written.append("results.csv")
                    tick()
                elif f == "gpkg":
                    from .styles import qml
                    st = {n: qml(n, results["d_horizontal_mm"] if n == "vectors" else None)
                          for n in frames}
                    batch.write("results.gpkg",
                                lambda p: G.write_gpkg(p, frames, results.meta, ex, st))
                    written.append("results.gpkg")
                    tick()
                else:
                    for n in layers:
                        files = G.expected_files(f, n)
                        batch.write(files[0], lambda p, n=n: G.write_layer_file(
                            p, frames[n], f, n))
                        missing = [x for x in files if x not in batch.staged()]
                        if missing:
                            raise SurveyError(f"the {f} writer did not write {missing[0]}",
                                              outdir)
                        written += files
                        for _ in files:
                            tick()
            if pictures:
                from . import pictures as P
                batch.write("map.png", lambda p: P.map_picture(results, p, exaggeration=ex))
                tick()
                batch.write("profile.png", lambda p: P.profile_picture(results, p))
                tick()
                written += list(PICTURES)
    bar.close()
    return [os.path.join(outdir, n) for n in written]

