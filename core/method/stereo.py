"""Coordinates of points from a stereopair (after M. A. Blyumin).

Space intersection of the rays of a stereopair taken with base ``B`` by two
cameras with principal distances ``f1`` and ``f2``, orientation corrections and
a-priori standard errors of the result, re-derived in the project's conventions
(see ``docs/stereopair.md`` for the derivations and the map to the printed
equations).

Frames and signs
----------------
*Base frame* (the "left-camera frame" of the print, which coincides with the
left camera's own frame in the normal case): origin at the left projection
centre; ``X`` horizontal along the base toward the right station; ``Y``
horizontal, perpendicular to the base, forward (the normal-case optical axis,
depth); ``Z`` up.  The right projection centre is at ``(B, 0, 0)``.

Image coordinates ``x`` (right) and ``z`` (up) in millimetres, as on a positive
print looking along the optical axis.  A point in front of the cameras has the
x-parallax ``p = x1 - x2 > 0`` (normal case: ``Y = B f / p``).

Orientation of one camera, applied in this order to the measured coordinates:

``alpha`` (radians)
    Roll (swing, the printed "угол крена") of the frame about the optical axis:
    the angle from the horizontal to the frame's x axis, counter-clockwise
    positive as seen on the positive print (right side of the frame up).  The
    levelled coordinates are ``x' = x cos(alpha) - z sin(alpha)``,
    ``z' = x sin(alpha) + z cos(alpha)``; the print has ``- z cos(alpha)`` in
    ``z'``, a sign error (that would be a reflection, not a rotation).
``Fx, Fz`` (mm)
    Lumped corrections ``Fx = x0 + f*yaw``, ``Fz = z0 + f*tilt``: the levelled
    image coordinates of the vanishing point of the nominal axis direction
    (the base normal, turned by the convergence).  ``yaw`` (the printed
    ``alpha`` of ``F_x``, a different angle from the roll) is the turn of the
    optical axis to the LEFT of its nominal direction (counter-clockwise seen
    from above, a positive rotation about +Z); ``tilt`` (the printed
    ``omega``) is the depression of the optical axis (positive DOWN).  With
    these signs the corrections are subtracted, as printed:
    ``X' = x' - Fx``, ``Z' = z' - Fz``.  The first-order form holds for
    ``x, z << f``; exactly, ``Fx - x0' = f tan(yaw) / cos(tilt)`` and
    ``Fz - z0' = f tan(tilt)`` (see :func:`orientation_corrections`).
``convergence`` (radians)
    Each optical axis is turned toward the other station by this angle (the
    left one to the right, the right one to the left; the axes meet at
    ``2*convergence``).  Zero is the normal case.

All functions are vectorised: array arguments broadcast against each other.
"""

import math
import numpy as np

from .frames import alignment2map
from ..input.errors import SurveyError

__all__ = [
    "orientation_corrections",
    "level_image_coordinates",
    "camera_rays",
    "intersect_stereopair",
    "intersect_stereopair_approx",
    "stereopair_accuracy",
    "stereopair_accuracy_normal",
    "stereo_to_map",
    "intersect_table",
    "stereopair_results",
    "DEFAULT_PRECISIONS",
    "RESULT_COLUMNS",
    "MAP_COLUMNS",
]


def orientation_corrections(f_mm, yaw=0.0, tilt=0.0, *, x0_mm=0.0, z0_mm=0.0,
                            exact=True):
    """Orientation corrections ``Fx, Fz`` from the principal point and angles.

    Parameters
    ----------
    f_mm : array_like
        Principal distance, mm.
    yaw : array_like
        Turn of the optical axis to the left of its nominal direction
        (counter-clockwise seen from above), radians.
    tilt : array_like
        Depression of the optical axis (positive down), radians.
    x0_mm, z0_mm : array_like
        Principal point in the levelled image coordinates, mm.
    exact : bool
        ``True``: the vanishing point of the nominal axis direction,
        ``Fx = x0 + f tan(yaw)/cos(tilt)``, ``Fz = z0 + f tan(tilt)``.
        ``False``: Blyumin's first-order form ``Fx = x0 + f*yaw``,
        ``Fz = z0 + f*tilt``.

    Returns
    -------
    Fx, Fz : ndarray
        Corrections, mm, to be subtracted from the levelled coordinates.

    Examples
    --------
    >>> Fx, Fz = orientation_corrections(50.0, 0.001, 0.002, exact=False)
    >>> round(float(Fx), 6), round(float(Fz), 6)
    (0.05, 0.1)
    """
    f = np.asarray(f_mm, dtype=float)
    yaw = np.asarray(yaw, dtype=float)
    tilt = np.asarray(tilt, dtype=float)
    if exact:
        return (x0_mm + f * np.tan(yaw) / np.cos(tilt), z0_mm + f * np.tan(tilt))
    return x0_mm + f * yaw, z0_mm + f * tilt


