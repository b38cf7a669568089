"""The camera: collinearity with full rotation matrices, and its first-order form.

* :func:`rotation`, :func:`project`, :func:`cut_ray`: the exact model the
  rigorous and adjusted methods use (frames and signs: CONVENTIONS; image
  coordinates in mm, object coordinates in mm of the alignment frame);
* :func:`image_basis`: the first-order effects of swing and tilt on image
  coordinates relative to the target O, which the paper method and the
  a-priori accuracy use;
* the weak prior on orientation changes shared by the orientation solvers.
"""

import numpy as np

__all__ = ["rotation", "project", "cut_ray", "image_basis", "PRIOR_SIGMA_RAD", "OBS_SIGMA_MM"]

PRIOR_SIGMA_RAD = 0.05       # weak prior on orientation changes (keeps 2x2 systems regular)
OBS_SIGMA_MM = 0.002         # nominal image precision used only to weight that prior

def rotation(alpha, kappa, omega):
    """Camera-to-frame rotation R = R_azimuth(alpha) @ R_x(omega) @ R_y(kappa).

    Columns of R are the camera axes (x right, y optical axis, z up) in the
    alignment frame.  ``alpha`` turns the optical axis from ``along`` toward
    ``across`` (right); ``omega`` (tilt) about the camera x axis; ``kappa``
    (swing) about the optical axis.  Broadcasts; result ``[..., 3, 3]``.
    """
    alpha, kappa, omega = np.broadcast_arrays(np.asarray(alpha, float),
                                              np.asarray(kappa, float),
                                              np.asarray(omega, float))
    ca, sa = np.cos(alpha), np.sin(alpha)
    ck, sk = np.cos(kappa), np.sin(kappa)
    co, so = np.cos(omega), np.sin(omega)
    one, zero = np.ones_like(ca), np.zeros_like(ca)
    Ra = np.stack([np.stack([ca, sa, zero], -1), np.stack([-sa, ca, zero], -1),
                   np.stack([zero, zero, one], -1)], -2)
    Rx = np.stack([np.stack([one, zero, zero], -1), np.stack([zero, co, -so], -1),
                   np.stack([zero, so, co], -1)], -2)
    Ry = np.stack([np.stack([ck, zero, sk], -1), np.stack([zero, one, zero], -1),
                   np.stack([-sk, zero, ck], -1)], -2)
    return Ra @ Rx @ Ry


def project(P, C, R, f):
    """Image coordinates (x, z) in mm of frame points ``P`` (``[..., 3]``, mm)."""
    d = P - C
    q0 = R[..., 0, 0] * d[..., 0] + R[..., 1, 0] * d[..., 1] + R[..., 2, 0] * d[..., 2]
    q1 = R[..., 0, 1] * d[..., 0] + R[..., 1, 1] * d[..., 1] + R[..., 2, 1] * d[..., 2]
    q2 = R[..., 0, 2] * d[..., 0] + R[..., 1, 2] * d[..., 1] + R[..., 2, 2] * d[..., 2]
    return f * q0 / q1, f * q2 / q1


def cut_ray(xr, zr, f, C, R, Yplane):
    """Cut the ray of raw image point (xr, zr) from camera (C, R, f) by Y = Yplane.

    Returns X, Z of the intersection (mm).  ``C`` and ``R`` broadcast
    against the image arrays as ``[..., 3]`` and ``[..., 3, 3]``.
    """
    dx = R[..., 0, 0] * xr + R[..., 0, 1] * f + R[..., 0, 2] * zr
    dy = R[..., 1, 0] * xr + R[..., 1, 1] * f + R[..., 1, 2] * zr
    dz = R[..., 2, 0] * xr + R[..., 2, 1] * f + R[..., 2, 2] * zr
    t = (Yplane - C[..., 1]) / dy
    return C[..., 0] + t * dx, C[..., 2] + t * dz


def image_basis(x, z, zO_raw, f):
    """First-order image effects of swing and tilt on coordinates relative to O.

    Returns (bx_kappa, bx_omega, bz_kappa, bz_omega) such that
    dx_rel = bx_kappa*kappa + bx_omega*omega, dz_rel = bz_kappa*kappa + bz_omega*omega.
    """
    zr = z + zO_raw
    return -z, -x * zr / f, x, -(zr * zr - zO_raw * zO_raw) / f


