"""Small geodetic helpers in numpy: geocentric (ECEF) to local east-north-up.

GNSS monitoring results (e.g. Bernese SINEX files) give station coordinates
as geocentric Cartesian X, Y, Z with a full covariance matrix.  A
displacement is easier to read in the local geodetic frame at the point:
north, east and up along the ellipsoidal normal.  This module converts ECEF
coordinates to geodetic latitude/longitude/height (iteratively, to 1e-15 rad)
and rotates ECEF difference vectors and their covariances into the local
frame.

The default ellipsoid is GRS 80 (a = 6378137 m, 1/f = 298.257222101), which
agrees with WGS 84 and ITRF/IGS frames to well below a millimetre in the
rotation.
"""

import numpy as np

__all__ = [
    "GRS80_A",
    "GRS80_INV_F",
    "ecef_to_geodetic",
    "enu_rotation",
    "ecef_to_enu_delta",
    "ecef_to_enu_covariance",
]

GRS80_A = 6378137.0
GRS80_INV_F = 298.257222101


def ecef_to_geodetic(xyz, a=GRS80_A, inv_f=GRS80_INV_F):
    """Geodetic latitude, longitude (radians) and ellipsoidal height (m) from ECEF.

    Parameters
    ----------
    xyz : array_like, shape (..., 3)
        Geocentric Cartesian coordinates X, Y, Z in metres.
    a : float, optional
        Semi-major axis of the ellipsoid (m); GRS 80 by default.
    inv_f : float, optional
        Inverse flattening.

    Returns
    -------
    lat, lon, h : ndarray, shape (...)
        Latitude and longitude in radians (longitude in (-pi, pi]), height in
        metres.

    Notes
    -----
    Fixed-point iteration ``tan(lat) = Z / (p (1 - e^2 N / (N + h)))`` with
    ``p = sqrt(X^2 + Y^2)``, started from ``h = 0``; it converges to machine
    precision in a few steps away from the poles.

    Examples
    --------
    >>> import numpy as np
    >>> from profileshift.geodesy import ecef_to_geodetic
    >>> lat, lon, h = ecef_to_geodetic([6378137.0, 0.0, 0.0])
    >>> float(lat), float(lon), round(float(h), 9)
    (0.0, 0.0, 0.0)
    """
    xyz = np.asarray(xyz, dtype=float)
    x, y, z = xyz[..., 0], xyz[..., 1], xyz[..., 2]
    f = 1.0 / inv_f
    e2 = f * (2.0 - f)
    p = np.hypot(x, y)
    lon = np.arctan2(y, x)
    lat = np.arctan2(z, p * (1.0 - e2))
    for _ in range(30):
        s = np.sin(lat)
        n = a / np.sqrt(1.0 - e2 * s * s)
        c = np.cos(lat)
        with np.errstate(divide="ignore", invalid="ignore"):
            h = np.where(np.abs(c) > 1e-12, p / c - n, np.abs(z) - n * (1.0 - e2))
            new = np.arctan2(z, p * (1.0 - e2 * n / (n + h)))
        done = np.all(np.abs(new - lat) < 1e-15)
        lat = new
        if done:
            break
    s = np.sin(lat)
    c = np.cos(lat)
    n = a / np.sqrt(1.0 - e2 * s * s)
    h = np.where(np.abs(c) > 1e-12, p / np.where(np.abs(c) > 1e-12, c, 1.0) - n,
                 np.abs(z) - n * (1.0 - e2))
    return lat, lon, h


def enu_rotation(lat, lon):
    """Rotation matrices R with ``[e, n, u] = R @ [dX, dY, dZ]``.

    Parameters
    ----------
    lat, lon : array_like
        Geodetic latitude and longitude in radians (broadcast together).

    Returns
    -------
    ndarray, shape (..., 3, 3)
        Rows are the unit vectors east, north, up expressed in ECEF.

    Examples
    --------
    >>> import numpy as np
    >>> from profileshift.geodesy import enu_rotation
    >>> np.round(enu_rotation(0.0, 0.0), 12).tolist()   # equator, Greenwich
    [[-0.0, 1.0, 0.0], [-0.0, -0.0, 1.0], [1.0, 0.0, 0.0]]
    """
    lat, lon = np.broadcast_arrays(np.asarray(lat, dtype=float), np.asarray(lon, dtype=float))
    sl, cl = np.sin(lat), np.cos(lat)
    so, co = np.sin(lon), np.cos(lon)
    zero = np.zeros_like(sl)
    east = np.stack([-so, co, zero], axis=-1)
    north = np.stack([-sl * co, -sl * so, cl], axis=-1)
    up = np.stack([cl * co, cl * so, sl], axis=-1)
    return np.stack([east, north, up], axis=-2)


def ecef_to_enu_delta(dxyz, ref_xyz, a=GRS80_A, inv_f=GRS80_INV_F):
    """Rotate ECEF difference vectors into local east, north, up at a point.

    Parameters
    ----------
    dxyz : array_like, shape (..., 3)
        Differences dX, dY, dZ (any unit; the result has the same unit).
    ref_xyz : array_like, shape (..., 3)
        ECEF coordinates (m) of the point at which the local frame is taken
        (normally the reference-epoch position).

    Returns
    -------
    ndarray, shape (..., 3)
        dE, dN, dU.

    Examples
    --------
    >>> import numpy as np
    >>> from profileshift.geodesy import ecef_to_enu_delta
    >>> np.round(ecef_to_enu_delta([0.0, 0.0, 1.0], [6378137.0, 0.0, 0.0]), 12).tolist()
    [0.0, 1.0, 0.0]
    """
    lat, lon, _ = ecef_to_geodetic(ref_xyz, a, inv_f)
    r = enu_rotation(lat, lon)
    return np.einsum("...ij,...j->...i", r, np.asarray(dxyz, dtype=float))


def ecef_to_enu_covariance(cov_xyz, ref_xyz, a=GRS80_A, inv_f=GRS80_INV_F):
    """Rotate 3x3 ECEF covariance matrices into local east, north, up: R C R'.

    Parameters
    ----------
    cov_xyz : array_like, shape (..., 3, 3)
    ref_xyz : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> import numpy as np
    >>> from profileshift.geodesy import ecef_to_enu_covariance
    >>> c = np.diag([1.0, 4.0, 9.0])
    >>> np.round(np.diag(ecef_to_enu_covariance(c, [6378137.0, 0, 0])), 12).tolist()
    [4.0, 9.0, 1.0]
    """
    lat, lon, _ = ecef_to_geodetic(ref_xyz, a, inv_f)
    r = enu_rotation(lat, lon)
    c = np.asarray(cov_xyz, dtype=float)
    return np.einsum("...ij,...jk,...lk->...il", r, c, r)
