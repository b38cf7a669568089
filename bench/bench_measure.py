"""Speed of the image measurement: time per point and per megapixel.

Renders one alignment of N benchmarks spread over the plate (target disks,
blur, another illumination on the current epoch, noise; tests/render.py from
the forward model's exact projections), then times ``measure_survey`` on it
and prints, measured in this one run:

* seconds per point and plate (both epochs, both passes, the correlation);
* seconds per megapixel of image read (both epochs);
* the share of reading the images (Pillow) in the whole;
* the RMS error of the measured centres against the truth, px (a check that
  the timed work is the real one).

Usage: ``.venv/bin/python bench/bench_measure.py [--points 300] [--plates 4]``
"""

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

import forward  # noqa: E402
from render import render, save  # noqa: E402

F = 190.0
PIXEL_MM = 0.02


def spread_site(n, rng, n_plates):
    """One alignment whose N benchmarks lie on the plate at least 1.5 mm apart."""
    S = forward.Benchmark("S", "P1", 350000.0, 5420000.0, 500.0)
    O = forward.Benchmark("O", "P1", 350000.0, 5420150.0, 500.0)
    pts, bms = [(0.0, -F * 1.5 / 150.0)], []
    while len(bms) < n:
        x, z = rng.uniform(-60, 60), rng.uniform(-30, 10)
        if min(math.hypot(x - a, z - b) for a, b in pts) < 1.5:
            continue
        Y = rng.uniform(20.0, 140.0)
        pts.append((x, z))
        bms.append(forward.Benchmark(f"B{len(bms) + 1}", "P1", 350000.0 + x * Y / F,
                                     5420000.0 + Y, 500.0 + 1.5 + z * Y / F, alignment="A1"))
    shifts = {b.id: tuple(rng.uniform(-20, 20, 3)) for b in bms}
    al = forward.AlignmentSpec("A1", "P1", "S", "O", ("B1",), n_plates=n_plates,
                               orientation_sigma_rad=1e-4)
    return forward.Site([S, O] + bms, [al], shifts, profiles=[forward.Profile("P1")])


def make(out, n, n_plates, seed=0):
    rng = np.random.default_rng(seed)
    site = spread_site(n, rng, n_plates)
    truth = forward.simulate(site, out, rng=rng)
    x0, z0 = 3200.0, 650.0
    shape = (2400, 6400)
    Y = {k[1]: v["Y_m"] for k, v in truth.points.items()}
    rows, true = [], {}
    for plate in range(1, n_plates + 1):
        pts = {b: v for (a, p, b), v in truth.image_xz.items() if p == plate}
        for e, epoch in enumerate(("reference", "current")):
            sig = []
            for bid, v in pts.items():
                col, row = x0 + v[2 * e] / PIXEL_MM, z0 - v[2 * e + 1] / PIXEL_MM
                sig.append((col, row, min(F * 0.05 / Y[bid] / PIXEL_MM, 20.0), 8000.0))
                true[(plate, bid, e)] = (col, row)
            kw = dict(blur=0.8) if e == 0 else dict(blur=1.1, gain=0.8, offset=1500.0)
            img = render(shape, sig, background=10000.0, noise=200.0, rng=rng, **kw)
            name = f"p{plate}_{epoch[:3]}.png"
            save(Path(out) / name, img)
            rows.append(f"A1,{plate},{epoch},{name},{PIXEL_MM},{x0},{z0}")
    (Path(out) / "images.csv").write_text("alignment,plate,epoch,file,pixel_mm,x0_px,z0_px\n"
                                          + "\n".join(rows) + "\n")
    toml = (Path(out) / "survey.toml").read_text().replace('parallaxes = "parallaxes.csv"',
                                                          'images = "images.csv"')
    (Path(out) / "image_survey.toml").write_text(toml)
    return true, shape


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=300)
    ap.add_argument("--plates", type=int, default=4)
    args = ap.parse_args()
    from profileshift import read_survey
    from profileshift.measurement import measure as M
    from profileshift.measurement import rasters
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        true, shape = make(d, args.points, args.plates)
        print(f"rendered {2 * args.plates} images of {shape[1]}x{shape[0]} px with "
              f"{args.points + 1} points in {time.perf_counter() - t:.1f} s")
        survey = read_survey(os.path.join(d, "image_survey.toml"))
        t_read = time.perf_counter()
        for f in survey.options["images"].files():
            rasters.load_grey(type("R", (), dict(path=f, file=f, row=0))(), "images.csv")
        t_read = time.perf_counter() - t_read
        t = time.perf_counter()
        _, m = M.measure_survey(survey, M.MeasureOptions(search_mm=0.5))
        total = time.perf_counter() - t
    c = m.columns
    err = []
    for i in range(0, len(c["id"]), 2):
        p, b = int(c["plate"][i]), c["id"][i]
        err += [c["ref_col_px"][i] - true[(p, b, 0)][0], c["ref_row_px"][i] - true[(p, b, 0)][1],
                c["cur_col_px"][i] - true[(p, b, 1)][0], c["cur_row_px"][i] - true[(p, b, 1)][1]]
    n_pp = len(c["id"]) // 2
    print(f"measured {n_pp} point-plates ({len(m.rejected)} rejected) in {total:.2f} s: "
          f"{1e3 * total / n_pp:.2f} ms per point and plate, "
          f"{total / m.megapixels:.3f} s per megapixel ({m.megapixels:.1f} Mpixel)")
    print(f"reading the images: {100 * t_read / total:.0f} % of the whole")
    print(f"RMS error of the centres: {np.sqrt(np.mean(np.square(err))):.4f} px")


if __name__ == "__main__":
    main()
