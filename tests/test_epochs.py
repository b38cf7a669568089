"""Many epochs (format profileshift/2): splitting, cumulative series, velocities.

* an exact forward model (tests/forward.py) over five epochs with a known
  velocity and acceleration: both recovered within their standard errors;
* geodetic-only surveys through the same path: the Salmon Falls GPS series
  (monthly epochs) and the Hornbergl epochs, their velocities against an
  independent weighted np.polyfit of the positions (skipped without ../shared);
* the format's errors, the CLI and the bundled four-series demo.
"""
from __future__ import annotations

import csv
import datetime as dt
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import forward as fw  # noqa: E402

from profileshift.commands.main import main  # noqa: E402
from profileshift.input.epoch_survey import build_epoch_survey, read_epoch_survey  # noqa: E402
from profileshift.method.epochs import reduce_epochs, trend  # noqa: E402
from profileshift.input.errors import SurveyError  # noqa: E402
from profileshift import read_survey  # noqa: E402
from profileshift.input.tables import RawTable  # noqa: E402

REALDATA = Path(__file__).resolve().parents[1].parent / "shared" / "realdata"


def dyear(iso):
    """Decimal year, written here independently of the package."""
    d = dt.date.fromisoformat(iso)
    start = dt.date(d.year, 1, 1)
    return d.year + (d - start).days / (dt.date(d.year + 1, 1, 1) - start).days


def read_rows(path):
    with open(path, newline="", encoding="utf-8") as fh:
        r = csv.reader(fh)
        return next(r), list(r)


def write_rows(path, header, rows):
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(header)
        w.writerows(rows)


# ---------------------------------------------------------------------------
# five epochs from the exact forward model

DATES = ["2001-05-10", "2002-05-02", "2003-04-28", "2004-05-11", "2005-05-06"]
V_TRUE = {"B1": (0.0, 0.0, 0.0), "B2": (42.0, 6.0, -15.0), "B3": (85.0, 11.0, -33.0)}
A_TRUE = {"B1": (0.0, 0.0, 0.0), "B2": (9.0, 1.0, -4.0), "B3": (-14.0, 0.0, 6.0)}


