"""Default a-priori precisions of a stereopair (no imports: the CLI's --help reads them).

From the seeds: the base taped to 1:10 000, f known to 0.1 mm, image
coordinates measured to 0.02 mm; ``m_p=None``: ``x2`` carries ``m_x`` (a
stereocomparator such as the Stecometer measures the parallax to about
0.002 mm); the rolls and the corrections ``Fx, Fz`` are not given in the seeds
and are taken as exact (0).
"""

DEFAULT_PRECISIONS = {"m_B_ratio": 1e-4, "m_f": 0.1, "m_x": 0.02, "m_z": 0.02,
                      "m_p": None, "m_alpha": 0.0, "m_Fx": 0.0, "m_Fz": 0.0}