def level_image_coordinates(x_mm, z_mm, alpha=0.0, Fx=0.0, Fz=0.0):
    """Blyumin's "pre-transformation": roll removed, corrections subtracted.

    ``X' = x cos(alpha) - z sin(alpha) - Fx``,
    ``Z' = x sin(alpha) + z cos(alpha) - Fz`` (the print's ``- z cos`` in
    ``Z'`` is a sign error).  First order in the yaw and tilt contained in
    ``Fx, Fz``; exact for the roll and a principal-point offset.

    Parameters
    ----------
    x_mm, z_mm : array_like
        Measured image coordinates, mm.
    alpha : array_like
        Roll of the frame, radians (see the module notes).
    Fx, Fz : array_like
        Orientation corrections, mm.

    Returns
    -------
    xl, zl : ndarray
        Pre-transformed ("normal-case") image coordinates, mm.

    Examples
    --------
    >>> xl, zl = level_image_coordinates(1.0, 0.0, alpha=np.pi / 2)
    >>> round(float(xl), 12), round(float(zl), 12)
    (0.0, 1.0)
    """
    x = np.asarray(x_mm, dtype=float)
    z = np.asarray(z_mm, dtype=float)
    c, s = np.cos(alpha), np.sin(alpha)
    return x * c - z * s - Fx, x * s + z * c - Fz


def camera_rays(x_mm, z_mm, f_mm, *, alpha=0.0, Fx=0.0, Fz=0.0, x0_mm=0.0,
                z0_mm=0.0, heading=0.0):
    """Directions of the rays of image points in the base frame (exact).

    The measured coordinates are reduced to the principal point
    ``(x0_mm, z0_mm)`` (measured system) and levelled by the roll; the yaw
    and tilt are recovered exactly from what remains of ``Fx, Fz`` (the
    vanishing point of the nominal direction, see
    :func:`orientation_corrections`); the ray ``(x', f, z')`` of the levelled
    camera is rotated by ``R = Rz(heading + yaw) @ Rx(-tilt)``.

    Parameters
    ----------
    x_mm, z_mm : array_like
        Measured image coordinates, mm.
    f_mm : array_like
        Principal distance, mm.
    alpha, Fx, Fz : array_like
        Roll (radians) and the lumped corrections (mm), see the module notes.
    x0_mm, z0_mm : array_like
        The principal-point part of ``Fx, Fz`` in the measured system, mm
        (default 0: ``Fx, Fz`` are due to the angles alone).
    heading : array_like
        Nominal direction of the optical axis, counter-clockwise from the base
        normal seen from above, radians (``-convergence`` for the left camera,
        ``+convergence`` for the right one).

    Returns
    -------
    ndarray, shape (..., 3)
        Ray directions ``(X, Y, Z)`` in the base frame, in mm (not unit).
    """
    x = np.asarray(x_mm, dtype=float)
    z = np.asarray(z_mm, dtype=float)
    f = np.asarray(f_mm, dtype=float)
    c, s = np.cos(alpha), np.sin(alpha)
    a, b = x - x0_mm, z - z0_mm
    u = a * c - b * s
    w = a * s + b * c
    # what is left of F after the levelled principal point: angles
    x0l = x0_mm * c - z0_mm * s
    z0l = x0_mm * s + z0_mm * c
    tilt = np.arctan2(Fz - z0l, f)
    yaw = np.arctan((Fx - x0l) * np.cos(tilt) / f)
    # Rx(-tilt): axis turned down by tilt
    ct, st = np.cos(tilt), np.sin(tilt)
    v1 = f * ct + w * st
    w1 = -f * st + w * ct
    # Rz(phi): counter-clockwise about +Z
    phi = heading + yaw
    cp, sp = np.cos(phi), np.sin(phi)
    X = u * cp - v1 * sp
    Y = u * sp + v1 * cp
    X, Y, w1 = np.broadcast_arrays(X, Y, w1)
    return np.stack([X, Y, w1], axis=-1)


