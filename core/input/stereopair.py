"""The stereopair measurement table: read, checked, with its configuration.

One row per point: image coordinates on the left and right frames (x right,
z up, mm, as on a positive print) and optionally the x-parallax.  The
intersection is :mod:`..method.stereo` (docs/stereopair.md).
"""

from dataclasses import dataclass, field

import numpy as np

from .errors import SurveyError
from .tables import read_csv_table

__all__ = ["StereopairTable", "read_stereopair_table", "stereopair_table_from_raw",
           "ORIENTATION_KEYS"]

ORIENTATION_KEYS = ("alpha1", "alpha2", "Fx1", "Fz1", "Fx2", "Fz2",
                     "convergence", "x01_mm", "z01_mm", "x02_mm", "z02_mm",
                     "method")


@dataclass(frozen=True)
class StereopairTable:
    """A stereopair measurement table with its configuration.

    Attributes
    ----------
    ids : list of str
        Point ids.
    x1_mm, z1_mm, x2_mm, z2_mm : ndarray
        Image coordinates, mm (``x2_mm`` is ``x1_mm - p_mm`` where only the
        parallax was given).
    p_mm : ndarray or None
        Measured x-parallax, mm (NaN where not given), or None without the
        column.
    config : dict
        ``base_m``, ``f1_mm``, ``f2_mm`` and orientation keywords of
        :func:`..method.stereo.intersect_stereopair`.
    """

    ids: list
    x1_mm: np.ndarray
    z1_mm: np.ndarray
    x2_mm: np.ndarray
    z2_mm: np.ndarray
    p_mm: object = None
    config: dict = field(default_factory=dict)
    name: object = None
    row_numbers: object = None

    def error(self, message, i=None, column=None):
        """A SurveyError located at record ``i`` (0-based) of the source table."""
        row = None
        if i is not None and self.row_numbers is not None:
            row = int(self.row_numbers[i])
        return SurveyError(message, self.name, row, column)


def read_stereopair_table(path, *, base_m=None, f1_mm=None, f2_mm=None,
                          p_tolerance_mm=0.001, **orientation):
    """Read a stereopair measurement table (CSV).

    Read with :func:`profileshift.tables.read_csv_table` (UTF-8, comma
    separated, header row = row 1).  Columns ``id, x1_mm, z1_mm, x2_mm, z2_mm`` and optionally ``p_mm`` (the
    x-parallax ``x1 - x2``); other columns are ignored.  ``x2_mm`` may be
    empty where ``p_mm`` is given; where both are given they must agree
    within ``p_tolerance_mm``.  The configuration (base, focal lengths,
    orientation) comes as keyword arguments and is kept with the table.

    Parameters
    ----------
    path : str or path-like
        CSV file (UTF-8, header row, ``.`` decimal point).
    base_m, f1_mm, f2_mm : float, optional
        Base (m) and principal distances (mm); ``f2_mm`` defaults to
        ``f1_mm``.
    p_tolerance_mm : float
        Allowed ``|x1 - x2 - p|`` where both are given, mm.
    **orientation
        Keywords of :func:`..method.stereo.intersect_stereopair` (``alpha1``, ``Fx1``, ...,
        ``convergence``, ``method``).

    Returns
    -------
    StereopairTable

    Raises
    ------
    profileshift.errors.SurveyError
        On bad input, naming the file, the row (1-based, the header is row 1)
        and the column.

    Examples
    --------
    >>> import os, tempfile
    >>> d = tempfile.mkdtemp(); fn = os.path.join(d, "pair.csv")
    >>> _ = open(fn, "w").write("id,x1_mm,z1_mm,x2_mm,z2_mm\\nA,2,1,1,1\\n")
    >>> t = read_stereopair_table(fn, base_m=10.0, f1_mm=50.0)
    >>> t.ids, t.config["f2_mm"]
    (['A'], 50.0)
    """
    _check_orientation_keys(orientation)
    return stereopair_table_from_raw(read_csv_table(path), base_m=base_m,
                                     f1_mm=f1_mm, f2_mm=f2_mm,
                                     p_tolerance_mm=p_tolerance_mm,
                                     **orientation)


