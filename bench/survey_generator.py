"""Synthetic surveys of many profiles, written as the four CSV tables and a survey.toml.

Each profile is a line of partial alignments end to end (the target of one is the
station of the next), like the demo: per alignment one control near the camera,
then photographed benchmarks, then the target.  Images are exact (the reference
camera aimed at its target, the current one at the moved target from the moved
station, raised by the instrument height change), plus a comparator offset per
plate and 1.5 micrometre pointing noise.  Every (point, plate, pass) has two or
three pointings, forward and backward.

With the defaults (two alignments of 4 and 3 photographed benchmarks, 10
benchmarks a profile, 8 plates) 1000 profiles give 10^4 benchmarks and about
3.8e5 pointing rows.

The tables are formatted with numpy alone (digits by integer arithmetic into a
byte matrix, padding dropped), so 10^4 profiles (3.8e6 rows, ~200 MB) take
seconds to write.

Usage::

    python bench/survey_generator.py OUTDIR --profiles 1000 [--seed 0]
"""

import argparse
import os
import time

import numpy as np

F = 190.0
PLATES = 8
CRS = "EPSG:32635"


# ---- text of columns, vectorised ---------------------------------------------------

def _digits(a, width):
    """(n, width) ASCII digits of non-negative ints ``a``, leading zeros as 0 bytes
    (the units digit always kept)."""
    p = 10 ** np.arange(width - 1, -1, -1, dtype=np.int64)
    d = (a[:, None] // p) % 10
    out = (d + 48).astype(np.uint8)
    lead = (a[:, None] < p) & (p > 1)
    out[lead] = 0
    return out


def fixed_bytes(v, decimals):
    """(n, w) byte matrix of ``v`` with ``decimals`` decimals (round half away,
    good enough for synthetic data); 0 bytes are padding."""
    q = np.round(np.asarray(v, float) * 10 ** decimals).astype(np.int64)
    a = np.abs(q)
    ip, fp = a // 10 ** decimals, a % 10 ** decimals
    width = max(len(str(int(ip.max()))) if ip.size else 1, 1)
    sign = np.where(q < 0, ord("-"), 0).astype(np.uint8)[:, None]
    parts = [sign, _digits(ip, width)]
    if decimals:
        parts += [np.full((len(a), 1), ord("."), np.uint8), _digits(fp, decimals)]
        parts[-1][parts[-1] == 0] = ord("0")      # the fraction keeps its zeros
    return np.hstack(parts)


def int_bytes(v):
    return fixed_bytes(v, 0)


def label_bytes(labels, codes):
    """(n, w) byte matrix of ``labels[codes]`` (UTF-8, 0-padded)."""
    enc = [str(s).encode() for s in labels]
    w = max((len(e) for e in enc), default=1) or 1
    m = np.zeros((len(enc), w), np.uint8)
    for i, e in enumerate(enc):
        m[i, :len(e)] = np.frombuffer(e, np.uint8)
    return m[np.asarray(codes)]


def write_table(path, header, columns, chunk=500_000):
    """Write a CSV from byte-matrix makers: ``columns`` are callables (lo, hi) -> matrix."""
    n = None
    with open(path, "wb") as fh:
        fh.write((",".join(header) + "\n").encode())
        n = columns[0][1]
        for lo in range(0, n, chunk):
            hi = min(n, lo + chunk)
            mats = []
            for j, (make, _) in enumerate(columns):
                mats.append(make(lo, hi))
                sep = ord(",") if j < len(columns) - 1 else ord("\n")
                mats.append(np.full((hi - lo, 1), sep, np.uint8))
            m = np.hstack(mats).ravel()
            fh.write(m[m != 0].tobytes())


def _col(fn, n):
    return (fn, n)


# ---- geometry ----------------------------------------------------------------------

def generate(n_profiles, photographed=(4, 3), plates=PLATES, seed=0, empty_xz=0.0):
    """Arrays of a synthetic survey (see the module docstring).

    Returns
    -------
    dict of arrays: per benchmark (profile-major, ``per`` slots a profile) its
    coordinates, shifts and alignment code; the geodetic and taped rows; the
    pointings ``par``; ``alignments`` and ``profiles`` for the TOML.
    """
    rng = np.random.default_rng(seed)
    lay = _layout(photographed)
    site = _sites(rng, n_profiles, photographed, lay)
    shifts = _shifts(rng, n_profiles, lay)
    par = _pointings(rng, n_profiles, photographed, plates, site, shifts, empty_xz)
    out = dict(P=n_profiles, per=lay["per"], nal=len(photographed), **site, **shifts,
               **_rows(rng, n_profiles, photographed, lay, site, shifts), par=par)
    for k in ("E", "N", "H", "dE", "dN", "dH"):
        out[k] = out[k].ravel()
    return out


def _layout(photographed):
    """Benchmark slots of a profile: S1, [photographed of A1], T1 = S2, [of A2], T2, ...
    (the first photographed benchmark of each alignment is its control)."""
    per = 1 + sum(n + 1 for n in photographed)
    slot_al, slot_t = [-1], [False]
    for j, n in enumerate(photographed):
        slot_al += [j] * (n + 1)
        slot_t += [False] * n + [True]
    slot_ctl = np.zeros(per, bool)
    slot_ctl[np.cumsum([1] + [n + 1 for n in photographed[:-1]])] = True
    slot_t = np.array(slot_t)
    small = slot_t | slot_ctl
    small[0] = True                     # station, targets and controls barely move
    return dict(per=per, slot_al=np.array(slot_al), slot_t=slot_t, slot_ctl=slot_ctl,
                small=small)


def _sites(rng, P, photographed, lay):
    """Profiles on a grid 1.5 km apart in UTM 35N; per alignment its azimuth, length,
    instrument height and height change; the benchmarks' coordinates."""
    nal, per = len(photographed), lay["per"]
    pe = 300000.0 + 1500.0 * (np.arange(P) % 200)
    pn = 5300000.0 + 1500.0 * (np.arange(P) // 200)
    az0 = rng.uniform(0, 2 * np.pi, P)
    bend = rng.uniform(-0.4, 0.4, (P, nal))
    bend[:, 0] = 0.0
    az = az0[:, None] + np.cumsum(bend, axis=1)                      # [P, nal]
    D = rng.uniform(150.0, 250.0, (P, nal))
    h = rng.uniform(1.3, 1.6, (P, nal))
    dh = rng.uniform(-60.0, 60.0, (P, nal))                          # mm
    aE, aN = np.sin(az), np.cos(az)
    rE, rN = aN, -aE
    SE, SN, SH = (np.empty((P, nal + 1)) for _ in range(3))           # stations
    SE[:, 0], SN[:, 0], SH[:, 0] = pe, pn, 600.0
    for j in range(nal):
        SE[:, j + 1] = SE[:, j] + D[:, j] * aE[:, j]
        SN[:, j + 1] = SN[:, j] + D[:, j] * aN[:, j]
        SH[:, j + 1] = SH[:, j] - 0.08 * D[:, j] + rng.uniform(-1, 1, P)
    E, N, H, d_of = (np.zeros((P, per)) for _ in range(4))
    E[:, 0], N[:, 0], H[:, 0] = SE[:, 0], SN[:, 0], SH[:, 0]
    s = 1
    for j, n in enumerate(photographed):
        d = np.sort(rng.uniform(0.1, 0.95, (P, n)), axis=1) * D[:, j:j + 1]
        d[:, 0] = rng.uniform(12.0, 20.0, P)                         # the control, near
        d = np.sort(d, axis=1)
        off = rng.uniform(-2.0, 2.0, (P, n))
        sl = slice(s, s + n)
        d_of[:, sl] = d
        E[:, sl] = SE[:, j:j + 1] + d * aE[:, j:j + 1] + off * rE[:, j:j + 1]
        N[:, sl] = SN[:, j:j + 1] + d * aN[:, j:j + 1] + off * rN[:, j:j + 1]
        H[:, sl] = SH[:, j:j + 1] - 0.08 * d + rng.uniform(-1.0, 1.0, (P, n))
        d_of[:, s + n] = D[:, j]
        E[:, s + n], N[:, s + n], H[:, s + n] = SE[:, j + 1], SN[:, j + 1], SH[:, j + 1]
        s += n + 1
    return dict(E=np.round(E, 3), N=np.round(N, 3), H=np.round(H, 3), d_of=d_of, aE=aE,
                aN=aN, rE=rE, rN=rN, h=h, dh=dh)


def _shifts(rng, P, lay):
    """Map shifts (mm): photographed benchmarks move, the rest barely."""
    per = lay["per"]
    amp = np.where(lay["small"], 8.0, 200.0)
    amp[lay["slot_ctl"]] = 4.0
    return dict(dE=rng.uniform(-1, 1, (P, per)) * amp, dN=rng.uniform(-1, 1, (P, per)) * amp,
                dH=rng.uniform(-1, 1, (P, per)) * amp * 0.5)


def _images(site, shifts, j, st, sv):
    """Reference and current raw images (mm) of the points ``sv`` of alignment ``j``
    from its station slot ``st``: [P, G] each."""
    E, N, H, dE, dN, dH = (site["E"], site["N"], site["H"], shifts["dE"], shifts["dN"],
                           shifts["dH"])
    aE, aN, rE, rN = (site[k][:, j:j + 1] for k in ("aE", "aN", "rE", "rN"))
    ee, nn = E[:, sv] - E[:, st:st + 1], N[:, sv] - N[:, st:st + 1]
    X, Y = ee * rE + nn * rN, ee * aE + nn * aN
    Z = H[:, sv] - (H[:, st] + site["h"][:, j])[:, None]
    sx, sy = (dE[:, sv] * rE + dN[:, sv] * rN) / 1e3, (dE[:, sv] * aE + dN[:, sv] * aN) / 1e3
    C = ((dE[:, st:st + 1] * rE + dN[:, st:st + 1] * rN) / 1e3,
         (dE[:, st:st + 1] * aE + dN[:, st:st + 1] * aN) / 1e3,
         dH[:, st:st + 1] / 1e3 + site["dh"][:, j:j + 1] / 1e3)
    X1, Y1, Z1 = X + sx - C[0], Y + sy - C[1], Z + dH[:, sv] / 1e3 - C[2]
    al = np.arctan2(X1[:, 0], Y1[:, 0])[:, None]          # the camera aimed at moved O
    den = X1 * np.sin(al) + Y1 * np.cos(al)
    return (F * X / Y, F * Z / Y, F * (X1 * np.cos(al) - Y1 * np.sin(al)) / den,
            F * Z1 / den)


def _pointings(rng, P, photographed, plates, site, shifts, empty_xz):
    """The stereocomparator record: per profile, alignment and plate every point (the
    target first) in both passes, two or three pointings each."""
    nal = len(photographed)
    rows = []
    first = 1
    for j, n in enumerate(photographed):
        sv = np.array([first + n] + list(range(first, first + n)))      # target first
        st = 0 if j == 0 else first - 1                                  # previous target
        x0, z0, xc, zc = _images(site, shifts, j, st, sv)
        shape = (P, plates, len(sv), 2)                                  # [.., 2 passes]
        t = rng.uniform(-2.0, 2.0, (P, plates, 1, 1, 2))                 # comparator zero
        cols = dict(px=(xc - x0)[:, None, :, None] + t[..., 0],
                    pz=(zc - z0)[:, None, :, None] + t[..., 1],
                    x=(x0 - x0[:, :1])[:, None, :, None], z=(z0 - z0[:, :1])[:, None, :, None],
                    profile=np.arange(P)[:, None, None, None],
                    plate=np.arange(1, plates + 1)[None, :, None, None],
                    slot=sv[None, None, :, None], fwd=np.array([True, False]))
        rows.append({k: np.broadcast_to(v, shape).ravel() for k, v in cols.items()})
        rows[-1]["al"] = np.full(rows[-1]["px"].size, j)
        first += n + 1
    base = {k: np.concatenate([r[k] for r in rows]) for k in rows[0]}
    # order: profile, alignment (plate, point, pass within each block already)
    order = np.argsort(base["profile"] * nal + base["al"], kind="stable")
    reps = rng.choice([2, 3], size=len(order), p=[0.36, 0.64])
    par = {k: np.repeat(v[order], reps) for k, v in base.items()}
    m = len(par["px"])
    noise = rng.normal(0.0, 0.0015, (4, m))
    for i, k in enumerate(("x", "z", "px", "pz")):
        par[k] = par[k] + noise[i]
    if empty_xz:
        par["empty"] = rng.random(m) < empty_xz
    return par


def _rows(rng, P, photographed, lay, site, shifts):
    """Per benchmark its alignment code; the geodetic rows (stations, targets,
    controls), the taped rows (the other photographed benchmarks); the TOML's
    alignments and profiles."""
    per, nal = lay["per"], len(photographed)
    slot_all = np.tile(np.arange(per), P)
    prof_all = np.repeat(np.arange(P), per)
    al_code = np.where(lay["slot_t"][slot_all] | (lay["slot_al"][slot_all] < 0), -1,
                       prof_all * nal + lay["slot_al"][slot_all])
    geo_b = np.flatnonzero(lay["small"][slot_all])
    tap_b = np.flatnonzero((al_code >= 0) & ~lay["slot_ctl"][slot_all])
    # taped along-line shift: the along component in the benchmark's alignment frame
    jj, pp = lay["slot_al"][slot_all[tap_b]], prof_all[tap_b]
    along = (shifts["dE"].ravel()[tap_b] * site["aE"][pp, jj]
             + shifts["dN"].ravel()[tap_b] * site["aN"][pp, jj])
    m_along = 1.0 + 0.1 * site["d_of"].ravel()[tap_b]
    along = along + rng.normal(0, 1, along.size) * m_along * 0.3
    profiles = [dict(id=f"P{p}", common_line=[f"P{p}R0", f"P{p}R{per - 1}"]) for p in range(P)]
    first, al_rows = 1, []
    for j, n in enumerate(photographed):
        al_rows.append((j, 0 if j == 0 else first - 1, first + n, first))
        first += n + 1
    h, dh = site["h"], site["dh"]
    alignments = [dict(id=f"P{p}A{j + 1}", profile=f"P{p}", station=f"P{p}R{st}",
                       target=f"P{p}R{tg}", controls=[f"P{p}R{ctl}"],
                       instrument_height_m=round(float(h[p, j]), 3),
                       instrument_height_change_mm=round(float(dh[p, j]), 1))
                  for p in range(P) for j, st, tg, ctl in al_rows]
    return dict(al_code=al_code, prof=prof_all, geo_b=geo_b, tap_b=tap_b, along=along,
                m_along=m_along, alignments=alignments, profiles=profiles)


def _bench_labels(P, per):
    return [f"P{p}R{i}" for p in range(P) for i in range(per)]


def write_survey(out, n_profiles, photographed=(4, 3), plates=PLATES, seed=0,
                 empty_xz=0.0, name=None):
    """Generate and write ``out/survey.toml`` with its four tables; the toml's path."""
    os.makedirs(out, exist_ok=True)
    s = generate(n_profiles, photographed, plates, seed, empty_xz)
    P, per, nal = s["P"], s["per"], s["nal"]
    blabels = _bench_labels(P, per)
    plabels = [f"P{p}" for p in range(P)]
    alabels = [f"P{p}A{j + 1}" for p in range(P) for j in range(nal)] + [""]
    nb = P * per
    write_table(os.path.join(out, "benchmarks.csv"), ["id", "profile", "alignment", "E_m",
                                                      "N_m", "H_m"], [
        (lambda lo, hi: label_bytes(blabels, np.arange(lo, hi)), nb),
        (lambda lo, hi: label_bytes(plabels, s["prof"][lo:hi]), nb),
        (lambda lo, hi: label_bytes(alabels, s["al_code"][lo:hi]), nb),
        (lambda lo, hi: fixed_bytes(s["E"][lo:hi], 3), nb),
        (lambda lo, hi: fixed_bytes(s["N"][lo:hi], 3), nb),
        (lambda lo, hi: fixed_bytes(s["H"][lo:hi], 3), nb)])
    gb = s["geo_b"]
    ng = len(gb)
    write_table(os.path.join(out, "geodetic.csv"), ["id", "dE_mm", "dN_mm", "dH_mm",
                                                    "m_plan_mm", "m_H_mm"], [
        (lambda lo, hi: label_bytes(blabels, gb[lo:hi]), ng),
        (lambda lo, hi: fixed_bytes(s["dE"][gb[lo:hi]], 3), ng),
        (lambda lo, hi: fixed_bytes(s["dN"][gb[lo:hi]], 3), ng),
        (lambda lo, hi: fixed_bytes(s["dH"][gb[lo:hi]], 3), ng),
        (lambda lo, hi: fixed_bytes(np.full(hi - lo, 0.5), 3), ng),
        (lambda lo, hi: fixed_bytes(np.full(hi - lo, 0.5), 3), ng)])
    tb = s["tap_b"]
    nt = len(tb)
    write_table(os.path.join(out, "taping.csv"), ["id", "d_along_mm", "m_along_mm"], [
        (lambda lo, hi: label_bytes(blabels, tb[lo:hi]), nt),
        (lambda lo, hi: fixed_bytes(s["along"][lo:hi], 3), nt),
        (lambda lo, hi: fixed_bytes(s["m_along"][lo:hi], 3), nt)])
    par = s["par"]
    n = len(par["px"])
    bcode = par["profile"] * per + par["slot"]
    acode = par["profile"] * nal + par["al"]
    empty = par.get("empty")

    def xz(c):
        def make(lo, hi):
            m = fixed_bytes(par[c][lo:hi], 3)
            if empty is not None:
                m[empty[lo:hi]] = 0
            return m
        return make
    write_table(os.path.join(out, "parallaxes.csv"), ["alignment", "plate", "id", "pass",
                                                      "x_mm", "z_mm", "px_mm", "pz_mm"], [
        (lambda lo, hi: label_bytes(alabels, acode[lo:hi]), n),
        (lambda lo, hi: int_bytes(par["plate"][lo:hi]), n),
        (lambda lo, hi: label_bytes(blabels, bcode[lo:hi]), n),
        (lambda lo, hi: label_bytes(["B", "F"], par["fwd"][lo:hi].astype(int)), n),
        (xz("x"), n), (xz("z"), n),
        (lambda lo, hi: fixed_bytes(par["px"][lo:hi], 3), n),
        (lambda lo, hi: fixed_bytes(par["pz"][lo:hi], 3), n)])
    path = os.path.join(out, "survey.toml")
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(_toml(name or f"synthetic, {P} profiles", s["profiles"], s["alignments"]))
    return path


def _toml(name, profiles, alignments):
    out = [f'format = "profileshift/1"\nname = "{name}"\ncrs = "{CRS}"\n',
           '[epochs]\nreference = "2001-05-14"\ncurrent = "2002-05-20"\n',
           f"[camera]\nfocal_length_mm = {F}\n",
           '[tables]\nbenchmarks = "benchmarks.csv"\ngeodetic = "geodetic.csv"\n'
           'taping = "taping.csv"\nparallaxes = "parallaxes.csv"\n',
           '[options]\npass_tolerance_mm = 0.015\nmethod = "rigorous"\n']
    for p in profiles:
        out.append(f'[[profile]]\nid = "{p["id"]}"\ncommon_line = ["{p["common_line"][0]}", '
                   f'"{p["common_line"][1]}"]\n')
    for a in alignments:
        out.append(
            f'[[alignment]]\nid = "{a["id"]}"\nprofile = "{a["profile"]}"\n'
            f'station = "{a["station"]}"\ntarget = "{a["target"]}"\n'
            f'controls = [{", ".join(chr(34) + c + chr(34) for c in a["controls"])}]\n'
            f'instrument_height_m = {a["instrument_height_m"]}\n'
            f'instrument_height_change_mm = {a["instrument_height_change_mm"]}\n')
    return "\n".join(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--profiles", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--plates", type=int, default=PLATES)
    args = ap.parse_args(argv)
    t = time.perf_counter()
    path = write_survey(args.out, args.profiles, plates=args.plates, seed=args.seed)
    size = sum(os.path.getsize(os.path.join(args.out, f)) for f in os.listdir(args.out))
    print(f"{path}: {size / 1e6:.1f} MB in {time.perf_counter() - t:.1f} s")


if __name__ == "__main__":
    main()
