"""The adjusted method against the exact, independent forward model (tests/forward.py).

Independence: benchmarks of one alignment share the noise of its plates, its
station, target and controls; different alignments share nothing.  The
Monte-Carlo tests therefore simulate surveys of many alignments with ONE
benchmark each (or compare per benchmark position across replicas), so every
sample counted is independent.  Tolerances are stated as requirements:
coverage within +-0.03 of the nominal rate over >= 2000 benchmarks (binomial
sd 0.010 at 0.683), the adjustment's standard errors within 10 % of the
Monte-Carlo scatter and of the a-priori formulas.
"""

import csv
from pathlib import Path

import numpy as np
import pytest

from conftest import errors_vs_truth, fw, reduce_site

NOISE = dict(pointing_sigma_mm=0.002, geodetic_noise=True, taping_noise=True,
             reference_xz_sigma_mm=0.002)


def multi_site(rng, J, n_ctl=None, nb=1, ori=1e-4, template=None):
    """J independent alignments (far apart), each its own profile.

    Alignment j: station S{j}, target O{j}, ``n_ctl`` controls (random 0..3 when
    None) and ``nb`` benchmarks at random distances within 2 m of the line.
    ``template``: a dict (D, az, slope, ds, xs, hs, is_ctl, shifts) repeated for
    every alignment (replicas of one geometry with independent noise).
    """
    bms, als, shifts, profs = [], [], {}, []
    for j in range(J):
        if template is None:
            nc = int(rng.integers(0, 4)) if n_ctl is None else n_ctl
            n = nc + nb
            D = float(rng.uniform(80, 250))
            t = dict(D=D, az=rng.uniform(0, 360), slope=rng.uniform(-0.1, 0.1),
                     ds=np.sort(rng.uniform(12, 0.92 * D, n)), xs=rng.uniform(-2, 2, n),
                     hs=rng.uniform(-1, 1, n), is_ctl=rng.permutation(n) < nc,
                     dh=float(rng.uniform(-200, 200)))
            t["shifts"] = [tuple(rng.uniform(-30, 30, 3) if c else rng.uniform(-300, 300, 3))
                           for c in t["is_ctl"]] + [tuple(rng.uniform(-30, 30, 3))
                                                    for _ in range(2)]
        else:
            t = template
        az = np.radians(t["az"])
        al = np.array([np.sin(az), np.cos(az)])
        ac = np.array([al[1], -al[0]])
        e0, n0, h0 = 350000.0 + 3000.0 * j, 5420000.0, 500.0
        p, a = f"P{j}", f"A{j}"

        def place(d, x):
            return e0 + d * al[0] + x * ac[0], n0 + d * al[1] + x * ac[1]
        bms.append(fw.Benchmark(f"S{j}", p, e0, n0, h0))
        E, N = place(t["D"], 0.0)
        bms.append(fw.Benchmark(f"O{j}", p, E, N, h0 + t["slope"] * t["D"]))
        ctl = []
        for i, (d, x, h, c) in enumerate(zip(t["ds"], t["xs"], t["hs"], t["is_ctl"])):
            E, N = place(d, x)
            bid = f"{'C' if c else 'B'}{j}_{i}"
            bms.append(fw.Benchmark(bid, p, E, N, h0 + t["slope"] * d + h, alignment=a))
            if c:
                ctl.append(bid)
            shifts[bid] = t["shifts"][i]
        shifts[f"S{j}"], shifts[f"O{j}"] = t["shifts"][-2], t["shifts"][-1]
        als.append(fw.AlignmentSpec(a, p, f"S{j}", f"O{j}", tuple(ctl),
                                    instrument_height_m=1.5,
                                    instrument_height_change_mm=t["dh"],
                                    orientation_sigma_rad=ori))
        profs.append(fw.Profile(p, (f"S{j}", f"O{j}")))
    return fw.Site(bms, als, shifts, profiles=profs, origin_EN=(350000.0, 5420000.0))


def run(site, path, methods=("adjusted",), rng=None, **sim):
    from profileshift import reduce_survey
    from profileshift import read_survey
    truth = fw.simulate(site, path, rng=rng, **sim)
    s = read_survey(Path(path) / "survey.toml")
    return [reduce_survey(s, method=m) for m in methods], truth, s


