"""``profileshift stereo``: a table made here from an exact forward model
(collinearity with full rotation matrices, independent of core/stereo.py)
goes through the CLI and gives back the model's points; bad input is one
line, exit 2, nothing written."""

import csv
import math
import os
from pathlib import Path

import numpy as np
import pytest

from profileshift.commands.main import main
from profileshift.input.stereopair import read_stereopair_table
from profileshift.method.stereo import DEFAULT_PRECISIONS, intersect_table, stereopair_accuracy

# -- forward model: tests/stereo_forward.py (shared with test_stereo.py) -----------

from stereo_forward import Camera  # noqa: E402


def points(rng, n, B):
    Y = rng.uniform(120.0, 450.0, n)
    return np.column_stack([B / 2 + rng.uniform(-0.08, 0.08, n) * Y, Y,
                            rng.uniform(-0.06, 0.06, n) * Y])


def write_table(path, ids, x1, z1, x2, z2, p=None):
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["id", "x1_mm", "z1_mm", "x2_mm", "z2_mm"] + (["p_mm"] if p is not None
                                                                 else []))
        for i in range(len(ids)):
            row = [ids[i]] + [repr(float(v[i])) for v in (x1, z1, x2, z2)]
            if p is not None:
                row.append(repr(float(p[i])))
            w.writerow(row)
    return path


