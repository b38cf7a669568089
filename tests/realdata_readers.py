"""Readers of the public monitoring data used by the validation tests.

Test helpers only (not part of the package).  The data live outside the
repository in ``../shared/realdata`` (see its SOURCES.txt); nothing of them is
committed.
"""

import re
from pathlib import Path

import numpy as np

REALDATA = Path(__file__).resolve().parents[1].parent / "shared" / "realdata"


# ---------------------------------------------------------------------------
# Hannover dam crown (AmirAbbasSaberi/Observation-Analysis, P002)
# ---------------------------------------------------------------------------

def read_points(path):
    """``PointNo Y X`` rows -> (ids, coordinates (n, 2) in metres)."""
    rows = np.loadtxt(path)
    return rows[:, 0].astype(int), rows[:, 1:]


def read_lower_triangular(path):
    """Square matrix stored as its lower triangle (upper part zeros)."""
    m = np.loadtxt(path)
    return np.tril(m) + np.tril(m, -1).T


# ---------------------------------------------------------------------------
# Bernese 5.2 output (bbilgen/DefAn-for-GNSS-networks sample data)
# ---------------------------------------------------------------------------

def read_bernese_out(path):
    """Degrees of freedom, a-posteriori RMS of unit weight (m), reference
    epoch and station coordinates ``{name: (X, Y, Z)}`` (m, as printed to
    0.01 mm in the "Station coordinates and velocities" table)."""
    text = Path(path).read_text(errors="replace").splitlines()
    dof = rms = epoch = None
    coords = {}
    in_table = False
    current = None
    for line in text:
        if dof is None and "Degree of freedom (DOF)" in line:
            dof = int(line.split()[-1])
        elif rms is None and "A posteriori RMS of unit weight" in line:
            rms = float(line.split()[-2])
        elif line.strip().startswith("Reference epoch:"):
            epoch = line.split(":", 1)[1].strip()
            in_table = True
        elif in_table and "Troposphere parameters" in line:
            break
        elif in_table:
            m = re.match(r"^ (\S{4}) .*?\s+X\s+(\S+)\s+(\S+)", line)
            if m:
                current = m.group(1)
                coords[current] = [float(m.group(3))]
                continue
            m = re.match(r"^\s+([YZ])\s+(\S+)\s+(\S+)", line)
            if m and current is not None and len(coords[current]) < 3:
                coords[current].append(float(m.group(3)))
    coords = {k: tuple(v) for k, v in coords.items()}
    return {"dof": dof, "rms": rms, "epoch": epoch, "coords": coords}


def read_sinex(path):
    """SINEX estimates and full covariance.

    Returns ``(labels, values, cov)``: labels ``(site, 'X'|'Y'|'Z')`` in the
    file's parameter order, estimated values (m) and the symmetric covariance
    matrix (m^2) of SOLUTION/MATRIX_ESTIMATE L COVA.
    """
    lines = Path(path).read_text(errors="replace").splitlines()
    labels, values = [], []
    i = lines.index(next(l for l in lines if l.startswith("+SOLUTION/ESTIMATE")))
    for line in lines[i + 1:]:
        if line.startswith("-SOLUTION/ESTIMATE"):
            break
        if line.startswith("*"):
            continue
        f = line.split()
        labels.append((f[2], f[1][-1]))
        values.append(float(f[8]))
    m = len(labels)
    cov = np.zeros((m, m))
    i = lines.index(next(l for l in lines if l.startswith("+SOLUTION/MATRIX_ESTIMATE L COVA")))
    for line in lines[i + 1:]:
        if line.startswith("-SOLUTION/MATRIX_ESTIMATE"):
            break
        if line.startswith("*"):
            continue
        f = line.split()
        r, c = int(f[0]) - 1, int(f[1]) - 1
        for k, v in enumerate(f[2:]):
            cov[r, c + k] = float(v)
    cov = np.tril(cov) + np.tril(cov, -1).T
    return labels, np.array(values), cov


def read_defan_report(path):
    """Published single-point test and local displacements of the DefAn sample.

    Returns ``{"critical": float, "single": {site: (DX, DY, DZ, |d|, T, status)},
    "local": {site: (Dn, De, Du, |d|)}, "iterations": int}``.
    """
    text = Path(path).read_text(errors="replace")
    out = {"single": {}, "local": {}}
    out["critical"] = float(re.search(r"Critical Value on \S+ : (\S+)", text).group(1))
    out["iterations"] = int(re.search(r"Number of Iterations: (\d+)", text).group(1))
    t3 = text.split("Table 3:")[1].split("Table 4:")[0]
    for m in re.finditer(r"^(\w{4}) (\S+) (\S+) (\S+) (\S+) (\S+) (stable|unstable)$", t3, re.M):
        out["single"][m.group(1)] = tuple(float(m.group(k)) for k in range(2, 7)) + (m.group(7),)
    t4 = text.split("Table 4:")[1]
    for m in re.finditer(r"^(\w{4}) (\S+) (\S+) (\S+) (\S+)$", t4, re.M):
        out["local"][m.group(1)] = tuple(float(m.group(k)) for k in range(2, 6))
    return out