def intersect_stereopair(x1, z1, x2, z2, base_m, f1_mm, f2_mm, *, alpha1=0.0,
                         alpha2=0.0, Fx1=0.0, Fz1=0.0, Fx2=0.0, Fz2=0.0,
                         convergence=0.0, x01_mm=0.0, z01_mm=0.0, x02_mm=0.0,
                         z02_mm=0.0, method="midpoint", return_gap=False):
    """Rigorous space intersection of a stereopair.

    Rays are built with full rotation matrices (:func:`camera_rays`) from the
    left centre ``(0, 0, 0)`` and the right centre ``(B, 0, 0)``.

    Parameters
    ----------
    x1, z1, x2, z2 : array_like
        Measured image coordinates on the left and right frames, mm.
    base_m : array_like
        Base ``B``, m (horizontal, along +X).
    f1_mm, f2_mm : array_like
        Principal distances, mm.
    alpha1, alpha2 : array_like
        Rolls of the frames, radians.
    Fx1, Fz1, Fx2, Fz2 : array_like
        Orientation corrections ``Fx = x0 + f*yaw``, ``Fz = z0 + f*tilt``, mm.
    convergence : array_like
        Inward turn of each optical axis, radians.
    x01_mm, z01_mm, x02_mm, z02_mm : array_like
        Principal-point parts of the corrections (measured systems), mm.
    method : {"midpoint", "left"}
        ``"midpoint"``: the least-squares point, midway along the common
        perpendicular of the two rays.  ``"left"``: Blyumin's N-form, the
        point on the left ray whose horizontal projection lies on the right
        ray's, ``N = B Y2' / (X1' Y2' - Y1' X2')``, ``(X, Y, Z) = N (X1', Y1', Z1')``.
        Both are exact for consistent rays; they differ with noise.
    return_gap : bool
        Also return the shortest distance between the two rays, m.

    Returns
    -------
    X, Y, Z : ndarray
        Coordinates in the base frame, m.
    gap : ndarray
        Only with ``return_gap``.

    Examples
    --------
    Normal case: ``Y = B f / p``.

    >>> X, Y, Z = intersect_stereopair(2.0, 1.0, 1.0, 1.0, 10.0, 50.0, 50.0)
    >>> [round(float(v), 9) for v in (X, Y, Z)]
    [20.0, 500.0, 10.0]
    """
    d1 = camera_rays(x1, z1, f1_mm, alpha=alpha1, Fx=Fx1, Fz=Fz1, x0_mm=x01_mm,
                     z0_mm=z01_mm, heading=-np.asarray(convergence, dtype=float))
    d2 = camera_rays(x2, z2, f2_mm, alpha=alpha2, Fx=Fx2, Fz=Fz2, x0_mm=x02_mm,
                     z0_mm=z02_mm, heading=np.asarray(convergence, dtype=float))
    d1, d2 = np.broadcast_arrays(d1, d2)
    B = np.asarray(base_m, dtype=float)
    if method == "left":
        P, gap = _intersect_left(d1, d2, B, return_gap)
    elif method == "midpoint":
        P, gap = _intersect_midpoint(d1, d2, B, return_gap)
    else:
        raise ValueError(f"method must be 'midpoint' or 'left', not {method!r}")
    out = (P[..., 0], P[..., 1], P[..., 2])
    return out + (gap,) if return_gap else out


def _intersect_left(d1, d2, B, return_gap):
    """Blyumin's N-form: the point ``(..., 3)`` on the left ray (directions ``d1``
    from the origin) whose horizontal projection lies on the right ray's
    (``d2`` from ``(B, 0, 0)``); with ``return_gap`` its distance from the
    right ray (else None)."""
    N = B * d2[..., 1] / (d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0])
    P = N[..., None] * d1
    if not return_gap:
        return P, None
    Q = P - np.stack(np.broadcast_arrays(B, 0.0, 0.0), axis=-1)
    cr = np.cross(Q, d2)
    return P, np.linalg.norm(cr, axis=-1) / np.linalg.norm(d2, axis=-1)


def _intersect_midpoint(d1, d2, B, return_gap):
    """The least-squares point ``(..., 3)`` of the rays ``d1`` from the origin
    and ``d2`` from ``(B, 0, 0)``: midway along their common perpendicular;
    with ``return_gap`` the length of that perpendicular (else None)."""
    # minimise |s d1 - (b + t d2)|^2, b = (B, 0, 0)
    a = np.einsum("...i,...i", d1, d1)
    bb = np.einsum("...i,...i", d1, d2)
    c = np.einsum("...i,...i", d2, d2)
    d = -B * d1[..., 0]
    e = -B * d2[..., 0]
    den = a * c - bb * bb
    s = (bb * e - c * d) / den
    t = (a * e - bb * d) / den
    P1 = s[..., None] * d1
    P2 = t[..., None] * d2
    P2 = P2 + np.stack(np.broadcast_arrays(B + 0 * t, 0 * t, 0 * t), axis=-1)
    P = 0.5 * (P1 + P2)
    return P, (np.linalg.norm(P1 - P2, axis=-1) if return_gap else None)


def intersect_stereopair_approx(x1, z1, x2, z2, base_m, f1_mm, f2_mm, *,
                                alpha1=0.0, alpha2=0.0, Fx1=0.0, Fz1=0.0,
                                Fx2=0.0, Fz2=0.0):
    """Blyumin's working formulas after pre-transformation (normal case).

    With the pre-transformed coordinates ``x°, z°`` of
    :func:`level_image_coordinates` and ``D = x1° f2 - x2° f1``::

        X = B f2 x1° / D,   Y = B f2 f1 / D,   Z = B f2 z1° / D.

    Exact in the normal case with rolls and principal-point offsets; the
    yaw and tilt in ``Fx, Fz`` are taken to first order, so the relative error
    grows linearly with them, about ``angle * x / f`` (the print's
    ``x, z << f``).  Convergent pairs need :func:`intersect_stereopair`.

    Parameters
    ----------
    x1, z1, x2, z2 : array_like
        Measured image coordinates, mm.
    base_m : array_like
        Base, m.
    f1_mm, f2_mm : array_like
        Principal distances, mm.
    alpha1, alpha2, Fx1, Fz1, Fx2, Fz2 : array_like
        Rolls (radians) and corrections (mm), as in
        :func:`intersect_stereopair`.

    Returns
    -------
    X, Y, Z : ndarray
        Coordinates in the base frame, m.

    Examples
    --------
    >>> X, Y, Z = intersect_stereopair_approx(2.0, 1.0, 1.0, 1.0, 10.0, 50.0, 50.0)
    >>> [round(float(v), 9) for v in (X, Y, Z)]
    [20.0, 500.0, 10.0]
    """
    X1, Z1 = level_image_coordinates(x1, z1, alpha1, Fx1, Fz1)
    X2, _ = level_image_coordinates(x2, z2, alpha2, Fx2, Fz2)
    N = np.asarray(base_m, dtype=float) * f2_mm / (X1 * f2_mm - X2 * f1_mm)
    return N * X1, N * np.asarray(f1_mm, dtype=float), N * Z1


