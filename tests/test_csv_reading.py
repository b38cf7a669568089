"""The fast CSV route gives what the careful reader gives: the same header, row
numbers, typed columns and the same one-line messages, on clean tables and on
every kind of damage; and it is the route taken for clean tables."""

import random

import numpy as np
import pytest

from profileshift.input import tables as T
from profileshift.input.errors import SurveyError
from profileshift.input.tables import read_csv_table

NUMBERS = {"plate", "x_mm", "px_mm", "E_m"}
HEADER = "alignment,plate,id,pass,x_mm,px_mm,note"


def _plain(v):
    """Values as comparable Python objects (floats bit for bit)."""
    if isinstance(v, tuple):
        return tuple(_plain(x) for x in v)
    if isinstance(v, np.ndarray):
        return (v.dtype.kind, v.tolist() if v.dtype.kind != "f" else
                [("nan" if np.isnan(x) else x.hex()) for x in v.tolist()])
    return v


def _outcome(fn):
    try:
        return ("ok", _plain(fn()))
    except SurveyError as e:
        return ("error", str(e), e.row, e.column)


def _everything(table):
    """Every typed access of every column (and of a missing one)."""
    out = [table.header, list(table.row_numbers), len(table), table.rows]
    for h in table.header + ["missing"]:
        for req in (True, False):
            out.append(_outcome(lambda: table.strings(h, req)))
            out.append(_outcome(lambda: table.factorized(h, req)))
        for kw in ({}, {"allow_empty": True}, {"required": False}):
            out.append(_outcome(lambda: table.floats(h, **kw)))
        out.append(_outcome(lambda: table.ints(h)))
        if h != "missing":
            out.append(_outcome(lambda: table.raw(h)))
    out.append({k: v.tolist() for k, v in table.extra_columns({"id"}).items()})
    return out


def _compare(path, numbers=NUMBERS):
    """The careful reader's outcome (a table's every access, or its error)
    and the fast route's."""
    def read(fn):
        try:
            return ("table", _everything(fn()))
        except SurveyError as e:
            return ("error", str(e))
    careful = read(lambda: T._read_careful(path, "t.csv"))
    fast = read(lambda: read_csv_table(path, "t.csv", numbers=numbers))
    assert fast == careful