def errors3(res, truth, roles=("benchmark",)):
    """Rows, errors [n, 3] (across, along, up) and covariances [n, 3, 3]."""
    i = np.flatnonzero(np.isin(res["role"], roles))
    t = np.array([[truth.benchmarks[b][k] for k in ("dX_mm", "d_along_mm", "dZ_mm")]
                  for b in res["id"][i]])
    e = np.stack([res["dX_mm"][i], res["d_along_mm"][i], res["dZ_mm"][i]], -1) - t
    C = np.empty((len(i), 3, 3))
    for (p, q), name in zip([(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)],
                            ["XX", "XY", "XZ", "YY", "YZ", "ZZ"]):
        C[:, p, q] = C[:, q, p] = res[f"c_{name}_mm2"][i]
    return i, e, C


# ---------------------------------------------------------------------------
# exactness

@pytest.mark.parametrize("controls", [(), ("B1",), ("B1", "B3"), ("B1", "B2", "B4")])
def test_exact_without_noise(tmp_path, controls):
    rng = np.random.default_rng(len(controls))
    site = fw.random_site(rng, n_benchmarks=6, distance_range_m=(60, 300), max_shift_mm=500,
                          max_base_shift_mm=100, controls=controls)
    for c in controls:
        site.shifts_mm[c] = tuple(rng.uniform(-50, 50, 3))
    res, truth, _ = reduce_site(site, tmp_path, "adjusted", rng=rng)
    _, e, C = errors3(res, truth)
    assert np.abs(e).max() < 1e-3
    assert np.all(np.linalg.eigvalsh(C) > 0)
    info = res.meta["alignments"][0]["adjustment"]
    assert info["redundancy"] > 0 and info["snooping_rejects"] is None
    assert (info["focal_length_change_estimated_mm"] is not None) == (len(controls) >= 2)


# ---------------------------------------------------------------------------
# coverage over independent benchmarks

@pytest.fixture(scope="module")
def coverage_sample(tmp_path_factory):
    """36 surveys x 56 alignments, one benchmark each: 2016 independent benchmarks."""
    from profileshift.method.shift_significance import add_significance
    rng = np.random.default_rng(7)
    base = tmp_path_factory.mktemp("coverage")
    es, Cs, dmap, Qmap, vf, nctl = [], [], [], [], [], []
    for s in range(36):
        (res,), truth, _ = run(multi_site(rng, 56), base / str(s), rng=rng, **NOISE)
        add_significance(res, conf=0.95)
        i, e, C = errors3(res, truth)
        es.append(e)
        Cs.append(C)
        tE = np.array([[truth.benchmarks[b][k] for k in ("dE_mm", "dN_mm", "dH_mm")]
                       for b in res["id"][i]])
        dmap.append(np.stack([res["dE_mm"][i], res["dN_mm"][i], res["dH_mm"][i]], -1) - tE)
        from profileshift.method.shift_significance import covariance_map
        Qmap.append(covariance_map(res)[1][i])
        vf += [a["adjustment"]["variance_factor"] for a in res.meta["alignments"]]
        nctl += [len(a["adjustment"]["controls_used"]) for a in res.meta["alignments"]]
    return dict(e=np.concatenate(es), C=np.concatenate(Cs), dmap=np.concatenate(dmap),
                Qmap=np.concatenate(Qmap), vf=np.array(vf), nctl=np.array(nctl))


def test_one_sigma_intervals_cover_at_0683(coverage_sample):
    e, C = coverage_sample["e"], coverage_sample["C"]
    assert len(e) >= 2000
    z = np.abs(e) / np.sqrt(np.diagonal(C, axis1=1, axis2=2))
    cover = (z <= 1.0).mean(axis=0)
    print("1-sigma coverage (across, along, up):", np.round(cover, 4))
    assert np.all(np.abs(cover - 0.6827) < 0.03), cover
    # every control count contributes (0 .. 3 controls per alignment)
    assert set(coverage_sample["nctl"]) == {0, 1, 2, 3}


@pytest.mark.parametrize("conf", [0.3935, 0.95])
def test_error_ellipses_cover_at_their_confidence(coverage_sample, conf):
    """Horizontal errors in the map frame inside the ellipse of cov_EE/EN/NN."""
    from profileshift.statistics.significance import error_ellipse
    from profileshift.statistics.distributions import chi2_ppf
    d, Q = coverage_sample["dmap"][:, :2], coverage_sample["Qmap"][:, :2, :2]
    a, b, az = error_ellipse(Q, conf=conf)
    t = np.radians(az)                                   # major axis direction (E, N)
    u = d[:, 0] * np.sin(t) + d[:, 1] * np.cos(t)
    v = d[:, 0] * np.cos(t) - d[:, 1] * np.sin(t)
    inside = (u / a) ** 2 + (v / b) ** 2 <= 1.0
    q = np.einsum("ni,ni->n", d, np.linalg.solve(Q, d[..., None])[..., 0])
    np.testing.assert_array_equal(inside, q <= chi2_ppf(conf, 2) * (1 + 1e-12))
    print(f"ellipse {conf}: coverage {inside.mean():.4f}")
    assert abs(inside.mean() - conf) < 0.03


