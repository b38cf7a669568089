"""Time the adjusted method: one alignment, 50 benchmarks, 8 plates, 4 controls.

Run: python bench/bench_adjustment.py  (prints the time; no assertion)
"""
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

import forward as fw  # noqa: E402


def build(tmp):
    rng = np.random.default_rng(1)
    n = 54
    d = np.sort(rng.uniform(15.0, 280.0, n))
    ctl = tuple(f"B{i + 1}" for i in (0, 10, 25, 40))
    shifts = {f"B{i + 1}": tuple(rng.uniform(-200, 200, 3)) for i in range(n)}
    for b in ("S", "O") + ctl:
        shifts[b] = tuple(rng.uniform(-30, 30, 3))
    site = fw.straight_site(target_distance_m=300.0, benchmark_distances_m=list(d),
                            offsets_m=list(rng.uniform(-2, 2, n)),
                            heights_m=list(rng.uniform(-1, 1, n)), slope=-0.05,
                            shifts_mm=shifts, controls=ctl, orientation_sigma_rad=1e-4,
                            instrument_height_change_mm=165.3)
    fw.simulate(site, tmp, rng=rng, pointing_sigma_mm=0.002, geodetic_noise=True,
                taping_noise=True)
    from profileshift import read_survey
    return read_survey(Path(tmp) / "survey.toml")


def main():
    from profileshift.method.adjustment import reduce_adjusted
    with tempfile.TemporaryDirectory() as tmp:
        survey = build(tmp)
    nb = int((survey.ap_role == 2).sum())
    nc = len(survey.alignments[0].controls)
    reduce_adjusted(survey)                       # warm-up
    times = []
    for _ in range(10):
        t = time.perf_counter()
        res = reduce_adjusted(survey)
        times.append(time.perf_counter() - t)
    info = res.meta["alignments"][0]["adjustment"]
    print(f"adjusted: 1 alignment, {nb} benchmarks, {survey.n_plates_max} plates, {nc} controls: "
          f"best {min(times) * 1e3:.1f} ms, median {np.median(times) * 1e3:.1f} ms "
          f"({info['iterations']} Gauss-Newton iterations, redundancy {info['redundancy']}, "
          f"variance factor {info['variance_factor']:.3f})")


if __name__ == "__main__":
    main()
