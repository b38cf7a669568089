"""Scan pixels to plate coordinates (mm) and back.

A :class:`PlateFrame` is a 3x3 homography ``H`` from (column, row, 1) to
(x_mm, z_mm, 1) up to scale: x to the right, z up, origin at the principal
point (CONVENTIONS).  It is built either from the pixel size and the
principal point of ``images.csv`` (x = (col - x0) p, z = (z0 - row) p) or, for a
scanned plate, from its fiducial marks: an affine (>= 3 marks) or projective
(>= 4 marks) transformation fitted by least squares, whose residuals must stay
within a tolerance.
"""

import numpy as np

from ..input.errors import SurveyError

__all__ = ["PlateFrame", "frame_of", "TRANSFORMS"]

TRANSFORMS = ("affine", "projective")


class PlateFrame:
    """Pixel <-> plate mm for one image.

    Attributes
    ----------
    H : ndarray (3, 3)
        (col, row, 1) -> homogeneous (x_mm, z_mm, w).
    residuals_mm : ndarray or None
        Fiducial residuals (n, 2), mm, when fitted.
    kind : str
        ``"scale"``, ``"affine"`` or ``"projective"``.
    """

    def __init__(self, H, kind="scale", residuals_mm=None):
        self.H = np.asarray(H, float)
        self.Hinv = np.linalg.inv(self.H)
        self.kind = kind
        self.residuals_mm = residuals_mm

    @classmethod
    def from_scale(cls, pixel_mm, x0_px, z0_px):
        p = float(pixel_mm)
        return cls([[p, 0.0, -x0_px * p], [0.0, -p, z0_px * p], [0.0, 0.0, 1.0]])

    def to_mm(self, col, row):
        """Plate coordinates (x_mm, z_mm) of pixel positions (arrays broadcast)."""
        return _apply(self.H, col, row)

    def to_px(self, x_mm, z_mm):
        """Pixel positions (col, row) of plate coordinates."""
        return _apply(self.Hinv, x_mm, z_mm)

    def jacobian(self, col, row):
        """d(x, z)/d(col, row) at one pixel position: [[dx/dc, dx/dr], [dz/dc, dz/dr]]."""
        h = 0.5
        x1, z1 = self.to_mm(col + h, row)
        x0, z0 = self.to_mm(col - h, row)
        x3, z3 = self.to_mm(col, row + h)
        x2, z2 = self.to_mm(col, row - h)
        return np.array([[x1 - x0, x3 - x2], [z1 - z0, z3 - z2]]) / (2 * h)

    def pixel_mm(self, col=0.0, row=0.0):
        """Mean pixel size at a pixel position (sqrt of the Jacobian's determinant), mm."""
        return float(np.sqrt(abs(np.linalg.det(self.jacobian(col, row)))))


def _apply(H, u, v):
    u = np.asarray(u, float)
    v = np.asarray(v, float)
    w = H[2, 0] * u + H[2, 1] * v + H[2, 2]
    return (H[0, 0] * u + H[0, 1] * v + H[0, 2]) / w, (H[1, 0] * u + H[1, 1] * v + H[1, 2]) / w


