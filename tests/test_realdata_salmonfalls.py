"""Salmon Falls landslide GNSS series (../shared/realdata/salmonfalls_gps) as a
geodetic-only survey: two epochs (the first and the last day all seven stations
observed) give dE, dN, dH and magnitudes equal to the file's own values, in
layers in the UTM zone of the site.  Skipped when the data are absent; nothing
of them is committed (the survey is built in a temporary folder)."""

import csv
import math
from pathlib import Path

import numpy as np
import pytest

REALDATA = Path(__file__).resolve().parents[1].parent / "shared" / "realdata"
SF = REALDATA / "salmonfalls_gps"

pytestmark = pytest.mark.skipif(not SF.is_dir(), reason="../shared/realdata absent")

pyproj = pytest.importorskip("pyproj")
pyogrio = pytest.importorskip("pyogrio")


def read_pbo(path):
    """(reference lat, lon, h) and {date: (N, E, U, sN, sE, sU)} in mm."""
    ref, rows = None, {}
    with open(path, encoding="utf-8", errors="replace") as fh:
        lines = fh.read().splitlines()
    for i, ln in enumerate(lines):
        if ln.startswith("Reference position"):
            p = [x.strip() for x in ln.split(",")[1:]]
            lat = float(p[0].split()[0]) * (1 if "North" in p[0] else -1)
            lon = float(p[1].split()[0]) * (1 if "East" in p[1] else -1)
            h = float(p[2].split()[0])
            ref = (lat, lon, h)
        if ln.startswith("Date,"):
            for r in csv.reader(lines[i + 1:]):
                if r and r[0].strip():
                    rows[r[0].strip()] = tuple(float(x) for x in r[1:7])
            break
    return ref, rows


@pytest.fixture(scope="module")
def salmonfalls(tmp_path_factory):
    series = {p.name.split(".")[0]: read_pbo(p) for p in sorted(SF.glob("*.pbo.nam08.csv"))}
    assert len(series) == 7
    common = sorted(set.intersection(*(set(r) for _, r in series.values())))
    d0, d1 = common[0], common[-1]
    lon0 = np.mean([ref[1] for ref, _ in series.values()])
    zone = int((lon0 + 180) // 6) + 1
    crs = f"EPSG:{32600 + zone}"
    tr = pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    d = tmp_path_factory.mktemp("salmonfalls")
    expect = {}
    with open(d / "benchmarks.csv", "w", newline="") as fb, \
            open(d / "geodetic.csv", "w", newline="") as fg:
        wb, wg = csv.writer(fb), csv.writer(fg)
        wb.writerow(["id", "profile", "alignment", "E_m", "N_m", "H_m"])
        wg.writerow(["id", "dE_mm", "dN_mm", "dH_mm", "m_plan_mm", "m_H_mm"])
        for sid, ((lat, lon, h), rows) in series.items():
            e, n = tr.transform(lon, lat)
            a, b = rows[d0], rows[d1]
            dN, dE, dU = b[0] - a[0], b[1] - a[1], b[2] - a[2]
            m_plan = math.sqrt((a[3] ** 2 + a[4] ** 2 + b[3] ** 2 + b[4] ** 2) / 2)
            m_h = math.hypot(a[5], b[5])
            wb.writerow([sid, "SF", "", f"{e:.4f}", f"{n:.4f}", f"{h:.4f}"])
            wg.writerow([sid, f"{dE:.2f}", f"{dN:.2f}", f"{dU:.2f}", f"{m_plan:.3f}",
                         f"{m_h:.3f}"])
            expect[sid] = dict(dE=dE, dN=dN, dH=dU, E=e, N=n)
    (d / "survey.toml").write_text(f'''format = "profileshift/1"
name = "Salmon Falls landslide GNSS, {d0} to {d1}"
crs = "{crs}"

[epochs]
reference = "{d0}"
current = "{d1}"

[camera]
focal_length_mm = 190.0

[[profile]]
id = "SF"
common_line = ["BASE", "STOE"]

[tables]
benchmarks = "benchmarks.csv"
geodetic = "geodetic.csv"
''')
    out = d / "out"
    from profileshift.commands.main import main
    assert main(["run", str(d / "survey.toml"), "-o", str(out), "-q"]) == 0
    return d, out, expect, crs, (d0, d1)


def test_shifts_equal_the_files_values(salmonfalls):
    d, out, expect, crs, _ = salmonfalls
    rows = {r["id"]: r for r in csv.DictReader(open(out / "results.csv"))}
    assert set(rows) == set(expect)
    for sid, e in expect.items():
        r = rows[sid]
        assert float(r["dE_mm"]) == pytest.approx(e["dE"], abs=1e-3)
        assert float(r["dN_mm"]) == pytest.approx(e["dN"], abs=1e-3)
        assert float(r["dH_mm"]) == pytest.approx(e["dH"], abs=1e-3)
        assert float(r["d_horizontal_mm"]) == pytest.approx(math.hypot(e["dE"], e["dN"]),
                                                            abs=1e-3)
        az = math.degrees(math.atan2(e["dE"], e["dN"])) % 360
        assert float(r["azimuth_deg"]) == pytest.approx(az, abs=1e-3)
    # the slide moved: the upper block by decimetres, the base by millimetres
    assert float(rows["BLOK"]["d_horizontal_mm"]) > 100
    assert float(rows["BASE"]["d_horizontal_mm"]) < 20


def test_layers_in_the_utm_zone(salmonfalls):
    d, out, expect, crs, (d0, d1) = salmonfalls
    assert crs == "EPSG:32611"
    g = out / "results.gpkg"
    for name in ("benchmarks", "vectors", "ellipses", "profiles"):
        assert pyogrio.read_info(g, layer=name)["crs"] == crs
    b = pyogrio.read_dataframe(g, layer="benchmarks").set_index("id")
    v = pyogrio.read_dataframe(g, layer="vectors").set_index("id")
    x = float(v.exaggeration.iloc[0])
    for sid, e in expect.items():
        assert b.loc[sid].geometry.x == pytest.approx(e["E"], abs=1e-4)
        assert b.loc[sid].reference_epoch == d0 and b.loc[sid].current_epoch == d1
        (e0, n0), (e1, n1) = v.loc[sid].geometry.coords
        assert e1 == pytest.approx(e0 + x * float(v.loc[sid].dE_mm) / 1000, abs=1e-6)
        assert n1 == pytest.approx(n0 + x * float(v.loc[sid].dN_mm) / 1000, abs=1e-6)
        assert float(v.loc[sid].dE_mm) == pytest.approx(e["dE"], abs=1e-9)
    assert (out / "map.png").stat().st_size > 10000
    assert all(p.stat().st_size > 10000 for p in out.glob("profile_*.png"))


def test_report_of_the_geodetic_only_survey(salmonfalls, tmp_path):
    from profileshift.commands.main import main
    d, out, expect, crs, _ = salmonfalls
    assert main(["report", str(d / "survey.toml"), "-o", str(tmp_path), "-q"]) == 0
    text = (tmp_path / "report.html").read_text(encoding="utf-8")
    for sid in expect:
        assert f"<td>{sid}</td>" in text
    assert (tmp_path / "report.pdf").stat().st_size > 10000