def read_out(folder):
    with open(Path(folder) / "stereopair.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    return rows


def col(rows, name):
    return np.array([float(r[name]) for r in rows])


def run(args, capsys):
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


def scene(seed=1, B=18.0, f1=100.0, f2=100.0, conv=0.0, yaw=(0, 0), tilt=(0, 0),
          roll=(0, 0), n=40):
    rng = np.random.default_rng(seed)
    left = Camera([0, 0, 0], f1, -conv, yaw[0], tilt[0], roll[0])
    right = Camera([B, 0, 0], f2, conv, yaw[1], tilt[1], roll[1])
    P = points(rng, n, B)
    x1, z1 = left.project(P)
    x2, z2 = right.project(P)
    return left, right, P, (x1, z1, x2, z2)


def orientation_args(left, right, conv):
    Fx1, Fz1 = left.corrections()
    Fx2, Fz2 = right.corrections()
    return ["--alpha1", repr(math.degrees(left.roll)), "--alpha2",
            repr(math.degrees(right.roll)), "--Fx1", repr(Fx1), "--Fz1", repr(Fz1),
            "--Fx2", repr(Fx2), "--Fz2", repr(Fz2), "--convergence", repr(math.degrees(conv))]


# -- the forward model's points come back -----------------------------------------


def test_normal_pair_gives_the_model_points(tmp_path, capsys):
    _, _, P, img = scene()
    ids = [f"P{i}" for i in range(len(P))]
    table = write_table(tmp_path / "pair.csv", ids, *img)
    rc, out, err = run(["stereo", table, "--base-m", 18.0, "--focal-mm", 100.0,
                        "-o", tmp_path / "out"], capsys)
    assert rc == 0, err
    assert "wrote" in out and err == ""
    rows = read_out(tmp_path / "out")
    assert list(rows[0]) == ["id", "X_m", "Y_m", "Z_m", "m_X_m", "m_Y_m", "m_Z_m", "gap_m"]
    assert [r["id"] for r in rows] == ids
    got = np.column_stack([col(rows, "X_m"), col(rows, "Y_m"), col(rows, "Z_m")])
    np.testing.assert_allclose(got, P, rtol=0, atol=1e-6)
    assert np.all(col(rows, "gap_m") < 1e-6)
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["stereopair.csv"]


@pytest.mark.parametrize("method", ["midpoint", "left"])
def test_convergent_tilted_rolled_pair(tmp_path, capsys, method):
    conv = 0.04
    left, right, P, img = scene(seed=2, B=22.0, f1=99.0, f2=101.5, conv=conv,
                                yaw=(0.012, -0.02), tilt=(0.03, -0.015),
                                roll=(0.05, -0.07))
    table = write_table(tmp_path / "pair.csv", [str(i) for i in range(len(P))], *img)
    rc, _, err = run(["stereo", table, "--base-m", 22.0, "--focal-mm", 99.0,
                      "--focal2-mm", 101.5, "--method", method, "-q", "-o", tmp_path / "o"]
                     + orientation_args(left, right, conv), capsys)
    assert rc == 0, err
    rows = read_out(tmp_path / "o")
    got = np.column_stack([col(rows, "X_m"), col(rows, "Y_m"), col(rows, "Z_m")])
    np.testing.assert_allclose(got, P, rtol=0, atol=1e-6)


def test_parallax_column_with_empty_x2(tmp_path, capsys):
    _, _, P, (x1, z1, x2, z2) = scene(seed=3, n=6)
    p = x1 - x2
    path = tmp_path / "pair.csv"
    write_table(path, list("ABCDEF"), x1, z1, x2, z2, p)
    text = path.read_text().splitlines()
    parts = text[2].split(",")
    parts[3] = ""                      # B: x2 empty, the parallax given
    text[2] = ",".join(parts)
    path.write_text("\n".join(text) + "\n")
    rc, _, err = run(["stereo", path, "--base-m", 18, "--focal-mm", 100, "-o",
                      tmp_path / "o", "-q"], capsys)
    assert rc == 0, err
    rows = read_out(tmp_path / "o")
    np.testing.assert_allclose(col(rows, "Y_m"), P[:, 1], rtol=0, atol=1e-6)


def test_georeferencing(tmp_path, capsys):
    _, _, P, img = scene(seed=4, n=10)
    table = write_table(tmp_path / "pair.csv", [str(i) for i in range(10)], *img)
    A, k, E0, N0, H0, hi = 37.5, 0.9996, 512345.0, 6012345.0, 210.0, 1.45
    rc, _, err = run(["stereo", table, "--base-m", 18, "--focal-mm", 100, "--station-E", E0,
                      "--station-N", N0, "--station-H", H0, "--base-azimuth-deg", A,
                      "--instrument-height-m", hi, "--grid-scale", k, "-o", tmp_path / "o",
                      "-q"], capsys)
    assert rc == 0, err
    rows = read_out(tmp_path / "o")
    assert list(rows[0])[-3:] == ["E_m", "N_m", "H_m"]
    # X along the base (azimuth A), Y to its left looking along the base (A - 90)
    a, b = math.radians(A), math.radians(A - 90.0)
    E = E0 + k * (P[:, 0] * math.sin(a) + P[:, 1] * math.sin(b))
    N = N0 + k * (P[:, 0] * math.cos(a) + P[:, 1] * math.cos(b))
    np.testing.assert_allclose(col(rows, "E_m"), E, rtol=0, atol=1e-6)
    np.testing.assert_allclose(col(rows, "N_m"), N, rtol=0, atol=1e-6)
    np.testing.assert_allclose(col(rows, "H_m"), H0 + hi + P[:, 2], rtol=0, atol=1e-6)


def test_crs_gives_the_grid_factor_at_the_station(tmp_path, capsys):
    pytest.importorskip("pyproj")
    from profileshift.input.crs import site_factors
    _, _, P, img = scene(seed=5, n=4)
    table = write_table(tmp_path / "pair.csv", list("abcd"), *img)
    E0, N0, H0 = 300000.0, 5500000.0, 800.0
    rc, out, err = run(["stereo", table, "--base-m", 18, "--focal-mm", 100, "--station-E",
                        E0, "--station-N", N0, "--station-H", H0, "--base-azimuth-deg", 90,
                        "--crs", "EPSG:32635", "-o", tmp_path / "o"], capsys)
    assert rc == 0, err
    k = float(site_factors("EPSG:32635", [E0], [N0], [H0])["combined"][0])
    assert abs(k - 1) > 1e-5 and f"{k:.8f}" in out
    rows = read_out(tmp_path / "o")
    # base toward east: X east, Y north
    np.testing.assert_allclose(col(rows, "E_m"), E0 + k * P[:, 0], rtol=0, atol=1e-6)
    np.testing.assert_allclose(col(rows, "N_m"), N0 + k * P[:, 1], rtol=0, atol=1e-6)


def test_standard_errors_are_the_core_propagation_with_the_documented_defaults(tmp_path,
                                                                              capsys):
    _, _, P, img = scene(seed=6, n=8)
    table = write_table(tmp_path / "pair.csv", [str(i) for i in range(8)], *img)
    rc, _, err = run(["stereo", table, "--base-m", 18, "--focal-mm", 100, "-o",
                      tmp_path / "o", "-q"], capsys)
    assert rc == 0, err
    rows = read_out(tmp_path / "o")
    assert DEFAULT_PRECISIONS == {"m_B_ratio": 1e-4, "m_f": 0.1, "m_x": 0.02, "m_z": 0.02,
                                  "m_p": None, "m_alpha": 0.0, "m_Fx": 0.0, "m_Fz": 0.0}
    want = stereopair_accuracy(*img, 18.0, 100.0, 100.0, m_B=18.0e-4, m_f=0.1, m_x=0.02,
                               m_z=0.02)
    for name, w in zip(("m_X_m", "m_Y_m", "m_Z_m"), want):
        np.testing.assert_allclose(col(rows, name), w, rtol=0, atol=1e-6)
    # every precision option reaches the propagation (angles in degrees)
    rc, _, err = run(["stereo", table, "--base-m", 18, "--focal-mm", 100, "-o",
                      tmp_path / "o2", "-q", "--m-B", 0.005, "--m-f", 0.05, "--m-x", 0.003,
                      "--m-z", 0.004, "--m-p", 0.002, "--m-alpha", 0.01, "--m-Fx", 0.01,
                      "--m-Fz", 0.02], capsys)
    assert rc == 0, err
    rows = read_out(tmp_path / "o2")
    want = stereopair_accuracy(*img, 18.0, 100.0, 100.0, m_B=0.005, m_f=0.05, m_x=0.003,
                               m_z=0.004, m_p=0.002, m_alpha=math.radians(0.01), m_Fx=0.01,
                               m_Fz=0.02)
    for name, w in zip(("m_X_m", "m_Y_m", "m_Z_m"), want):
        np.testing.assert_allclose(col(rows, name), w, rtol=0, atol=1e-6)


def test_help_documents_the_defaults(capsys):
    with pytest.raises(SystemExit):
        main(["stereo", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "1 : 10 000" in text and "0.1 mm" in text and "0.02 mm" in text
    assert "Stecometer" in text and "degrees" in text


def test_overwrite(tmp_path, capsys):
    _, _, P, img = scene(seed=7, n=3)
    table = write_table(tmp_path / "pair.csv", list("abc"), *img)
    args = ["stereo", table, "--base-m", 18, "--focal-mm", 100, "-o", tmp_path / "o", "-q"]
    assert run(args, capsys)[0] == 0
    before = (tmp_path / "o" / "stereopair.csv").read_bytes()
    rc, out, err = run(args + ["--base-m", 20], capsys)
    assert rc == 2 and "--overwrite" in err and err.count("\n") == 1
    assert (tmp_path / "o" / "stereopair.csv").read_bytes() == before
    assert run(args + ["--base-m", 20, "--overwrite"], capsys)[0] == 0
    assert (tmp_path / "o" / "stereopair.csv").read_bytes() != before


# -- bad input: one line, exit 2, nothing written -----------------------------------

GOOD = "id,x1_mm,z1_mm,x2_mm,z2_mm\nA,4,1,1,1\nB,3,-1,1,-1\n"


@pytest.mark.parametrize("text, extra, expect", [
    ("id,x1_mm,z1_mm,x2_mm\nA,4,1,1\n", [], "pair.csv, row 1, column z2_mm"),
    ("id,x1_mm,z1_mm,x2_mm,z2_mm\nA,4,1,1,1\nB,3,x,1,1\n", [], "row 3, column z1_mm"),
    ("id,x1_mm,z1_mm,x2_mm,z2_mm\nA,4,1,1,1\nA,3,1,1,1\n", [], "duplicate id"),
    ("id,x1_mm,z1_mm,x2_mm,z2_mm\n", [], "no data rows"),
    ("id,x1_mm,z1_mm,x2_mm,z2_mm\nA,4,1,1,1\nB,2,1,2,1\n", [], "row 3"),   # p = 0
    ("id,x1_mm,z1_mm,x2_mm,z2_mm\nA,1,1,4,1\n", [], "in front of the cameras"),
    ("id,x1_mm,z1_mm,x2_mm,z2_mm,p_mm\nA,4,1,1,1,2\n", [], "column p_mm"),
    ("id,x1_mm,z1_mm,x2_mm,z2_mm\nA,1e300,1,1,1\n", [],       # overflow warnings before
     "row 2, column x1_mm: 1e+300 mm is on no image"),
    ("id,x1_mm,z1_mm,x2_mm,z2_mm,p_mm\nA,4,1,,1,-1e300\n", [], "row 2, column p_mm: "),
    (GOOD, ["--base-m", "1e300"], "--base-m must be 0 to 100000 m"),      # was written
    (GOOD, ["--focal-mm", "1e-300"], "--focal-mm must be 1 to 5000 mm"),
    (GOOD, ["--base-m", "0"], "--base-m must be a number > 0"),
    (GOOD, ["--focal-mm", "nan"], "--focal-mm"),
    (GOOD, ["--m-x", "-1"], "--m-x must be a number >= 0"),
    (GOOD, ["--station-E", "1", "--station-N", "2"], "missing --station-H, --base-azimuth-deg"),
    (GOOD, ["--crs", "EPSG:32635"], "--crs needs the station"),
    (GOOD, ["--station-E", "5e5", "--station-N", "6e6", "--station-H", "1",
            "--base-azimuth-deg", "0", "--crs", "EPSG:4326"], "not projected"),
    (GOOD, ["--station-E", "5e5", "--station-N", "6e6", "--station-H", "1",
            "--base-azimuth-deg", "0", "--crs", "EPSG:99999999"], "unknown CRS"),
    (GOOD, ["--grid-scale", "0", "--station-E", "1", "--station-N", "2", "--station-H", "1",
            "--base-azimuth-deg", "0"], "--grid-scale"),
])
def test_bad_input(tmp_path, capsys, text, extra, expect):
    if "--crs" in extra and "--station-E" in extra:
        pytest.importorskip("pyproj")
    table = tmp_path / "pair.csv"
    table.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    rc, stdout, err = run(["stereo", table, "--base-m", 10, "--focal-mm", 50, "-o", out]
                          + extra, capsys)
    assert rc == 2
    assert err.startswith("profileshift: error: ") and err.count("\n") == 1, err
    assert expect in err, err
    assert not (out / "stereopair.csv").exists()
    assert not out.exists() or not os.listdir(out)


def test_missing_table_and_output_onto_the_input(tmp_path, capsys):
    rc, _, err = run(["stereo", tmp_path / "nope.csv", "--base-m", 10, "--focal-mm", 50,
                      "-o", tmp_path / "o"], capsys)
    assert rc == 2 and "table file not found" in err and err.count("\n") == 1
    table = tmp_path / "stereopair.csv"
    table.write_text(GOOD, encoding="utf-8")
    rc, _, err = run(["stereo", table, "--base-m", 10, "--focal-mm", 50, "-o", tmp_path,
                      "--overwrite"], capsys)
    assert rc == 2 and "overwrite an input" in err
    assert table.read_text(encoding="utf-8") == GOOD


def test_reader_with_renamed_columns():
    """stereopair_table_from_raw (the plugin's door) names the table's columns."""
    from profileshift.input.errors import SurveyError
    from profileshift.input.stereopair import stereopair_table_from_raw
    from profileshift.input.tables import RawTable
    t = RawTable.from_rows("layer", ["pt", "xl", "zl", "xr", "zr"],
                           [["A", 2.0, 1.0, 1.0, 1.0], ["B", "2", "1", "bad", "1"]], [7, 9])
    with pytest.raises(SurveyError) as info:
        stereopair_table_from_raw(t, columns={"id": "pt", "x1_mm": "xl", "z1_mm": "zl",
                                              "x2_mm": "xr", "z2_mm": "zr"})
    assert str(info.value).startswith("layer, row 9, column xr")
    t.rows[1][3] = "1.5"
    st = stereopair_table_from_raw(t, columns={"id": "pt", "x1_mm": "xl", "z1_mm": "zl",
                                               "x2_mm": "xr", "z2_mm": "zr"},
                                   base_m=10.0, f1_mm=50.0)
    X, Y, Z = intersect_table(st)
    np.testing.assert_allclose(Y, [500.0, 1000.0])
    assert read_stereopair_table  # the CSV door is the same reader
