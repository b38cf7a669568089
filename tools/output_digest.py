"""Digest of every output the commands write, for before/after comparisons.

    python tools/output_digest.py > before.json      # on the old tree
    python tools/output_digest.py > after.json       # on the new tree
    python tools/output_digest.py --compare before.json after.json

It runs ``python -m profileshift`` (so it works whatever the package layout)
on the demo (every format, every method), the many-series demo, a stereopair
table and generated surveys of the forward model (tests/forward.py), and
prints one SHA-256 per output: CSV and text files byte for byte, GeoPackages
table by table (rows as SQLite returns them, without the timestamps GDAL
writes), PNGs by their decoded pixels (matplotlib's metadata aside).
"""

import argparse
import hashlib
import json
import os
import sqlite3
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

_TIMESTAMP_COLUMNS = {"last_change", "update_time", "timestamp"}


def _sha(data):
    return hashlib.sha256(data).hexdigest()


def _gpkg_digest(path, tmp):
    con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    out = {}
    try:
        names = [r[0] for r in con.execute(
            "SELECT name FROM sqlite_master WHERE type='table' ORDER BY name")]
        for n in names:
            cols = [r[1] for r in con.execute(f'PRAGMA table_info("{n}")')]
            keep = [c for c in cols if c not in _TIMESTAMP_COLUMNS]
            if not keep:
                continue
            sel = ", ".join(f'"{c}"' for c in keep)
            rows = con.execute(f'SELECT {sel} FROM "{n}" ORDER BY rowid').fetchall()
            out[n] = _sha(repr((keep, rows)).replace(tmp, "<tmp>").encode())
    finally:
        con.close()
    return out


def _png_digest(path):
    try:
        import matplotlib.image as mpimg
    except ImportError:
        return _sha(Path(path).read_bytes())
    a = mpimg.imread(path)
    return _sha(a.tobytes() + repr(a.shape).encode())


def digest_folder(folder):
    out = {}
    for p in sorted(Path(folder).rglob("*")):
        if not p.is_file():
            continue
        rel = str(p.relative_to(folder))
        if p.suffix == ".gpkg":
            for t, h in _gpkg_digest(p, str(folder)).items():
                out[f"{rel}:{t}"] = h
        elif p.suffix == ".png":
            out[rel] = _png_digest(p)
        else:
            out[rel] = _sha(p.read_bytes().replace(str(folder).encode(), b"<tmp>"))
    return out


def _cli(*args, cwd=None):
    r = subprocess.run([sys.executable, "-m", "profileshift", *map(str, args)],
                       capture_output=True, text=True, cwd=cwd)
    return {"status": r.returncode, "stdout": r.stdout, "stderr": r.stderr}


def _generated_surveys(base):
    import numpy as np
    import forward as fw
    surveys = {}
    rng = np.random.default_rng(7)
    for i in range(3):
        site = fw.random_site(rng, n_benchmarks=5, orientation_sigma_rad=2e-4)
        d = base / f"random{i}"
        fw.simulate(site, d, rng=np.random.default_rng(i), pointing_sigma_mm=0.003,
                    geodetic_noise=True, taping_noise=True)
        surveys[f"random{i}"] = d / "survey.toml"
    return surveys


def run_all(work):
    work = Path(work)
    cases = {}
    demo = work / "demo"
    cases["demo"] = _cli("demo", "-o", demo)
    for m in ("rigorous", "paper", "adjusted"):
        cases[f"demo-{m}"] = _cli("run", str(demo_survey()), "-o", work / f"demo-{m}",
                                  "--method", m, "--format", "csv,gpkg,geojson,shp")
    cases["epochs"] = _cli("epochs", "--demo", "-o", work / "epochs")
    cases["check"] = _cli("check", str(demo_survey()))
    table = work / "pair.csv"
    table.write_text("id,x1_mm,z1_mm,x2_mm,z2_mm\nP1,12.5,-3.2,4.1,-3.1\n"
                     "P2,-20.0,5.5,-31.2,5.6\nP3,3.3,1.1,-6.0,1.0\n")
    cases["stereo"] = _cli("stereo", table, "--base-m", "18", "--focal-mm", "100",
                           "-o", work / "stereo")
    for name, path in _generated_surveys(work / "gen").items():
        for m in ("rigorous", "paper", "adjusted"):
            cases[f"{name}-{m}"] = _cli("run", path, "-o", work / f"{name}-{m}",
                                        "--method", m, "--no-pictures")
    return cases


def demo_survey():
    return ROOT / "core" / "data" / "demo" / "survey.toml"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--compare", nargs=2, metavar=("BEFORE", "AFTER"))
    a = ap.parse_args(argv)
    if a.compare:
        before, after = (json.loads(Path(p).read_text()) for p in a.compare)
        bad = [k for k in sorted(set(before) | set(after)) if before.get(k) != after.get(k)]
        for k in bad:
            print(f"differs: {k}")
        print(f"{len(before)} digests before, {len(after)} after, {len(bad)} differ")
        return 1 if bad else 0
    with tempfile.TemporaryDirectory() as t:
        cases = run_all(t)
        out = {}
        for name, r in cases.items():
            out[f"{name}/status"] = r["status"]
            out[f"{name}/stdout"] = _sha(r["stdout"].replace(t, "<tmp>").encode())
            out[f"{name}/stderr"] = _sha(r["stderr"].replace(t, "<tmp>").encode())
        out.update(digest_folder(t))
    json.dump(out, sys.stdout, indent=1, sort_keys=True)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