# -- accuracy -----------------------------------------------------------------

_SOURCES = ("B", "f1", "f2", "x1", "z1", "x2", "z2", "alpha1", "alpha2",
            "Fx1", "Fx2", "Fz1", "Fz2")


def stereopair_accuracy(x1, z1, x2, z2, base_m, f1_mm, f2_mm, *, m_B=0.0,
                        m_f=0.0, m_x=0.0, m_z=0.0, m_p=None, m_alpha=0.0,
                        m_Fx=0.0, m_Fz=0.0, alpha1=0.0, alpha2=0.0, Fx1=0.0,
                        Fz1=0.0, Fx2=0.0, Fz2=0.0, convergence=0.0,
                        method="midpoint", return_cov=False,
                        return_terms=False):
    """A-priori standard errors of X, Y, Z by full linear propagation.

    The Jacobian of :func:`intersect_stereopair` (central differences) with
    respect to every uncertain input, combined with independent errors:
    ``B`` (``m_B``), ``f1, f2`` (``m_f`` each), ``x1`` (``m_x``), ``z1, z2``
    (``m_z`` each), ``x2`` (``m_x``, or through the x-parallax, see
    ``m_p``), the rolls (``m_alpha`` each), ``Fx1, Fx2`` (``m_Fx`` each) and
    ``Fz1, Fz2`` (``m_Fz`` each).

    Parameters
    ----------
    x1, z1, x2, z2, base_m, f1_mm, f2_mm : array_like
        Geometry, as in :func:`intersect_stereopair`.
    m_B : float
        Standard error of the base, m.
    m_f : float
        Standard error of each principal distance, mm.
    m_x, m_z : float
        Standard errors of the image coordinates, mm.
    m_p : float or None
        Standard error of the x-parallax ``p = x1 - x2``, mm.  ``None``: the
        right coordinate ``x2`` is measured on its own with ``m_x``.  Given:
        ``x2 = x1 - p`` is derived from the measured ``x1`` (``m_x``) and the
        measured parallax (``m_p``), Blyumin's assumption.
    m_alpha : float
        Standard error of each roll, radians.
    m_Fx, m_Fz : float
        Standard errors of the corrections, mm.
    alpha1, alpha2, Fx1, Fz1, Fx2, Fz2, convergence, method
        As in :func:`intersect_stereopair`.
    return_cov : bool
        Also return the covariance matrices, shape ``(..., 3, 3)``, m^2.
    return_terms : bool
        Also return a dict ``source -> (m_X, m_Y, m_Z)`` of the contribution
        of each source (``"p"`` replaces ``"x2"`` when ``m_p`` is given).

    Returns
    -------
    m_X, m_Y, m_Z : ndarray
        Standard errors, m (1-sigma).

    Examples
    --------
    Depth error from the parallax alone, ``m_Y = Y^2 m_p / (B f)``:

    >>> mX, mY, mZ = stereopair_accuracy(2.0, 1.0, 1.0, 1.0, 10.0, 50.0, 50.0,
    ...                                  m_p=0.01)
    >>> round(float(mY), 6)
    5.0
    """
    geo = dict(x1=x1, z1=z1, x2=x2, z2=z2, B=base_m, f1=f1_mm, f2=f2_mm,
               alpha1=alpha1, alpha2=alpha2, Fx1=Fx1, Fx2=Fx2, Fz1=Fz1,
               Fz2=Fz2)
    geo = {k: np.asarray(v, dtype=float) for k, v in geo.items()}
    fscale = np.abs(geo["f1"]) + np.abs(geo["f2"])
    sig = dict(B=m_B, f1=m_f, f2=m_f, x1=m_x, z1=m_z, x2=m_x, z2=m_z,
               alpha1=m_alpha, alpha2=m_alpha, Fx1=m_Fx, Fx2=m_Fx, Fz1=m_Fz,
               Fz2=m_Fz)
    parallax = m_p is not None
    if parallax:
        sig["p"] = m_p
        del sig["x2"]
        geo["p"] = geo["x1"] - geo.pop("x2")
    cov, terms = _propagate(geo, sig, fscale, parallax, convergence, method, return_terms)
    m = np.sqrt(np.diagonal(cov, axis1=-2, axis2=-1))
    out = (m[..., 0], m[..., 1], m[..., 2])
    if return_cov:
        out = out + (cov,)
    if return_terms:
        out = out + (terms,)
    return out


