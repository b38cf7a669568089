"""``profileshift report``: report.html opened in headless Chromium (screenshot not
blank, no network request), report.pdf through poppler (page count, no blank page),
and every benchmark of the demo in the tables at the printed precision, checked
against results.csv of a separate ``profileshift run``."""

import csv
import html.parser
import math
import re
import shutil
import socket
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest

from profileshift import demo_epochs_path, demo_survey_path
from profileshift.commands.main import main

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
PDFTOPPM = shutil.which("pdftoppm")
need_chromium = pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not "
                                   "installed (bash run.sh test installs it)")
need_poppler = pytest.mark.skipif(PDFTOPPM is None, reason="poppler-utils is not installed "
                                  "(bash run.sh test installs it)")


@pytest.fixture(scope="module")
def demo_report(tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    assert main(["run", demo_survey_path(), "-o", str(d / "run"), "-q", "--format", "csv",
                 "--no-pictures"]) == 0
    assert main(["report", demo_survey_path(), "-o", str(d / "rep"), "-q"]) == 0
    return d


class Tables(html.parser.HTMLParser):
    """The tables of a page: {class: [rows of cell texts]} plus the row classes."""

    def __init__(self):
        super().__init__()
        self.tables, self.stack, self.row, self.cell = [], [], None, None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self.tables.append(dict(cls=a.get("class", ""), rows=[], row_cls=[]))
        elif tag == "tr" and self.tables:
            self.row = []
            self.tables[-1]["row_cls"].append(a.get("class", ""))
        elif tag in ("td", "th") and self.row is not None:
            self.cell = ""

    def handle_data(self, data):
        if self.cell is not None:
            self.cell += data

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self.cell is not None:
            self.row.append(self.cell.strip())
            self.cell = None
        elif tag == "tr" and self.row is not None:
            self.tables[-1]["rows"].append(self.row)
            self.row = None


def _tables(path, cls):
    p = Tables()
    p.feed(Path(path).read_text(encoding="utf-8"))
    return [t for t in p.tables if t["cls"] == cls]


def _decimals(s):
    return len(s.split(".")[1]) if "." in s else 0


CSV_OF = {"chainage (m)": "chainage_m", "across (mm)": "d_across_common_mm",
          "along (mm)": "d_along_common_mm", "vertical (mm)": "dH_mm",
          "\u03c3 vertical (mm)": "m_dH_mm", "horizontal (mm)": "d_horizontal_mm",
          "azimuth (\u00b0)": "azimuth_deg", "test T": "T_3d", "p": "p_3d"}


def test_every_benchmark_in_the_tables_at_the_printed_precision(demo_report):
    rows = {r["id"]: r for r in csv.DictReader(open(demo_report / "run" / "results.csv"))}
    seen = {}
    for t in _tables(demo_report / "rep" / "report.html", "benchmarks"):
        head = t["rows"][0]
        for cells, cls in zip(t["rows"][1:], t["row_cls"][1:]):
            r = dict(zip(head, cells))
            seen[r["id"]] = r
            want = rows[r["id"]]
            assert r["role"] == want["role"]
            assert r["moving"] == ("yes" if want["moving"] == "True" else "no")
            assert ("moving" in cls) == (want["moving"] == "True")   # marked rows
            for h, col in CSV_OF.items():
                d = _decimals(r[h])
                # printed at d decimals from a value that results.csv holds at 4
                assert abs(float(r[h]) - float(want[col])) <= 0.5 * 10 ** -d + 0.5e-4 + 1e-9, \
                    (r["id"], h, r[h], want[col])
            # the across/along errors are the map covariance turned to the common line:
            # their squares add up to its trace (rotation invariant)
            sa, sl = float(r["\u03c3 across (mm)"]), float(r["\u03c3 along (mm)"])
            tr = float(want["cov_EE_mm2"]) + float(want["cov_NN_mm2"])
            assert abs(sa * sa + sl * sl - tr) <= 2 * (sa + sl) * 0.005 + 1e-3 + 1e-3 * tr
    assert set(seen) == set(rows)


def test_pdf_has_every_benchmark_and_no_blank_page(demo_report, tmp_path):
    if PDFTOPPM is None:
        pytest.skip("poppler-utils is not installed (bash run.sh test installs it)")
    pdf = demo_report / "rep" / "report.pdf"
    text = subprocess.run(["pdftotext", "-layout", str(pdf), "-"], capture_output=True,
                          text=True, check=True).stdout
    ids = [r["id"] for r in csv.DictReader(open(demo_report / "run" / "results.csv"))]
    for bid in ids:
        assert re.search(rf"(?m)^\s*{bid}\s+(station|target|control|benchmark|geodetic)\b",
                         text), bid
    pages = _pages(pdf, tmp_path)
    # title + summary + map, the profile, the diagnostics and lineage
    assert len(pages) == 3
    for p in pages:
        assert _ink(p) > 0.01, p


def _pages(pdf, folder):
    subprocess.run([PDFTOPPM, "-r", "40", "-png", str(pdf), str(folder / "page")], check=True)
    return sorted(folder.glob("page*.png"))


def _ink(png):
    """Fraction of the pixels that are not white."""
    from PIL import Image
    a = np.asarray(Image.open(png).convert("L"), float)
    return float(np.mean(a < 235))


@need_poppler
def test_many_series_report_has_the_history_and_velocities(tmp_path):
    out = tmp_path / "rep"
    assert main(["report", demo_epochs_path(), "-o", str(out), "-q"]) == 0
    v = _tables(out / "report.html", "velocities")
    assert len(v) == 1 and len(v[0]["rows"]) == 13          # header + 12 benchmarks
    pages = _pages(out / "report.pdf", tmp_path)
    assert len(pages) >= 4 and all(_ink(p) > 0.01 for p in pages)


EXTERNAL = re.compile(r"""(?:src|href)\s*=\s*["'](?!data:|#)([^"']+)"""
                      r"""|url\(\s*["']?(?!data:)([^)"']+)""", re.I)


def test_html_refers_to_nothing_outside(demo_report):
    text = (demo_report / "rep" / "report.html").read_text(encoding="utf-8")
    assert EXTERNAL.findall(text) == []
    assert "<script" not in text and "<link" not in text and "@import" not in text
    assert text.count("data:image/png;base64,") == 2        # the map and the profile
    # the checker does find an outside reference
    assert EXTERNAL.findall('<img src="http://example.invalid/a.png">')


class LoggingProxy:
    """An HTTP proxy on the loopback that answers nothing and logs every request
    (its request line and headers)."""

    def __init__(self):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(16)
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.requests, self.stop = [], False
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self):
        while not self.stop:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            with conn:
                conn.settimeout(1.0)
                try:
                    self.requests.append(conn.recv(8192).decode("latin-1"))
                    conn.sendall(b"HTTP/1.1 404 Not Found\r\nContent-Length: 0\r\n\r\n")
                except OSError:
                    self.requests.append("(connection)")

    def close(self):
        self.stop = True
        self.thread.join(2)
        self.sock.close()


