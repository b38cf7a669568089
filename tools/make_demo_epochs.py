#!/usr/bin/env python3
"""Build the bundled four-series demo ``core/data/demo_epochs/`` (format profileshift/2).

The site is that of the two-series demo (tools/make_demo.py: profile P1, R1..R12,
alignments A1 and A2); the survey gains a third and a fourth series:

=====  ==========  =========================================================
epoch  date        cumulative true shift
=====  ==========  =========================================================
S1     1977-10-05  reference
S2     1978-03-21  the shifts of the two-series demo (g = 1)
S3     1978-10-12  g(S3) times those shifts
S4     1979-04-18  g(S4) times those shifts
=====  ==========  =========================================================

with g(tau) = (tau + 0.4 tau^2) / (tau2 + 0.4 tau2^2), tau the time since S1 in
decimal years: every benchmark moves at a velocity that grows linearly in time
(constant acceleration), so the fits have something to find.

Each pair is simulated with the exact forward model (tests/forward.py):

* S1 against S2, S3, S4 (direct pairs): plates of S1 measured with those of
  the later series; their geodetic shifts (cumulative, with noise) and taping
  give the ``geodetic.csv`` and ``taping.csv`` rows of that epoch;
* S2 against S3 and S3 against S4 (previous pairs): plates of the previous
  series measured with the next; the simulated site then has the benchmarks at
  their true positions of the previous epoch; only the pointings are kept
  (rows with ``reference_epoch`` = the previous epoch): geodetic and taped
  increments come from differences of the cumulative rows.

Instrument heights change per epoch (A1 +165.3, +20.0, +98.7 mm; A2 -42.5,
+12.0, -30.0 mm against S1).  The gross pointing error of the two-series demo is
kept in the S1/S2 pair.  The truth (ground mm, per benchmark and epoch) goes to
``tests/data/demo_epochs_truth.csv``, not into the package.

Usage (repository root)::

    python tools/make_demo_epochs.py
"""
from __future__ import annotations

import argparse
import csv
import dataclasses
import datetime as dt
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "tools"))
import forward as fw  # noqa: E402
import make_demo as md  # noqa: E402

OUT_DIR = ROOT / "core" / "data" / "demo_epochs"
TRUTH_CSV = ROOT / "tests" / "data" / "demo_epochs_truth.csv"
SEED = 19790418
EPOCHS = [("S1", "1977-10-05"), ("S2", "1978-03-21"), ("S3", "1978-10-12"),
          ("S4", "1979-04-18")]
HEIGHT_CHANGE = {"A1": {"S2": 165.3, "S3": 20.0, "S4": 98.7},
                 "A2": {"S2": -42.5, "S3": 12.0, "S4": -30.0}}
ACCEL = 0.4   # g(tau) = tau + ACCEL tau^2


def decimal_year(iso: str) -> float:
    d = dt.date.fromisoformat(iso)
    y0 = dt.date(d.year, 1, 1)
    return d.year + (d - y0).days / (dt.date(d.year + 1, 1, 1) - y0).days


def factors() -> dict:
    t = {e: decimal_year(d) - decimal_year(EPOCHS[0][1]) for e, d in EPOCHS}
    g = {e: v + ACCEL * v * v for e, v in t.items()}
    return {e: g[e] / g["S2"] for e in g}


def _read(path: Path):
    with open(path, newline="", encoding="utf-8") as fh:
        r = csv.reader(fh)
        header = next(r)
        return header, list(r)


def _pair_site(base: fw.Site, cum: dict, prev: str, cur: str) -> fw.Site:
    """The site with plates of ``prev`` (reference) and ``cur``: positions at ``prev``."""
    fac = factors()
    bms = []
    for b in base.benchmarks:
        s = np.asarray(base.shifts_mm.get(b.id, (0.0, 0.0, 0.0))) * fac[prev] if prev != "S1" \
            else np.zeros(3)
        bms.append(dataclasses.replace(b, E=b.E + s[0] / 1000.0, N=b.N + s[1] / 1000.0,
                                       H=b.H + s[2] / 1000.0))
    shifts = {bid: tuple(np.asarray(v) * (fac[cur] - (fac[prev] if prev != "S1" else 0.0)))
              for bid, v in base.shifts_mm.items()}
    als = []
    for a in base.alignments:
        hp = HEIGHT_CHANGE[a.id].get(prev, 0.0)
        hc = HEIGHT_CHANGE[a.id][cur]
        als.append(dataclasses.replace(a, instrument_height_m=a.instrument_height_m + hp / 1000.0,
                                       instrument_height_change_mm=hc - hp))
    dates = dict(EPOCHS)
    return dataclasses.replace(base, benchmarks=bms, alignments=als, shifts_mm=shifts,
                               epochs=(dates[prev], dates[cur]))