def _propagate(geo, sig, fscale, parallax, convergence, method, all_terms):
    """Covariance ``(..., 3, 3)`` (m^2) of X, Y, Z from the independent errors
    ``sig`` of the inputs ``geo``, and each source's ``(m_X, m_Y, m_Z)``
    (sources of zero error skipped unless ``all_terms``)."""
    cov = 0.0
    terms = {}
    for name, s in sig.items():
        if np.all(np.asarray(s) == 0) and not all_terms:
            continue
        J = _scaled_derivative(geo, name, s, _step(name, geo, fscale), parallax,
                               convergence, method)
        terms[name] = tuple(np.abs(J[..., i]) for i in range(3))
        cov = cov + J[..., :, None] * J[..., None, :]
    if np.ndim(cov) == 0:  # every source had zero error
        shape = np.broadcast_shapes(*(np.shape(v) for v in geo.values()))
        cov = np.zeros(shape + (3, 3))
    return cov, terms


def _step(name, geo, fscale):
    """Step of the central difference by input ``name``: 1e-6 of the base, 1e-6
    rad for a roll, 1e-7 of f1 + f2 (mm) for a principal distance or an image
    coordinate."""
    if name == "B":
        return 1e-6 * np.abs(geo["B"])
    if name.startswith("alpha"):
        return np.full_like(fscale, 1e-6)
    return 1e-7 * fscale


def _scaled_derivative(geo, name, s, h, parallax, convergence, method):
    """d(X, Y, Z)/d ``name`` times its standard error ``s`` (m), ``(..., 3)``, by
    central differences of :func:`intersect_stereopair` at the inputs ``geo``
    (with ``p`` instead of ``x2`` when ``parallax``)."""
    def run(g):
        x2v = g["x1"] - g["p"] if parallax else g["x2"]
        return np.stack(intersect_stereopair(
            g["x1"], g["z1"], x2v, g["z2"], g["B"], g["f1"], g["f2"],
            alpha1=g["alpha1"], alpha2=g["alpha2"], Fx1=g["Fx1"], Fz1=g["Fz1"],
            Fx2=g["Fx2"], Fz2=g["Fz2"], convergence=convergence,
            method=method), axis=-1)
    gp = dict(geo)
    gm = dict(geo)
    gp[name] = geo[name] + h
    gm[name] = geo[name] - h
    return (run(gp) - run(gm)) / (2 * h)[..., None] * s


def stereopair_accuracy_normal(x1, z1, x2, base_m, f_mm, *, m_B=0.0, m_f=0.0,
                               m_x=0.0, m_z=0.0, m_p=None, m_alpha=0.0,
                               m_Fx=0.0, m_Fz=0.0, form="full",
                               return_terms=False):
    """Blyumin's accuracy formulas (3)-(5) and (7), re-derived analytically.

    Linear propagation through the N-form (``method="left"``) at the normal
    case of the print: ``alpha = 0``, ``F = 0``, ``f1 = f2 = f``,
    ``z1 = z2 = z``, the corrections to first order (``Y' = f``).  With
    ``p = x1 - x2``, ``N = Y / f = B / p`` (image scale, m/mm) and
    ``m_p`` given (x2 derived from x1 and p)::

        m_X^2 = (X m_B / B)^2 + 2 (N x1 x2 m_f / (f p))^2 + (N m_x)^2
                + (N x1 m_p / p)^2 + (N z m_alpha / p)^2 (x1^2 + x2^2)
                + (N m_Fx / p)^2 (x1^2 + x2^2)
        m_Y^2 = (Y m_B / B)^2 + (N m_f / p)^2 (x1^2 + x2^2) + (N f m_p / p)^2
                + 2 (N f z m_alpha / p)^2 + 2 (N f m_Fx / p)^2
        m_Z^2 = (Z m_B / B)^2 + 2 (N z x2 m_f / (f p))^2 + (N m_z)^2
                + (N z m_p / p)^2 + N^2 m_alpha^2 ((z^2/p + x1)^2 + z^4/p^2)
                + 2 (N z m_Fx / p)^2 + (N m_Fz)^2

    With ``m_p=None`` (x2 measured on its own with ``m_x``) the ``m_x`` and
    ``m_p`` terms become ``(N m_x / p)^2 (x1^2 + x2^2)``,
    ``2 (N f m_x / p)^2`` and ``2 (N z m_x / p)^2``.

    Parameters
    ----------
    x1, z1, x2 : array_like
        Image coordinates, mm (``z1`` is the common ``z``).
    base_m : array_like
        Base, m.
    f_mm : array_like
        Principal distance (both cameras), mm.
    m_B, m_f, m_x, m_z, m_p, m_alpha, m_Fx, m_Fz : float
        As in :func:`stereopair_accuracy`.
    form : {"full", "simplified", "printed"}
        ``"full"``: all the terms above (re-derived (3)-(5)).
        ``"simplified"``: re-derived (7), the terms in ``m_x, m_z, m_p,
        m_Fx, m_Fz`` only (``m_B, m_f, m_alpha`` ignored).
        ``"printed"``: the printed practical form of (7),
        ``m_X = N sqrt(m_x^2 + x^2 m_p^2/p^2 + 5 m_Fx^2)``,
        ``m_Y = N f sqrt((m_p^2 + 2 m_Fx^2)/p^2)``,
        ``m_Z = N sqrt(m_z^2 + z^2 (m_p^2 + 2 m_Fx^2)/p^2 + m_Fz^2)``, with
        its constant 5 (it stands for ``(x1^2 + x2^2)/p^2`` of the author's
        one-point case ``x1 = 2p``, ``x2 = p``); needs ``m_p``.
    return_terms : bool
        Also return a dict ``source -> (m_X, m_Y, m_Z)``.

    Returns
    -------
    m_X, m_Y, m_Z : ndarray
        Standard errors, m.

    Examples
    --------
    >>> mX, mY, mZ = stereopair_accuracy_normal(2.0, 1.0, 1.0, 10.0, 50.0,
    ...                                         m_p=0.01, form="simplified")
    >>> round(float(mY), 6)
    5.0
    """
    x1, z, x2, B, f = (np.asarray(v, dtype=float) for v in (x1, z1, x2, base_m, f_mm))
    p = x1 - x2
    N = B / p
    Y = N * f
    q = x1 * x1 + x2 * x2
    if form == "printed":
        if m_p is None:
            raise ValueError("form='printed' needs m_p (the printed form "
                             "measures the x-parallax)")
        t = _printed_terms(x1, z, p, N, f, m_x, m_z, m_p, m_Fx, m_Fz)
    elif form in ("full", "simplified"):
        t = _rederived_terms(x1, z, p, N, f, q, m_x, m_z, m_p, m_Fx, m_Fz)
        if form == "full":
            t.update(_base_focal_roll_terms(x1, z, x2, p, N, B, Y, f, q, m_B, m_f, m_alpha))
    else:
        raise ValueError(f"form must be 'full', 'simplified' or 'printed', "
                         f"not {form!r}")
    t, out = _root_sum_of_squares(t, N.shape)
    return out + (t,) if return_terms else out