#: the browser's own services (time, component updates, accounts): Chromium asks them
#: itself whatever the page.  A page's reference to them would go unseen here, but not
#: by the static check above (test_html_refers_to_nothing_outside).
BROWSER_SERVICES = re.compile(r"(^|\.)(google\.com|googleapis\.com|gstatic\.com|gvt1\.com)$",
                              re.I)


def page_requests(requests):
    """The request lines of everything but the browser's own services."""
    out = []
    for r in requests:
        line = r.split("\r\n", 1)[0]
        m = re.search(r"(?im)^host:\s*([^:\s]+)", r)
        if not (m and BROWSER_SERVICES.search(m.group(1))):
            out.append(line)
    return out


def _screenshot(page, png, tmp_path, proxy):
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
           "--no-first-run", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", "--disable-default-apps", "--no-default-browser-check",
           f"--user-data-dir={tmp_path / 'chromium-profile'}",
           f"--proxy-server=http://127.0.0.1:{proxy.port}", "--proxy-bypass-list=<-loopback>",
           "--disable-features=NetworkTimeServiceQuerying,OptimizationHints,MediaRouter,"
           "AutofillServerCommunication,CertificateTransparencyComponentUpdater",
           "--window-size=1200,3000", f"--screenshot={png}", page.as_uri()]
    subprocess.run(cmd, capture_output=True, timeout=120, check=False)
    assert png.exists(), "chromium wrote no screenshot"