def _check_orientation_keys(orientation):
    unknown = sorted(set(orientation) - set(ORIENTATION_KEYS))
    if unknown:
        raise TypeError(f"read_stereopair_table: unknown keyword(s) "
                        f"{', '.join(unknown)}")


def stereopair_table_from_raw(t, *, columns=None, base_m=None, f1_mm=None,
                              f2_mm=None, p_tolerance_mm=0.001, **orientation):
    """A :class:`StereopairTable` from a :class:`profileshift.tables.RawTable`.

    The reader behind :func:`read_stereopair_table`, for tables that do not
    come from a CSV file (the QGIS plugin builds the RawTable from a layer
    with :meth:`RawTable.from_rows`).

    Parameters
    ----------
    t : RawTable
    columns : dict, optional
        The table's names of the standard columns, e.g.
        ``{"id": "point", "x1_mm": "xl"}``; ``"p_mm": None`` ignores a
        parallax column.  Error messages name the table's column.
    base_m, f1_mm, f2_mm, p_tolerance_mm, **orientation
        As in :func:`read_stereopair_table`.
    """
    _check_orientation_keys(orientation)
    names = {k: k for k in ("id", "x1_mm", "z1_mm", "x2_mm", "z2_mm", "p_mm")}
    names.update(columns or {})
    c_id, c_x1, c_z1, c_x2, c_z2 = (names[k] for k in
                                    ("id", "x1_mm", "z1_mm", "x2_mm", "z2_mm"))
    c_p = names["p_mm"]
    if f2_mm is None:
        f2_mm = f1_mm
    t.require(c_id, c_x1, c_z1, c_x2, c_z2)
    if not len(t):
        raise SurveyError("no data rows; expected one row per point", t.name, 2)
    ids = t.strings(c_id)
    first = {}
    for i, pid in enumerate(ids):
        if pid in first:
            raise t.error(f"duplicate id {pid!r} (first at row "
                          f"{t.row_numbers[first[pid]]})", i, c_id)
        first[pid] = i
    has_p = bool(c_p) and t.has(c_p)
    x1 = t.floats(c_x1)
    z1 = t.floats(c_z1)
    z2 = t.floats(c_z2)
    x2 = t.floats(c_x2, allow_empty=has_p)
    p = t.floats(c_p, allow_empty=True) if has_p else None
    if has_p:
        both = np.flatnonzero(np.isnan(x2) & np.isnan(p))
        if both.size:
            raise t.error(f"{c_x2} and {c_p} both empty; expected one of them",
                          both[0], c_x2)
        bad = np.flatnonzero(np.abs(x1 - x2 - p) > p_tolerance_mm)
        if bad.size:
            i = bad[0]
            raise t.error(f"{c_p} = {p[i]:g} disagrees with {c_x1} - {c_x2} = "
                          f"{x1[i] - x2[i]:.6g} by more than {p_tolerance_mm} mm",
                          i, c_p)
        x2 = np.where(np.isnan(x2), x1 - p, x2)
    _on_an_image(t, [(c_x1, x1), (c_z1, z1)] + ([(c_p, p)] if has_p else [])
                 + [(c_x2, x2), (c_z2, z2)])
    config = {"base_m": base_m, "f1_mm": f1_mm, "f2_mm": f2_mm, **orientation}
    return StereopairTable(list(ids), x1, z1, x2, z2, p, config, t.name,
                           np.asarray(t.row_numbers))


#: Image coordinates (and parallaxes) beyond this, mm, are on no frame: typing errors
#: (a 1e300 overflowed the intersection, with warnings before the message).
IMAGE_LIMIT_MM = 1000.0


def _on_an_image(t, columns):
    for c, v in columns:
        far = np.flatnonzero(np.abs(v) > IMAGE_LIMIT_MM)
        if far.size:
            raise t.error(f"{v[far[0]]:g} mm is on no image: expected image coordinates "
                          f"within {IMAGE_LIMIT_MM:g} mm of the principal point",
                          int(far[0]), c)