def _root_sum_of_squares(terms, shape):
    """The terms as absolute values of ``shape`` and (m_X, m_Y, m_Z), the root of
    the sum of the squared terms of every source."""
    terms = {k: tuple(np.abs(np.broadcast_to(c, shape)) for c in v) for k, v in terms.items()}
    return terms, tuple(np.sqrt(sum(v[i] ** 2 for v in terms.values())) for i in range(3))


def _printed_terms(x1, z, p, N, f, m_x, m_z, m_p, m_Fx, m_Fz):
    """Terms ``source -> (m_X, m_Y, m_Z)`` of the printed practical form of (7)."""
    zero = 0.0 * N
    return {"x": (N * m_x, zero, zero),
            "p": (N * x1 * m_p / p, N * f * m_p / p, N * z * m_p / p),
            "Fx": (N * math.sqrt(5.0) * m_Fx, N * f * math.sqrt(2.0) * m_Fx / p,
                   N * z * math.sqrt(2.0) * m_Fx / p),
            "z": (zero, zero, N * m_z),
            "Fz": (zero, zero, N * m_Fz)}


def _rederived_terms(x1, z, p, N, f, q, m_x, m_z, m_p, m_Fx, m_Fz):
    """Terms of the image coordinates, the parallax and the corrections of the
    re-derived (7) (``q = x1^2 + x2^2``; ``m_p=None``: x2 measured with m_x)."""
    zero = 0.0 * N
    t = {}
    if m_p is None:
        t["x"] = (N * m_x * np.sqrt(q) / np.abs(p),
                  N * f * m_x * math.sqrt(2.0) / np.abs(p),
                  N * np.abs(z) * m_x * math.sqrt(2.0) / np.abs(p))
    else:
        t["x"] = (N * m_x, zero, zero)
        t["p"] = (N * np.abs(x1) * m_p / np.abs(p), N * f * m_p / np.abs(p),
                  N * np.abs(z) * m_p / np.abs(p))
    t["z"] = (zero, zero, N * m_z)
    t["Fx"] = (N * m_Fx * np.sqrt(q) / np.abs(p),
               N * f * m_Fx * math.sqrt(2.0) / np.abs(p),
               N * np.abs(z) * m_Fx * math.sqrt(2.0) / np.abs(p))
    t["Fz"] = (zero, zero, N * m_Fz)
    return t


def _base_focal_roll_terms(x1, z, x2, p, N, B, Y, f, q, m_B, m_f, m_alpha):
    """The terms of the base, the principal distances and the rolls that the
    full form (3)-(5) adds to :func:`_rederived_terms`."""
    X, Z = N * x1, N * z
    return {"B": (np.abs(X) * m_B / B, Y * m_B / B, np.abs(Z) * m_B / B),
            "f": (math.sqrt(2.0) * N * np.abs(x1 * x2) * m_f / (f * np.abs(p)),
                  N * m_f * np.sqrt(q) / np.abs(p),
                  math.sqrt(2.0) * N * np.abs(z * x2) * m_f / (f * np.abs(p))),
            "alpha": (N * np.abs(z) * m_alpha * np.sqrt(q) / np.abs(p),
                      math.sqrt(2.0) * N * f * np.abs(z) * m_alpha / np.abs(p),
                      N * m_alpha * np.sqrt((z * z / p + x1) ** 2 + (z * z / p) ** 2))}


