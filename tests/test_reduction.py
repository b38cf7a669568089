"""The reduction against the exact, independent forward model (tests/forward.py).

Each tolerance is stated per quantity, as a requirement, not fitted to the
code: 0.001 mm for the rigorous method without noise, 0.05 mm paper vs
rigorous on the bundled example, 0.1 mm with orientation changes of 2e-4 rad
and one control per alignment.
"""

import numpy as np
import pytest

from conftest import errors_vs_truth, fw, reduce_site


def _near_line_site(rng, orientation=None, max_shift=500.0, max_base=100.0, D=None,
                    n=5, controls=("B1",), **kw):
    """A profile-line alignment: benchmarks within 2 m of the line, 10 m .. 0.95 D."""
    D = D or float(rng.uniform(50, 300))
    d = np.sort(rng.uniform(10.0, 0.95 * D, size=n))
    shifts = {f"B{i + 1}": tuple(rng.uniform(-max_shift, max_shift, 3)) for i in range(n)}
    for b in ("S", "O") + tuple(controls):
        shifts[b] = tuple(rng.uniform(-max_base, max_base, 3))
    return fw.straight_site(
        target_distance_m=D, benchmark_distances_m=list(d),
        offsets_m=list(rng.uniform(-2, 2, n)), heights_m=list(rng.uniform(-1, 1, n)),
        slope=float(rng.uniform(-0.1, 0.1)), azimuth_deg=float(rng.uniform(0, 360)),
        shifts_mm=shifts, orientation_rad=orientation, controls=controls,
        instrument_height_change_mm=float(rng.uniform(-200, 200)), **kw)


# ---------------------------------------------------------------------------
# exactness without noise

@pytest.mark.parametrize("seed", range(6))
def test_rigorous_recovers_shifts_exactly_without_noise(tmp_path, seed):
    """Distances up to 300 m, shifts up to 0.5 m, moving S, O and control."""
    rng = np.random.default_rng(seed)
    site = fw.random_site(rng, n_benchmarks=6, distance_range_m=(50, 300),
                          max_shift_mm=500, max_base_shift_mm=100)
    res, truth, _ = reduce_site(site, tmp_path, "rigorous", rng=rng)
    _, eX, eZ = errors_vs_truth(res, truth)
    assert np.abs(eX).max() < 1e-3
    assert np.abs(eZ).max() < 1e-3
    assert (res["n_plates"][res["role"] == "benchmark"] == 8).all()


def test_rigorous_with_known_focal_change_and_no_control(tmp_path):
    site = fw.straight_site(target_distance_m=250, benchmark_distances_m=(30, 120, 200),
                            slope=-0.06, focal_length_change_mm=0.08, controls=(),
                            shifts_mm={"B1": (50, -20, -30), "B2": (120, 40, -80),
                                       "B3": (-90, 10, 60), "S": (5, 3, -2),
                                       "O": (-12, 8, 4)})
    res, truth, _ = reduce_site(site, tmp_path, "rigorous")
    _, eX, eZ = errors_vs_truth(res, truth)
    assert np.abs(eX).max() < 1e-3 and np.abs(eZ).max() < 1e-3
    b = res["role"] == "benchmark"
    assert (res["orientation"][b] == "uncorrected").all()


def test_paper_agrees_with_rigorous_on_the_bundled_example(demo_path):
    from profileshift import reduce_survey
    from profileshift import read_survey
    s = read_survey(demo_path)
    rig = reduce_survey(s, method="rigorous")
    pap = reduce_survey(s, method="paper")
    b = rig["role"] == "benchmark"
    assert np.abs(pap["dX_mm"][b] - rig["dX_mm"][b]).max() < 0.05
    assert np.abs(pap["dZ_mm"][b] - rig["dZ_mm"][b]).max() < 0.05


