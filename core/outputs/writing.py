"""All outputs of a run written at once: results.csv, GeoPackage or files, pictures.

``OUTDIR`` receives, by default, ``results.csv``, ``results.gpkg`` (styled
layers) and the pictures: the site map ``map.png`` and one section picture
``profile_<id>.png`` per profile (past :data:`PROFILE_PICTURE_LIMIT`
profiles the site map only, unless ``all_profiles``); an
:class:`OutputRequest` picks among csv, gpkg, geojson (one file per layer) and
shp (one shapefile per layer), the layers, the vector exaggeration, whether
the pictures are drawn and the DEM under them.  :func:`write_epoch_outputs` does the same for many
series.

Writing is all or nothing: every option, name and dependency is checked
first; then every output is written into a hidden staging folder in
``OUTDIR`` and only when all are complete are they renamed into place
(:class:`.atomic.AtomicBatch`).  A full disk, an error or an interrupt leaves
the previous outputs as they were.
"""

import os
import signal
from dataclasses import dataclass, field

from .layer_names import LAYER_NAMES
from .progress import ProgressBar
from ..input.errors import SurveyError

__all__ = ["OutputRequest", "write_outputs", "write_epoch_outputs", "epoch_output_names",
           "output_names",
           "picture_plan", "pictures_note", "PROFILE_PICTURE_LIMIT",
           "FORMATS", "DEFAULT_FORMATS", "PICTURES", "TermAsInterrupt"]

FORMATS = ("csv", "gpkg", "geojson", "shp")
DEFAULT_FORMATS = ("csv", "gpkg")
PICTURES = ("map.png",)       # and profile_<id>.png, see picture_plan
#: past this many profiles a run writes the site map only (``all_profiles`` for the rest)
PROFILE_PICTURE_LIMIT = 50


@dataclass
class OutputRequest:
    """What to write: formats, layers, exaggeration, pictures (every section picture
    past the limit with ``all_profiles``; a DEM under them), and whether an existing
    output may be replaced."""
    formats: list = field(default_factory=lambda: list(DEFAULT_FORMATS))
    layers: list = field(default_factory=lambda: list(LAYER_NAMES[::-1]))
    scale: float = None
    pictures: bool = True
    overwrite: bool = False
    all_profiles: bool = False
    dem: str = None
    extra: dict = field(default_factory=dict)   # further files {name: text}, e.g. a record


def picture_plan(results, request):
    """The pictures a run writes: (names, [(profile id, name)], profiles left out)."""
    if not request.pictures:
        return [], [], 0
    from .pictures import section_picture_names
    ids = [p["id"] for p in results.meta.get("profiles", [])]
    if len(ids) > PROFILE_PICTURE_LIMIT and not request.all_profiles:
        return list(PICTURES), [], len(ids)
    sections = list(zip(ids, section_picture_names(ids)))
    return list(PICTURES) + [n for _, n in sections], sections, 0


def pictures_note(results, request):
    """One line for the user when the section pictures were left out, else None."""
    left = picture_plan(results, request)[2]
    if not left:
        return None
    return (f"{left} profiles: wrote the site map only; pass --all-profiles for one "
            f"section picture per profile (profile_<id>.png)")


def output_names(formats, layers, pictures):
    """File names written into OUTDIR for these options (``pictures``: their names)."""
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
    return names + list(pictures or [])


class TermAsInterrupt:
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


def _check_libraries(results, survey, geo, pictures):
    """The CRS (projected, metres) and the libraries the requested outputs need."""
    if geo or pictures:
        from ..input.crs import check_projected_metres
        check_projected_metres(results.meta.get("crs"),
                               (os.path.basename(survey.source) if survey is not None
                                and getattr(survey, "source", None) else None, None, "crs"))
    if geo:
        from .gpkg import need_libraries
        need_libraries()
    if pictures:
        from .pictures import need_matplotlib
        need_matplotlib()


