"""A large survey for scaling tests and benches: the demo survey repeated.

The bundled demo (one profile line of 12 benchmarks, two partial alignments,
8 plates a series, forward and backward passes, one gross pointing error) is
copied ``n`` times side by side on a grid of ``spacing`` metres, each copy
with its own ids (``K<k>R<i>``), profile (``P<k>``) and alignments
(``K<k>A1``, ``K<k>A2``).  A translation changes none of the photogrammetric
records, so every copy is a valid survey of the same format
``profileshift/1``; ``n = 1000`` gives 12 000 benchmarks.

Usage::

    from big_survey import write_big_survey
    path = write_big_survey(tmp_dir, n_profiles=1000)     # -> tmp_dir/survey.toml
"""

import csv
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "core" / "data" / "demo"

__all__ = ["write_big_survey"]


def _read(name):
    with open(DEMO / name, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def _write(path, header, rows):
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(header)
        w.writerows(rows)


def _offsets(n, spacing, per_row):
    return [((k % per_row) * spacing, (k // per_row) * spacing) for k in range(n)]


def write_big_survey(folder, n_profiles, spacing=600.0, per_row=40, name=None):
    """Write ``folder/survey.toml`` and its four tables; return the survey's path.

    Parameters
    ----------
    folder : str or Path
        Created if missing.
    n_profiles : int
        Copies of the demo's profile line (12 benchmarks each).
    spacing : float
        Distance between neighbouring copies, m (E and N).
    per_row : int
        Copies along E before the next row (N).
    """
    folder = Path(folder)
    os.makedirs(folder, exist_ok=True)
    offs = _offsets(n_profiles, spacing, per_row)
    bh, brows = _read("benchmarks.csv")
    _write(folder / "benchmarks.csv", bh,
           [[f"K{k}{r[0]}", f"P{k}", f"K{k}{r[2]}" if r[2] else "",
             f"{float(r[3]) + dE:.3f}", f"{float(r[4]) + dN:.3f}", r[5]]
            for k, (dE, dN) in enumerate(offs) for r in brows])
    for table in ("geodetic.csv", "taping.csv"):
        h, rows = _read(table)
        _write(folder / table, h, [[f"K{k}{r[0]}"] + r[1:] for k in range(n_profiles)
                                   for r in rows])
    ph, prow = _read("parallaxes.csv")
    _write(folder / "parallaxes.csv", ph, [[f"K{k}{r[0]}", r[1], f"K{k}{r[2]}"] + r[3:]
                                           for k in range(n_profiles) for r in prow])
    (folder / "survey.toml").write_text(_toml(n_profiles, name), encoding="utf-8")
    return str(folder / "survey.toml")


def _toml(n, name):
    demo = (DEMO / "survey.toml").read_text(encoding="utf-8")
    head = demo.split("[[profile]]")[0].replace(
        'name = "Example landslide, profile line P1"',
        f'name = "{name or f"Generated landslide, {n} profile lines"}"')
    tail = "[tables]" + demo.split("[tables]")[1]
    parts = [head]
    for k in range(n):
        parts.append(f'[[profile]]\nid = "P{k}"\ncommon_line = ["K{k}R1", "K{k}R12"]\n\n')
    for k in range(n):
        for aid, st, tg, ctl, h, dh in (("A1", "R1", "R7", "R2", 1.45, 165.3),
                                        ("A2", "R7", "R12", "R8", 1.52, -42.5)):
            parts.append(f'[[alignment]]\nid = "K{k}{aid}"\nprofile = "P{k}"\n'
                         f'station = "K{k}{st}"\ntarget = "K{k}{tg}"\ncontrols = ["K{k}{ctl}"]\n'
                         f'instrument_height_m = {h}\ninstrument_height_change_mm = {dh}\n'
                         f'focal_length_change_mm = 0.0\n\n')
    parts.append(tail)
    return "".join(parts)
