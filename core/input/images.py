"""The plates as images: ``images.csv`` (and ``fiducials.csv``), read and validated.

A survey may name ``images = "images.csv"`` in ``[tables]`` in place of
``parallaxes`` (FORMAT.md).  :func:`read_image_tables` reads it, checks every
row (alignment, plate, epoch, file, pixel size and principal point, or the
fiducial marks of a scan) and makes the *skeleton record*: one zero pointing
per point and plate, named after ``images.csv``, so that
:func:`.survey.build_survey` validates the survey and numbers its points and
plates as usual.  The measurement (``core/measurement``) then replaces the
skeleton by the measured record; the reduction refuses a survey whose images
are not measured yet.

No image is opened here (that needs Pillow, imported by the measurement).
"""

import os
from dataclasses import dataclass, field

import numpy as np

from .errors import SurveyError
from .files import not_a_file
from .tables import RawTable, read_csv_table

__all__ = ["ImageSet", "ImageRow", "read_image_tables", "EPOCHS", "FIDUCIAL_COLUMNS"]

EPOCHS = ("reference", "current")
IMAGE_COLUMNS = ("alignment", "plate", "epoch", "file", "pixel_mm", "x0_px", "z0_px")
FIDUCIAL_COLUMNS = ("file", "mark", "x_mm", "z_mm", "col_px", "row_px")


@dataclass
class ImageRow:
    """One image: its plate, epoch and how its pixels map to plate millimetres.

    ``fiducials`` is None or a dict of arrays ``mark``, ``x_mm``, ``z_mm``,
    ``col``, ``row``, ``rows`` (row numbers in fiducials.csv); otherwise
    ``pixel_mm``, ``x0_px``, ``z0_px`` give the plain scale and principal point.
    """
    alignment: str
    plate: int
    epoch: str
    file: str            # as written in images.csv
    path: str            # absolute
    pixel_mm: float
    x0_px: float
    z0_px: float
    row: int             # row number in images.csv
    fiducials: dict = None


@dataclass
class ImageSet:
    """The images of a survey, with what is needed to rebuild the survey once measured.

    ``pairs`` maps (alignment id, plate number) to {epoch: ImageRow}.
    ``data``, ``tables`` and ``meta`` are the survey's TOML dict, its other
    tables and its :class:`~.survey_file.Meta`, kept for
    :func:`.survey.build_survey` with the measured record.
    """
    name: str                        # images.csv as named in the TOML
    fiducials_name: str
    pairs: dict
    data: dict
    tables: dict
    meta: object
    base: str
    paths: dict = field(default_factory=dict)

    def files(self):
        """Absolute paths of every image, in images.csv order."""
        rows = sorted((r for p in self.pairs.values() for r in p.values()), key=lambda r: r.row)
        return [r.path for r in rows]


def read_image_tables(meta, data, base, tables_d, tables):
    """Read ``images.csv`` (and ``fiducials.csv``) named in ``[tables]``.

    Parameters
    ----------
    meta : Meta
        Errors pointing into the TOML.
    data : dict
        The survey TOML.
    base : str
        The survey's folder.
    tables_d : dict
        The ``[tables]`` section.
    tables : dict of RawTable
        The tables read so far (benchmarks first); gains ``parallaxes``, the
        skeleton record, named after images.csv.

    Returns
    -------
    ImageSet

    Raises
    ------
    SurveyError
        A missing table, column or image file, a bad value, a plate without
        both epochs, a duplicate image, fiducials that name no image.
    """
    from .survey_file import get_value
    rel = get_value(meta, tables_d, "images", str, "tables")
    path = os.path.normpath(os.path.join(base, rel))
    if not os.path.isfile(path):
        raise meta.error(not_a_file("table file", rel, path, base), "images", "tables")
    it = read_csv_table(path, rel)
    paths = {"images": path}
    fid_name, fid = "", None
    if "fiducials" in tables_d:
        frel = get_value(meta, tables_d, "fiducials", str, "tables")
        fpath = os.path.normpath(os.path.join(base, frel))
        if not os.path.isfile(fpath):
            raise meta.error(not_a_file("table file", frel, fpath, base), "fiducials",
                             "tables")
        fid_name, fid = frel, read_csv_table(fpath, frel)
        paths["fiducials"] = fpath
    pairs = _image_rows(it, base, _fiducials(fid, it) if fid is not None else {})
    _check_pairs(it, pairs)
    tables["parallaxes"] = _skeleton(it, pairs, data, tables.get("benchmarks"))
    images = ImageSet(rel, fid_name, pairs, data, {k: v for k, v in tables.items()
                                                   if k != "parallaxes"}, meta, base, paths)
    for r in images.files():
        paths[f"image:{r}"] = r
    return images


