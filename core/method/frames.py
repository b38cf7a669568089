"""Frames: map (E, N, H), alignment (across, along, up) and common line.

Conventions (see docs/method.md):

* map frame: E, N grid metres of the survey's projected CRS, H metres;
* alignment frame of a partial alignment, fixed by the reference epoch: origin
  at the camera's projection centre (station S plus instrument height),
  ``along`` horizontal from S toward the target O, ``across`` horizontal and
  positive to the right looking from S toward O, ``up`` vertical;
* common-line frame: the same construction for the profile's common line,
  origin at its first benchmark.

Horizontal grid distances are divided by the grid scale factor ``k`` to give
ground distances; heights are not scaled.  Azimuths are grid azimuths in
degrees clockwise from grid north.

Function names follow ``src2dst``.  Every function works on whole arrays.
"""

import numpy as np

__all__ = ["grid_azimuth", "axes_from_azimuth", "map2alignment", "alignment2map",
           "shift_map2alignment", "shift_alignment2map", "alignment2common"]


def grid_azimuth(dE, dN):
    """Grid azimuth of the direction (dE, dN), degrees clockwise from grid north.

    Examples
    --------
    >>> float(grid_azimuth(1.0, 0.0)), float(grid_azimuth(0.0, -1.0))
    (90.0, 180.0)
    """
    az = np.degrees(np.arctan2(dE, dN)) % 360.0
    return np.where(np.isclose(az, 360.0), 0.0, az)


def axes_from_azimuth(azimuth_deg):
    """Unit ``along`` and ``across`` vectors (E, N components) of a frame.

    Parameters
    ----------
    azimuth_deg : array_like
        Grid azimuth of ``along``.

    Returns
    -------
    along_E, along_N, across_E, across_N : ndarray
        ``across`` is ``along`` turned 90 degrees clockwise (to the right).
    """
    t = np.radians(azimuth_deg)
    aE, aN = np.sin(t), np.cos(t)
    return aE, aN, aN, -aE


def map2alignment(E, N, H, E0, N0, H0, azimuth_deg, grid_scale=1.0):
    """Map coordinates to alignment-frame coordinates.

    Parameters
    ----------
    E, N, H : array_like
        Points, grid metres and metres.
    E0, N0, H0 : array_like
        Origin of the frame (the projection centre).
    azimuth_deg : array_like
        Grid azimuth of the ``along`` axis.
    grid_scale : array_like, optional
        Grid scale factor k (grid distance = k * ground distance).

    Returns
    -------
    X, Y, Z : ndarray
        across (right), along, up in ground metres.
    """
    aE, aN, rE, rN = axes_from_azimuth(azimuth_deg)
    dE = (np.asarray(E) - E0) / grid_scale
    dN = (np.asarray(N) - N0) / grid_scale
    return dE * rE + dN * rN, dE * aE + dN * aN, np.asarray(H) - H0


def alignment2map(X, Y, Z, E0, N0, H0, azimuth_deg, grid_scale=1.0):
    """Inverse of :func:`map2alignment`."""
    aE, aN, rE, rN = axes_from_azimuth(azimuth_deg)
    E = E0 + grid_scale * (np.asarray(X) * rE + np.asarray(Y) * aE)
    N = N0 + grid_scale * (np.asarray(X) * rN + np.asarray(Y) * aN)
    return E, N, H0 + np.asarray(Z)


def shift_map2alignment(dE, dN, dH, azimuth_deg, grid_scale=1.0):
    """A displacement in the map frame (grid) to the alignment frame (ground).

    Units are those of the input (e.g. mm in, mm out).
    """
    aE, aN, rE, rN = axes_from_azimuth(azimuth_deg)
    dE = np.asarray(dE) / grid_scale
    dN = np.asarray(dN) / grid_scale
    return dE * rE + dN * rN, dE * aE + dN * aN, np.asarray(dH, dtype=float)


def shift_alignment2map(dX, dY, dZ, azimuth_deg, grid_scale=1.0):
    """A displacement in the alignment frame (ground) to the map frame (grid)."""
    aE, aN, rE, rN = axes_from_azimuth(azimuth_deg)
    dX = np.asarray(dX)
    dY = np.asarray(dY)
    return (grid_scale * (dX * rE + dY * aE), grid_scale * (dX * rN + dY * aN),
            np.asarray(dZ, dtype=float))


def alignment2common(dX, dY, azimuth_alignment_deg, azimuth_common_deg):
    """Horizontal shift components of a partial alignment onto the common line.

    A plane rotation by the difference of the two grid azimuths (both frames
    are ground frames, so no scale enters).

    Returns
    -------
    d_across_common, d_along_common : ndarray

    Examples
    --------
    >>> [round(float(v), 12) for v in alignment2common(1.0, 0.0, 90.0, 0.0)]
    [0.0, -1.0]
    """
    t = np.radians(np.asarray(azimuth_alignment_deg) - azimuth_common_deg)
    c, s = np.cos(t), np.sin(t)
    dX = np.asarray(dX)
    dY = np.asarray(dY)
    return dX * c + dY * s, dY * c - dX * s
