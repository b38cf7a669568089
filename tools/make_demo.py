#!/usr/bin/env python3
"""Build the bundled demo survey ``core/data/demo/`` with the exact forward model.

The demo is a synthetic but realistic phototheodolite survey of one landslide
profile line, generated deterministically (fixed seed) by ``tests/forward.py``:

* "Example landslide, profile line P1", EPSG:32635 (UTM 35N), a slope in the
  Carpathian foothills near Ivano-Frankivsk (E ~351 200 m, N ~5 421 800 m);
* epochs 1977-10-05 and 1978-03-21; Zeiss Photheo 19/1318, f = 190.0 mm;
  8 plates a series; stereocomparator pointing noise 2 micrometres, 2 pointings
  per pass (forward F and backward B); pass tolerance 0.015 mm; method rigorous;
* bent profile line of 12 benchmarks R1..R12 going downhill: partial alignment
  A1 (station R1, target R7, 240 m, grid azimuth 200 deg; photographed R2..R6,
  control R2) and A2 (station R7, target R12, 200 m, azimuth 225 deg, i.e. a
  25 deg bend at R7; photographed R8..R11, control R8);
* instrument heights 1.45 m (A1, raised by 165.3 mm in the current series, as in
  the paper) and 1.52 m (A2, lowered by 42.5 mm);
* per-plate orientation errors (eps, omega, kappa) drawn with sigma 1.5e-4 rad;
  comparator offsets up to +-2 mm; geodetic standard errors 0.5 mm (plan per
  axis and height) with matching noise; taping 1:10 000 of the distance with
  matching noise;
* ONE gross pointing error: +0.040 mm in px on the first forward pointing of
  R4, plate 5 of A1; the 0.015 mm pass tolerance must reject that pair.

The truth is NOT shipped in the package: it is printed to stdout and written to
``tests/data/demo_truth.csv`` (ground millimetres; alignment-frame components
for photographed benchmarks, map components for all).

Usage (from the repository root, any Python >= 3.9 with numpy)::

    python tools/make_demo.py                 # rewrite core/data/demo/ and tests/data/demo_truth.csv
    python tools/make_demo.py --out /tmp/demo --truth /tmp/demo_truth.csv

Re-running it reproduces the committed files byte for byte (a test checks this).
"""
from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
import forward as fw  # noqa: E402

SEED = 19771005
DEMO_DIR = ROOT / "core" / "data" / "demo"
TRUTH_CSV = ROOT / "tests" / "data" / "demo_truth.csv"

# Station R1 (reference epoch), map coordinates in EPSG:32635.
R1_EN = (351240.000, 5421830.000)
# Alignment layout: (id, station, target, azimuth deg, length m, instrument height m,
# height change mm, control, [(benchmark, distance m, across offset m)])
LAYOUT = [
    ("A1", "R1", "R7", 200.0, 240.0, 1.45, 165.3, "R2",
     [("R2", 18.0, 0.85), ("R3", 62.0, -1.20), ("R4", 105.0, 1.55), ("R5", 148.0, -0.70), ("R6", 196.0, 1.10)]),
    ("A2", "R7", "R12", 225.0, 200.0, 1.52, -42.5, "R8",
     [("R8", 16.0, -0.75), ("R9", 58.0, 1.35), ("R10", 101.0, -1.60), ("R11", 152.0, 0.90)]),
]
HEIGHTS = {  # mark centres, m
    "R1": 612.400, "R2": 611.050, "R3": 607.920, "R4": 604.310, "R5": 600.180, "R6": 596.450,
    "R7": 593.270, "R8": 592.160, "R9": 589.540, "R10": 586.900, "R11": 583.720, "R12": 580.950,
}
# True shifts (dX across right, d_along toward the target, dZ up), ground mm, in the
# frame of the alignment given; R1 stable.
FRAME_SHIFTS = {
    "A1": {"R2": (3.2, -1.5, -1.1), "R3": (48.0, 12.0, -21.0), "R4": (186.0, 35.0, -74.0),
           "R5": (263.0, 41.0, -102.0), "R6": (121.0, 18.0, -47.0), "R7": (40.0, 15.0, -10.0)},
    "A2": {"R8": (4.1, 2.0, -1.8), "R9": (152.0, 22.0, -58.0), "R10": (238.0, 30.0, -95.0),
           "R11": (97.0, 11.0, -36.0), "R12": (2.3, -1.2, 0.8)},
}
GROSS = [("A1", 5, "R4", "F", 0.040, 0.0)]
PASS_TOL = 0.015


