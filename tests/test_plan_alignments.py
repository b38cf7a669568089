"""accuracy_plan.plan_alignments (the planning algorithm's loop, in the core) gives,
per planned alignment, what plan() and plan_controls() give for it alone."""

import numpy as np

from profileshift.method import accuracy_plan as ap


def test_plan_alignments_is_plan_per_line():
    lines = [("A", (350000.0, 5420000.0, 600.0), (350100.0, 5420120.0, 590.0)),
             ("B", (351000.0, 5420000.0, 610.0), (351005.0, 5420008.0, 610.0)),   # too short
             ("C", (352000.0, 5421000.0, 620.0), (351880.0, 5421090.0, 640.0))]
    ks = [0.99991, 1.0, 1.00002]
    kw = dict(instrument_height_m=1.4, sigma_parallax_mm=0.004, n_plates=6)
    pts, ctl, empty = ap.plan_alignments(lines, 25.0, 190.0, ks, control_distance_m=40.0,
                                         evaluate_controls=True, **kw)
    assert empty == ["B"]
    for aid, S, O in (lines[0], lines[2]):
        k = ks[[ln[0] for ln in lines].index(aid)]
        E, N, H, _ = ap.points_along(S, O, 25.0)
        p = ap.plan(190.0, S, O, E, N, H, grid_scale=k, **kw)
        c = int(np.argmin(np.abs(p["distance_m"] - 40.0)))
        pc = ap.plan(190.0, S, O, E, N, H, grid_scale=k, control=c, **kw)
        cc = ap.plan_controls(190.0, S, O, E, N, H, grid_scale=k, **kw)
        rows = pts["alignment"] == aid
        assert np.array_equal(pts["E_m"][rows], E, equal_nan=True) and np.array_equal(pts["N_m"][rows], N)
        assert np.array_equal(pts["mp_dX_mm"][rows], p["mp_dX_mm"], equal_nan=True)
        assert np.array_equal(pts["mp_dZ_control_mm"][rows], pc["mp_dZ_mm"], equal_nan=True)
        assert np.all(pts["control_distance_m"][rows] == p["distance_m"][c])
        assert np.allclose(pts["relative_dX"][rows], p["distance_m"] * 1000 / p["mp_dX_mm"])
        r = ctl["alignment"] == aid
        for col in ("max_mp_dX_mm", "rms_mp_dZ_mm"):
            assert np.array_equal(ctl[col][r], cc[col], equal_nan=True)
    fractions = []
    ap.plan_alignments(lines[:1], 25.0, 190.0, ks[:1], progress=fractions.append, **kw)
    assert fractions[-1] == 1.0 and fractions == sorted(fractions)