@need_chromium
def test_html_in_headless_chromium_not_blank_and_offline(demo_report, tmp_path):
    proxy = LoggingProxy()
    try:
        control = tmp_path / "control.html"
        control.write_text('<html><body><p>x</p><img src="http://example.invalid/a.png">'
                           '<img src="https://example.invalid/b.png"></body></html>',
                           encoding="utf-8")
        _screenshot(control, tmp_path / "control.png", tmp_path, proxy)
        seen_by_control = page_requests(proxy.requests)
        proxy.requests.clear()
        shot = tmp_path / "report.png"
        _screenshot(demo_report / "rep" / "report.html", shot, tmp_path, proxy)
    finally:
        proxy.close()
    # the proxy sees a page's requests, plain and tunnelled
    assert any(r.startswith("GET http://example.invalid/") for r in seen_by_control)
    assert any(r.startswith("CONNECT example.invalid:443") for r in seen_by_control)
    assert page_requests(proxy.requests) == []                     # the report makes none
    from PIL import Image
    a = np.asarray(Image.open(shot).convert("RGB"), float)
    assert a.shape[0] == 3000 and a.shape[1] == 1200
    assert _ink(shot) > 0.05                    # text, tables and the map drawn
    assert a.std() > 20
    # the map's colours are on the page (the embedded PNG was decoded and drawn)
    reds = (a[..., 0] > 150) & (a[..., 1] < 90) & (a[..., 2] < 90)
    assert reds.sum() > 200


def test_report_refuses_to_overwrite_and_replaces_with_overwrite(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["report", demo_survey_path(), "-o", str(out), "-q", "--format", "html"]) == 0
    before = (out / "report.html").read_bytes()
    assert main(["report", demo_survey_path(), "-o", str(out), "-q", "--format", "html"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--overwrite" in err
    assert (out / "report.html").read_bytes() == before
    assert sorted(p.name for p in out.iterdir()) == ["report.html"]


def test_lineage_lists_the_inputs_with_their_sha256(demo_report):
    import hashlib
    files = _tables(demo_report / "rep" / "report.html", "files")[0]["rows"][1:]
    got = {Path(f).name: h for f, _, h in files}
    demo = Path(demo_survey_path()).parent
    for name in ("survey.toml", "benchmarks.csv", "geodetic.csv", "taping.csv",
                 "parallaxes.csv"):
        assert got[name] == hashlib.sha256((demo / name).read_bytes()).hexdigest()
    assert math.isfinite(len(got))


def test_report_progress_goes_through_its_stages(tmp_path):
    import io
    from profileshift.commands.run import load_and_reduce
    from profileshift.outputs.progress import ProgressBar
    from profileshift.outputs.report import ReportRequest, write_report
    survey, res = load_and_reduce(demo_survey_path())
    buf = io.StringIO()
    bar = ProgressBar(True, stream=buf, delay=0.0)
    write_report(res, survey, str(tmp_path), ReportRequest(formats=["html", "pdf"]), [],
                 "profileshift report", progress=bar)
    text = buf.getvalue()
    stages = [m.group(1) for m in re.finditer(r"\r(\w+)\s+\[", text)]
    assert list(dict.fromkeys(stages)) == ["drawing", "html", "pdf"]
    assert "100%" in text


@need_chromium
@need_poppler
def test_html_prints_one_profile_a_page(tmp_path):
    """Chromium prints the page with its print style sheet: every profile of a survey of
    three starts a page of its own."""
    from big_survey import write_big_survey
    survey = write_big_survey(tmp_path / "s", 3)
    assert main(["report", survey, "-o", str(tmp_path / "rep"), "-q", "--format", "html"]) == 0
    pdf = tmp_path / "printed.pdf"
    subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                    "--no-pdf-header-footer", f"--user-data-dir={tmp_path / 'profile'}",
                    f"--print-to-pdf={pdf}", (tmp_path / "rep" / "report.html").as_uri()],
                   capture_output=True, timeout=120, check=False)
    pages = _pages(pdf, tmp_path)
    assert all(_ink(p) > 0.01 for p in pages)
    tops = []
    for k in range(1, len(pages) + 1):
        text = subprocess.run(["pdftotext", "-f", str(k), "-l", str(k), str(pdf), "-"],
                              capture_output=True, text=True, check=True).stdout
        tops.append(text.lstrip().split("\n", 1)[0].strip())
    assert [t for t in tops if t.startswith("Profile ")] == ["Profile P0", "Profile P1",
                                                            "Profile P2"]


