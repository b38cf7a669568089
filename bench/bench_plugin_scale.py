#!/usr/bin/env python3
"""Bench: profileshift:benchmarkshifts to temporary outputs (benchmarks,
vectors, alignments and profiles layers) on surveys of 1000 to 10^4 profiles,
one alignment each (a station, a target and 8 photographed benchmarks, 2 plates,
forward and backward passes: 3.6·10^5 parallax rows at 10^4 profiles), each size
in a QGIS process of its own.

Prints, measured in this one run, per size: the seconds of a warm run, the
microseconds per benchmark, and the growth of the process's peak resident
memory during the runs (after the input layers are open); then the ratio of
the largest size's time per benchmark to the smallest's (linear growth: about
1 or below) and the same for the memory per benchmark.

Run with Debian's python3 (QGIS 3.22):
    QT_QPA_PLATFORM=offscreen /usr/bin/python3 bench/bench_plugin_scale.py [--profiles 1000 2500 10000]
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LAYERS = ("benchmarks", "geodetic", "taping", "parallaxes", "alignments")


def _session():
    sys.path.insert(0, str(ROOT / "tools"))
    sys.path.insert(0, str(ROOT / "bench"))
    import qgis_session
    return qgis_session, qgis_session.start(ROOT)


def make(folder, profiles):
    """Write the survey's GeoPackage layers into ``folder`` (a process of its own)."""
    qgis_session, (app, plugin) = _session()
    import bench_plugin
    data = bench_plugin.make_survey(Path(folder), profiles, 8, per_profile=1)
    print(json.dumps(dict(n=data["n"], n_parallaxes=data["n_parallaxes"])))
    data = None
    qgis_session.stop(app, plugin)


def run(folder):
    """One warm timed run on the layers in ``folder``: JSON seconds and memory."""
    qgis_session, (app, plugin) = _session()
    import processing
    from qgis.core import QgsVectorLayer
    layers = {k: QgsVectorLayer(str(Path(folder) / ("%s.gpkg" % k)), k, "ogr") for k in LAYERS}
    assert all(v.isValid() for v in layers.values())
    params = {"BENCHMARKS": layers["benchmarks"], "PARALLAXES": layers["parallaxes"],
              "GEODETIC": layers["geodetic"], "TAPING": layers["taping"],
              "ALIGNMENT_TABLE": layers["alignments"], "FOCAL_LENGTH": 190.0,
              "REFERENCE_EPOCH": "2000-01-01", "CURRENT_EPOCH": "2001-01-01",
              "EXAGGERATION": 100.0}
    for key in ("OUTPUT", "VECTORS", "ALIGNMENTS", "PROFILES"):
        params[key] = "TEMPORARY_OUTPUT"
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    out = processing.run("profileshift:benchmarkshifts", params)   # the first call: caches
    out = None
    t0 = time.perf_counter()
    out = processing.run("profileshift:benchmarkshifts", params)
    seconds = time.perf_counter() - t0
    counts = {k: v.featureCount() for k, v in out.items() if isinstance(v, QgsVectorLayer)}
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    out = layers = params = None
    print(json.dumps(dict(seconds=seconds, memory_mb=(peak - before) / 1024.0, counts=counts)))
    qgis_session.stop(app, plugin)


def _child(*args):
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen")
    res = subprocess.run([sys.executable, __file__] + list(args), env=env, check=True,
                         capture_output=True, text=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profiles", type=int, nargs="+", default=[1000, 2500, 10000])
    ap.add_argument("--make", help=argparse.SUPPRESS)
    ap.add_argument("--run", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.make:
        return make(args.make, args.profiles[0])
    if args.run:
        return run(args.run)
    rows = []
    with tempfile.TemporaryDirectory(prefix="profileshift-scale-") as tmp:
        for p in args.profiles:
            folder = os.path.join(tmp, "p%d" % p)
            os.makedirs(folder)
            size = _child("--make", folder, "--profiles", str(p))
            got = _child("--run", folder)
            n = size["n"]
            rows.append((p, n, got))
            print("%6d profiles, %7d benchmarks, %7d parallax rows: %.2f s, %.1f us/benchmark, "
                  "peak memory +%.0f MB (%.2f kB/benchmark); features %s" % (
                      p, n, size["n_parallaxes"], got["seconds"], 1e6 * got["seconds"] / n,
                      got["memory_mb"], 1024 * got["memory_mb"] / n, got["counts"]), flush=True)
    (p0, n0, g0), (p1, n1, g1) = rows[0], rows[-1]
    print("time per benchmark, %d profiles against %d: ratio %.2f (linear: about 1 or below)" % (
        p1, p0, (g1["seconds"] / n1) / (g0["seconds"] / n0)))
    print("memory per benchmark, %d profiles against %d: ratio %.2f" % (
        p1, p0, (g1["memory_mb"] / n1) / max(g0["memory_mb"] / n0, 1e-9)))


if __name__ == "__main__":
    sys.exit(main())