def five_epoch_survey(out, sigma_mm=0.002, with_previous=False, seed=7, orientation_rad=1e-4):
    """Write a profileshift/2 survey of five epochs; return the true frame shifts."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    t0 = dyear(DATES[0])
    tables = {"geodetic": [], "taping": [], "parallaxes": []}
    heads = {}
    truth = {}
    pairs = [(0, i) for i in range(1, 5)]
    if with_previous:
        pairs += [(i - 1, i) for i in range(2, 5)]
    def cumulative(c):
        tau = dyear(DATES[c]) - t0
        return {b: np.array([v * tau + 0.5 * a * tau * tau for v, a in zip(V_TRUE[b], A_TRUE[b])])
                for b in V_TRUE}

    for r, c in pairs:
        shifts = cumulative(c)
        truth[c] = {b: tuple(v) for b, v in shifts.items()}
        before = cumulative(r)
        site = fw.straight_site(target_distance_m=160.0, benchmark_distances_m=(25.0, 70.0, 120.0),
                                offsets_m=(1.0, -1.5, 2.0), heights_m=(0.5, -0.8, 1.2),
                                slope=-0.08, controls=("B1",),
                                frame_shifts_mm={b: tuple(shifts[b] - before[b]) for b in shifts},
                                orientation_sigma_rad=orientation_rad, n_plates=6)
        if r > 0:   # plates of epoch r: the benchmarks stand at their positions of epoch r
            for b in site.benchmarks:
                if b.id in before:
                    dE, dN, dH = fw.frame_to_map(30.0, *before[b.id])
                    b.E, b.N, b.H = b.E + dE / 1000, b.N + dN / 1000, b.H + dH / 1000
        d = out / f"sim_{r}_{c}"
        fw.simulate(site, d, rng=rng, n_pointings_per_pass=2, pointing_sigma_mm=sigma_mm,
                    pass_tolerance_mm=1.0)
        if r == 0:
            for name in ("geodetic", "taping"):
                h, rows = read_rows(d / f"{name}.csv")
                heads[name] = h + ["epoch"]
                tables[name] += [row + [f"E{c}"] for row in rows]
            h, rows = read_rows(d / "benchmarks.csv")
            write_rows(out / "benchmarks.csv", h, rows)
        h, rows = read_rows(d / "parallaxes.csv")
        heads["parallaxes"] = h + ["epoch", "reference_epoch"]
        tables["parallaxes"] += [row + [f"E{c}", f"E{r}"] for row in rows]
    for name, rows in tables.items():
        write_rows(out / f"{name}.csv", heads[name], rows)
    epochs = "\n".join(f'[[epoch]]\nid = "E{i}"\ndate = {d}\n' for i, d in enumerate(DATES))
    (out / "survey.toml").write_text(f'''format = "profileshift/2"
name = "Five epochs"
crs = "EPSG:32635"
reference_epoch = "E0"

{epochs}
[camera]
focal_length_mm = 190.0

[[profile]]
id = "P1"
common_line = ["S", "O"]

[[alignment]]
id = "A1"
profile = "P1"
station = "S"
target = "O"
controls = ["B1"]
instrument_height_m = 1.5
instrument_height_change_mm = {{ E1 = 0.0 }}

[tables]
benchmarks = "benchmarks.csv"
geodetic = "geodetic.csv"
taping = "taping.csv"
parallaxes = "parallaxes.csv"

[options]
pass_tolerance_mm = 1.0
''', encoding="utf-8")
    return truth


def _row(res, bid):
    v = res.velocities
    return int(np.flatnonzero(v["id"] == bid)[0])


def test_exact_five_epochs_noise_free(tmp_path):
    # no noise and no orientation errors (one control cannot fix all three angles)
    truth = five_epoch_survey(tmp_path, sigma_mm=0.0, orientation_rad=0.0)
    res = reduce_epochs(read_epoch_survey(tmp_path / "survey.toml"))
    s = res.series
    for c, shifts in truth.items():
        for b, (dX, dY, dZ) in shifts.items():
            i = np.flatnonzero((s["id"] == b) & (s["epoch"] == f"E{c}"))[0]
            assert s["dX_mm"][i] == pytest.approx(dX, abs=2e-3)
            assert s["dZ_mm"][i] == pytest.approx(dZ, abs=2e-3)
    # the exact parabola: velocity at the reference epoch and acceleration exactly
    from profileshift.method.epochs import SERIES_COMPONENTS  # noqa: F401
    T = 5
    for b in ("B2", "B3"):
        m = s["id"] == b
        t = s["decimal_year"][m]
        fit = trend(t[1:], s["dX_mm"][m][None, 1:], s["se_dX_mm"][m][None, 1:], t_ref=t[0])
        assert fit["a"][0] == pytest.approx(A_TRUE[b][0], abs=5e-3)
        assert fit["v0"][0] == pytest.approx(V_TRUE[b][0], abs=5e-3)
        assert fit["n"][0] == T


@pytest.fixture(scope="module")
def noisy(tmp_path_factory):
    d = tmp_path_factory.mktemp("five")
    five_epoch_survey(d, sigma_mm=0.002, with_previous=True)
    es = read_epoch_survey(d / "survey.toml")
    return es, reduce_epochs(es)


def test_five_epochs_velocity_and_acceleration_within_errors(noisy):
    es, res = noisy
    s = res.series
    report = []
    for b in ("B2", "B3"):
        m = s["id"] == b
        t = s["decimal_year"][m]
        for k, comp in ((0, "dX"), (2, "dZ")):
            fit = trend(t[1:], s[f"{comp}_mm"][m][None, 1:], s[f"se_{comp}_mm"][m][None, 1:],
                        t_ref=t[0])
            a, ma = fit["a"][0], fit["m_a"][0]
            v0 = fit["v0"][0]
            report.append((b, comp, A_TRUE[b][k], a, ma, V_TRUE[b][k], v0))
            assert abs(a - A_TRUE[b][k]) < 2.5 * ma, (b, comp, a, ma)
            # mean velocity of the straight line against the true mean slope of the parabola
            tau = t - t[0]
            w = 1.0 / np.r_[np.median(s[f"se_{comp}_mm"][m][1:]) / math.sqrt(2),
                            s[f"se_{comp}_mm"][m][1:] / math.sqrt(2)]
            truth_line = np.polyfit(tau, V_TRUE[b][k] * tau + 0.5 * A_TRUE[b][k] * tau ** 2,
                                    1, w=w)[0]
            assert abs(fit["v"][0] - truth_line) < 2.5 * fit["m_v"][0]
    print("\nb comp a_true a_est m_a v_true v0_est", *report, sep="\n")


def test_previous_pairs_increments_and_chaining(noisy):
    es, res = noisy
    kinds = [(p.reference, p.current, p.kind) for p in es.pairs]
    assert ("E1", "E2", "previous") in kinds and ("E3", "E4", "previous") in kinds
    s = res.series
    for b in ("B2", "B3"):
        m = s["id"] == b
        diff = np.diff(s["dX_mm"][m])[1:]
        inc = s["inc_dX_mm"][m][2:]
        mi = s["se_inc_dX_mm"][m][2:]
        assert np.all(np.abs(inc - diff) < 4 * mi)
        assert list(s["previous_epoch"][m]) == ["", "E0", "E1", "E2", "E3"]
        assert list(s["source"][m]) == ["reference"] + ["direct"] * 4


def test_trend_matches_polyfit_of_positions():
    rng = np.random.default_rng(3)
    t = np.array([2000.1, 2000.9, 2001.7, 2002.2, 2003.4, 2004.0])
    sig = np.array([1.5, 0.8, 2.0, 1.1, 0.6, 1.3])          # per-epoch position sigmas
    pos = 3.0 + 12.0 * (t - t[0]) + rng.normal(size=t.size) * sig
    y = (pos[1:] - pos[0])[None]
    s = np.sqrt(sig[1:] ** 2 + sig[0] ** 2)[None]
    f = trend(t[1:], y, s, s_ref=[sig[0]], t_ref=t[0])
    p, cov = np.polyfit(t, pos, 1, w=1 / sig, cov="unscaled")
    assert f["v"][0] == pytest.approx(p[0], rel=1e-10)
    assert f["m_v_formal"][0] == pytest.approx(math.sqrt(cov[0, 0]), rel=1e-10)
    p, cov = np.polyfit(t, pos, 1, w=1 / sig, cov=True)
    assert f["scaled_v"][0] and f["m_v"][0] == pytest.approx(math.sqrt(cov[0, 0]), rel=1e-9)
    q, covq = np.polyfit(t - t[0], pos, 2, w=1 / sig, cov=True)
    assert f["a"][0] == pytest.approx(2 * q[0], rel=1e-9)
    assert f["m_a"][0] == pytest.approx(2 * math.sqrt(covq[0, 0]), rel=1e-9)   # dof 3: scaled
    # missing epochs (NaN) are dropped by their weights
    y2 = y.copy()
    y2[0, 2] = np.nan
    f2 = trend(t[1:], y2, s, s_ref=[sig[0]], t_ref=t[0])
    keep = np.r_[True, np.isfinite(y2[0])]
    p2 = np.polyfit(t[keep], pos[keep], 1, w=1 / sig[keep])
    assert f2["v"][0] == pytest.approx(p2[0], rel=1e-10) and f2["n"][0] == 5


# ---------------------------------------------------------------------------
# format, errors, CLI, demo

def test_version1_file_reads_as_two_epochs(tmp_path):
    site = fw.straight_site(frame_shifts_mm={"B2": (10.0, 2.0, -3.0)})
    fw.simulate(site, tmp_path)
    read_survey(tmp_path / "survey.toml")                      # still version 1
    es = read_epoch_survey(tmp_path / "survey.toml")
    res = reduce_epochs(es)
    v = res.velocities
    i = _row(res, "B2")
    dt_yr = dyear(site.epochs[1]) - dyear(site.epochs[0])
    ser = res.series
    j = np.flatnonzero((ser["id"] == "B2") & (ser["epoch"] == "current"))[0]
    assert v["v_E_mm_yr"][i] == pytest.approx(ser["dE_mm"][j] / dt_yr, rel=1e-9)
    assert v["n_epochs"][i] == 2 and v["dof_v"][i] == 0 and not v["scaled_v"][i]


@pytest.mark.parametrize("edit, expect", [
    (lambda t: t.replace('reference_epoch = "E0"', 'reference_epoch = "E9"'),
     "survey.toml, line 4, key reference_epoch: reference_epoch 'E9' is not an [[epoch]] id"),
    (lambda t: t.replace("date = 2003-04-28", 'date = "2003-13-28"'),
     "key epoch[2].date: expected an ISO date"),
    (lambda t: t.replace("{ E1 = 0.0 }", "{ E7 = 0.0 }"),
     "key alignment[0].instrument_height_change_mm: unknown epoch 'E7'"),
    (lambda t: t.replace("{ E1 = 0.0 }", "{ E1 = 1" + "0" * 400 + " }"),  # OverflowError
     "key alignment[0].instrument_height_change_mm: epoch E1 against E0: "
     "instrument_height_change_mm inf"),
    (lambda t: t.replace('reference_epoch = "E0"', 'reference_epoch = ["E0"]'),
     "line 4, key reference_epoch: expected an epoch id (text), got ['E0']"),
])
def test_toml_errors(tmp_path, edit, expect):
    five_epoch_survey(tmp_path, sigma_mm=0.0)
    p = tmp_path / "survey.toml"
    p.write_text(edit(p.read_text()))
    with pytest.raises(SurveyError) as e:
        read_epoch_survey(p)
    assert expect in str(e.value)
    assert "\n" not in str(e.value)


def test_table_errors(tmp_path):
    five_epoch_survey(tmp_path, sigma_mm=0.0)
    h, rows = read_rows(tmp_path / "geodetic.csv")
    rows[3][-1] = "E8"
    write_rows(tmp_path / "geodetic.csv", h, rows)
    with pytest.raises(SurveyError) as e:
        read_epoch_survey(tmp_path / "survey.toml")
    assert str(e.value).startswith("geodetic.csv, row 5, column epoch: unknown epoch 'E8'")
    rows[3][-1] = "E2"
    del rows[1]                                                  # O has no shift in E1
    write_rows(tmp_path / "geodetic.csv", h, rows)
    with pytest.raises(SurveyError) as e:
        read_epoch_survey(tmp_path / "survey.toml")
    assert "epoch E1 against E0:" in str(e.value) and "has no shift" in str(e.value)


def test_cli_epochs_demo(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["epochs", "--demo", "-o", str(out)]) == 0
    for n in ("series.csv", "velocities.csv", "history_P1.png"):
        assert (out / n).stat().st_size > 500
    h, rows = read_rows(out / "series.csv")
    assert {"id", "epoch", "date", "dE_mm", "se_dE_mm", "d_across_common_mm",
            "inc_dX_mm"} <= set(h)
    assert len(rows) == 12 * 4
    assert main(["epochs", "--demo", "-o", str(out)]) == 2          # exists, no --overwrite
    assert "pass --overwrite" in capsys.readouterr().err
    # the demo's truth: cumulative shifts of photographed benchmarks within 3 sigma
    truth = {(r[0], r[1]): r for r in read_rows(Path(__file__).parent / "data" /
                                                 "demo_epochs_truth.csv")[1]}
    ix = {c: h.index(c) for c in h}
    n = 0
    for r in rows:
        if r[ix["role"]] == "benchmark" and (r[ix["id"]], r[ix["epoch"]]) in truth:
            t = truth[(r[ix["id"]], r[ix["epoch"]])]
            for c, k in (("dX_mm", 5), ("dZ_mm", 7)):
                assert abs(float(r[ix[c]]) - float(t[k])) < 3.5 * float(r[ix["se_" + c]])
            n += 1
    assert n == 7 * 3          # R3..R6, R9..R11 (R2, R8 are controls)


def test_demo_is_reproducible(tmp_path):
    import importlib.util
    root = Path(__file__).resolve().parent.parent
    spec = importlib.util.spec_from_file_location("mde", root / "tools" / "make_demo_epochs.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.build(tmp_path / "d", tmp_path / "t.csv")
    for f in sorted((root / "core" / "data" / "demo_epochs").iterdir()):
        assert (tmp_path / "d" / f.name).read_bytes() == f.read_bytes(), f.name


# ---------------------------------------------------------------------------
# real data, geodetic only

def geodetic_survey(name, crs, epochs, ref, positions):
    """A geodetic-only profileshift/2 survey from positions.

    positions: {id: {epoch: (E_m, N_m, H_m, s_plan_mm, s_H_mm)}}; cumulative shifts
    against ``ref`` with m = sqrt(s_i^2 + s_ref^2) and a reference row s_ref.
    """
    bm_rows, g_rows = [], []
    for bid, pe in positions.items():
        E0, N0, H0, sp0, sh0 = pe[ref]
        bm_rows.append([bid, "P", "", E0, N0, H0])
        g_rows.append([bid, 0.0, 0.0, 0.0, sp0, sh0, ref])
        for e, (E, N, H, sp, sh) in pe.items():
            if e == ref:
                continue
            g_rows.append([bid, (E - E0) * 1000, (N - N0) * 1000, (H - H0) * 1000,
                           math.hypot(sp, sp0), math.hypot(sh, sh0), e])
    data = {"format": "profileshift/2", "name": name, "crs": crs, "reference_epoch": ref,
            "epoch": [{"id": e, "date": d} for e, d in epochs], "camera": {"focal_length_mm": 1.0},
            "profile": [{"id": "P"}]}
    tables = {"benchmarks": RawTable.from_rows("benchmarks", ["id", "profile", "alignment",
                                                               "E_m", "N_m", "H_m"], bm_rows),
              "geodetic": RawTable.from_rows("geodetic", ["id", "dE_mm", "dN_mm", "dH_mm",
                                                           "m_plan_mm", "m_H_mm", "epoch"], g_rows)}
    return build_epoch_survey(data, tables, source=name)


def independent_velocity(positions, epochs, bid, k, sk):
    """np.polyfit of the positions with weights 1/sigma: (v, m_v formal, m_v scaled)."""
    dates = dict(epochs)
    pe = positions[bid]
    t = np.array([dyear(dates[e]) for e in pe])
    x = np.array([v[k] * 1000.0 for v in pe.values()])
    s = np.array([v[sk] for v in pe.values()])
    p, cu = np.polyfit(t, x - x[0], 1, w=1 / s, cov="unscaled")
    if len(t) > 3:
        _, cs = np.polyfit(t, x - x[0], 1, w=1 / s, cov=True)
    else:
        cs = cu
    return p[0], math.sqrt(cu[0, 0]), math.sqrt(cs[0, 0])


def check_against_polyfit(res, positions, epochs, tol_v=1e-6):
    v = res.velocities
    lines = []
    for bid in positions:
        i = int(np.flatnonzero(v["id"] == bid)[0])
        for comp, k, sk in (("E", 0, 3), ("N", 1, 3), ("H", 2, 4)):
            vi, mu, ms = independent_velocity(positions, epochs, bid, k, sk)
            mine, m = v[f"v_{comp}_mm_yr"][i], v[f"m_v_{comp}_mm_yr"][i]
            assert mine == pytest.approx(vi, abs=tol_v), (bid, comp)
            assert m == pytest.approx(ms if v["scaled_v"][i] else mu, rel=1e-6), (bid, comp)
            lines.append(f"{bid} v_{comp} {mine:9.3f} +- {m:6.3f} mm/yr  polyfit {vi:9.3f}")
    print("\n" + "\n".join(lines))


@pytest.mark.skipif(not (REALDATA / "salmonfalls_gps").is_dir(), reason="../shared absent")
def test_salmon_falls_monthly_velocities():
    pyproj = pytest.importorskip("pyproj")
    folder = REALDATA / "salmonfalls_gps"
    months = [(y, m) for y in (2017, 2018) for m in range(1, 13)
              if (2017, 3) <= (y, m) <= (2018, 5)]
    epochs = [(f"{y}-{m:02d}", f"{y}-{m:02d}-15") for y, m in months]
    utm = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32611", always_xy=True)
    positions = {}
    for f in sorted(folder.glob("*.pbo.nam08.csv")):
        lines = f.read_text().splitlines()
        ref = next(l for l in lines if l.startswith("Reference position"))
        nums = [float(x) for x in
                __import__("re").findall(r"-?\d+\.\d+", ref)]
        lat, lon, h = nums[:3]
        E0, N0 = utm.transform(lon, lat)
        start = next(i for i, l in enumerate(lines) if l.startswith("Date,")) + 1
        daily = {}
        for l in lines[start:]:
            c = [x.strip() for x in l.split(",")]
            if len(c) >= 7 and c[0]:
                daily[c[0]] = [float(x) for x in c[1:7]]
        pe = {}
        for e, d in epochs:
            day = dt.date.fromisoformat(d)
            for off in (0, 1, -1, 2, -2, 3, -3):
                key = (day + dt.timedelta(days=off)).isoformat()
                if key in daily:
                    n_, e_, u_, sn, se, su = daily[key]
                    # local east/north offsets on the UTM grid: the grid convergence
                    # (< 0.1 deg here) is below what matters for velocities
                    pe[e] = (E0 + e_ / 1000, N0 + n_ / 1000, h + u_ / 1000,
                             math.sqrt((sn ** 2 + se ** 2) / 2), su)
                    break
        assert epochs[0][0] in pe, f.name
        positions[f.name.split(".")[0]] = pe
    es = geodetic_survey("Salmon Falls GPS", "EPSG:32611", epochs, epochs[0][0], positions)
    res = reduce_epochs(es)
    check_against_polyfit(res, positions, epochs)
    v = res.velocities
    i = int(np.flatnonzero(v["id"] == "BLOK")[0])
    assert v["v_E_mm_yr"][i] < -50 and v["significant_v"][i]   # the upper block moves west
    j = int(np.flatnonzero(v["id"] == "BASE")[0])
    assert abs(v["v_E_mm_yr"][j]) < 10                          # the base off the slide


@pytest.mark.skipif(not (REALDATA / "hannover_congruence" / "P004_File.txt").is_file(),
                    reason="../shared absent")
def test_hornbergl_epochs_velocities():
    rows = np.loadtxt(REALDATA / "hannover_congruence" / "P004_File.txt")
    years = sorted({int(y) for y in rows[:, 1]})
    epochs = [(str(y), f"{y}-07-01") for y in years]       # campaign dates: the year only
    positions = {}
    for r in rows:
        # EPSG:31254 (MGI / Austria GK West) has false northing -5 000 000 m, not applied
        positions.setdefault(f"P{int(r[2])}", {})[str(int(r[1]))] = (
            r[3], r[4] - 5_000_000.0, r[5], math.sqrt((r[6] ** 2 + r[7] ** 2) / 2), r[8])
    es = geodetic_survey("Hornbergl", "EPSG:31254", epochs, "2006", positions)
    assert len(es.pairs) == 4 + 3                                   # direct and previous
    res = reduce_epochs(es)
    check_against_polyfit(res, positions, epochs)
    v = res.velocities
    assert set(v["n_epochs"]) == {5} and all(v["scaled_v"])
    s = res.series
    # increments against the previous epoch = differences of the positions
    m = (s["id"] == "P1") & (s["epoch"] == "2010")
    assert s["inc_dN_mm"][m][0] == pytest.approx((5259334.052 - 5259334.045) * 1000, abs=1e-6)


def test_pairs_csv_carries_the_format_columns_per_pair(tmp_path):
    """FORMAT.md: every output carries the result columns per benchmark and epoch pair."""
    import csv as _csv
    from profileshift.commands.main import main
    assert main(["epochs", "--demo", "-o", str(tmp_path), "-q", "--no-pictures",
                 "--no-layers"]) == 0
    rows = list(_csv.DictReader(open(tmp_path / "pairs.csv")))
    required = ["id", "profile", "alignment", "dX_mm", "d_along_mm", "dZ_mm", "m_dX_mm",
                "m_dZ_mm", "mp_dX_mm", "mp_dZ_mm", "d_across_common_mm", "d_along_common_mm",
                "dE_mm", "dN_mm", "dH_mm", "d_horizontal_mm", "azimuth_deg", "n_plates",
                "n_rejected", "role"]
    assert set(required) <= set(rows[0])
    pairs = {(r["reference_epoch"], r["current_epoch"], r["kind"]) for r in rows}
    assert ("S1", "S4", "direct") in pairs and ("S3", "S4", "previous") in pairs
    per_pair = {p: sum(1 for r in rows if (r["reference_epoch"], r["current_epoch"],
                                             r["kind"]) == p) for p in pairs}
    assert set(per_pair.values()) == {12}          # every benchmark in every pair