def _fit(kind, col, row, x, z):
    """Least-squares H of ``kind`` from marks (pixel -> mm); conditioned by centring."""
    cm, rm, s = col.mean(), row.mean(), max(np.ptp(col), np.ptp(row), 1.0)
    xm, zm, t = x.mean(), z.mean(), max(np.ptp(x), np.ptp(z), 1e-9)
    u, v = (col - cm) / s, (row - rm) / s
    X, Z = (x - xm) / t, (z - zm) / t
    n = len(u)
    one, zero = np.ones(n), np.zeros(n)
    if kind == "affine":
        A = np.vstack([np.column_stack([u, v, one, zero, zero, zero]),
                       np.column_stack([zero, zero, zero, u, v, one])])
        p = np.linalg.lstsq(A, np.concatenate([X, Z]), rcond=None)[0]
        Hn = np.array([[p[0], p[1], p[2]], [p[3], p[4], p[5]], [0.0, 0.0, 1.0]])
    else:
        A = np.vstack([np.column_stack([u, v, one, zero, zero, zero, -u * X, -v * X]),
                       np.column_stack([zero, zero, zero, u, v, one, -u * Z, -v * Z])])
        p = np.linalg.lstsq(A, np.concatenate([X, Z]), rcond=None)[0]
        Hn = np.array([[p[0], p[1], p[2]], [p[3], p[4], p[5]], [p[6], p[7], 1.0]])
    Tin = np.array([[1 / s, 0, -cm / s], [0, 1 / s, -rm / s], [0, 0, 1]])
    Tout = np.array([[t, 0, xm], [0, t, zm], [0, 0, 1]])
    return Tout @ Hn @ Tin


def frame_of(image, transform="affine", tolerance_mm=0.025):
    """The :class:`PlateFrame` of an :class:`~..input.images.ImageRow`.

    With fiducial marks: the ``transform`` fitted to them; SurveyError naming
    the fiducials table and the row of the worst mark when a residual exceeds
    ``tolerance_mm``, when there are too few marks, or when they lie on a line.
    """
    fid = image.fiducials
    if fid is None:
        return PlateFrame.from_scale(image.pixel_mm, image.x0_px, image.z0_px)
    if transform not in TRANSFORMS:
        raise SurveyError(f"unknown fiducial transformation {transform!r}: expected one of "
                          f"{', '.join(TRANSFORMS)}")
    need = 3 if transform == "affine" else 4
    n = len(fid["mark"])
    table, rows = fid["table"], fid["rows"]
    if n < need:
        raise SurveyError(f"'{image.file}' has {n} fiducial mark(s): the {transform} "
                          f"transformation needs at least {need}", table, int(rows[0]), "mark")
    col, row, x, z = fid["col"], fid["row"], fid["x_mm"], fid["z_mm"]
    for a, b, column, what in ((col, row, "col_px", ""), (x, z, "x_mm", "calibrated ")):
        P = np.column_stack([a - a.mean(), b - b.mean()])
        sv = np.linalg.svd(P, compute_uv=False)
        if sv[-1] < 1e-6 * max(sv[0], 1e-12):
            raise SurveyError(f"the {what}fiducial marks of '{image.file}' lie on a line: "
                              "they cannot fix a transformation", table, int(rows[0]), column)
    H = _fit(transform, col, row, x, z)
    xf, zf = _apply(H, col, row)
    res = np.column_stack([xf - x, zf - z])
    r = float(np.hypot(res[:, 0], res[:, 1]).max())
    if r > tolerance_mm:
        worst = _worst_mark(transform, col, row, x, z, need, res)
        r = float(np.hypot(*res[worst]))
        raise SurveyError(f"the fiducials of '{image.file}' do not fit: mark "
                          f"'{fid['mark'][worst]}' is {r:.4f} mm off the {transform} "
                          f"transformation (tolerance {tolerance_mm} mm); check its "
                          "calibrated coordinates and its pixel position", table,
                          int(rows[worst]), "x_mm")
    return PlateFrame(H, transform, res)


def _worst_mark(kind, col, row, x, z, need, res):
    """The mark that fits worst: the largest residual when left out of the fit (a least
    squares fit spreads one bad mark over the others); the largest residual where too
    few marks remain."""
    n = len(col)
    if n <= need:
        return int(np.argmax(np.hypot(res[:, 0], res[:, 1])))
    loo = np.empty(n)
    for i in range(n):
        k = np.arange(n) != i
        xi, zi = _apply(_fit(kind, col[k], row[k], x[k], z[k]), col[i], row[i])
        loo[i] = np.hypot(xi - x[i], zi - z[i])
    return int(np.argmax(loo))