def _clean_rows(n, rng):
    rows = []
    for i in range(n):
        rows.append([f"A{i // 40}", str(1 + (i // 8) % 8), f"R{i % 13}", "FB"[i % 2],
                     f"{rng.uniform(-80, 80):.3f}", f"{rng.uniform(-5, 5):.4f}",
                     ["", "ok", "Рейка 1", " x "][i % 4]])
    return rows


def _write(path, header, rows, end="\n", bom=False):
    text = end.join([header] + [",".join(r) for r in rows]) + end
    path.write_bytes((b"\xef\xbb\xbf" if bom else b"") + text.encode("utf-8"))


def test_clean_tables_take_the_fast_route_and_read_the_same(tmp_path, monkeypatch):
    rng = random.Random(1)
    for n, end, bom in ((0, "\n", False), (1, "\n", False), (500, "\n", True),
                        (3000, "\r\n", False)):
        p = tmp_path / f"t{n}.csv"
        _write(p, HEADER, _clean_rows(n, rng), end, bom)
        t = read_csv_table(p, "t.csv", numbers=NUMBERS)
        assert isinstance(t, T._CsvTable), (n, end)
        _compare(p)
    # blocks smaller than the table, text wider than the first rows said
    monkeypatch.setattr(T, "_ROWS", 7)
    monkeypatch.setattr(T, "_SCAN", 100)
    monkeypatch.setattr(T, "_SAMPLE", 64)
    rows = _clean_rows(400, rng)
    rows[350][2] = "a-much-longer-benchmark-id-than-any-before-it"
    p = tmp_path / "blocks.csv"
    _write(p, HEADER, rows)
    assert isinstance(read_csv_table(p, "t.csv", numbers=NUMBERS), T._CsvTable)
    _compare(p)


def test_empty_number_cells_stay_on_the_fast_route(tmp_path, monkeypatch):
    monkeypatch.setattr(T, "_SAMPLE", 128)      # the empty cells come after the sample
    rows = _clean_rows(300, random.Random(2))
    for i in (5, 250, 299):
        rows[i][4] = ""
    p = tmp_path / "e.csv"
    _write(p, HEADER, rows)
    t = read_csv_table(p, "t.csv", numbers=NUMBERS)
    assert isinstance(t, T._CsvTable)
    assert np.isnan(t.floats("x_mm", allow_empty=True)[[5, 250, 299]]).all()
    with pytest.raises(SurveyError, match="row 7, column x_mm: expected a number, found an "
                                          "empty cell"):
        t.floats("x_mm")
    _compare(p)


DAMAGE = [
    ("a number with a comma", lambda r: r[3].__setitem__(5, "1,25")),
    ("a letter for a digit", lambda r: r[3].__setitem__(5, "l.25")),
    ("underscores (Python reads them)", lambda r: r[3].__setitem__(5, "1_000.5")),
    ("a number among spaces", lambda r: r[3].__setitem__(5, "  2.5  ")),
    ("inf", lambda r: r[3].__setitem__(5, "inf")),
    ("nan", lambda r: r[3].__setitem__(5, "nan")),
    ("1e308", lambda r: r[3].__setitem__(4, "1e308")),
    ("1e400", lambda r: r[3].__setitem__(4, "1e400")),
    ("a half plate", lambda r: r[3].__setitem__(1, "2.5")),
    ("a plate 3.0", lambda r: r[3].__setitem__(1, "3.0")),
    ("an empty plate", lambda r: r[3].__setitem__(1, "")),
    ("a blank id", lambda r: r[3].__setitem__(2, "   ")),
    ("unicode digits", lambda r: r[3].__setitem__(5, "١٢")),
    ("a quoted cell", lambda r: r[3].__setitem__(2, '"R1"')),
    ("a quoted comma", lambda r: r[3].__setitem__(6, '"a, b"')),
    ("a short row", lambda r: r.__setitem__(3, r[3][:5])),
    ("a long row", lambda r: r[3].append("extra")),
    ("a blank row", lambda r: r.insert(3, [""] * 7)),
    ("a row of spaces", lambda r: r.insert(3, ["  "] * 7)),
    ("an empty line", lambda r: r.insert(3, [])),
    ("blank lines at the end", lambda r: r.extend([[], [], ["   "]])),
    ("a NUL byte", lambda r: r[3].__setitem__(6, "a\0b")),
    ("a carriage return inside", lambda r: r[3].__setitem__(6, "a\rb")),
]


@pytest.mark.parametrize("what,damage", DAMAGE, ids=[d[0] for d in DAMAGE])
def test_damaged_tables_read_as_the_careful_reader_reads_them(tmp_path, what, damage):
    rows = _clean_rows(40, random.Random(3))
    damage(rows)
    p = tmp_path / "d.csv"
    _write(p, HEADER, rows)
    _compare(p)


def test_bytes_that_are_not_utf8_and_files_that_are_not_tables(tmp_path):
    rows = _clean_rows(20, random.Random(4))
    p = tmp_path / "l1.csv"
    _write(p, HEADER, rows)
    p.write_bytes(p.read_bytes().replace("Рейка".encode(), b"\xd0Reika"))
    _compare(p)
    for text in (b"", b"\n\n", b"\xef\xbb\xbf", b"id\n", b" \nid,x\n1,2\n", b"id,x_mm\n1,2"):
        q = tmp_path / "odd.csv"
        q.write_bytes(text)
        _compare(q, numbers={"x_mm"})


def test_text_only_tables_and_any_column_as_text(tmp_path):
    rows = _clean_rows(60, random.Random(5))
    p = tmp_path / "t.csv"
    _write(p, HEADER, rows)
    _compare(p, numbers=set())
    rows.insert(10, [",,"] * 0 + [""] * 7)
    _write(p, HEADER, rows)
    _compare(p, numbers=set())


def test_random_damage(tmp_path):
    """Random cells replaced by random junk: the same outcome, every time."""
    rng = random.Random(6)
    junk = ["", " ", "1e5", "-0", "+.5", "5.", ".", "-", "1e", "0x10", "1.5.3", "—", "NaN",
            "Infinity", "1 5", "\t3", "3\t", "1e-400", "9" * 30, "0.1e1", "R1", "Å", "'"]
    for k in range(40):
        rows = _clean_rows(30, rng)
        for _ in range(rng.randint(1, 3)):
            rows[rng.randrange(30)][rng.randrange(7)] = rng.choice(junk)
        p = tmp_path / f"r{k}.csv"
        _write(p, HEADER, rows, rng.choice(["\n", "\r\n"]))
        _compare(p)


def test_a_whole_run_gives_the_same_results_either_way(tmp_path, monkeypatch):
    """results.csv of the demo and of a generated survey (with empty image
    coordinates): the fast route, then the careful reader alone, byte for byte."""
    import sys
    from pathlib import Path

    from profileshift import demo_survey_path
    from profileshift.commands.run import load_and_reduce
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
    import survey_generator
    gen = survey_generator.write_survey(str(tmp_path / "g"), 25, seed=4, empty_xz=0.2)
    for path in (demo_survey_path(), gen):
        for method in ("rigorous", "adjusted"):
            fast = load_and_reduce(path, method)[1].to_csv_bytes()
            with monkeypatch.context() as m:
                m.setattr(T, "_read_fast", lambda *a: None)
                careful = load_and_reduce(path, method)[1].to_csv_bytes()
            assert fast == careful, (path, method)
    # and the fast route was the one taken
    from profileshift.input.survey import read_survey
    seen = []
    real = T._read_fast
    monkeypatch.setattr(T, "_read_fast", lambda *a: seen.append(real(*a)) or seen[-1])
    read_survey(gen)
    assert len(seen) == 4 and all(isinstance(t, T._CsvTable) for t in seen)