def _image_rows(it, base, fid):
    it.require("alignment", "plate", "epoch", "file")
    al = it.strings("alignment")
    plate = it.ints("plate")
    epoch = it.strings("epoch")
    files = it.strings("file")
    has_fid = np.array([f in fid for f in files], dtype=bool)
    px = it.floats("pixel_mm", required=False, allow_empty=True)
    x0 = it.floats("x0_px", required=False, allow_empty=True)
    z0 = it.floats("z0_px", required=False, allow_empty=True)
    pairs = {}
    for i in range(len(it)):
        if epoch[i] not in EPOCHS:
            raise it.error(f"epoch must be 'reference' or 'current', got {epoch[i]!r}", i,
                           "epoch")
        if not has_fid[i]:
            for col, v in (("pixel_mm", px[i]), ("x0_px", x0[i]), ("z0_px", z0[i])):
                if np.isnan(v):
                    it.require(col)
                    raise it.error(f"expected a number (or fiducial marks for "
                                   f"'{files[i]}' in the fiducials table), found an empty cell",
                                   i, col)
            _check_scale(it, i, px[i], x0[i], z0[i])
        p = os.path.normpath(os.path.join(base, files[i]))
        if not os.path.isfile(p):
            raise it.error(not_a_file("image file", files[i], p, base), i, "file")
        key = (al[i], int(plate[i]))
        pair = pairs.setdefault(key, {})
        if epoch[i] in pair:
            raise it.error(f"a second {epoch[i]} image of plate {plate[i]} of {al[i]} (the first "
                           f"at row {pair[epoch[i]].row})", i, "epoch")
        pair[epoch[i]] = ImageRow(al[i], int(plate[i]), epoch[i], files[i], p, float(px[i]),
                                  float(x0[i]), float(z0[i]), int(it.row_numbers[i]),
                                  fid.get(files[i]))
    return pairs


#: Pixel sizes on the image plane accepted in images.csv, mm (a scan of 0.1 um to a
#: coarse 10 mm); the principal point at most this far off the image's first pixel, mm.
PIXEL_MM = (1e-4, 10.0)
PRINCIPAL_POINT_MM = 1000.0
#: A fiducial mark's pixel position at most this far from the first pixel (any scan).
PIXEL_POSITION = 1e7


def _check_scale(it, i, px, x0, z0):
    """Row ``i``'s pixel size and principal point: plausible, or the typing error named."""
    if not px > 0:
        raise it.error(f"the pixel size must be positive, got {px}", i, "pixel_mm")
    if not PIXEL_MM[0] <= px <= PIXEL_MM[1]:
        raise it.error(f"expected a pixel size of {PIXEL_MM[0]:g} to {PIXEL_MM[1]:g} mm, "
                       f"got {px}", i, "pixel_mm")
    for col, v in (("x0_px", x0), ("z0_px", z0)):
        if not abs(v) * px <= PRINCIPAL_POINT_MM:
            raise it.error(f"the principal point {v} px is {abs(v) * px:.6g} mm from the "
                           f"image's first pixel: expected at most {PRINCIPAL_POINT_MM:g} mm",
                           i, col)


