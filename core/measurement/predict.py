"""Where every point should show on its plates, from the survey geometry.

The reference camera is the ideal one at the origin of the alignment frame
(optical axis along); the current camera stands at the station's geodetic
shift plus the instrument height change and looks at the target's current
position (:func:`..method.geometry.current_camera`).  A point is projected
with its known shift only (geodetic for the target and the controls, taped
along-line for a benchmark, whose across and up motion is what the
measurement finds).  Plate orientation errors are unknown here: the
measurement anchors each plate on the target's found image.
"""

import numpy as np

from ..method.camera import project, rotation
from ..method.geometry import current_camera, geometry, predicted_image, target_points

__all__ = ["predicted_points"]


def predicted_points(survey, grid_scale=1.0):
    """Raw image coordinates (mm, origin at the principal point) of every alignment point.

    Returns
    -------
    dict of ndarray [G]
        ``x_ref``, ``z_ref`` on the reference plate and ``x_cur``, ``z_cur``
        on the current plate.
    """
    geo = geometry(survey, grid_scale)
    cam = current_camera(geo)
    ga = survey.ap_alignment
    x_ref, z_rel, zO_raw = predicted_image(geo, ga, target_points(survey))
    z_ref = z_rel + zO_raw[ga]
    P0 = np.stack([geo.X, geo.Y, geo.Z], -1)
    P1 = P0 + np.nan_to_num(geo.shift)
    R1 = rotation(cam["alpha"][ga], 0.0, 0.0)
    x_cur, z_cur = project(P1, cam["C1"][ga], R1, geo.f1[ga])
    return dict(x_ref=x_ref, z_ref=z_ref, x_cur=x_cur, z_cur=z_cur)
