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


# ---------------------------------------------------------------------------
# values that can only be typing errors, through every output stage

STAGES = [["--format", "csv", "--no-pictures"], ["--format", "gpkg", "--no-pictures"],
          ["--format", "geojson", "--no-pictures"], ["--format", "shp", "--no-pictures"],
          ["--format", "csv"], ["--format", "csv,gpkg", "--method", "adjusted"],
          ["--format", "csv", "--method", "paper"]]


def _cell(path, row, column, value):
    t = rows(path)
    t[row][t[0].index(column)] = value
    write(path, t)


def _every_plate_of(path, bid, column, value):
    t = rows(path)
    j, k = t[0].index("id"), t[0].index(column)
    for r in t[1:]:
        if r[j] == bid:
            r[k] = value
    write(path, t)


def _swap_E_N(path, row):
    t = rows(path)
    e, n = t[0].index("E_m"), t[0].index("N_m")
    t[row][e], t[row][n] = t[row][n], t[row][e]
    write(path, t)


def _behind_the_camera(path):
    # R3 (A1, station R1 at row 2) mirrored through R1: 40 m behind the camera
    t = rows(path)
    e, n = t[0].index("E_m"), t[0].index("N_m")
    r1, r3 = t[1], t[3]
    for c in (e, n):
        r3[c] = f"{2 * float(r1[c]) - float(r3[c]):.3f}"
    write(path, t)


IMPLAUSIBLE = [
    ("E 1e308", lambda s: _cell(s / "benchmarks.csv", 3, "E_m", "1e308"),
     ("benchmarks.csv", "row 4", "column E_m", "fits no projected CRS")),
    ("pseudo-parallax 250 mm on every plate", lambda s: _every_plate_of(
        s / "parallaxes.csv", "R4", "px_mm", "250.0"),
     ("parallaxes.csv", "column px_mm", "off the current plate")),
    ("x off the plate", lambda s: _cell(s / "parallaxes.csv", 40, "x_mm", "120.0"),
     ("parallaxes.csv", "row 41", "column x_mm", "off the plate")),
    ("pz off the plate", lambda s: _cell(s / "parallaxes.csv", 41, "pz_mm", "-180.0"),
     ("parallaxes.csv", "row 42", "column pz_mm", "off the current plate")),
    ("px larger than the plate (x empty)", lambda s: (
        _cell(s / "parallaxes.csv", 42, "x_mm", ""),
        _cell(s / "parallaxes.csv", 42, "px_mm", "190.0")),
     ("parallaxes.csv", "row 43", "column px_mm", "larger than the 180 x 130 mm plate")),
    ("H 1e308", lambda s: _cell(s / "benchmarks.csv", 5, "H_m", "1e308"),
     ("benchmarks.csv", "row 6", "column H_m", "off the Earth's surface")),
    ("E and N swapped", lambda s: _swap_E_N(s / "benchmarks.csv", 6),
     ("benchmarks.csv", "row 7", "column E_m", "outside the area of use of EPSG:32635")),
    ("E 5e7 (no place on Earth)", lambda s: _cell(s / "benchmarks.csv", 7, "E_m", "5e7"),
     ("benchmarks.csv", "row 8", "column E_m", "no place on Earth")),
    ("a geodetic shift of 10 km", lambda s: _cell(s / "geodetic.csv", 2, "dN_mm", "1e7"),
     ("geodetic.csv", "row 3", "column dN_mm", "beyond any plate")),
    ("a geodetic standard error of 0", lambda s: _cell(s / "geodetic.csv", 3, "m_H_mm", "0"),
     ("geodetic.csv", "row 4", "column m_H_mm", "standard error of 0")),
    ("a taping standard error of 0", lambda s: _cell(s / "taping.csv", 4, "m_along_mm", "0.0"),
     ("taping.csv", "row 5", "column m_along_mm", "standard error of 0")),
    ("a geodetic standard error of 1e300 mm (overflowed)", lambda s: _cell(
        s / "geodetic.csv", 3, "m_plan_mm", "1e300"),
     ("geodetic.csv", "row 4", "column m_plan_mm", "standard error of 1e+300 mm")),
    ("a taping standard error of 1e15 mm", lambda s: _cell(
        s / "taping.csv", 4, "m_along_mm", "1e15"),
     ("taping.csv", "row 5", "column m_along_mm", "beyond any plate")),
    ("a taped shift of 5 km", lambda s: _cell(s / "taping.csv", 2, "d_along_mm", "5e6"),
     ("taping.csv", "row 3", "column d_along_mm", "beyond any plate")),
    ("grid_scale 0", lambda s: edit_toml(s / "survey.toml", 'method = "rigorous"',
                                         'method = "rigorous"\ngrid_scale = 0'),
     ("survey.toml", "options[0].grid_scale", "within 1 % of 1")),
    ("a plate format of one number", lambda s: edit_toml(
        s / "survey.toml", "focal_length_mm = 190.0",
        "focal_length_mm = 190.0\nplate_format_mm = [180]"),
     ("survey.toml", "camera[0].plate_format_mm", "width and height")),
    ("a benchmark behind the camera", lambda s: _behind_the_camera(s / "benchmarks.csv"),
     ("benchmarks.csv", "row 4", "column E_m", "behind")),
]