def build_site() -> fw.Site:
    """The demo site (coordinates rounded to the millimetre)."""
    pos = {"R1": R1_EN}
    bms = []
    alignments = []
    shifts = {}
    for aid, st, tg, az, length, h, dh, ctl, pts in LAYOUT:
        a = math.radians(az)
        along = np.array([math.sin(a), math.cos(a)])
        across = np.array([along[1], -along[0]])
        e0, n0 = pos[st]
        for bid, d, x in pts + [(tg, length, 0.0)]:
            p = np.array([e0, n0]) + d * along + x * across
            pos[bid] = (round(float(p[0]), 3), round(float(p[1]), 3))
        for bid, (dx, dy, dz) in FRAME_SHIFTS[aid].items():
            shifts[bid] = tuple(round(v, 2) for v in fw.frame_to_map(az, dx, dy, dz))
        alignments.append(fw.AlignmentSpec(
            aid, "P1", st, tg, (ctl,), instrument_height_m=h, instrument_height_change_mm=dh,
            n_plates=8, orientation_sigma_rad=1.5e-4, comparator_offset_max_mm=2.0))
    photographed = {bid: aid for aid, *_, pts in LAYOUT for bid, _, _ in pts}
    for i in range(1, 13):
        bid = f"R{i}"
        bms.append(fw.Benchmark(bid, "P1", pos[bid][0], pos[bid][1], HEIGHTS[bid],
                                alignment=photographed.get(bid, ""), m_plan_mm=0.5, m_H_mm=0.5))
    return fw.Site(
        bms, alignments, shifts,
        profiles=[fw.Profile("P1", ("R1", "R12"))],
        name="Example landslide, profile line P1", crs="EPSG:32635",
        epochs=("1977-10-05", "1978-03-21"), focal_length_mm=190.0, origin_EN=R1_EN)


def build(out_dir: Path = DEMO_DIR, truth_csv: Path = TRUTH_CSV) -> fw.Truth:
    """Write the demo survey to ``out_dir`` and the truth to ``truth_csv``."""
    site = build_site()
    truth = fw.simulate(
        site, out_dir, method="rigorous", rng=np.random.default_rng(SEED),
        pass_tolerance_mm=PASS_TOL, n_pointings_per_pass=2, pointing_sigma_mm=0.002,
        gross_errors=GROSS, write_reference_xz=True, reference_xz_sigma_mm=0.002,
        geodetic_noise=True, taping_noise=True, round_mm=3)
    Path(truth_csv).parent.mkdir(parents=True, exist_ok=True)
    truth.to_csv(truth_csv, decimals=4)
    _check(Path(out_dir))
    return truth


def _check(out_dir: Path) -> None:
    """Image ranges and that the pass tolerance catches exactly the gross error."""
    with open(out_dir / "parallaxes.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    xs = [abs(float(r["x_mm"])) for r in rows]
    zs = [abs(float(r["z_mm"])) for r in rows]
    assert max(xs) < 80.0 and max(zs) < 60.0, (max(xs), max(zs))
    groups = {}
    for r in rows:
        groups.setdefault((r["alignment"], int(r["plate"]), r["id"], r["pass"]), []).append(r)
    flagged = set()
    for (aid, plate, bid, pas), g in groups.items():
        if pas != "F":
            continue
        b = groups[(aid, plate, bid, "B")]
        for c in ("px_mm", "pz_mm"):
            f_ = [float(r[c]) for r in g]
            b_ = [float(r[c]) for r in b]
            pair = max(abs(u - v) for u, v in zip(f_, b_))
            means = abs(np.mean(f_) - np.mean(b_))
            if pair > PASS_TOL or means > PASS_TOL:
                flagged.add((aid, plate, bid, c, pair > PASS_TOL, means > PASS_TOL))
    expected = {(g[0], g[1], g[2], "px_mm", True, True) for g in GROSS}
    assert flagged == expected, flagged


def summary(truth: fw.Truth, out_dir: Path = DEMO_DIR) -> str:
    lines = ["id   alignment role       dX_mm  d_along_mm   dZ_mm    dE_mm    dN_mm    dH_mm    Y_m   x_ref_mm z_ref_mm"]
    for r in truth.rows():
        def g(k, w=8, d=1):
            v = r[k]
            return " " * (w - 1) + "-" if (isinstance(v, float) and math.isnan(v)) else f"{v:{w}.{d}f}"
        lines.append(f"{r['id']:<4} {r['alignment'] or '-':<9} {r['role']:<9} {g('dX_mm')} {g('d_along_mm', 10)} "
                     f"{g('dZ_mm')} {g('dE_mm')} {g('dN_mm')} {g('dH_mm')} {g('Y_m', 7)} {g('x_ref_mm', 8, 2)} "
                     f"{g('z_ref_mm', 8, 2)}")
    for aid, fr in truth.frames.items():
        o = truth.points[(aid, next(a.target for a in build_site().alignments if a.id == aid))]
        lines.append(f"{aid}: origin E {fr.origin_map[0]:.3f} N {fr.origin_map[1]:.3f} H {fr.origin_map[2]:.3f}, "
                     f"target at Y = {o['Y_m']:.3f} m, Z = {o['Z_m']:.3f} m")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=DEMO_DIR, help="survey directory (default core/data/demo)")
    ap.add_argument("--truth", type=Path, default=TRUTH_CSV, help="truth CSV (default tests/data/demo_truth.csv)")
    args = ap.parse_args(argv)
    truth = build(args.out, args.truth)
    print(summary(truth, args.out))
    print(f"wrote {args.out} and {args.truth}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