def test_demo_against_its_truth_within_the_apriori_errors(demo_path):
    """The shipped demo has realistic noise: errors stay within 3 mp."""
    import csv
    from conftest import HERE
    from profileshift import reduce_survey
    from profileshift import read_survey
    truth = {r["id"]: r for r in csv.DictReader(open(HERE / "data" / "demo_truth.csv"))}
    res = reduce_survey(read_survey(demo_path))
    b = np.flatnonzero(res["role"] == "benchmark")
    for i in b:
        t = truth[res["id"][i]]
        assert abs(res["dX_mm"][i] - float(t["dX_mm"])) < 3 * res["mp_dX_mm"][i]
        assert abs(res["dZ_mm"][i] - float(t["dZ_mm"])) < 3 * res["mp_dZ_mm"][i]
    # the gross pointing error on R4, plate 5 is caught by the pass tolerance
    r4 = int(np.flatnonzero(res["id"] == "R4")[0])
    assert res["n_rejected"][r4] == 1 and res["n_plates"][r4] == 7
    assert res["n_rejected"][b].sum() == 1


# ---------------------------------------------------------------------------
# orientation changes corrected from one control

def test_orientation_changes_corrected_by_one_control(tmp_path):
    """Per-plate changes of 2e-4 rad in azimuth, tilt and swing between the series.

    rigorous: within 0.1 mm of the truth.  paper: its orientation correction removes
    the changes to 0.05 mm (the same survey without them gives the same numbers; the
    paper method's own linearisation error, which does not depend on the plates, is
    the subject of docs/paper_vs_rigorous.md).  Without the control the changes
    cost several times more.
    """
    rng = np.random.default_rng(11)
    worst_rig = worst_pap = worst_raw = 0.0
    for trial in range(8):
        o = np.zeros((2, 8, 3))
        o[1] = rng.choice([-2e-4, 2e-4], (8, 3))
        site = _near_line_site(rng, orientation=o, max_shift=300, max_base=50)
        seed = int(rng.integers(2 ** 31))
        res, truth, _ = reduce_site(site, tmp_path / f"{trial}r", "rigorous", rng=seed)
        _, eX, eZ = errors_vs_truth(res, truth)
        worst_rig = max(worst_rig, np.abs(eX).max(), np.abs(eZ).max())
        pap, _, _ = reduce_site(site, tmp_path / f"{trial}p", "paper", rng=seed)
        site.alignments[0].orientation_rad = np.zeros((2, 8, 3))
        ref, _, _ = reduce_site(site, tmp_path / f"{trial}q", "paper", rng=seed)
        b = pap["role"] == "benchmark"
        worst_pap = max(worst_pap, np.abs(pap["dX_mm"][b] - ref["dX_mm"][b]).max(),
                        np.abs(pap["dZ_mm"][b] - ref["dZ_mm"][b]).max())
        # the same orientation changes with the control's correction switched off
        site.alignments[0].orientation_rad = o
        site.alignments[0].controls = ()
        raw, t2, _ = reduce_site(site, tmp_path / f"{trial}u", "rigorous", rng=seed)
        _, uX, uZ = errors_vs_truth(raw, t2)
        worst_raw = max(worst_raw, np.abs(uX).max(), np.abs(uZ).max())
    assert worst_rig < 0.1
    assert worst_pap < 0.05
    assert worst_raw > 5 * worst_rig


def test_orientation_errors_on_both_plates_demo_geometry(tmp_path):
    """The demo's geometry with 2e-4 rad errors on reference and current plates."""
    import sys
    from conftest import HERE
    sys.path.insert(0, str(HERE.parent / "tools"))
    import make_demo
    site = make_demo.build_site()
    rng = np.random.default_rng(4)
    for a in site.alignments:
        a.orientation_rad = rng.choice([-2e-4, 2e-4], (2, a.n_plates, 3))
    res, truth, _ = reduce_site(site, tmp_path, "rigorous", rng=rng)
    _, eX, eZ = errors_vs_truth(res, truth)
    assert np.abs(eX).max() < 0.1 and np.abs(eZ).max() < 0.1
    # and the correction matters: the same data without controls is off by more
    for a in site.alignments:
        a.controls = ()
    site.benchmarks = [fw.Benchmark(b.id, b.profile, b.E, b.N, b.H, b.alignment)
                       for b in site.benchmarks]
    res2, truth2, _ = reduce_site(site, tmp_path / "noctl", "rigorous", rng=np.random.default_rng(4))
    _, eX2, eZ2 = errors_vs_truth(res2, truth2)
    assert max(np.abs(eX2).max(), np.abs(eZ2).max()) > 5 * max(np.abs(eX).max(),
                                                               np.abs(eZ).max())


