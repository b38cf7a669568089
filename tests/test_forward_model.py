"""Self-tests of the forward model (tests/forward.py) against plain geometry.

None of these needs the reduction: they check that the simulator itself is
right, so that it can serve as the truth the reduction is tested against.
"""
from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent))
import forward as fw  # noqa: E402

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    tomllib = pytest.importorskip("tomli")

F = 190.0


def read_csv(path):
    with open(path, newline="", encoding="utf-8") as fh:
        r = csv.DictReader(fh)
        return r.fieldnames, list(r)


def parallaxes(out):
    """{(plate, id): list of rows} with floats."""
    _, rows = read_csv(Path(out) / "parallaxes.csv")
    d = {}
    for r in rows:
        rr = dict(r)
        for c in ("x_mm", "z_mm", "px_mm", "pz_mm"):
            rr[c] = float(r[c]) if r[c] != "" else math.nan
        d.setdefault((int(r["plate"]), r["id"]), []).append(rr)
    return d


def mean_p(d, plate, bid):
    rows = d[(plate, bid)]
    return np.mean([r["px_mm"] for r in rows]), np.mean([r["pz_mm"] for r in rows])


def level_site(**kw):
    """Flat site with the target at camera height (raw image of O at 0, 0)."""
    kw.setdefault("instrument_height_m", 1.5)
    kw.setdefault("target_height_m", 500.0 + kw["instrument_height_m"])
    return fw.straight_site(station_H=500.0, **kw)


# --------------------------------------------------------------------------
def test_rotation_error_is_orthonormal_and_signs():
    r = fw.rotation_error(0.01, -0.02, 0.03)
    assert np.allclose(r @ r.T, np.eye(3))
    assert np.isclose(np.linalg.det(r), 1.0)
    fwd = np.array([0.0, 1.0, 0.0])
    assert fw.rotation_error(0.01, 0, 0) @ fwd @ np.array([1, 0, 0]) < 0  # eps>0: axis to the left
    assert fw.rotation_error(0, 0.01, 0) @ fwd @ np.array([0, 0, 1]) > 0  # omega>0: axis up
    right = np.array([1.0, 0.0, 0.0])
    assert fw.rotation_error(0, 0, 0.01) @ right @ np.array([0, 0, 1]) < 0  # kappa>0: right side down


def test_frame_axes_right_handed_across():
    across, along, up = fw.horizontal_axes((0, 0), (0, 10))  # looking north
    assert np.allclose(along, [0, 1, 0])
    assert np.allclose(across, [1, 0, 0])  # right of north is east
    across, along, up = fw.horizontal_axes((0, 0), (10, 0))  # looking east
    assert np.allclose(across, [0, -1, 0])  # right of east is south
    assert np.allclose(fw.frame_to_map(90.0, 1.0, 0.0, 0.0), (0.0, -1.0, 0.0))


def test_target_image_at_origin_and_px_equals_offset(tmp_path):
    site = fw.straight_site(slope=-0.05, frame_shifts_mm={"O": (30.0, 10.0, -5.0), "S": (-8, 3, 2)},
                            instrument_height_change_mm=120.0)
    fw.simulate(site, tmp_path)
    d = parallaxes(tmp_path)
    off = None
    for plate in range(1, 9):
        rows = d[(plate, "O")]
        assert all(r["x_mm"] == 0.0 and r["z_mm"] == 0.0 for r in rows)
    # px of O equals the comparator offset exactly (camera re-aimed at O1)
    _, rows = read_csv(tmp_path / "parallaxes.csv")
    truth = fw.simulate(site, tmp_path)
    off = truth.plates["A1"]["comparator_offset_mm"]
    for plate in range(1, 9):
        px, _ = mean_p(d, plate, "O")
        assert px == pytest.approx(off[plate - 1, 0], abs=1e-12)


def test_point_on_line_at_camera_height_images_at_zero(tmp_path):
    site = level_site(benchmark_distances_m=(40.0,), heights_m=(1.5,), controls=())
    truth = fw.simulate(site, tmp_path)
    d = parallaxes(tmp_path)
    for r in d[(1, "B1")]:
        assert r["x_mm"] == pytest.approx(0.0, abs=1e-7)
        assert r["z_mm"] == pytest.approx(0.0, abs=1e-7)
    assert truth.benchmarks["B1"]["x_ref_mm"] == pytest.approx(0.0, abs=1e-7)