# -- georeferencing -----------------------------------------------------------

def stereo_to_map(X, Y, Z, station_E, station_N, station_H, base_azimuth_deg,
                  *, instrument_height_m=0.0, convergence=0.0, grid_scale=1.0):
    """Map coordinates of points given in the base (left-camera) frame.

    The frame's origin is the left projection centre, above the left station
    ``(station_E, station_N, station_H)`` by the instrument height.  ``X``
    points along the base at the grid azimuth ``base_azimuth_deg``; ``Y``
    (the optical axis of the normal case) is horizontal, perpendicular to the
    base, with ``X`` to its right (azimuth ``base - 90 deg``), turned by
    ``convergence`` toward the right station when the coordinates refer to
    the left camera's own axis (keep 0 for the output of
    :func:`intersect_stereopair`, which is in the base frame for any
    convergence).  The frame is then an alignment frame (across = X,
    along = Y) and :func:`profileshift.frames.alignment2map` places it.

    Parameters
    ----------
    X, Y, Z : array_like
        Coordinates in the frame, ground metres.
    station_E, station_N, station_H : array_like
        Map coordinates and height of the left station mark, m.
    base_azimuth_deg : array_like
        Grid azimuth of the base, left station toward right, degrees clockwise
        from grid north.
    instrument_height_m : array_like
        Height of the projection centre above the station mark, m.
    convergence : array_like
        Turn of the frame's Y axis from the base normal toward the right
        station, radians.
    grid_scale : array_like
        Grid scale factor (grid distance = k * ground distance).

    Returns
    -------
    E, N, H : ndarray
        Map coordinates, m.

    Examples
    --------
    Base pointing east: Y is north.

    >>> E, N, H = stereo_to_map(1.0, 100.0, 2.0, 500.0, 1000.0, 50.0, 90.0,
    ...                         instrument_height_m=1.5)
    >>> [round(float(v), 9) for v in (E, N, H)]
    [501.0, 1100.0, 53.5]
    """
    axis_az = (np.asarray(base_azimuth_deg, dtype=float) - 90.0
               + np.degrees(convergence))
    return alignment2map(np.asarray(X, dtype=float), np.asarray(Y, dtype=float),
                         np.asarray(Z, dtype=float), station_E, station_N,
                         np.asarray(station_H, dtype=float) + instrument_height_m,
                         axis_az, grid_scale)


def intersect_table(table, **overrides):
    """:func:`intersect_stereopair` of every row of a :class:`StereopairTable`
    with the table's configuration (``overrides`` replace its keywords)."""
    cfg = {**table.config, **overrides}
    missing = [k for k in ("base_m", "f1_mm", "f2_mm") if cfg.get(k) is None]
    if missing:
        raise SurveyError(f"missing configuration {', '.join(missing)} "
                          f"(keywords of read_stereopair_table)")
    base, f1, f2 = cfg.pop("base_m"), cfg.pop("f1_mm"), cfg.pop("f2_mm")
    return intersect_stereopair(table.x1_mm, table.z1_mm, table.x2_mm,
                                table.z2_mm, base, f1, f2, **cfg)


# -- results: coordinates, standard errors, map coordinates --------------------

#: Default a-priori standard errors of the CLI and the plugin, from the seeds
#: (docs/stereopair.md, section 9): base taped to 1 : 10 000 (``m_B`` is that
#: ratio times the base), principal distance known to 0.1 mm, image
#: coordinates measured to 0.02 mm; the x-parallax is not measured on its own
#: (``m_p=None``: ``x2`` carries ``m_x``; a stereocomparator such as the
#: Stecometer measures it to about 0.002 mm); the rolls and the corrections
#: ``Fx, Fz`` are not given in the seeds and are taken as exact (0).
from .stereo_defaults import DEFAULT_PRECISIONS  # noqa: E402  (shared with the CLI)

#: Columns of :func:`stereopair_results` (``MAP_COLUMNS`` follow with a station).
RESULT_COLUMNS = ("id", "X_m", "Y_m", "Z_m", "m_X_m", "m_Y_m", "m_Z_m", "gap_m")
MAP_COLUMNS = ("E_m", "N_m", "H_m")

_ACCURACY_KEYS = ("alpha1", "alpha2", "Fx1", "Fz1", "Fx2", "Fz2", "convergence",
                  "method")


def _positive(name, v):
    if v is None or not math.isfinite(v) or v <= 0:
        raise SurveyError(f"{name} must be a number > 0, got {v!r}")


def _finite(name, v):
    if v is None or not math.isfinite(v):
        raise SurveyError(f"{name} must be a finite number, got {v!r}")


def _check_configuration(cfg):
    """SurveyError unless the base and the principal distances are > 0 and the
    orientation of the table's configuration is finite."""
    for k in ("base_m", "f1_mm", "f2_mm"):
        _positive(k, cfg.get(k))
    for k in ("alpha1", "alpha2", "Fx1", "Fz1", "Fx2", "Fz2", "convergence",
              "x01_mm", "z01_mm", "x02_mm", "z02_mm"):
        if k in cfg:
            _finite(k, cfg[k])


