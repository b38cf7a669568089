"""Accuracy planning (profileshift.accuracy_plan): the a-priori errors of a
planned alignment are the reduction's mp_dX/mp_dZ for that geometry."""

import numpy as np
import pytest

from profileshift.method.accuracy_plan import plan, plan_controls, points_along
from profileshift.input.gridscale import combined_factor, site_centre

S = (351240.0, 5421830.0, 612.4)
O = (351100.0, 5421500.0, 580.0)


def test_points_along_spacing_and_heights():
    E, N, H, d = points_along(S, O, 50.0)
    L = np.hypot(O[0] - S[0], O[1] - S[1])
    assert d[0] == 50.0 and d[-1] < L
    np.testing.assert_allclose(np.hypot(E - S[0], N - S[1]), d)
    np.testing.assert_allclose(H, S[2] + d / L * (O[2] - S[2]))


def test_errors_grow_with_distance_without_control():
    E, N, H, d = points_along(S, O, 25.0)
    p = plan(190.0, S, O, E, N, H)
    assert np.all(np.diff(p["mp_dX_mm"]) > 0) and np.all(np.diff(p["mp_dZ_mm"]) > 0)
    np.testing.assert_allclose(p["distance_m"], d, rtol=1e-9)
    np.testing.assert_allclose(p["offset_m"], 0.0, atol=1e-9)
    np.testing.assert_allclose(p["m_along_mm"], d * 1000 / 10000.0)


def test_image_part_scales_with_depth_over_focal_length():
    # only the pointing error: m_dX is proportional to sigma and to the depth y'/f
    E, N, H, d = points_along(S, O, 25.0)
    kw = dict(m_plan_mm=0.0, m_H_mm=0.0, taping_ratio=1e12)
    a = plan(190.0, S, O, E, N, H, sigma_parallax_mm=0.005, **kw)["mp_dX_mm"]
    b = plan(190.0, S, O, E, N, H, sigma_parallax_mm=0.010, **kw)["mp_dX_mm"]
    np.testing.assert_allclose(b, 2 * a, rtol=1e-9)
    c = plan(380.0, S, O, E, N, H, sigma_parallax_mm=0.005, **kw)["mp_dX_mm"]
    np.testing.assert_allclose(c, a / 2, rtol=1e-6)
    ratio = a / d
    np.testing.assert_allclose(ratio, ratio[0], rtol=0.02)


def test_more_plates_smaller_errors_and_control_excluded():
    E, N, H, _ = points_along(S, O, 40.0)
    p2 = plan(190.0, S, O, E, N, H, n_plates=2, m_plan_mm=0.0, m_H_mm=0.0)
    p8 = plan(190.0, S, O, E, N, H, n_plates=8, m_plan_mm=0.0, m_H_mm=0.0)
    assert np.all(p8["mp_dX_mm"] < p2["mp_dX_mm"])
    pc = plan(190.0, S, O, E, N, H, control=0)
    assert np.isnan(pc["mp_dX_mm"][0]) and np.isfinite(pc["mp_dX_mm"][1:]).all()


def test_plan_controls_reports_every_candidate():
    E, N, H, _ = points_along(S, O, 60.0)
    seen = []
    out = plan_controls(190.0, S, O, E, N, H, progress=seen.append)
    assert len(seen) == len(E) and seen[-1] == 1.0
    for v in out.values():
        assert v.shape == (len(E),) and np.isfinite(v).all()
    # the seeds: the best control is near the station, the worst near the target
    assert out["max_mp_dX_mm"][0] < out["max_mp_dX_mm"][-1]


def test_combined_factor_matches_pyproj_site_factors():
    pytest.importorskip("pyproj")
    from profileshift.input.crs import site_factors
    import pyproj
    c = pyproj.CRS("EPSG:32635")
    fac = pyproj.Proj(c).get_factors(27.3, 48.9)
    tr = pyproj.Transformer.from_crs("EPSG:4326", c, always_xy=True)
    E, N = tr.transform(27.3, 48.9)
    k, scale, hf = combined_factor([fac.meridional_scale], [fac.parallel_scale], [600.0])
    ref = site_factors("EPSG:32635", [E], [N], [600.0])
    # site_factors differences the projection itself (gridscale.numeric_factors);
    # PROJ's get_factors is good to ~5e-11 (its meridional and parallel scale of
    # this conformal projection differ by that much)
    np.testing.assert_allclose(k, ref["combined"], rtol=2e-10)
    np.testing.assert_allclose(scale, ref["scale"], rtol=2e-10)
    assert site_centre([1.0, 3.0], [2.0, np.nan], [5.0, 7.0]) == (2.0, 2.0, 6.0)
