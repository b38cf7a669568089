"""Pictures and reports at 10, 100 and 1000 profiles: time and peak memory, one run.

For each size it generates a survey (``tests/big_survey.py``: the demo's profile
line of 12 benchmarks, two alignments, 8 plates, forward and backward passes,
repeated side by side) and runs, each in its own process (peak resident memory
from the child's rusage):

* ``profileshift run`` with ``--no-pictures`` (results.csv, results.gpkg);
* the default ``profileshift run`` (the same and the pictures: the site map, and
  one section picture per profile up to 50 profiles), and the ratio of the two
  (goal at 1000 profiles: <= 3);
* ``profileshift run --all-profiles`` (every section picture), with the picture
  time per profile;
* ``profileshift report`` (report.html and report.pdf).

Usage: ``.venv/bin/python bench/bench_report.py [--sizes 10,100,1000]``
"""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from big_survey import write_big_survey  # noqa: E402


def run(args):
    """Run ``profileshift ARGS`` in a child; (seconds, peak RSS in MB)."""
    exe = [sys.executable, "-m", "profileshift"] + args
    t0 = time.perf_counter()
    p = subprocess.Popen(exe, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, ru = os.wait4(p.pid, 0)
    dt = time.perf_counter() - t0
    err = p.stderr.read().decode()
    p.stderr.close()
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"failed: {' '.join(args)}\n{err}")
    return dt, ru.ru_maxrss / 1024.0


def bench(n, work):
    survey = write_big_survey(work / f"survey{n}", n)
    out = work / f"out{n}"
    rows = {}
    for label, extra in (("no pictures", ["--no-pictures"]), ("default", []),
                         ("all profiles", ["--all-profiles"])):
        rows[label] = run(["run", survey, "-o", str(out / label.replace(" ", "_")), "-q"]
                          + extra)
    rows["report"] = run(["report", survey, "-o", str(out / "report"), "-q"])
    pdf = out / "report" / "report.pdf"
    html = out / "report" / "report.html"
    sizes = pdf.stat().st_size / 1e6, html.stat().st_size / 1e6
    shutil.rmtree(out, ignore_errors=True)
    return rows, sizes[0], sizes[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="10,100,1000")
    a = ap.parse_args()
    sizes = [int(s) for s in a.sizes.split(",")]
    work = Path(tempfile.mkdtemp(prefix="profileshift-bench-report-"))
    try:
        print(f"{'profiles':>8} {'benchmarks':>10} | {'run --no-pictures':>18} | "
              f"{'run (default)':>18} | ratio | {'run --all-profiles':>18} | pictures/profile | "
              f"{'report':>18} | html MB | pdf MB")
        for n in sizes:
            rows, pdf_mb, html_mb = bench(n, work)
            base, dflt, allp, rep = (rows[k] for k in ("no pictures", "default",
                                                       "all profiles", "report"))
            per = (allp[0] - base[0]) / n
            print(f"{n:>8} {12 * n:>10} | {base[0]:7.1f} s {base[1]:6.0f} MB | "
                  f"{dflt[0]:7.1f} s {dflt[1]:6.0f} MB | {dflt[0] / base[0]:5.2f} | "
                  f"{allp[0]:7.1f} s {allp[1]:6.0f} MB | {per:12.3f} s | "
                  f"{rep[0]:7.1f} s {rep[1]:6.0f} MB | {html_mb:7.1f} | {pdf_mb:6.1f}",
                  flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