def test_several_controls_by_least_squares(tmp_path):
    rng = np.random.default_rng(3)
    o = np.zeros((2, 8, 3))
    o[1] = rng.choice([-2e-4, 2e-4], (8, 3))
    site = _near_line_site(rng, orientation=o, n=6, controls=("B1", "B2"), D=250)
    res, truth, _ = reduce_site(site, tmp_path, "rigorous", rng=rng)
    _, eX, eZ = errors_vs_truth(res, truth)
    assert np.abs(eX).max() < 0.1 and np.abs(eZ).max() < 0.1
    assert set(res["role"][np.isin(res["id"], ["B1", "B2"])]) == {"control"}


# ---------------------------------------------------------------------------
# invariances that the printed eq. (5) fails

def printed_eq5(x, dx, f, y, y_, y0_, y__, dXO, dXS):
    """Burak's printed eq. (5) in its symbols (y: reference distance of the point, y_: its
    current distance y', y0_: current distance S'O' (y'_0), y__: y'' = y'_0 cos(alpha)).

    The OCR's "y'' y'_0 / y'_0" is read as y'' y' / y'_0 (the projection of y' by
    cos(alpha) = y''/y'_0); the sign of the station term is as printed.
    """
    return ((x / f) * (y - y__ * y_ / y0_) - dx * y_ * y__ / (f * y0_) + (y_ / y0_) * dXO
            - dXS * (y_ / y0_ + 1))


def _exact_image_shift(f, X, y, y0, dXS, dXO):
    """Relative image x of a fixed point before and after: S moved dXS, O moved dXO."""
    alpha = np.arctan((dXO - dXS) / y0)
    relX, relY = X - dXS, y
    x1 = f * (relX * np.cos(alpha) - relY * np.sin(alpha)) / (relX * np.sin(alpha)
                                                              + relY * np.cos(alpha))
    return f * X / y, x1, np.hypot(y0, dXO - dXS)


def test_printed_eq5_fails_one_invariance_under_either_sign():
    """A fixed benchmark: S moves 30 mm across (station case) or O does (rotation case).

    The truth is dX = 0 in both.  With the image x axis as on a positive print the
    printed (5) fails the rotation case; mirrored (a negative plate) it gets the
    rotation right and fails the station case: its -(k + 1) where the geometry gives
    +(1 - k) puts the result off by twice the station shift.  Our M5 (docs/method.md) passes both: see
    test_fixed_benchmark_gets_zero_displacement.
    """
    f, y, y0, X = 190.0, 100_000.0, 200_000.0, 1000.0   # mm
    got = {}
    for case, (dXS, dXO) in {"station": (30.0, 0.0), "rotation": (0.0, 30.0)}.items():
        x0, x1, y0_ = _exact_image_shift(f, X, y, y0, dXS, dXO)
        for sign in (+1, -1):
            got[case, sign] = printed_eq5(sign * x0, sign * (x1 - x0), f, y, y, y0_,
                                          y0, dXO, dXS)
    assert abs(got["rotation", -1]) < 0.01                 # mirrored axis: rotation right
    assert abs(got["station", -1] + 2 * 30.0) < 0.01       # ... and the station case off
    assert abs(got["rotation", +1]) > 10.0                 # positive print: rotation wrong
    for sign in (+1, -1):
        assert max(abs(got["station", sign]), abs(got["rotation", sign])) > 10.0