def _check_georeferencing(station, base_azimuth_deg, instrument_height_m, grid_scale):
    """SurveyError unless the grid scale is > 0, the instrument height finite
    and a station comes as finite E, N, H with a finite base azimuth."""
    _finite("grid_scale", grid_scale)
    _positive("grid_scale", grid_scale)
    _finite("instrument_height_m", instrument_height_m)
    if station is None:
        return
    if len(station) != 3:
        raise SurveyError("the station needs E, N and H")
    for k, v in zip(("station E", "station N", "station H"), station):
        _finite(k, v)
    if base_azimuth_deg is None:
        raise SurveyError("the base azimuth is needed with the station")
    _finite("base azimuth", base_azimuth_deg)


def _intersect_in_front(table):
    """X, Y, Z and the ray gap (m) of every row of ``table``; the table's error
    naming the first row whose rays do not meet in front of the cameras."""
    X, Y, Z, gap = intersect_table(table, return_gap=True)
    bad = np.flatnonzero(~(np.isfinite(X) & np.isfinite(Y) & np.isfinite(Z)) | (Y <= 0))
    if bad.size:
        i = int(bad[0])
        raise table.error(
            f"point {table.ids[i]!r}: the rays do not meet in front of the "
            f"cameras (Y = {Y[i]:.6g} m, x-parallax x1 - x2 = "
            f"{table.x1_mm[i] - table.x2_mm[i]:.6g} mm; expected > 0)", i, None)
    return X, Y, Z, gap


def stereopair_results(table, *, m_B=None, m_f=DEFAULT_PRECISIONS["m_f"],
                       m_x=DEFAULT_PRECISIONS["m_x"], m_z=DEFAULT_PRECISIONS["m_z"],
                       m_p=None, m_alpha=0.0, m_Fx=0.0, m_Fz=0.0, station=None,
                       base_azimuth_deg=None, instrument_height_m=0.0,
                       grid_scale=1.0):
    """Coordinates, standard errors and map coordinates of a table's points.

    What the ``profileshift stereo`` command and the QGIS algorithm
    ``profileshift:stereopair`` compute: :meth:`StereopairTable.intersect`
    (with the ray gap), :func:`stereopair_accuracy` with the table's
    orientation and, with a ``station``, :func:`stereo_to_map`.

    Parameters
    ----------
    table : StereopairTable
        With ``base_m``, ``f1_mm``, ``f2_mm`` in its config.
    m_B : float, optional
        Standard error of the base, m (default: base / 10 000).
    m_f, m_x, m_z, m_p, m_alpha, m_Fx, m_Fz : float
        As in :func:`stereopair_accuracy` (mm, radians); defaults
        :data:`DEFAULT_PRECISIONS`.
    station : (E, N, H), optional
        Map coordinates of the left station mark, m.
    base_azimuth_deg : float
        Grid azimuth of the base (needed with ``station``).
    instrument_height_m, grid_scale : float
        As in :func:`stereo_to_map`.

    Returns
    -------
    dict
        Ordered columns :data:`RESULT_COLUMNS` (and :data:`MAP_COLUMNS` with a
        station), numpy arrays (``id`` of str).

    Raises
    ------
    SurveyError
        On a bad configuration, or naming the first row whose rays do not
        meet in front of the cameras.
    """
    cfg = dict(table.config)
    _check_configuration(cfg)
    if m_B is None:
        m_B = DEFAULT_PRECISIONS["m_B_ratio"] * cfg["base_m"]
    prec = dict(m_B=m_B, m_f=m_f, m_x=m_x, m_z=m_z, m_alpha=m_alpha, m_Fx=m_Fx,
                m_Fz=m_Fz)
    if m_p is not None:
        prec["m_p"] = m_p
    for k, v in prec.items():
        if v is None or not math.isfinite(v) or v < 0:
            raise SurveyError(f"{k} must be a number >= 0, got {v!r}")
    _check_georeferencing(station, base_azimuth_deg, instrument_height_m, grid_scale)
    with np.errstate(divide="ignore", invalid="ignore"):
        X, Y, Z, gap = _intersect_in_front(table)
        acc = {k: cfg[k] for k in _ACCURACY_KEYS if k in cfg}
        mX, mY, mZ = stereopair_accuracy(
            table.x1_mm, table.z1_mm, table.x2_mm, table.z2_mm, cfg["base_m"],
            cfg["f1_mm"], cfg["f2_mm"], **prec, **acc)
    n = len(table.ids)
    out = {"id": np.array(table.ids, dtype=object)}
    for k, v in zip(RESULT_COLUMNS[1:], (X, Y, Z, mX, mY, mZ, gap)):
        out[k] = np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy()
    if station is not None:
        E, N, H = stereo_to_map(X, Y, Z, station[0], station[1], station[2],
                                base_azimuth_deg,
                                instrument_height_m=instrument_height_m,
                                grid_scale=grid_scale)
        for k, v in zip(MAP_COLUMNS, (E, N, H)):
            out[k] = np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy()
    return out
