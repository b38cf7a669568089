"""Exact forward model of a phototheodolite stereopair for the tests (independent of
core/stereo.py): collinearity with full rotation matrices, convergence, tilt, roll,
principal points."""

import numpy as np


def Rz(a):
    """Right-handed rotation about +Z (counter-clockwise seen from above)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def Rx(a):
    """Right-handed rotation about +X (turns +Y toward +Z)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def Rroll(k):
    """Levelling of a frame rolled by k (its x axis k counter-clockwise)."""
    c, s = np.cos(k), np.sin(k)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


class Camera:
    """Camera at C; heading: nominal axis counter-clockwise from the base
    normal; yaw: extra turn to the left; tilt: depression; roll; principal
    point (x0, z0) in the measured system."""

    def __init__(self, C, f, heading=0.0, yaw=0.0, tilt=0.0, roll=0.0, x0=0.0,
                 z0=0.0):
        self.C = np.asarray(C, dtype=float)
        self.f, self.heading, self.roll = f, heading, roll
        self.x0, self.z0 = x0, z0
        # camera (x - x0, f, z - z0) -> base frame
        self.R = Rz(heading + yaw) @ Rx(-tilt) @ Rroll(roll)

    def project_direction(self, d):
        r = np.atleast_2d(d) @ self.R  # R^T d, row-wise
        return (self.x0 + self.f * r[:, 0] / r[:, 1],
                self.z0 + self.f * r[:, 2] / r[:, 1])

    def project(self, P):
        return self.project_direction(np.atleast_2d(P) - self.C)

    def corrections(self):
        """Fx, Fz: levelled measured image of the nominal axis direction."""
        n = Rz(self.heading) @ np.array([0.0, 1.0, 0.0])
        (x,), (z,) = self.project_direction(n)
        c, s = np.cos(self.roll), np.sin(self.roll)
        return float(x * c - z * s), float(x * s + z * c)


def make_pair(B, f1, f2, conv=0.0, yaw=(0, 0), tilt=(0, 0), roll=(0, 0),
              pp=((0, 0), (0, 0))):
    left = Camera([0, 0, 0], f1, -conv, yaw[0], tilt[0], roll[0], *pp[0])
    right = Camera([B, 0, 0], f2, conv, yaw[1], tilt[1], roll[1], *pp[1])
    return left, right


def pair_kwargs(left, right, with_pp=True):
    Fx1, Fz1 = left.corrections()
    Fx2, Fz2 = right.corrections()
    kw = dict(alpha1=left.roll, alpha2=right.roll, Fx1=Fx1, Fz1=Fz1, Fx2=Fx2,
              Fz2=Fz2, convergence=-left.heading)
    if with_pp:
        kw.update(x01_mm=left.x0, z01_mm=left.z0, x02_mm=right.x0,
                  z02_mm=right.z0)
    return kw