def test_false_alarm_rate_of_the_3d_test(coverage_sample):
    """The error vector tested as a shift: 'moving' at alpha = 0.05 in 5 % of cases."""
    from profileshift.statistics.significance import displacement_test
    r = displacement_test(coverage_sample["dmap"], coverage_sample["Qmap"], alpha=0.05)
    assert abs(r.moving.mean() - 0.05) < 0.015, r.moving.mean()


def test_variance_factor_near_one(coverage_sample):
    vf = coverage_sample["vf"]
    print("mean variance factor", vf.mean())
    assert 0.85 < np.median(vf) < 1.3


# ---------------------------------------------------------------------------
# adjusted versus paper on the same data

@pytest.mark.parametrize("n_ctl,ratio_max", [(1, 1.03), (3, 0.97)])
def test_adjusted_errors_no_larger_than_paper(tmp_path, n_ctl, ratio_max):
    """RMS of the actual errors over 600 independent benchmarks, same surveys."""
    rng = np.random.default_rng(100 + n_ctl)
    ea, ep, ma, mp = [], [], [], []
    for s in range(12):
        (adj, pap), truth, _ = run(multi_site(rng, 50, n_ctl=n_ctl), tmp_path / str(s),
                                   methods=("adjusted", "paper"), rng=rng, **NOISE)
        _, e, C = errors3(adj, truth)
        _, eX, eZ = errors_vs_truth(pap, truth)
        ea.append(e[:, [0, 2]])
        ep.append(np.stack([eX, eZ], -1))
        b = pap["role"] == "benchmark"
        ma.append(np.sqrt(C[:, [0, 2], [0, 2]]))
        mp.append(np.stack([pap["mp_dX_mm"][b], pap["mp_dZ_mm"][b]], -1))
    rms_a = np.sqrt((np.concatenate(ea) ** 2).mean(0))
    rms_p = np.sqrt((np.concatenate(ep) ** 2).mean(0))
    ratio = rms_a / rms_p
    print(f"{n_ctl} control(s): RMS adjusted {np.round(rms_a, 4)}, paper {np.round(rms_p, 4)}"
          f", ratio {np.round(ratio, 3)}; mean sigma adjusted "
          f"{np.round(np.concatenate(ma).mean(0), 4)}, paper mp "
          f"{np.round(np.concatenate(mp).mean(0), 4)}")
    assert np.all(ratio <= ratio_max), ratio


# ---------------------------------------------------------------------------
# the a-priori formulas, the adjustment's covariance and a Monte Carlo

