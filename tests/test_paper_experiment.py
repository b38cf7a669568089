"""Burak's experiment table (seed 001): what can be reproduced from it.

The table gives, per point, the along-axis distance y_i, the true and the
measured shifts, confidence intervals, m_Delta, mu and the relative errors
(measured - true) / y_i.  The plate measurements themselves are not printed,
so the measured shifts cannot be recomputed; what can be checked is the
arithmetic of the relative-error column, and the a-priori accuracy claims
against our re-derived formulas.  docs/method.md lists what cannot be
reproduced and why.

Values transcribed from the OCR (comma decimal points); the OCR merged the dx
and dz halves of the table, see docs/method.md for the reading used here.
"""

import numpy as np
import pytest

# point: (y_i in m, true dX mm, measured dX mm)
DX = {3: (215.523, 0.0, -1.7), 4: (196.009, -176.2, -177.7), 6: (156.509, -107.2, -107.4),
      7: (137.138, 0.0, -1.5), 8: (68.577, 0.0, +1.4)}
# printed relative errors 1:N for dX (point -> N)
DX_PRINTED = {3: 127_000, 4: 131_000, 6: 782_000, 7: 91_000, 8: 50_000}
# dZ rows that can be matched to a point (true, measured), the rest are "not measured"
DZ = {5: (176.227, 0.0, -3.1), 7: (137.138, -5.0, -6.9), 8: (68.577, 0.0, -0.4)}
DZ_PRINTED = {5: 57_000, 7: 72_000, 8: 170_000}


def denominators(table):
    return {p: y * 1000.0 / abs(meas - true) for p, (y, true, meas) in table.items()}


@pytest.mark.parametrize("table,printed", [(DX, DX_PRINTED), (DZ, DZ_PRINTED)])
def test_relative_error_column(table, printed):
    """(measured - true) / y_i reproduces the printed 1:N to its rounding (2-3 digits)."""
    got = denominators(table)
    for p, n in printed.items():
        # printed values are rounded to 2-3 significant digits (e.g. 48 984 -> 1:50 000)
        assert abs(got[p] - n) / n < 0.025, (p, got[p], n)


def test_point_2_implies_a_measured_value_lost_in_ocr():
    """Point 2 (y = 235.075 m, true 0) has 1:2 350 000 printed: measured |dX| = 0.1 mm."""
    y = 235.075e3
    assert abs(y / 0.1 - 2_350_000) / 2_350_000 < 0.001


def test_relative_photogrammetric_precision_claim():
    """'RMS relative error of the photogrammetric measurements not worse than 1:70 000'.

    The RMS of (measured - true)/y_i over the table's reproducible rows
    (dX: points 2, 3, 4, 6, 7, 8; dZ: points 5, 7, 8) is about 1:88 000 (dX alone
    1:96 000, dZ alone 1:75 000): the claim follows from the table.
    """
    rel = [abs(m - t) / (y * 1e3) for y, t, m in list(DX.values()) + list(DZ.values())]
    rel.append(0.1 / 235.075e3)                  # point 2, see the test above
    rms = np.sqrt(np.mean(np.square(rel)))
    assert 1 / rms > 70_000
    assert 80_000 < 1 / rms < 95_000             # the figure quoted in docs/method.md