@pytest.mark.parametrize("X,Y,Zrel", [(2.0, 30.0, -1.0), (-3.5, 80.0, 2.0), (0.7, 150.0, 0.0)])
def test_image_is_central_projection(tmp_path, X, Y, Zrel):
    site = level_site(benchmark_distances_m=(Y,), offsets_m=(X,), heights_m=(1.5 + Zrel,),
                      controls=(), azimuth_deg=217.0)
    truth = fw.simulate(site, tmp_path)
    rec = truth.benchmarks["B1"]
    assert rec["X_m"] == pytest.approx(X, abs=1e-8)
    assert rec["Y_m"] == pytest.approx(Y, abs=1e-8)
    assert rec["Z_m"] == pytest.approx(Zrel, abs=1e-8)
    r = parallaxes(tmp_path)[(3, "B1")][0]
    assert r["x_mm"] == pytest.approx(F * X / Y, abs=1e-8)
    assert r["z_mm"] == pytest.approx(F * Zrel / Y, abs=1e-8)


@given(seed=st.integers(0, 2**32 - 1))
@settings(max_examples=25, deadline=None)
def test_rigid_motion_gives_pure_comparator_offsets(seed, tmp_path_factory):
    rng = np.random.default_rng(seed)
    site = fw.random_site(rng, instrument_height_change_mm=0.0)
    v = tuple(rng.uniform(-300, 300, 3))
    site.shifts_mm = {b.id: v for b in site.benchmarks}
    out = tmp_path_factory.mktemp("rigid")
    truth = fw.simulate(site, out, rng=rng)
    d = parallaxes(out)
    off = truth.plates["A1"]["comparator_offset_mm"]
    for (plate, bid), rows in d.items():
        for r in rows:
            assert r["px_mm"] == pytest.approx(off[plate - 1, 0], abs=1e-9)
            assert r["pz_mm"] == pytest.approx(off[plate - 1, 1], abs=1e-9)


def _single_error_site(angles_cur, df=0.0):
    ori = np.zeros((2, 8, 3))
    ori[1, :, :] = angles_cur
    return level_site(benchmark_distances_m=(15.0, 40.0), offsets_m=(1.2, -2.0), heights_m=(-1.0, 2.5),
                      controls=(), orientation_rad=ori, comparator_offset_mm=np.zeros((8, 2)),
                      focal_length_change_mm=df)


def _rel(tmp_path, site, bid):
    fw.simulate(site, tmp_path)
    d = parallaxes(tmp_path)
    r = d[(1, bid)][0]
    po = d[(1, "O")][0]
    return r["x_mm"], r["z_mm"], r["px_mm"] - po["px_mm"], r["pz_mm"] - po["pz_mm"]


@pytest.mark.parametrize("bid", ["B1", "B2"])
def test_swing_sign(tmp_path, bid):
    kappa = 2e-4
    x, z, dpx, dpz = _rel(tmp_path, _single_error_site((0, 0, kappa)), bid)
    # current-plate swing kappa>0: relative px = -kappa*z, pz = +kappa*x
    # exact: x' = x cos(kappa) - z sin(kappa), so the error is second order
    assert dpx == pytest.approx(-kappa * z, rel=1e-3)
    assert dpz == pytest.approx(+kappa * x, rel=1e-3)
    # on the reference plate the sign flips
    ori = np.zeros((2, 8, 3))
    ori[0, :, 2] = kappa
    site = _single_error_site((0, 0, 0))
    site.alignments[0].orientation_rad = ori
    x, z, dpx, dpz = _rel(tmp_path, site, bid)
    assert dpx == pytest.approx(+kappa * z, rel=1e-3)


@pytest.mark.parametrize("bid", ["B1", "B2"])
def test_tilt_sign(tmp_path, bid):
    omega = 2e-4
    x, z, dpx, dpz = _rel(tmp_path, _single_error_site((0, omega, 0)), bid)
    # second-order effects: first-order formula good to about omega*f relative
    assert dpz == pytest.approx(-omega * z * z / F, rel=2e-2)
    assert dpx == pytest.approx(-omega * x * z / F, rel=2e-2)
    fw.simulate(_single_error_site((0, omega, 0)), tmp_path)
    po = parallaxes(tmp_path)[(1, "O")][0]
    assert po["pz_mm"] == pytest.approx(-F * omega, rel=1e-6)


@pytest.mark.parametrize("bid", ["B1", "B2"])
def test_azimuth_sign(tmp_path, bid):
    eps = 2e-4
    x, z, dpx, dpz = _rel(tmp_path, _single_error_site((eps, 0, 0)), bid)
    assert dpx == pytest.approx(eps * x * x / F, rel=2e-2)
    assert dpz == pytest.approx(eps * x * z / F, rel=2e-2)
    fw.simulate(_single_error_site((eps, 0, 0)), tmp_path)
    po = parallaxes(tmp_path)[(1, "O")][0]
    assert po["px_mm"] == pytest.approx(F * eps, rel=1e-6)


