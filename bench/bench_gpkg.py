"""Benchmark: 10^6 benchmarks -> GeoPackage with the benchmarks and vectors layers.

Measures, in one run, profileshift's whole path (layer tables from Results,
shapely geometries, GeoDataFrames, pyogrio writing, lineage and styles) against
pyogrio writing the same two prepared GeoDataFrames alone, and prints the
ratio (goal <= 1.3).  Usage: python bench/bench_gpkg.py [N]
"""

import os
import sys
import tempfile
import time

import numpy as np

from profileshift.outputs import gpkg, styles
from profileshift.method.results import RESULT_COLUMNS, Results, _empty


def synthetic_results(n, seed=0):
    rng = np.random.default_rng(seed)
    c = _empty(n)
    c["id"][:] = np.char.add("B", np.arange(n).astype(str)).astype(object)
    c["profile"][:] = "P1"
    c["alignment"][:] = np.where(np.arange(n) % 2, "A1", "A2").astype(object)
    c["role"][:] = "benchmark"
    c["orientation"][:] = "corrected"
    c["method"][:] = "rigorous"
    c["E_m"][:] = 350000 + rng.uniform(0, 5000, n)
    c["N_m"][:] = 5420000 + rng.uniform(0, 5000, n)
    for k in RESULT_COLUMNS:
        if c[k].dtype.kind == "f" and k not in ("E_m", "N_m"):
            c[k][:] = rng.normal(0, 50, n)
    c["d_horizontal_mm"][:] = np.hypot(c["dE_mm"], c["dN_mm"])
    for k in ("cov_EE_mm2", "cov_NN_mm2"):
        c[k][:] = rng.uniform(0.1, 4, n)
    c["cov_EN_mm2"][:] = 0.0
    c["n_plates"][:] = 8
    al = [dict(id=a, profile="P1", station="S", target="O", controls=["C1"], E=(0, 1), N=(0, 1),
               length_m=1.0, azimuth_deg=0.0, grid_scale=0.9996, orientation="corrected",
               sigma_px_mm=0.001, sigma_pz_mm=0.001) for a in ("A1", "A2")]
    meta = dict(survey="bench", crs="EPSG:32635", epochs=["2020-01-01", "2021-01-01"],
                method="rigorous", focal_length_mm=190.0, alignments=al, profiles=[],
                warnings=[])
    return Results(c, meta)


def ours(res, path):
    t = gpkg.layer_tables(res, ("benchmarks", "vectors"))
    frames = gpkg.geodataframes(t, res.meta["crs"])
    st = {k: styles.qml(k, res["d_horizontal_mm"] if k == "vectors" else None) for k in frames}
    gpkg.write_gpkg(path, frames, res.meta, t["exaggeration"], st)


def pyogrio_alone(frames, path):
    import pyogrio
    pyogrio.write_dataframe(frames["benchmarks"], path, layer="benchmarks", driver="GPKG")
    pyogrio.write_dataframe(frames["vectors"], path, layer="vectors", driver="GPKG")


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 1_000_000
    res = synthetic_results(n)
    t = gpkg.layer_tables(res, ("benchmarks", "vectors"))
    frames = gpkg.geodataframes(t, res.meta["crs"])   # prepared outside the timing
    with tempfile.TemporaryDirectory() as d:
        times = {"ours": [], "pyogrio": []}
        for rep in range(3):          # interleaved, best of 3
            for name, fn in (("pyogrio", lambda p: pyogrio_alone(frames, p)),
                             ("ours", lambda p: ours(res, p))):
                p = os.path.join(d, f"{name}{rep}.gpkg")
                t0 = time.perf_counter()
                fn(p)
                times[name].append(time.perf_counter() - t0)
                os.unlink(p)
    a, b = min(times["ours"]), min(times["pyogrio"])
    print(f"{n} benchmarks: profileshift {a:.2f} s, pyogrio alone {b:.2f} s, "
          f"ratio {a / b:.2f} (goal <= 1.3)")


if __name__ == "__main__":
    main()
