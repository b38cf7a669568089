"""results.csv written a column at a time is, byte for byte, what the cell-by-cell
writer wrote: on the demo and generated surveys for every method, and on columns
made to be hard (ties, values a unit in the last place from a half, huge and tiny
numbers, text that must be quoted)."""

import csv
import io
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from profileshift import demo_survey_path
from profileshift.commands.run import load_and_reduce
from profileshift.method import table_text
from profileshift.method.results import INT_COLUMNS, Results

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
import survey_generator  # noqa: E402


def reference_text(results, decimals=4):
    """The writer as it was, one cell at a time (kept here as the reference)."""
    def fmt_float(v, d):
        if not math.isfinite(v):
            return ""
        s = f"{v:.{d}f}"
        return s[1:] if s.startswith("-") and float(s) == 0.0 else s

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    names = results.names
    w.writerow(names)
    cols = [results.columns[n] for n in names]
    fmt = []
    for n, c in zip(names, cols):
        if n in INT_COLUMNS:
            fmt.append(lambda v: str(int(v)))
        elif c.dtype.kind == "f":
            fmt.append(lambda v, d=decimals: fmt_float(v, d))
        else:
            fmt.append(str)
    for i in range(len(results)):
        w.writerow([fm(c[i]) for fm, c in zip(fmt, cols)])
    return buf.getvalue()


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    return survey_generator.write_survey(str(tmp_path_factory.mktemp("gen")), 40, seed=11)


@pytest.mark.parametrize("method", ["rigorous", "paper", "adjusted"])
def test_results_of_surveys_are_written_as_before(generated, method, monkeypatch):
    monkeypatch.setattr(table_text, "_ROWS", 97)        # rows in several blocks
    for path in (demo_survey_path(), generated):
        _, res = load_and_reduce(path, method)
        text = res.to_csv_text()
        assert text == reference_text(res)
        assert res.to_csv_bytes() == text.encode("utf-8")
        assert res.to_csv_text(2) == reference_text(res, 2)


def _hard_floats(rng, n):
    """Floats where a decimal text is hard to get right."""
    parts = [
        rng.normal(0, 1, n) * 10.0 ** rng.integers(-8, 12, n),           # any magnitude
        (rng.integers(-10 ** 6, 10 ** 6, n) + 0.5) / 10 ** 4,             # halves of 1e-4
        np.arange(-n // 2, n - n // 2) / 32.0,                            # exact ties
        rng.integers(-10 ** 8, 10 ** 8, n) / 10 ** 4,                     # 4 decimals
    ]
    ties = (rng.integers(-10 ** 6, 10 ** 6, n) + 0.5) / 10 ** 4
    parts.append(np.nextafter(ties, np.inf))                              # a unit off
    parts.append(np.nextafter(ties, -np.inf))
    special = np.array([0.0, -0.0, -1e-5, -4.9999e-5, -5e-5, 5e-5, 1e-300, -1e-300,
                        np.nan, np.inf, -np.inf, 2.0 ** 52, -2.0 ** 52, 2.0 ** 52 + 1,
                        2.0 ** 53, 1e15 + 0.5, 1e16, 1e22, -1e22, 9.2e18, 1e300, 0.00005,
                        0.00015, 0.00025, 123456789.00005, 2.675, 1.0005, -1.0005])
    v = np.concatenate(parts + [special])
    return v[rng.permutation(len(v))]


def _float32(v):
    with np.errstate(over="ignore"):
        return v.astype(np.float32)


def test_hard_columns_are_written_as_before(monkeypatch):
    rng = np.random.default_rng(7)
    monkeypatch.setattr(table_text, "_ROWS", 1000)
    v = _hard_floats(rng, 3000)
    n = len(v)
    texts = np.array(["R1", "a,b", 'say "x"', "two\nlines", "", " pad ", "Рейка", "c\rd",
                      None, 3.5, "é,é"], dtype=object)
    columns = {
        "id": np.array([f"B{i}" for i in range(n)], dtype=object),
        "x_mm": v,
        "y_mm": v[::-1].copy(),
        "small_mm": rng.normal(0, 1e-4, n),
        "f32": _float32(v),
        "n_plates": rng.integers(-5, 9, n),
        "n_rejected": rng.integers(0, 3, n).astype(float),
        "count": rng.integers(-10 ** 12, 10 ** 12, n),
        "moving": rng.random(n) < 0.5,
        "note": texts[rng.integers(0, len(texts), n)],
        "code": np.array(["A", "BB", "CCC"])[rng.integers(0, 3, n)],
    }
    res = Results(columns, {})
    for d in (4, 0, 2):
        assert res.to_csv_text(d) == reference_text(res, d)


def test_every_float_cell_is_pythons_own_text():
    rng = np.random.default_rng(8)
    v = _hard_floats(rng, 20000)
    for d in (4, 1, 0):
        m = table_text.fixed_column(v, d)
        got = [bytes(r[r != 0]).decode() for r in m]
        assert got == [table_text.fixed_cell(x, d) for x in v.tolist()]


def test_text_with_nul_goes_cell_by_cell():
    res = Results({"id": np.array(["a\0b", "c"], dtype=object), "x_mm": np.array([1.0, 2.0])},
                  {})
    assert res.to_csv_text() == reference_text(res)


def test_empty_results():
    res = Results({"id": np.array([], dtype=object), "x_mm": np.zeros(0)}, {})
    assert res.to_csv_text() == reference_text(res) == "id,x_mm\n"