@pytest.mark.parametrize("what,damage,expect", IMPLAUSIBLE, ids=[c[0] for c in IMPLAUSIBLE])
def test_implausible_values_refused_by_every_output_stage(survey, capsys, what, damage,
                                                          expect):
    damage(survey)
    out = survey.parent / "out"
    messages = set()
    for stage in STAGES:
        status = main(["run", str(survey / "survey.toml"), "-o", str(out)] + stage)
        err = capsys.readouterr().err.strip()
        assert status == 2, (stage, err)
        assert len(err.splitlines()) == 1 and "Traceback" not in err, (stage, err)
        for e in expect:
            assert e in err, (stage, e, err)
        assert not out.exists() or not any(out.iterdir()), ("written", stage)
        messages.add(err)
    assert len(messages) == 1, messages       # the same line whatever is written


def test_implausible_value_in_a_process_exits_2_without_traceback(survey):
    _cell(survey / "benchmarks.csv", 3, "E_m", "1e308")
    p = subprocess.run([sys.executable, "-m", "profileshift", "run", str(survey / "survey.toml"),
                        "-o", str(survey.parent / "out")], capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "Traceback" not in p.stderr
    assert "benchmarks.csv, row 4, column E_m" in p.stderr


def test_the_plate_format_sets_the_bound(survey, capsys):
    """x of 85 mm fits the default 180 mm plate, not a declared 150 mm one."""
    _cell(survey / "parallaxes.csv", 40, "x_mm", "85.0")
    assert main(["run", str(survey / "survey.toml"), "-o", str(survey.parent / "ok"),
                 "--format", "csv", "--no-pictures", "-q"]) == 0
    edit_toml(survey / "survey.toml", "focal_length_mm = 190.0",
              "focal_length_mm = 190.0\nplate_format_mm = [150, 130]")
    run_bad(survey, capsys, "parallaxes.csv", "row 41", "column x_mm", "80 mm",
            "150 x 130 mm plate")


# ---------------------------------------------------------------------------
# TOML values of the wrong type or not finite, and sections of the wrong shape

@pytest.mark.parametrize("old,new,expect", [
    ("focal_length_mm = 190.0", "focal_length_mm = inf", ("line 10", "camera[0].focal_length_mm",
                                                          "got inf")),
    ("focal_length_mm = 190.0", "focal_length_mm = 1e309", ("camera[0].focal_length_mm",
                                                            "1 to 5000 mm")),
    ("focal_length_mm = 190.0", "focal_length_mm = 1e-300", ("camera[0].focal_length_mm",)),
    ("instrument_height_m = 1.45", "instrument_height_m = 1" + "0" * 400,   # OverflowError
     ("line 22", "alignment[0].instrument_height_m", "got inf")),
    ("pass_tolerance_mm = 0.015", "pass_tolerance_mm = -1" + "0" * 400,
     ("options[0].pass_tolerance_mm", "got -inf")),
    ("pass_tolerance_mm = 0.015", "pass_tolerance_mm = inf",
     ("options[0].pass_tolerance_mm", "finite")),
    ('name = "Example landslide, profile line P1"', 'name = ["P1"]',
     ("line 2", "key name", "expected a string")),
    ('name = "Example landslide, profile line P1"', "name = 1.0", ("key name", "got 1.0")),
    ('[[alignment]]', '[[profile]]\nid = "P1"\n\n[[alignment]]',
     ("line 17", "profile[1].id", "duplicate profile id 'P1'")),
])
def test_toml_values_refused(survey, capsys, old, new, expect):
    edit_toml(survey / "survey.toml", old, new)
    run_bad(survey, capsys, "survey.toml", *expect)


@pytest.mark.parametrize("line,section,expect", [
    ("alignment = [1, 2]", None, ("line 1", "alignment[0]", "[[alignment]] table")),
    ("profile = ['P1']", '[[profile]]\nid = "P1"\ncommon_line = ["R1", "R12"]',
     ("line 1", "profile[0]", "[[profile]] table")),
    ("options = 1", '[options]\npass_tolerance_mm = 0.015\nmethod = "rigorous"',
     ("line 1", "key options", "section [options]")),
])
def test_toml_sections_of_the_wrong_shape(survey, capsys, line, section, expect):
    p = survey / "survey.toml"
    text = p.read_text()
    if section is None:             # the [[alignment]] tables replaced by the line
        text = text.split("[[alignment]]")[0] + "[tables]" + text.split("[tables]")[1]
    else:
        text = text.replace(section, "")
    p.write_text(line + "\n" + text)
    run_bad(survey, capsys, "survey.toml", *expect)


def test_toml_with_a_byte_order_mark_is_read(survey, capsys):
    p = survey / "survey.toml"
    p.write_bytes(b"\xef\xbb\xbf" + p.read_bytes())
    assert main(["check", str(p)]) == 0, capsys.readouterr().err


# ---------------------------------------------------------------------------
# CSV text that reads as something else than it says

def _bytes(path, fn):
    path.write_bytes(fn(path.read_bytes()))


@pytest.mark.parametrize("table,damage,expect", [
    ("geodetic.csv", lambda b: b.replace(b"R7", b'"R7', 1),
     ("geodetic.csv", "row 4", "quote opened here is never closed")),
    ("benchmarks.csv", lambda b: b.replace(b"R7", b'"R7', 1),
     ("benchmarks.csv", "row 8", "never closed")),
    ("taping.csv", lambda b: b.replace(b",", b";"),
     ("taping.csv", "row 1", "comma-separated", "';'")),
    ("taping.csv", lambda b: b.replace(b",", b";").replace(b".", b","),   # 3 cells in row 2
     ("taping.csv", "row 1", "comma-separated", "';'")),
    ("taping.csv", lambda b: b"\n" + b, ("taping.csv", "row 1", "the first row is empty")),
    ("parallaxes.csv", lambda b: b.replace(b"\n", b",id\n", 1).replace(b"\n", b",X\n")
     .replace(b",id,X\n", b",id\n", 1), ("parallaxes.csv", "row 1", "column id", "twice")),
    ("parallaxes.csv", lambda b: b.replace(b"A1,1,R7,F,-0.001", b"A1,99999999999999999999,R7,F,"
                                           b"-0.001", 1),
     ("parallaxes.csv", "row 2", "column plate", "whole number")),
])
def test_csv_text_refused_where_it_is(survey, capsys, table, damage, expect):
    _bytes(survey / table, damage)
    run_bad(survey, capsys, *expect)


def test_a_cell_with_line_breaks_is_quoted_on_one_line(survey, capsys):
    edit_toml(survey / "survey.toml", 'target = "R7"', 'target = "R7\\nR8"')
    err = run_bad(survey, capsys, "survey.toml", "alignment[0].target")
    assert "'R7\\nR8'" in err


def test_an_option_that_does_not_parse_is_one_line(survey, capsys):
    with pytest.raises(SystemExit) as e:
        main(["run", str(survey / "survey.toml"), "-o", str(survey.parent / "out"),
              "--alpha", "x"])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and len(err.splitlines()) == 1, err
    assert "--alpha" in err and "'x'" in err


@pytest.mark.parametrize("name", ["fid", "geom", "ID"])
def test_an_extra_column_named_as_a_field_is_left_out_with_a_warning(survey, capsys, name):
    """An extra benchmarks column named like a result column but for case, or like the
    GeoPackage's own fid and geometry: it was a pyogrio FieldError traceback."""
    t = rows(survey / "benchmarks.csv")
    write(survey / "benchmarks.csv", [t[0] + [name]] + [r + ["x"] for r in t[1:]])
    out = survey.parent / "out"
    assert main(["run", str(survey / "survey.toml"), "-o", str(out), "--no-pictures"]) == 0
    said = capsys.readouterr().out
    assert f"warning: benchmarks column '{name}' is not carried" in said
    assert (out / "results.gpkg").stat().st_size > 0
    assert name not in rows(out / "results.csv")[0]


def test_a_table_that_is_a_folder_is_named_so(survey, capsys):
    (survey / "taping.csv").unlink()
    (survey / "taping.csv").mkdir()
    run_bad(survey, capsys, "survey.toml", "tables[0].taping", "'taping.csv' is a folder")


def _geodetic_only(survey, keep):
    """The demo without its alignments: the benchmarks ``keep(rows)`` with a shift."""
    p = survey / "survey.toml"
    t = p.read_text()
    t = t.split("[[alignment]]")[0] + "[tables]" + t.split("[tables]")[1]
    p.write_text(t.replace('taping = "taping.csv"\n', "").replace(
        'parallaxes = "parallaxes.csv"\n', ""))
    b, g = rows(survey / "benchmarks.csv"), rows(survey / "geodetic.csv")
    shifted = {r[0] for r in g[1:]}
    write(survey / "benchmarks.csv",
          [b[0]] + keep([r[:2] + [""] + r[3:] for r in b[1:] if r[0] in shifted]))


@pytest.mark.parametrize("command", ["run", "epochs"])
def test_a_common_line_of_no_length_is_refused(survey, capsys, command):
    """Every benchmark of the profile at one point: 'epochs' divided by the length."""
    _geodetic_only(survey, lambda r: [x[:3] + r[0][3:] for x in r])
    out = survey.parent / "out"
    assert main([command, str(survey / "survey.toml"), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "line 14, key profile[0].common_line: the common line R1 -> R12" in err, err
    assert not out.exists() or not any(out.iterdir())


def test_a_profile_of_one_benchmark_needs_a_common_line(survey, capsys):
    _geodetic_only(survey, lambda r: r[:1])
    edit_toml(survey / "survey.toml", 'common_line = ["R1", "R12"]\n', "")
    run_bad(survey, capsys, "survey.toml", "line 13", "profile[0].id", "one benchmark, 'R1'")


def test_a_survey_of_geodetic_shifts_only_with_none_is_refused(survey, capsys):
    """geodetic.csv of a header only, no alignments: it wrote results of empty shifts."""
    _geodetic_only(survey, lambda r: r)
    write(survey / "geodetic.csv", rows(survey / "geodetic.csv")[:1])
    run_bad(survey, capsys, "geodetic.csv, row 2: the table has no rows")
