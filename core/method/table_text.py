"""CSV text of result columns, written a whole column at a time.

:func:`csv_text` gives, byte for byte, what :mod:`csv` writes when every cell
is formatted on its own (floats as ``f"{v:.4f}"`` without a ``-`` on a zero,
empty where not finite; whole-number columns as ``str(int(v))``; anything else
as ``str(v)``), but formats columns with numpy: the digits of a float come
from the integer ``round(v * 10**decimals)``, and the few cells where that
rounding could differ from the correctly rounded decimal (a value within a
few units in the last place of a half, or too large for 64-bit integers)
are formatted by Python.  Each column becomes a byte matrix, padded with
zeros; the rows are the matrices side by side with the zeros dropped.
"""

import csv
import io
import math

import numpy as np

from ..input.tables import factorize

__all__ = ["csv_text", "csv_bytes", "fixed_cell", "fixed_column"]

_ROWS = 1 << 15           # rows formatted at a time (bounds the byte matrices)


def fixed_cell(v, decimals):
    """One float as the results table writes it (the reference of :func:`fixed_column`)."""
    if not math.isfinite(v):
        return ""
    s = f"{v:.{decimals}f}"
    return s[1:] if s.startswith("-") and float(s) == 0.0 else s    # no "-0.0000"


_PAIRS = np.array([[48 + i // 10, 48 + i % 10] for i in range(100)], dtype=np.uint8)


def _digits(a, width):
    """(n, width) ASCII digits of non-negative int64 ``a``, leading zeros as 0 bytes
    (the units digit kept); two digits per division."""
    n_pairs = (width + 1) // 2
    p = 100 ** np.arange(n_pairs - 1, -1, -1, dtype=np.int64)
    out = _PAIRS[(a[:, None] // p) % 100].reshape(len(a), 2 * n_pairs)[:, 2 * n_pairs - width:]
    p10 = 10 ** np.arange(width - 1, 0, -1, dtype=np.int64)
    out[:, :width - 1][a[:, None] < p10] = 0
    return out


def _width(a):
    """Digits of the largest of the non-negative ints ``a``."""
    return len(str(int(a.max()))) if len(a) else 1


def fixed_column(v, decimals):
    """(n, w) byte matrix of ``fixed_cell(x, decimals)`` for each float ``x`` of ``v``
    (0 bytes are padding)."""
    v = np.asarray(v, dtype=np.float64)
    n = len(v)
    finite = np.isfinite(v)
    with np.errstate(invalid="ignore", over="ignore"):
        s = v * 10.0 ** decimals
        near_half = np.abs(s - np.floor(s) - 0.5) <= 4 * np.spacing(np.abs(s))
    python = finite & (near_half | ~(np.abs(s) < 2.0 ** 52))
    plain = finite & ~python
    q = np.zeros(n, dtype=np.int64)
    q[plain] = np.rint(s[plain]).astype(np.int64)
    a = np.abs(q)
    ip, fp = a // 10 ** decimals, a % 10 ** decimals
    sign = np.where((q != 0) & (v < 0), ord("-"), 0).astype(np.uint8)[:, None]
    parts = [sign, _digits(ip, _width(ip))]
    if decimals:
        frac = _digits(fp, decimals)
        frac[frac == 0] = ord("0")
        parts += [np.full((n, 1), ord("."), np.uint8), frac]
    m = np.hstack(parts)
    m[~plain] = 0
    if python.any():
        m = _put_texts(m, np.flatnonzero(python),
                       [fixed_cell(x, decimals) for x in v[python].tolist()])
    return m


def _int_column(v):
    """(n, w) byte matrix of ``str(int(x))`` for an integer column."""
    if v.dtype.kind == "u" and len(v) and int(v.max()) >= 2 ** 63:
        labels, codes = factorize([str(x) for x in v.tolist()])
        return _label_matrix(labels)[codes]
    v = np.asarray(v, dtype=np.int64)
    a = np.abs(v)
    if len(v) and a.min() < 0:                      # the most negative int64
        labels, codes = factorize([str(int(x)) for x in v.tolist()])
        return _label_matrix(labels)[codes]
    sign = np.where(v < 0, ord("-"), 0).astype(np.uint8)[:, None]
    return np.hstack([sign, _digits(a, _width(a))])


def _put_texts(m, rows, texts):
    """``m`` with the rows ``rows`` replaced by ``texts`` (widened as needed)."""
    enc = [t.encode("utf-8") for t in texts]
    w = max([m.shape[1]] + [len(e) for e in enc])
    if w > m.shape[1]:
        m = np.hstack([m, np.zeros((len(m), w - m.shape[1]), np.uint8)])
    for i, e in zip(rows.tolist(), enc):
        m[i] = 0
        m[i, :len(e)] = np.frombuffer(e, np.uint8)
    return m


class _CellByCell(Exception):
    """Text the byte matrices cannot hold (a NUL, taken for padding; a lone column)."""


def _label_matrix(labels):
    """(len(labels), w) byte matrix of CSV fields (UTF-8, 0-padded)."""
    if not labels:
        return np.zeros((0, 1), np.uint8)
    joined = "\0".join(labels)
    if joined.count("\0") != len(labels) - 1:
        raise _CellByCell
    if any(ch in joined for ch in _QUOTED):
        joined = "\0".join(_field(s) if any(ch in s for ch in _QUOTED) else s for s in labels)
    buf = np.frombuffer(joined.encode("utf-8"), np.uint8)
    sep = buf == 0
    row = np.cumsum(sep)                        # the label of every byte
    starts = np.concatenate(([0], np.flatnonzero(sep) + 1))
    col = np.arange(len(buf)) - starts[row]
    keep = ~sep
    w = max(1, int(col[keep].max()) + 1) if keep.any() else 1
    m = np.zeros((len(labels), w), np.uint8)
    m[row[keep], col[keep]] = buf[keep]
    return m


_QUOTED = ',"\n\r'     # a field holding one of these is quoted by the csv module


def _field(s):
    """A cell as the csv module writes it among others (quoted where it must be)."""
    if s == "":
        return ""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([s])
    return buf.getvalue()[:-1]


def _text_codes(c):
    """(labels, code per cell) with ``labels[code] == str(cell)`` for a column that is
    neither float nor whole numbers, formatted once per distinct value."""
    if c.dtype.kind == "b":
        return ["False", "True"], c.astype(np.int64)
    if c.dtype.kind in "US":
        uniq, inv = np.unique(c, return_inverse=True)
        return [str(v) for v in uniq.tolist()], inv.ravel()
    values = c.tolist()
    if set(map(type, values)) <= {str}:
        return factorize(values)
    try:       # a cell keeps its type: 1, 1.0 and True are three texts
        keys = [v if type(v) is str else (type(v), v) for v in values]
        uniq, codes = factorize(keys)
        return [k if type(k) is str else str(k[1]) for k in uniq], codes
    except TypeError:                     # unhashable cells
        return factorize([str(v) for v in values])


def _column_maker(name, c, decimals, int_columns):
    """A function (lo, hi) -> the byte matrix of rows lo..hi of one column, as the
    reference writer formats it (text columns are coded once, here)."""
    if c.dtype.kind in "iu" and (name in int_columns or c.dtype.kind == "i"):
        return lambda lo, hi: _int_column(c[lo:hi])
    if name in int_columns:
        labels, codes = factorize([str(int(v)) for v in c])
    elif c.dtype.kind == "f":
        return lambda lo, hi: fixed_column(c[lo:hi], decimals)
    else:
        labels, codes = _text_codes(c)
    m = _label_matrix(labels)
    return lambda lo, hi: m[codes[lo:hi]]


def csv_text(names, columns, decimals=4, int_columns=()):
    """The CSV text (header row, then one row per index) of equal-length columns.

    Parameters
    ----------
    names : list of str
        Column names, in order.
    columns : list of ndarray
        One per name.
    decimals : int
        Decimals of float columns.
    int_columns : set of str
        Columns written as whole numbers.

    Returns
    -------
    str
        The same text as :func:`reference_csv_text`.
    """
    return csv_bytes(names, columns, decimals, int_columns).decode("utf-8")


def csv_bytes(names, columns, decimals=4, int_columns=()):
    """:func:`csv_text` encoded as UTF-8 (what a file receives; no copy as str)."""
    try:
        return _matrix_bytes(names, columns, decimals, int_columns)
    except _CellByCell:
        return reference_csv_text(names, columns, decimals, int_columns).encode("utf-8")


def _matrix_bytes(names, columns, decimals, int_columns):
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(names)
    n = len(columns[0]) if columns else 0
    chunks = [buf.getvalue().encode("utf-8")]
    if len(names) == 1:      # a lone empty cell is written '""': cell by cell
        raise _CellByCell
    makers = [_column_maker(name, np.asarray(c), decimals, int_columns)
              for name, c in zip(names, columns)]
    for lo in range(0, n, _ROWS):
        hi = min(n, lo + _ROWS)
        mats = []
        for j, make in enumerate(makers):
            mats.append(make(lo, hi))
            sep = ord(",") if j < len(names) - 1 else ord("\n")
            mats.append(np.full((hi - lo, 1), sep, np.uint8))
        m = np.hstack(mats).ravel()
        del mats
        chunks.append(m[m != 0].tobytes())
    return b"".join(chunks)


def reference_csv_text(names, columns, decimals=4, int_columns=()):
    """The same text, one cell at a time with the csv module (slow; for checks and
    for cells :func:`csv_text` cannot take, e.g. text with NUL characters)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(names)
    fmt = []
    for n, c in zip(names, columns):
        if n in int_columns:
            fmt.append(lambda v: str(int(v)))
        elif c.dtype.kind == "f":
            fmt.append(lambda v, d=decimals: fixed_cell(v, d))
        else:
            fmt.append(str)
    for i in range(len(columns[0]) if columns else 0):
        w.writerow([fm(c[i]) for fm, c in zip(fmt, columns)])
    return buf.getvalue()