# ---------------------------------------------------------------------------
# precision from the measurements and a priori

def test_reported_internal_errors_match_actual_errors(tmp_path):
    """2 micrometre pointing noise: m_dX, m_dZ (Bessel over 8 plates) vs actual errors.

    Benchmarks of one survey share the per-plate noise of O and the control, so
    each of the 300 surveys contributes one benchmark: independent samples.
    With Gaussian noise err/m follows Student's t with 7 degrees of freedom:
    the 0.683 interval covers at 0.683 and the median of |err|/m is 0.711.
    """
    rng = np.random.default_rng(21)
    t, cover = [], []
    for trial in range(300):
        site = _near_line_site(rng, n=2, max_shift=200, max_base=30)
        res, truth, _ = reduce_site(site, tmp_path / str(trial), "rigorous", rng=rng,
                                    pointing_sigma_mm=0.002, reference_xz_sigma_mm=0.002)
        _, ex, ez = errors_vs_truth(res, truth)
        i = np.flatnonzero(res["role"] == "benchmark")[-1]
        t.append([ex[-1] / res["m_dX_mm"][i], ez[-1] / res["m_dZ_mm"][i]])
        cover.append([abs(ex[-1]) <= res["ci_dX_mm"][i], abs(ez[-1]) <= res["ci_dZ_mm"][i]])
    t, cover = np.abs(np.asarray(t)), np.asarray(cover)
    n = len(t)
    sd_cover = np.sqrt(0.683 * 0.317 / n)
    assert np.all(np.abs(cover.mean(axis=0) - 0.683) < 3 * sd_cover), cover.mean(axis=0)
    # sample median of |t_7|: sd = 1 / (2 f(m) sqrt(n)), f(m) = 2 pdf_t7(0.711) = 0.60
    sd_med = 1 / (2 * 0.60 * np.sqrt(n))
    assert np.all(np.abs(np.median(t, axis=0) - 0.711) < 3 * sd_med), np.median(t, axis=0)


def test_apriori_errors_match_monte_carlo(tmp_path):
    """mp_dX, mp_dZ against the scatter of the full simulation with all errors."""
    rng = np.random.default_rng(5)
    site = fw.straight_site(target_distance_m=240, benchmark_distances_m=(25, 80, 140, 210),
                            offsets_m=(0.8, -1.2, 1.5, -0.6), slope=-0.08,
                            instrument_height_change_mm=165.3,
                            shifts_mm={"B2": (60, -30, -40), "B3": (150, 20, -90),
                                       "B4": (80, 10, -50), "S": (5, 2, -3), "O": (20, 10, -5)})
    errs, mps = [], None
    for trial in range(150):
        res, truth, _ = reduce_site(site, tmp_path / str(trial), "rigorous", rng=rng,
                                    pointing_sigma_mm=0.002, geodetic_noise=True,
                                    taping_noise=True)
        ids, ex, ez = errors_vs_truth(res, truth)
        errs.append(np.concatenate([ex, ez]))
        b = res["role"] == "benchmark"
        mp = np.concatenate([res["mp_dX_mm"][b], res["mp_dZ_mm"][b]])
        mps = mp if mps is None else mps + mp
    errs = np.asarray(errs)
    mp_mean = mps / len(errs)
    emp = errs.std(axis=0, ddof=0)
    ratio = emp / mp_mean
    # 150 samples: the sample sd is within ~ +-17 % (3 sigma) of the true one
    print("empirical sd / mp:", np.round(ratio, 3))
    assert np.all((ratio > 0.8) & (ratio < 1.2)), np.round(ratio, 3)


# ---------------------------------------------------------------------------
# frames