def test_focal_change_scales_image(tmp_path):
    df = 0.3
    x, z, dpx, dpz = _rel(tmp_path, _single_error_site((0, 0, 0), df=df), "B1")
    assert dpz == pytest.approx(z * df / F, rel=1e-9)
    assert dpx == pytest.approx(x * df / F, rel=1e-9)


def test_height_change_of_instrument_only_moves_centre(tmp_path):
    # raising the camera by dh lowers every image by f*dh/Y (benchmarks fixed)
    dh = 165.3
    site = level_site(benchmark_distances_m=(20.0,), controls=(), instrument_height_change_mm=dh,
                      comparator_offset_mm=np.zeros((8, 2)))
    truth = fw.simulate(site, tmp_path)
    d = parallaxes(tmp_path)
    _, pz_b = mean_p(d, 1, "B1")
    _, pz_o = mean_p(d, 1, "O")
    y_b, y_o = 20.0, 150.0
    assert pz_b == pytest.approx(-F * dh / 1000 / y_b, rel=1e-9)
    assert pz_o == pytest.approx(-F * dh / 1000 / y_o, rel=1e-9)
    assert truth.benchmarks["B1"]["dZ_mm"] == 0.0


def test_files_have_format_columns_and_parse(tmp_path):
    site = fw.straight_site(slope=-0.04, frame_shifts_mm={"B2": (50, 5, -20)})
    truth = fw.simulate(site, tmp_path, n_pointings_per_pass=2, pointing_sigma_mm=0.002,
                        method="paper", pass_tolerance_mm=0.02)
    doc = tomllib.loads((tmp_path / "survey.toml").read_text(encoding="utf-8"))
    assert doc["format"] == "profileshift/1"
    assert set(doc) == {"format", "name", "crs", "epochs", "camera", "profile", "alignment", "tables", "options"}
    assert doc["crs"] == "EPSG:32635"
    assert set(doc["epochs"]) == {"reference", "current"}
    assert doc["camera"]["focal_length_mm"] == 190.0
    assert doc["profile"] == [{"id": "P1", "common_line": ["S", "O"]}]
    (al,) = doc["alignment"]
    assert set(al) == {"id", "profile", "station", "target", "controls", "instrument_height_m",
                       "instrument_height_change_mm", "focal_length_change_mm"}
    assert al["controls"] == ["B1"]
    assert doc["tables"] == {"benchmarks": "benchmarks.csv", "geodetic": "geodetic.csv",
                             "taping": "taping.csv", "parallaxes": "parallaxes.csv"}
    assert doc["options"] == {"pass_tolerance_mm": 0.02, "method": "paper"}
    for name, cols in [("benchmarks", fw.BENCHMARK_COLUMNS), ("geodetic", fw.GEODETIC_COLUMNS),
                       ("taping", fw.TAPING_COLUMNS), ("parallaxes", fw.PARALLAX_COLUMNS)]:
        header, rows = read_csv(tmp_path / doc["tables"][name])
        assert header == cols
        assert rows
    _, rows = read_csv(tmp_path / "parallaxes.csv")
    # 8 plates x (O + 3 benchmarks incl. control) x 2 passes x 2 pointings
    assert len(rows) == 8 * 4 * 2 * 2
    assert {r["pass"] for r in rows} == {"F", "B"}
    _, geo = read_csv(tmp_path / "geodetic.csv")
    assert [r["id"] for r in geo] == ["S", "O", "B1"]
    _, tap = read_csv(tmp_path / "taping.csv")
    assert [r["id"] for r in tap] == ["B1", "B2", "B3"]
    assert float(tap[1]["d_along_mm"]) == pytest.approx(5.0)
    assert float(tap[1]["m_along_mm"]) == pytest.approx(6.0)  # 60 m / 10000
    _, bm = read_csv(tmp_path / "benchmarks.csv")
    assert [r["alignment"] for r in bm] == ["", "", "A1", "A1", "A1"]
    assert truth.benchmarks["B2"]["dX_mm"] == pytest.approx(50.0)


def test_write_reference_xz_false_leaves_empty(tmp_path):
    fw.simulate(fw.straight_site(), tmp_path, write_reference_xz=False)
    _, rows = read_csv(tmp_path / "parallaxes.csv")
    assert all(r["x_mm"] == "" and r["z_mm"] == "" for r in rows)