def _check_pairs(it, pairs):
    for (aid, plate), pair in pairs.items():
        for e in EPOCHS:
            if e not in pair:
                other = next(iter(pair.values()))
                raise SurveyError(f"plate {plate} of {aid} has no {e} image: every plate needs "
                                  "a reference and a current image", it.name, other.row,
                                  "epoch")


def _fiducials(ft, it):
    """{image file: dict of arrays} from the fiducials table."""
    ft.require(*FIDUCIAL_COLUMNS)
    files = ft.strings("file")
    marks = ft.strings("mark")
    x, z = ft.floats("x_mm"), ft.floats("z_mm")
    col, row = ft.floats("col_px"), ft.floats("row_px")
    known = set(it.strings("file").tolist()) if it.has("file") else set()
    out = {}
    order = {}
    for i, f in enumerate(files.tolist()):
        if f not in known:
            raise ft.error(f"image '{f}' is not in {it.name}", i, "file")
        order.setdefault(f, []).append(i)
    for c, v, bound, what in (("x_mm", x, PRINCIPAL_POINT_MM, "mm from the principal point"),
                              ("z_mm", z, PRINCIPAL_POINT_MM, "mm from the principal point"),
                              ("col_px", col, PIXEL_POSITION, "px from the first pixel"),
                              ("row_px", row, PIXEL_POSITION, "px from the first pixel")):
        far = np.flatnonzero(~(np.abs(v) <= bound))
        if far.size:
            raise ft.error(f"expected at most {bound:g} {what}, got {v[far[0]]}",
                           int(far[0]), c)
    for f, idx in order.items():
        idx = np.asarray(idx)
        m = marks[idx].tolist()
        if len(set(m)) != len(m):
            dup = next(k for k in m if m.count(k) > 1)
            raise ft.error(f"fiducial mark '{dup}' of '{f}' is listed twice",
                           int(idx[[k for k, v in enumerate(m) if v == dup][1]]), "mark")
        out[f] = dict(mark=marks[idx], x_mm=x[idx], z_mm=z[idx], col=col[idx], row=row[idx],
                      rows=ft.row_numbers[idx], table=ft.name)
    return out


def _skeleton(it, pairs, data, bt):
    """One forward pointing of zero parallax per point and plate, named after
    images.csv, each row numbered as the reference image of its plate."""
    al_ids = []
    pointed = {}
    b_ids = bt.strings("id") if bt is not None and bt.has("id") else np.zeros(0, object)
    b_al = (bt.strings("alignment", required=False) if bt is not None
            else np.zeros(0, object))
    members = {}         # alignment id -> its benchmarks, grouped once
    for b, x in zip(b_ids.tolist(), b_al.tolist()):
        members.setdefault(x, []).append(b)
    for a in data.get("alignment", []) or []:
        if not isinstance(a, dict):
            continue
        aid = str(a.get("id", "")).strip()
        tg = str(a.get("target", "")).strip()
        st = str(a.get("station", "")).strip()
        ctl = [str(c).strip() for c in (a.get("controls") or []) if isinstance(c, str)]
        skip = set(ctl) | {st, tg}
        mine = [b for b in members.get(aid, []) if b not in skip]
        al_ids.append(aid)
        pointed[aid] = list(dict.fromkeys([tg] + ctl + mine))
    rows, numbers = [], []
    for (aid, plate), pair in sorted(pairs.items(), key=lambda kv: kv[1]["reference"].row):
        if aid not in pointed:
            raise SurveyError(f"unknown alignment '{aid}' (declared: {', '.join(al_ids)})",
                              it.name, pair["reference"].row, "alignment")
        for bid in pointed.get(aid, []):
            rows.append([aid, str(plate), bid, "F", "0", "0"])
            numbers.append(pair["reference"].row)
    return RawTable(it.name, ["alignment", "plate", "id", "pass", "px_mm", "pz_mm"], rows,
                    numbers)