def test_common_line_and_map_components(demo_path):
    from profileshift import reduce_survey
    from profileshift import read_survey
    res = reduce_survey(read_survey(demo_path))
    # magnitude is frame independent; common-line and map agree
    h_common = np.hypot(res["d_across_common_mm"], res["d_along_common_mm"])
    np.testing.assert_allclose(h_common, res["d_horizontal_mm"], atol=1e-9)
    # rebuild dE, dN from the alignment-frame components by hand
    for a in res.meta["alignments"]:
        sel = (res["alignment"] == a["id"]) & (res["role"] == "benchmark")
        t = np.radians(a["azimuth_deg"])
        dE = res["dX_mm"][sel] * np.cos(t) + res["d_along_mm"][sel] * np.sin(t)
        dN = -res["dX_mm"][sel] * np.sin(t) + res["d_along_mm"][sel] * np.cos(t)
        np.testing.assert_allclose(res["dE_mm"][sel], dE, atol=1e-9)
        np.testing.assert_allclose(res["dN_mm"][sel], dN, atol=1e-9)


def test_grid_scale_gives_the_same_ground_shifts(tmp_path):
    kw = dict(target_distance_m=200, benchmark_distances_m=(30, 90, 160), slope=-0.05,
              shifts_mm={"B1": (40, -20, -10), "B2": (200, 50, -60), "B3": (-80, 30, 20),
                         "S": (10, -5, 2), "O": (-20, 15, -4)})
    r1, t1, _ = reduce_site(fw.straight_site(grid_scale=1.0, **kw), tmp_path / "a",
                            grid_scale=1.0)
    r2, t2, _ = reduce_site(fw.straight_site(grid_scale=0.9996, **kw), tmp_path / "b",
                            grid_scale=0.9996)
    b = r1["role"] == "benchmark"
    for c in ("dX_mm", "dZ_mm", "d_along_mm"):
        np.testing.assert_allclose(r1[c][b], r2[c][b], atol=0.01)
    np.testing.assert_allclose(r2["dE_mm"][b], 0.9996 * r1["dE_mm"][b], atol=0.01)


def test_map_and_common_line_components_against_truth_at_k_not_1(tmp_path):
    """dE, dN (grid) = k x the true ground shift; across/along of the common line."""
    k = 0.9996
    site = fw.straight_site(target_distance_m=200, benchmark_distances_m=(30, 90, 160),
                            offsets_m=(0.5, -1.0, 1.5), slope=-0.05, azimuth_deg=237.0,
                            grid_scale=k,
                            shifts_mm={"B1": (3, -2, -1), "B2": (180, 60, -70),
                                       "B3": (-90, 40, 25), "S": (10, -5, 2), "O": (-20, 15, -4)})
    res, truth, _ = reduce_site(site, tmp_path, grid_scale=k)
    b = np.flatnonzero(res["role"] == "benchmark")
    tE = np.array([truth.benchmarks[i]["dE_mm"] for i in res["id"][b]])
    tN = np.array([truth.benchmarks[i]["dN_mm"] for i in res["id"][b]])
    tH = np.array([truth.benchmarks[i]["dH_mm"] for i in res["id"][b]])
    np.testing.assert_allclose(res["dE_mm"][b], k * tE, atol=1e-3)
    np.testing.assert_allclose(res["dN_mm"][b], k * tN, atol=1e-3)
    np.testing.assert_allclose(res["dH_mm"][b], tH, atol=1e-3)
    # the common line is S -> O here: its components are the alignment ones (ground)
    tX = np.array([truth.benchmarks[i]["dX_mm"] for i in res["id"][b]])
    tY = np.array([truth.benchmarks[i]["d_along_mm"] for i in res["id"][b]])
    np.testing.assert_allclose(res["d_across_common_mm"][b], tX, atol=1e-3)
    np.testing.assert_allclose(res["d_along_common_mm"][b], tY, atol=1e-3)
    # azimuth of the shift: clockwise from grid north
    np.testing.assert_allclose(res["azimuth_deg"][b],
                               np.degrees(np.arctan2(tE, tN)) % 360, atol=1e-4)
