"""Whole runs against a pandas floor, and the peak memory against the input size.

For surveys of 100, 1000 and 10^4 profiles (10 benchmarks each, two alignments,
8 plates, forward and backward passes: 3.8e5 pointing rows at 1000 profiles;
``bench/survey_generator.py``), this prints, measured in this one run:

* ``profileshift run SURVEY -o OUT --format csv --no-pictures`` as a whole
  process (read, validate, CRS check, reduce, significance, results.csv);
* the *floor*: a process that reads the same four CSV tables with
  ``pandas.read_csv`` and writes a table of as many rows and the same columns
  (floats rounded to 4 decimals, then pandas' own fast float text: a
  ``float_format`` would format every cell in Python, a slower floor) with
  ``DataFrame.to_csv``;
* their ratio (goals: <= 3x at 10^4 benchmarks, <= 2x at 10^5 benchmarks);
* for scale, the floor's reading alone (the same process without the table it
  writes: pandas' ``to_csv`` of 45 float columns is most of the floor) and our
  ratio to it;
* the peak resident memory of our process (``wait4``'s ``ru_maxrss``) against
  the size of the input tables on disk (goal: <= 3x);
* the time per pointing row at every size (linear growth: about constant).

Each pair of runs is interleaved and repeated (``--repeat``, best of), so both
see the same load on the machine.

Usage: ``.venv/bin/python bench/bench_run.py [--profiles 100 1000 10000] [--repeat 3]``
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))

FLOOR = r"""
import sys
import numpy as np
import pandas as pd
src, out, names = sys.argv[1], sys.argv[2], sys.argv[3].split(",")
t = {k: pd.read_csv(f"{src}/{k}.csv") for k in ("benchmarks", "geodetic", "taping",
                                                 "parallaxes")}
if out == "-":
    sys.exit(0)                       # the reading alone
b = t["benchmarks"]
n = len(b)
cols = {}
text = {"id": b["id"], "profile": b["profile"], "alignment": b["alignment"]}
nums = [b["E_m"], b["N_m"], b["H_m"]]
for k, name in enumerate(names):
    if name in text:
        cols[name] = text[name]
    elif name in ("role", "orientation", "method"):
        cols[name] = np.full(n, "benchmark")
    elif name in ("n_plates", "n_rejected"):
        cols[name] = np.full(n, 8)
    else:
        cols[name] = nums[k % 3].to_numpy() * (1.0 + 1e-3 * k)
pd.DataFrame(cols).round(4).to_csv(out, index=False)   # pandas' fast float text
"""


def _run(cmd):
    """Wall time (s) and peak RSS (bytes) of one process."""
    t = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(p.pid, 0)
    dt = time.perf_counter() - t
    err = p.stderr.read().decode()
    p.stderr.close()
    if status != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{err}")
    return dt, usage.ru_maxrss * 1024


def _input_bytes(folder):
    return sum(os.path.getsize(os.path.join(folder, f)) for f in
               ("benchmarks.csv", "geodetic.csv", "taping.csv", "parallaxes.csv"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profiles", type=int, nargs="+", default=[100, 1000, 10000])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--workdir", default=None, help="keep the surveys here (default: a "
                    "temporary folder)")
    args = ap.parse_args(argv)
    exe = os.path.join(os.path.dirname(sys.executable), "profileshift")
    tmp = tempfile.TemporaryDirectory() if args.workdir is None else None
    work = args.workdir or tmp.name
    print(f"{'profiles':>8} {'benchmarks':>10} {'pointings':>10} {'input MB':>8} "
          f"{'ours s':>7} {'floor s':>7} {'ratio':>6} {'read s':>6} {'ratio':>6} "
          f"{'peak MB':>7} {'peak/input':>10} {'us/pointing':>11}")
    for n in args.profiles:
        src = os.path.join(work, f"survey_{n}")
        toml = os.path.join(src, "survey.toml")
        if not os.path.exists(toml):
            # in a process of its own: Linux keeps a child's peak RSS across the
            # exec, and a child forked from this process once it had built a
            # survey of 4·10^6 rows counted that memory as its own (683 MB
            # against 544 MB for the same run)
            subprocess.run([sys.executable, os.path.join(HERE, "survey_generator.py"), src,
                            "--profiles", str(n)], check=True, stdout=subprocess.DEVNULL)
        out = os.path.join(work, f"out_{n}")
        ours = [exe, "run", toml, "-o", out, "--format", "csv", "--no-pictures",
                "--overwrite", "-q"]
        t_ours, peak = _run(ours)                            # warm-up (file cache)
        with open(os.path.join(out, "results.csv"), encoding="utf-8") as fh:
            names = fh.readline().strip()
            n_rows = sum(1 for _ in fh)
        floor = [sys.executable, "-c", FLOOR, src, os.path.join(work, f"floor_{n}.csv"), names]
        reading = [sys.executable, "-c", FLOOR, src, "-", names]
        t_floor, t_read = _run(floor)[0], _run(reading)[0]
        for _ in range(args.repeat):
            t, p = _run(ours)
            t_ours, peak = min(t_ours, t), max(peak, p)
            t_floor = min(t_floor, _run(floor)[0])
            t_read = min(t_read, _run(reading)[0])
        size = _input_bytes(src)
        with open(os.path.join(src, "parallaxes.csv"), "rb") as fh:
            n_point = sum(1 for _ in fh) - 1
        print(f"{n:8d} {n_rows:10d} {n_point:10d} {size / 1e6:8.1f} {t_ours:7.2f} "
              f"{t_floor:7.2f} {t_ours / t_floor:6.2f} {t_read:6.2f} {t_ours / t_read:6.2f} "
              f"{peak / 1e6:7.0f} {peak / size:10.2f} {1e6 * t_ours / n_point:11.2f}",
              flush=True)
    print("goals: ratio <= 3 at 10^4 benchmarks (1000 profiles), <= 2 at 10^5 (10^4 "
          "profiles); peak <= 3x the input; us/pointing about constant")
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main()