def build(out_dir: Path = OUT_DIR, truth_csv: Path = TRUTH_CSV) -> list:
    base = md.build_site()
    rng = np.random.default_rng(SEED)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = {"geodetic": [], "taping": [], "parallaxes": []}
    headers = {}
    truth_rows = []
    pairs = [("S1", "S2"), ("S1", "S3"), ("S1", "S4"), ("S2", "S3"), ("S3", "S4")]
    with tempfile.TemporaryDirectory() as tmp:
        for prev, cur in pairs:
            site = _pair_site(base, {}, prev, cur)
            d = Path(tmp) / f"{prev}_{cur}"
            truth = fw.simulate(
                site, d, method="rigorous", rng=rng, pass_tolerance_mm=md.PASS_TOL,
                n_pointings_per_pass=2, pointing_sigma_mm=0.002,
                gross_errors=md.GROSS if (prev, cur) == ("S1", "S2") else (),
                write_reference_xz=True, reference_xz_sigma_mm=0.002,
                geodetic_noise=True, taping_noise=True, round_mm=3)
            if prev == "S1":
                if cur == "S2":
                    shutil.copy(d / "benchmarks.csv", out_dir / "benchmarks.csv")
                for name in ("geodetic", "taping"):
                    h, rr = _read(d / f"{name}.csv")
                    headers[name] = h + ["epoch"]
                    rows[name] += [r + [cur] for r in rr]
                for r in truth.rows():
                    truth_rows.append([r["id"], cur] + [f"{r[c]:.4f}" for c in
                                      ("dE_mm", "dN_mm", "dH_mm", "dX_mm", "d_along_mm",
                                       "dZ_mm")])
            h, rr = _read(d / "parallaxes.csv")
            headers["parallaxes"] = h + ["epoch", "reference_epoch"]
            rows["parallaxes"] += [r + [cur, prev] for r in rr]
    for name, rr in rows.items():
        with open(out_dir / f"{name}.csv", "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(headers[name])
            w.writerows(rr)
    (out_dir / "survey.toml").write_text(_toml(base), encoding="utf-8")
    Path(truth_csv).parent.mkdir(parents=True, exist_ok=True)
    with open(truth_csv, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["id", "epoch", "dE_mm", "dN_mm", "dH_mm", "dX_mm", "d_along_mm", "dZ_mm"])
        w.writerows(truth_rows)
    return truth_rows


def _toml(base: fw.Site) -> str:
    lines = [
        'format = "profileshift/2"',
        'name = "Example landslide, profile line P1, four series"',
        'crs = "EPSG:32635"',
        'reference_epoch = "S1"',
        "",
    ]
    for e, d in EPOCHS:
        lines += ["[[epoch]]", f'id = "{e}"', f'date = "{d}"', ""]
    lines += ["[camera]", f"focal_length_mm = {base.focal_length_mm}", "",
              "[[profile]]", 'id = "P1"', 'common_line = ["R1", "R12"]', ""]
    for a in base.alignments:
        hc = ", ".join(f"{e} = {v}" for e, v in HEIGHT_CHANGE[a.id].items())
        lines += ["[[alignment]]", f'id = "{a.id}"', f'profile = "{a.profile}"',
                  f'station = "{a.station}"', f'target = "{a.target}"',
                  "controls = [" + ", ".join(f'"{c}"' for c in a.controls) + "]",
                  f"instrument_height_m = {a.instrument_height_m}",
                  f"instrument_height_change_mm = {{ {hc} }}", ""]
    lines += ["[tables]", 'benchmarks = "benchmarks.csv"', 'geodetic = "geodetic.csv"',
              'taping = "taping.csv"', 'parallaxes = "parallaxes.csv"', "",
              "[options]", f"pass_tolerance_mm = {md.PASS_TOL}", 'method = "rigorous"', ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT_DIR)
    ap.add_argument("--truth", type=Path, default=TRUTH_CSV)
    args = ap.parse_args(argv)
    build(args.out, args.truth)
    print(f"wrote {args.out} and {args.truth}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