def test_apriori_formulas_and_adjustment_covariance_against_monte_carlo(tmp_path):
    """One geometry (one control), 400 replicas with independent noise, 4 benchmarks each.

    Three estimates of the standard errors of dX and dZ agree within 10 %:
    the scatter of the adjusted estimates, the adjustment's covariance and the
    a-priori formulas (accuracy.apriori, mp_dX/mp_dZ of the rigorous method).
    """
    D = 240.0
    tmpl = dict(D=D, az=35.0, slope=-0.08, ds=np.array([25.0, 80.0, 140.0, 210.0, 60.0]),
                xs=np.array([0.8, -1.2, 1.5, -0.6, 1.0]), hs=np.array([0.3, -0.5, 0.2, 0.4, 0.0]),
                is_ctl=np.array([True, False, False, False, False]), dh=165.3,
                shifts=[(5, 2, -3), (60, -30, -40), (150, 20, -90), (80, 10, -50),
                        (30, 30, 30), (5, 2, -3), (20, 10, -5)])
    order = np.argsort(tmpl["ds"])
    for k in ("ds", "xs", "hs", "is_ctl"):
        tmpl[k] = tmpl[k][order]
    tmpl["shifts"] = [tmpl["shifts"][i] for i in order] + tmpl["shifts"][-2:]
    rng = np.random.default_rng(5)
    errs, sig_adj, mp_rig = [], [], []
    for s in range(8):
        (adj, rig), truth, _ = run(multi_site(rng, 50, template=tmpl, ori=0.0),
                                   tmp_path / str(s), methods=("adjusted", "rigorous"),
                                   rng=rng, **NOISE)
        i, e, C = errors3(adj, truth)
        errs.append(e.reshape(50, 4, 3))
        sig_adj.append(np.sqrt(np.diagonal(C, axis1=1, axis2=2)).reshape(50, 4, 3))
        b = rig["role"] == "benchmark"
        mp_rig.append(np.stack([rig["mp_dX_mm"][b], rig["mp_dZ_mm"][b]], -1).reshape(50, 4, 2))
    errs = np.concatenate(errs)                        # [400 replicas, 4 benchmarks, 3]
    sd_mc = errs[..., [0, 2]].std(axis=0)              # [4, 2]
    s_adj = np.concatenate(sig_adj)[..., [0, 2]].mean(axis=0)
    s_rig = np.concatenate(mp_rig).mean(axis=0)
    print("MC sd / adjustment sigma:", np.round(sd_mc / s_adj, 3).tolist())
    print("MC sd / a-priori mp:     ", np.round(sd_mc / s_rig, 3).tolist())
    print("a-priori mp / adj sigma: ", np.round(s_rig / s_adj, 3).tolist())
    assert np.all(np.abs(sd_mc / s_adj - 1) < 0.10)
    assert np.all(np.abs(sd_mc / s_rig - 1) < 0.10)
    assert np.all(np.abs(s_rig / s_adj - 1) < 0.10)


# ---------------------------------------------------------------------------
# data snooping

def _four_control_site(rng):
    o = np.zeros((2, 8, 3))
    o[1] = rng.normal(0, 1e-4, (8, 3))
    shifts = {f"B{i + 1}": tuple(rng.uniform(-200, 200, 3)) for i in range(8)}
    for b in ("S", "O", "B1", "B3", "B5", "B7"):
        shifts[b] = tuple(rng.uniform(-20, 20, 3))
    return fw.straight_site(target_distance_m=220, benchmark_distances_m=(20, 35, 55, 80, 105,
                                                                         130, 160, 190),
                            offsets_m=(1.5, -1, 2, 0.5, -2, 1, -1.5, 0.8),
                            heights_m=(0.5, -0.8, 1.0, -0.3, 0.7, -1.0, 0.2, 0.9), slope=-0.07,
                            controls=("B1", "B3", "B5", "B7"), shifts_mm=shifts,
                            orientation_rad=o, instrument_height_change_mm=120.0)


