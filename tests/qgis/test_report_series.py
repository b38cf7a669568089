"""The report algorithm (profileshift:report) in real QGIS on many series and on a
survey measured from images: its report.html has the tables, the headings and the
figures (by caption) of ``profileshift report`` (the venv's CLI, run on the same
files), the Qt PDF shows every page; a broken survey file is one line and writes
nothing."""

import html.parser
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from qgis.core import QgsProcessingException

from demo_layers import core
from epochs_data import demo_epochs_dir, run_cli


def demo_images_dir():
    return Path(core().__file__).parent / "data" / "demo_images"


class Page(html.parser.HTMLParser):
    """A report page: its tables ({class, rows of cell texts, row classes}), its
    headings and its figures' captions (``alt`` of every image)."""

    def __init__(self, text):
        super().__init__()
        self.tables, self.headings, self.figures = [], [], []
        self.row = self.cell = self.heading = None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self.tables.append(dict(cls=a.get("class", ""), rows=[], row_cls=[]))
        elif tag == "tr" and self.tables:
            self.row = []
            self.tables[-1]["row_cls"].append(a.get("class", ""))
        elif tag in ("td", "th") and self.row is not None:
            self.cell = ""
        elif tag in ("h1", "h2"):
            self.heading = ""
        elif tag == "img":
            self.figures.append(a.get("alt", ""))

    def handle_data(self, data):
        if self.cell is not None:
            self.cell += data
        if self.heading is not None:
            self.heading += data

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self.cell is not None:
            self.row.append(self.cell.strip())
            self.cell = None
        elif tag == "tr" and self.row is not None:
            self.tables[-1]["rows"].append(self.row)
            self.row = None
        elif tag in ("h1", "h2") and self.heading is not None:
            self.headings.append(self.heading.strip())
            self.heading = None

    def content(self):
        """What must agree between the CLI and QGIS: every table but the options (the
        last key-value table) with the software row of the title block left out, the
        headings and the figures."""
        kv = [t for t in self.tables if t["cls"] == "kv"]
        tables = []
        for t in self.tables:
            if t is kv[-1]:
                continue
            rows = [r for r in t["rows"] if not (t["cls"] == "kv" and r[0] == "software")]
            tables.append((t["cls"], rows, t["row_cls"] if t["cls"] != "kv" else None))
        return tables, self.headings, self.figures


def _page(path):
    return Page(Path(path).read_text(encoding="utf-8"))


def _cli_report(survey, out):
    run_cli("report", survey, "-o", out, "-q", "--format", "html")
    return _page(Path(out) / "report.html")


def _qgis_report(run_algorithm, survey, folder):
    html, pdf = folder / "report.html", folder / "report.pdf"
    out = run_algorithm("report", {"SURVEY": str(survey), "METHOD": 0, "ALPHA": 0.05,
                                   "OUTPUT_HTML": str(html), "OUTPUT_PDF": str(pdf)})
    assert out["OUTPUT_HTML"] == str(html) and out["OUTPUT_PDF"] == str(pdf)
    return _page(html), pdf


def _assert_same_content(got, want):
    gt, gh, gf = got.content()
    wt, wh, wf = want.content()
    assert gh == wh
    assert gf == wf
    assert [t[0] for t in gt] == [t[0] for t in wt]
    for g, w in zip(gt, wt):
        assert g == w, g[0]


def _pdf_pages_show_something(pdf, folder, words):
    if shutil.which("pdftoppm") is None:
        pytest.skip("poppler-utils is not installed")
    subprocess.run(["pdftoppm", "-r", "30", "-png", str(pdf), str(folder / "p")], check=True)
    pages = sorted(folder.glob("p-*.png"))
    assert len(pages) >= 3
    from qgis.PyQt.QtGui import QImage
    for p in pages:
        img = QImage(str(p))
        ink = sum(1 for y in range(0, img.height(), 3) for x in range(0, img.width(), 3)
                  if img.pixelColor(x, y).lightness() < 230)
        assert ink > 50, p
    text = subprocess.run(["pdftotext", str(pdf), "-"], capture_output=True, text=True).stdout
    assert all(w in text for w in words), [w for w in words if w not in text]


def test_many_series_report_equals_the_cli(run_algorithm, tmp_path):
    survey = demo_epochs_dir() / "survey.toml"
    want = _cli_report(survey, tmp_path / "cli")
    got, pdf = _qgis_report(run_algorithm, survey, tmp_path)
    _assert_same_content(got, want)
    velocities = [t for t in got.tables if t["cls"] == "velocities"]
    assert len(velocities) == 1 and len(velocities[0]["rows"]) == 13    # header + 12
    assert "Many series: history and velocities" in got.headings
    assert sum(f.endswith("cumulative shifts since the reference epoch")
               for f in got.figures) == 1
    kv = {r[0]: r[1] for r in got.tables[0]["rows"]}
    assert kv["map, sections, tables"].startswith("S1 \u2192 S4 (1977-10-05 \u2192 1979-04-18)")
    assert kv["software"].endswith("(QGIS plugin)")
    _pdf_pages_show_something(pdf, tmp_path, ["Velocities", "R12", "history"])


def test_image_survey_report_equals_the_cli_with_its_worst_chips(run_algorithm, tmp_path):
    survey = demo_images_dir() / "survey.toml"
    want = _cli_report(survey, tmp_path / "cli")
    got, _ = _qgis_report(run_algorithm, survey, tmp_path)
    _assert_same_content(got, want)
    chips = [t for t in got.tables if t["cls"] == "chips"]
    assert len(chips) == 1 and len(chips[0]["rows"]) == 7                # header + 6
    assert sum(", A1 plate " in f for f in got.figures) == 6


def _broken_series(folder):
    """The many-series demo with a bad cell in its geodetic table (row 3)."""
    shutil.copytree(demo_epochs_dir(), folder)
    path = folder / "geodetic.csv"
    lines = path.read_text(encoding="utf-8").splitlines()
    cells = lines[2].split(",")
    cells[1] = "1,5x"
    lines[2] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return folder / "survey.toml"


@pytest.mark.parametrize("case", ["bad cell", "bad toml"])
def test_a_broken_survey_file_is_one_line_and_writes_nothing(run_algorithm, tmp_path, case):
    if case == "bad cell":
        survey, name = _broken_series(tmp_path / "survey"), "geodetic.csv"
    else:
        survey, name = tmp_path / "survey.toml", "survey.toml"
        text = (demo_epochs_dir() / "survey.toml").read_text(encoding="utf-8")
        survey.write_text(text.replace('reference_epoch = "S1"', 'reference_epoch = "S1'),
                          encoding="utf-8")
    html, pdf = tmp_path / "report.html", tmp_path / "report.pdf"
    with pytest.raises(QgsProcessingException) as e:
        run_algorithm("report", {"SURVEY": str(survey), "OUTPUT_HTML": str(html),
                                 "OUTPUT_PDF": str(pdf)})
    msg = str(e.value)
    assert "\n" not in msg and name in msg, msg
    if case == "bad cell":
        assert re.search(r"row \d+", msg), msg
    assert not html.exists() and not pdf.exists()