def test_many_series_tables_are_the_reference_to_last_pair(tmp_path):
    """The map, sections and tables of a many-series report show the direct pair from
    the reference epoch S1 to the last one S4: its benchmark tables equal the rows of
    that pair in pairs.csv of ``profileshift epochs`` (not the last pair reduced, the
    previous pair S3 -> S4)."""
    assert main(["report", demo_epochs_path(), "-o", str(tmp_path / "rep"), "-q",
                 "--format", "html"]) == 0
    assert main(["epochs", demo_epochs_path(), "-o", str(tmp_path / "ep"), "-q",
                 "--no-pictures"]) == 0
    pairs = list(csv.DictReader(open(tmp_path / "ep" / "pairs.csv")))
    direct = {r["id"]: r for r in pairs if (r["reference_epoch"], r["current_epoch"],
                                             r["kind"]) == ("S1", "S4", "direct")}
    previous = {r["id"]: r for r in pairs if (r["reference_epoch"], r["current_epoch"]) ==
                ("S3", "S4")}
    seen = set()
    for t in _tables(tmp_path / "rep" / "report.html", "benchmarks"):
        head = t["rows"][0]
        for cells in t["rows"][1:]:
            r = dict(zip(head, cells))
            seen.add(r["id"])
            for h, col in CSV_OF.items():
                d = _decimals(r[h])
                assert abs(float(r[h]) - float(direct[r["id"]][col])) <= \
                    0.5 * 10 ** -d + 0.5e-4 + 1e-9, (r["id"], h)
    assert seen == set(direct)
    assert any(abs(float(direct[b]["dH_mm"]) - float(previous[b]["dH_mm"])) > 1.0
               for b in direct)          # the two pairs differ: the test can tell them apart
    kv = dict(_tables(tmp_path / "rep" / "report.html", "kv")[0]["rows"])
    assert kv["map, sections, tables"].startswith("S1 \u2192 S4 (1977-10-05 \u2192 1979-04-18)")


def test_dem_with_no_pictures_is_one_line_and_writes_nothing(tmp_path, capsys):
    """--dem draws under the pictures: with --no-pictures it is a conflict (exit 2), not
    silently ignored; the DEM need not even exist for the options to be refused."""
    out = tmp_path / "out"
    for cmd in (["run", demo_survey_path()], ["demo"]):
        rc = main(cmd + ["-o", str(out), "--no-pictures", "--dem", str(tmp_path / "dem.tif")])
        err = capsys.readouterr().err
        assert rc == 2, cmd
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
        assert "--dem" in err and "--no-pictures" in err, err
        assert not out.exists() or list(out.iterdir()) == []
