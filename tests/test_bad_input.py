"""Bad input: one line naming file, row and column; exit status 2; nothing written."""

import csv
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from profileshift import demo_survey_path
from profileshift.commands.main import main


@pytest.fixture
def survey(tmp_path):
    src = Path(demo_survey_path()).parent
    dst = tmp_path / "s"
    shutil.copytree(src, dst)
    return dst


def rows(path):
    with open(path, newline="") as fh:
        return list(csv.reader(fh))


def write(path, table):
    with open(path, "w", newline="") as fh:
        csv.writer(fh, lineterminator="\n").writerows(table)


def edit_toml(path, old, new, count=1):
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, count))


def run_bad(survey_dir, capsys, *expect):
    out = survey_dir.parent / "out"
    status = main(["run", str(survey_dir / "survey.toml"), "-o", str(out)])
    err = capsys.readouterr().err.strip()
    assert status == 2, err
    assert len(err.splitlines()) == 1, err
    assert "Traceback" not in err
    for e in expect:
        assert e in err, (e, err)
    assert not out.exists() or not any(out.iterdir()), "output written on bad input"
    return err


def test_missing_table(survey, capsys):
    (survey / "taping.csv").unlink()
    run_bad(survey, capsys, "survey.toml", "line ", "tables[0].taping", "not found")


def test_missing_column(survey, capsys):
    t = rows(survey / "parallaxes.csv")
    j = t[0].index("px_mm")
    write(survey / "parallaxes.csv", [r[:j] + r[j + 1:] for r in t])
    run_bad(survey, capsys, "parallaxes.csv", "row 1", "column px_mm", "missing column")


def test_non_numeric_value(survey, capsys):
    t = rows(survey / "parallaxes.csv")
    t[5][t[0].index("pz_mm")] = "1,25"
    write(survey / "parallaxes.csv", t)
    run_bad(survey, capsys, "parallaxes.csv", "row 6", "column pz_mm", "expected a number",
            "'1,25'")


def test_duplicate_benchmark_id(survey, capsys):
    t = rows(survey / "benchmarks.csv")
    t[4][0] = t[3][0]
    write(survey / "benchmarks.csv", t)
    run_bad(survey, capsys, "benchmarks.csv", "row 5", "column id", "duplicate")


def test_id_unknown_to_the_benchmarks_table(survey, capsys):
    t = rows(survey / "geodetic.csv")
    t[2][0] = "R99"
    write(survey / "geodetic.csv", t)
    run_bad(survey, capsys, "geodetic.csv", "row 3", "column id", "'R99'", "benchmarks.csv")


def test_station_equal_to_target(survey, capsys):
    edit_toml(survey / "survey.toml", 'target = "R7"', 'target = "R1"')
    run_bad(survey, capsys, "survey.toml", "line 20", "alignment[0].target", "both 'R1'")


def test_benchmark_with_no_pointings(survey, capsys):
    t = rows(survey / "parallaxes.csv")
    write(survey / "parallaxes.csv", [r for r in t if r[2] != "R5"])
    run_bad(survey, capsys, "benchmarks.csv", "row 6", "column alignment", "'R5'",
            "no pointings")


def test_plate_without_the_target(survey, capsys):
    t = rows(survey / "parallaxes.csv")
    write(survey / "parallaxes.csv",
          [r for r in t if not (r[0] == "A1" and r[1] == "3" and r[2] == "R7")])
    run_bad(survey, capsys, "parallaxes.csv", "row ", "column id", "plate 3", "'R7'")


def test_control_without_geodetic_shift(survey, capsys):
    t = rows(survey / "geodetic.csv")
    write(survey / "geodetic.csv", [r for r in t if r[0] != "R2"])
    run_bad(survey, capsys, "survey.toml", "alignment[0].controls", "'R2'", "geodetic.csv")


@pytest.mark.parametrize("crs,msg", [("EPSG:999999", "unknown CRS"),
                                     ("EPSG:4326", "not projected"),
                                     ("EPSG:2229", "expected metres")])
def test_crs_unknown_or_not_projected_in_metres(survey, capsys, crs, msg):
    edit_toml(survey / "survey.toml", 'crs = "EPSG:32635"', f'crs = "{crs}"')
    run_bad(survey, capsys, "survey.toml", "line 3", "key crs", msg)


def test_crs_in_degrees_names_the_utm_zone(survey, capsys):
    """Coordinates in degrees with a geographic CRS: the message names the UTM zone."""
    edit_toml(survey / "survey.toml", 'crs = "EPSG:32635"', 'crs = "EPSG:4326"')
    t = rows(survey / "benchmarks.csv")
    for i, r in enumerate(t[1:]):
        r[3], r[4] = f"{24.70 + i * 1e-4:.6f}", f"{48.92 + i * 1e-4:.6f}"   # Carpathians
    write(survey / "benchmarks.csv", t)
    run_bad(survey, capsys, "survey.toml", "line 3", "not projected", "EPSG:32635",
            "UTM zone 35N")