@pytest.mark.parametrize("bad,component", [("B3", "dH_mm"), ("B1", "dE_mm")])
def test_data_snooping_names_the_control_with_a_gross_geodetic_error(tmp_path, bad, component):
    from profileshift.method.adjustment import reduce_adjusted
    from profileshift import read_survey
    rng = np.random.default_rng(9)
    site = _four_control_site(rng)
    fw.simulate(site, tmp_path, rng=rng, **NOISE)
    clean = reduce_adjusted(read_survey(tmp_path / "survey.toml"))
    assert clean.meta["alignments"][0]["adjustment"]["snooping_rejects"] is None
    # a gross error of 12 mm (24 sigma) in one control's geodetic shift
    p = tmp_path / "geodetic.csv"
    rows = list(csv.DictReader(open(p)))
    for r in rows:
        if r["id"] == bad:
            r[component] = str(float(r[component]) + 12.0)
    with open(p, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    s = read_survey(tmp_path / "survey.toml")
    res = reduce_adjusted(s)
    info = res.meta["alignments"][0]["adjustment"]
    assert info["snooping_rejects"] == bad
    assert any(bad in w and "does not fit" in w for w in res.meta["warnings"])
    wmax = {k: max(abs(x) for x in (v["across"], v["along"], v["up"]) if x is not None)
            for k, v in info["w_test"].items()}
    assert max(wmax, key=wmax.get) == bad
    # excluded, the rest fits again
    res2 = reduce_adjusted(s, exclude_controls=(bad,))
    info2 = res2.meta["alignments"][0]["adjustment"]
    assert info2["snooping_rejects"] is None
    assert bad not in info2["controls_used"] and len(info2["controls_used"]) == 3
    assert any("excluded" in w for w in res2.meta["warnings"])


# ---------------------------------------------------------------------------
# frames and significance columns

def test_covariance_consistent_across_frames(demo_path):
    """T of the horizontal and 3D shift is the same in alignment, common and map frames."""
    from profileshift import reduce_survey
    from profileshift.method.shift_significance import add_significance
    from profileshift.statistics.significance import quadratic_form
    from profileshift import read_survey
    res = add_significance(reduce_survey(read_survey(demo_path), method="adjusted"))
    b = np.flatnonzero(res["role"] == "benchmark")
    c = res.columns
    C = np.empty((len(b), 3, 3))
    for (p, q), name in zip([(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)],
                            ["XX", "XY", "XZ", "YY", "YZ", "ZZ"]):
        C[:, p, q] = C[:, q, p] = c[f"c_{name}_mm2"][b]
    d = np.stack([c["dX_mm"][b], c["d_along_mm"][b], c["dZ_mm"][b]], -1)
    np.testing.assert_allclose(quadratic_form(d, C), c["T_3d"][b], rtol=1e-8)
    np.testing.assert_allclose(quadratic_form(d[:, :2], C[:, :2, :2]), c["T_h"][b], rtol=1e-8)
    dc = np.stack([c["d_across_common_mm"][b], c["d_along_common_mm"][b]], -1)
    Cc = np.empty((len(b), 2, 2))
    Cc[:, 0, 0] = c["c_across_common_mm2"][b]
    Cc[:, 1, 1] = c["c_along_common_mm2"][b]
    Cc[:, 0, 1] = Cc[:, 1, 0] = c["c_across_along_common_mm2"][b]
    np.testing.assert_allclose(quadratic_form(dc, Cc), c["T_h"][b], rtol=1e-8)
    np.testing.assert_allclose(c["m_dH_mm"][b] ** 2, c["cov_HH_mm2"][b])


@pytest.mark.parametrize("method", ["rigorous", "paper", "adjusted"])
def test_significance_columns_for_every_method(demo_path, method):
    from profileshift import reduce_survey
    from profileshift.method.shift_significance import SIGNIFICANCE_COLUMNS, add_significance
    from profileshift.statistics.significance import error_ellipse
    from profileshift.statistics.distributions import chi2_ppf
    from profileshift import read_survey
    res = add_significance(reduce_survey(read_survey(demo_path), method=method), alpha=0.05,
                           conf=0.95)
    for col in SIGNIFICANCE_COLUMNS:
        assert col in res.columns and len(res[col]) == len(res)
    b = res["role"] == "benchmark"
    assert np.isfinite(res["T_3d"][b]).all() and np.isfinite(res["mdd_3d_mm"][b]).all()
    np.testing.assert_array_equal(res["moving"][b], res["T_3d"][b] > chi2_ppf(0.95, 3))
    np.testing.assert_array_equal(res["moving_h"][b], res["T_h"][b] > chi2_ppf(0.95, 2))
    assert ((res["p_3d"][b] >= 0) & (res["p_3d"][b] <= 1)).all()
    Q = np.stack([np.stack([res["cov_EE_mm2"], res["cov_EN_mm2"]], -1),
                  np.stack([res["cov_EN_mm2"], res["cov_NN_mm2"]], -1)], -2)[b]
    a, bb, az = error_ellipse(Q, conf=0.95)
    np.testing.assert_allclose(res["ell95_a_mm"][b], a)
    np.testing.assert_allclose(res["ell95_azimuth_deg"][b], az)
    assert res.meta["significance"]["critical_3d"] == pytest.approx(chi2_ppf(0.95, 3))
    # geodetic rows (stations, targets, controls) are tested on their geodetic errors
    g = np.isin(res["role"], ["station", "target", "control"])
    assert np.isfinite(res["T_3d"][g]).all()


def test_method_adjusted_is_a_survey_option(tmp_path):
    from profileshift import reduce_survey
    from profileshift import read_survey
    from profileshift.input.model import METHODS
    assert "adjusted" in METHODS
    rng = np.random.default_rng(2)
    site = fw.random_site(rng, n_benchmarks=3)
    fw.simulate(site, tmp_path, rng=rng, method="adjusted", **NOISE)
    s = read_survey(tmp_path / "survey.toml")
    assert s.method == "adjusted"
    res = reduce_survey(s)
    assert res.meta["method"] == "adjusted" and "c_XX_mm2" in res.columns
    assert "variance_factor" in res.meta["alignments"][0]["adjustment"]