def write_outputs(results, survey, outdir, request, inputs, progress=None):
    """Write every requested output of ``results`` into ``outdir``; return the paths.

    Parameters
    ----------
    results : Results
    survey : Survey or None
        Names the survey file in messages.
    outdir : str
    request : OutputRequest
    inputs : sequence of str
        Input files, which an output may never replace (the DEM of ``request`` is
        one too).
    progress : ProgressBar, optional
        Its ``writing`` stage fills the second half of the bar.

    Everything is validated first (file names, ``overwrite``, outputs equal to
    inputs, CRS, libraries); then all outputs are staged and renamed together.
    Errors are :class:`SurveyError`.
    """
    from .atomic import AtomicBatch, prepare_outdir
    formats, layers, scale = request.formats, request.layers, request.scale
    pictures = request.pictures
    bar = progress or ProgressBar(False)
    pics, sections, _ = picture_plan(results, request)
    names = output_names(formats, layers, pics) + list(request.extra)
    prepare_outdir(outdir, names, request.overwrite,
                   list(inputs) + ([request.dem] if request.dem else []))
    geo = [f for f in formats if f in ("gpkg", "geojson", "shp")]
    _check_libraries(results, survey, geo, pictures)
    terrain = None
    if pictures and request.dem:
        from .dem import open_dem
        terrain = open_dem(request.dem, results)

    # ---- compute everything in memory --------------------------------------
    frames, ex = None, scale
    if geo:
        from . import gpkg as G
        tables = G.layer_tables(results, layers, exaggeration=scale)
        ex = tables["exaggeration"]
        frames = G.geodataframes(tables, results.meta.get("crs"))
    results.meta["exaggeration"] = ex     # the layers'; the map states its own

    done = [0]

    def tick(n=1):
        done[0] += n
        bar(done[0] / max(len(names), 1))

    bar.stage("writing", 0.5, 1.0)
    written = []
    with TermAsInterrupt():
        with AtomicBatch(outdir) as batch:
            for f in formats:
                written += _write_format(batch, f, results, frames, layers, ex, outdir)
                tick(len(written) - done[0])
            if pictures:
                written += _write_pictures(batch, results, scale, sections, terrain, tick)
            for name, text in request.extra.items():
                batch.write(name, text)
                written.append(name)
    bar.close()
    return [os.path.join(outdir, n) for n in written]


def _write_pictures(batch, results, scale, sections, terrain, tick):
    """Stage map.png and the section pictures; return their names.  The map
    exaggerates the vectors by ``scale`` (None: :func:`.pictures.map_exaggeration`)."""
    from . import pictures as P
    batch.write("map.png", lambda p: P.map_picture(results, p, exaggeration=scale,
                                                   terrain=terrain))
    tick()
    painter = P.SectionPainter(results, terrain=terrain) if sections else None
    for pid, n in sections:
        batch.write(n, lambda p, pid=pid: painter.write(pid, p))
        tick()
    return list(PICTURES) + [n for _, n in sections]


def _write_format(batch, fmt, results, frames, layers, exaggeration, outdir):
    """Stage the outputs of one format; return their names."""
    from . import gpkg as G
    if fmt == "csv":
        batch.write("results.csv", results.to_csv_bytes())
        return ["results.csv"]
    if fmt == "gpkg":
        from .styles import qml
        st = {n: qml(n, results["d_horizontal_mm"] if n == "vectors" else None)
              for n in frames}
        batch.write("results.gpkg",
                    lambda p: G.write_gpkg(p, frames, results.meta, exaggeration, st))
        return ["results.gpkg"]
    written = []
    for n in layers:
        files = G.expected_files(fmt, n)
        batch.write(files[0], lambda p, n=n: G.write_layer_file(p, frames[n], fmt, n))
        missing = [x for x in files if x not in batch.staged()]
        if missing:
            raise SurveyError(f"the {fmt} writer did not write {missing[0]}", outdir)
        written += files
    return written


def epoch_output_names(res, pictures=True, layers=True):
    """File names :func:`write_epoch_outputs` writes for ``res``: series.csv,
    velocities.csv, pairs.csv, epochs.gpkg (``layers``), history_<profile>.png
    (``pictures``)."""
    from .epochs_layers import GPKG_NAME
    from .epochs_plot import picture_name
    pics = [picture_name(p["id"]) for p in res.meta["profiles"]] if pictures else []
    return ["series.csv", "velocities.csv", "pairs.csv"] + ([GPKG_NAME] if layers else []) \
        + pics


def write_epoch_outputs(res, out, inputs=(), overwrite=False, pictures=True, layers=True,
                        scale=None):
    """Write series.csv, velocities.csv, pairs.csv, epochs.gpkg and history_<profile>.png
    of ``res`` into ``out``, all or nothing (:class:`.atomic.AtomicBatch`); return the
    paths."""
    from .atomic import AtomicBatch, prepare_outdir
    from .epochs_layers import GPKG_NAME, epoch_layer_tables, write_epochs_gpkg
    profiles = [p["id"] for p in res.meta["profiles"]]
    names = epoch_output_names(res, pictures, layers)
    pics = [n for n in names if n.startswith("history_")]
    prepare_outdir(out, names, overwrite, inputs)
    tables = None
    if layers:
        from .gpkg import need_libraries
        need_libraries()
        tables = epoch_layer_tables(res, scale)
        res.meta["exaggeration"] = tables["exaggeration"]
    if pics:
        from .pictures import need_matplotlib
        need_matplotlib()
    with TermAsInterrupt():
        with AtomicBatch(out) as batch:
            batch.write("series.csv", res.series_csv_text())
            batch.write("velocities.csv", res.velocities_csv_text())
            batch.write("pairs.csv", res.pairs_csv_text())
            if layers:
                batch.write(GPKG_NAME, lambda p: write_epochs_gpkg(p, res, tables))
            if pics:
                from .epochs_plot import history_figure, history_rows
                rows = history_rows(res)         # the series grouped once
                for pid, n in zip(profiles, pics):
                    batch.write(n, lambda p, pid=pid: history_figure(
                        res, pid, p, rows=rows.get(pid, ())))
    return [os.path.join(out, n) for n in names]