def test_alignment_with_fewer_than_two_plates(survey, capsys):
    t = rows(survey / "parallaxes.csv")
    write(survey / "parallaxes.csv", [t[0]] + [r for r in t[1:] if r[0] != "A1" or r[1] == "1"])
    run_bad(survey, capsys, "survey.toml", "alignment[0]", "1 plate(s)", "at least two")


def test_all_pointings_of_a_benchmark_rejected(survey, capsys):
    t = rows(survey / "parallaxes.csv")
    j = t[0].index("px_mm")
    for r in t[1:]:
        if r[2] == "R5" and r[3] == "F":
            r[j] = f"{float(r[j]) + 0.05:.3f}"
    write(survey / "parallaxes.csv", t)
    run_bad(survey, capsys, "parallaxes.csv", "row ", "column px_mm", "'R5'",
            "pass_tolerance_mm")


def test_bad_pass_and_plate(survey, capsys):
    t = rows(survey / "parallaxes.csv")
    t[3][3] = "X"
    write(survey / "parallaxes.csv", t)
    run_bad(survey, capsys, "parallaxes.csv", "row 4", "column pass", "F (forward)")


def test_invalid_toml(survey, capsys):
    (survey / "survey.toml").write_text("format = \n")
    run_bad(survey, capsys, "survey.toml", "not valid TOML")


def test_existing_output_needs_overwrite_and_inputs_are_never_overwritten(survey, capsys):
    out = survey.parent / "out"
    assert main(["run", str(survey / "survey.toml"), "-o", str(out), "-q"]) == 0
    first = (out / "results.csv").read_text()
    assert main(["run", str(survey / "survey.toml"), "-o", str(out), "-q"]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert (out / "results.csv").read_text() == first
    # the survey folder itself as output: results.csv is not an input there, but an
    # input named like an output must never be replaced
    shutil.copy(survey / "taping.csv", survey / "results.csv")
    edit_toml(survey / "survey.toml", 'taping = "taping.csv"', 'taping = "results.csv"')
    before = (survey / "results.csv").read_bytes()
    assert main(["run", str(survey / "survey.toml"), "-o", str(survey), "--overwrite",
                 "-q"]) == 2
    assert "overwrite an input" in capsys.readouterr().err
    assert (survey / "results.csv").read_bytes() == before


def test_cli_exit_status_and_no_traceback_in_a_subprocess(survey):
    (survey / "benchmarks.csv").write_text("id,profile\nR1,P1\n")
    p = subprocess.run([sys.executable, "-m", "profileshift", "run", str(survey / "survey.toml"),
                        "-o", str(survey.parent / "o")], capture_output=True, text=True)
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr
    assert "benchmarks.csv, row 1, column alignment: missing column" in p.stderr


@pytest.mark.parametrize("old,new,key", [
    ("focal_length_change_mm = 0.0", "focal_length_change_mm = -190.0",
     "alignment[0].focal_length_change_mm"),
    ("instrument_height_m = 1.45", "instrument_height_m = -3.0",
     "alignment[0].instrument_height_m"),
    ("instrument_height_change_mm = 165.3", "instrument_height_change_mm = -1500.0",
     "alignment[0].instrument_height_change_mm"),
])
def test_impossible_camera_values(survey, capsys, old, new, key):
    edit_toml(survey / "survey.toml", old, new)
    run_bad(survey, capsys, "survey.toml", "line ", key)


def test_missing_backward_pass_falls_back_on_plate_scatter(survey, capsys):
    """Only forward pointings: a warning, and a-priori errors from the plate scatter."""
    t = rows(survey / "parallaxes.csv")
    write(survey / "parallaxes.csv", [t[0]] + [r for r in t[1:] if r[3] == "F"])
    out = survey.parent / "out"
    assert main(["run", str(survey / "survey.toml"), "-o", str(out), "--format", "csv",
                 "--no-pictures"]) == 0
    err = capsys.readouterr()
    assert "pass tolerance was not checked" in err.out + err.err
    res = list(csv.DictReader(open(out / "results.csv")))
    r5 = next(r for r in res if r["id"] == "R5")
    assert float(r5["mp_dX_mm"]) >= float(r5["m_dX_mm"]) > 0
    assert r5["T_3d"] != "" and r5["moving"] == "True"        # a 270 mm shift is moving


def test_taped_control_contradicting_geodesy_is_reported(survey, capsys):
    t = rows(survey / "taping.csv")
    for r in t[1:]:
        if r[0] == "R2":
            r[1] = "25.0"                       # geodesy says about -1.9 mm
    write(survey / "taping.csv", t)
    assert main(["run", str(survey / "survey.toml"), "-o", str(survey.parent / "o"),
                 "--format", "csv", "--no-pictures"]) == 0
    out = capsys.readouterr()
    assert "control 'R2': taped along shift 25.00 mm differs" in out.out + out.err