def test_noise_and_gross_error(tmp_path):
    sig = 0.002
    site = fw.straight_site(n_plates=8)
    fw.simulate(site, tmp_path, rng=np.random.default_rng(5), n_pointings_per_pass=25,
                pointing_sigma_mm=sig, gross_errors=[("A1", 5, "B2", "F", 0.040, -0.01)])
    base = tmp_path / "base"
    fw.simulate(site, base, rng=np.random.default_rng(5), n_pointings_per_pass=25, pointing_sigma_mm=0.0)
    _, noisy = read_csv(tmp_path / "parallaxes.csv")
    _, clean = read_csv(base / "parallaxes.csv")
    r = np.array([[float(a["px_mm"]) - float(b["px_mm"]), float(a["pz_mm"]) - float(b["pz_mm"])]
                  for a, b in zip(noisy, clean)])
    hit = [i for i, a in enumerate(noisy) if a["plate"] == "5" and a["id"] == "B2" and a["pass"] == "F"][0]
    assert r[hit, 0] == pytest.approx(0.040, abs=6 * sig)
    assert r[hit, 1] == pytest.approx(-0.010, abs=6 * sig)
    rest = np.delete(r, hit, axis=0)
    assert np.std(rest) == pytest.approx(sig, rel=0.1)
    assert np.max(np.abs(rest)) < 6 * sig
    with pytest.raises(ValueError):
        fw.simulate(site, base, gross_errors=[("A1", 9, "B2", "F", 0.04, 0.0)])


def test_geodetic_and_taping(tmp_path):
    site = fw.straight_site(frame_shifts_mm={"S": (3.0, -2.0, 1.0), "O": (40.0, 15.0, -10.0),
                                             "B1": (1.0, 2.0, 3.0), "B3": (0.0, 77.0, 0.0)},
                            grid_scale=0.9996, azimuth_deg=200.0)
    truth = fw.simulate(site, tmp_path)
    _, geo = read_csv(tmp_path / "geodetic.csv")
    g = {r["id"]: r for r in geo}
    for bid in ("S", "O", "B1"):
        t = truth.benchmarks[bid]
        assert float(g[bid]["dE_mm"]) == pytest.approx(0.9996 * t["dE_mm"])
        assert float(g[bid]["dN_mm"]) == pytest.approx(0.9996 * t["dN_mm"])
        assert float(g[bid]["dH_mm"]) == pytest.approx(t["dH_mm"])
    _, tap = read_csv(tmp_path / "taping.csv")
    assert float({r["id"]: r for r in tap}["B3"]["d_along_mm"]) == pytest.approx(77.0)
    # grid distances are k times ground distances
    _, bm = read_csv(tmp_path / "benchmarks.csv")
    p = {r["id"]: np.array([float(r["E_m"]), float(r["N_m"])]) for r in bm}
    assert np.hypot(*(p["O"] - p["S"])) == pytest.approx(0.9996 * 150.0)
    assert truth.points[("A1", "O")]["Y_m"] == pytest.approx(150.0)
    assert truth.points[("A1", "O")]["dX_mm"] == pytest.approx(40.0)


def test_deterministic_with_seed(tmp_path):
    site = fw.random_site(np.random.default_rng(3), orientation_sigma_rad=1e-4)
    fw.simulate(site, tmp_path / "a", rng=7, pointing_sigma_mm=0.002)
    fw.simulate(site, tmp_path / "b", rng=7, pointing_sigma_mm=0.002)
    for name in ("survey.toml", "parallaxes.csv", "geodetic.csv", "taping.csv", "benchmarks.csv"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def _load_make_demo():
    import importlib.util
    path = Path(__file__).resolve().parent.parent / "tools" / "make_demo.py"
    spec = importlib.util.spec_from_file_location("make_demo", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_demo_is_reproducible_and_sane(tmp_path):
    md = _load_make_demo()
    truth = md.build(tmp_path / "demo", tmp_path / "truth.csv")  # also asserts ranges and the gross error
    root = Path(__file__).resolve().parent.parent
    for name in ("survey.toml", "benchmarks.csv", "geodetic.csv", "taping.csv", "parallaxes.csv"):
        assert (tmp_path / "demo" / name).read_bytes() == (root / "core" / "data" / "demo" / name).read_bytes(), name
    assert (tmp_path / "truth.csv").read_bytes() == (root / "tests" / "data" / "demo_truth.csv").read_bytes()
    assert sorted(p.name for p in (root / "core" / "data" / "demo").iterdir()) == [
        "benchmarks.csv", "geodetic.csv", "parallaxes.csv", "survey.toml", "taping.csv"]
    assert truth.points[("A1", "R7")]["dX_mm"] == pytest.approx(40.0, abs=0.02)
    assert truth.benchmarks["R1"]["dE_mm"] == 0.0
