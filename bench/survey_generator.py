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
    dict with ``benchmarks``, ``geodetic``, ``taping``, ``parallaxes`` (dicts of
    columns: ``labels``/``codes`` pairs for text, arrays for numbers),
    ``alignments`` (list of dicts for the TOML) and ``profiles``.
    """
    rng = np.random.default_rng(seed)
    nal = len(photographed)
    P = n_profiles
    # benchmark layout per profile: S1, [ph of A1], T1=S2, [ph of A2], T2, ...
    per = 1 + sum(n + 1 for n in photographed)
    pos_align = []   # (alignment within profile, kind) per benchmark slot
    for j, n in enumerate(photographed):
        pos_align += [(j, "ph")] * n + [(j, "T")]
    slot_al = np.array([-1] + [a for a, _ in pos_align])
    slot_t = np.array([False] + [k == "T" for _, k in pos_align])
    slot_ctl = np.zeros(per, bool)
    start = 1
    for n in photographed:
        slot_ctl[start] = True
        start += n + 1
    slot_st = np.zeros(per, bool)
    slot_st[0] = True
    slot_st[1:] = slot_t[1:]          # a target is the next alignment's station (last: none)

    # sites: a grid of profiles 1.5 km apart in UTM 35N (inside its area of use)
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
    # station positions
    SE = np.empty((P, nal + 1))
    SN = np.empty((P, nal + 1))
    SH = np.empty((P, nal + 1))
    SE[:, 0], SN[:, 0], SH[:, 0] = pe, pn, 600.0
    for j in range(nal):
        SE[:, j + 1] = SE[:, j] + D[:, j] * aE[:, j]
        SN[:, j + 1] = SN[:, j] + D[:, j] * aN[:, j]
        SH[:, j + 1] = SH[:, j] - 0.08 * D[:, j] + rng.uniform(-1, 1, P)
    E = np.empty((P, per))
    N = np.empty((P, per))
    H = np.empty((P, per))
    d_of = np.zeros((P, per))
    x_of = np.zeros((P, per))
    E[:, 0], N[:, 0], H[:, 0] = SE[:, 0], SN[:, 0], SH[:, 0]
    s = 1
    for j, n in enumerate(photographed):
        d = np.sort(rng.uniform(0.1, 0.95, (P, n)), axis=1) * D[:, j:j + 1]
        d[:, 0] = rng.uniform(12.0, 20.0, P)                         # the control, near
        d = np.sort(d, axis=1)
        off = rng.uniform(-2.0, 2.0, (P, n))
        sl = slice(s, s + n)
        d_of[:, sl], x_of[:, sl] = d, off
        E[:, sl] = SE[:, j:j + 1] + d * aE[:, j:j + 1] + off * rE[:, j:j + 1]
        N[:, sl] = SN[:, j:j + 1] + d * aN[:, j:j + 1] + off * rN[:, j:j + 1]
        H[:, sl] = SH[:, j:j + 1] - 0.08 * d + rng.uniform(-1.0, 1.0, (P, n))
        d_of[:, s + n] = D[:, j]
        E[:, s + n], N[:, s + n], H[:, s + n] = SE[:, j + 1], SN[:, j + 1], SH[:, j + 1]
        s += n + 1
    E, N, H = np.round(E, 3), np.round(N, 3), np.round(H, 3)
    # shifts, map frame, mm: photographed benchmarks move, the rest barely
    small = slot_st | slot_t | slot_ctl
    amp = np.where(small, 8.0, 200.0)
    amp[slot_ctl] = 4.0
    dE = rng.uniform(-1, 1, (P, per)) * amp
    dN = rng.uniform(-1, 1, (P, per)) * amp
    dH = rng.uniform(-1, 1, (P, per)) * amp * 0.5

    # ---- pointings: per alignment, target first, then its photographed points ----
    rows = []
    for j, n in enumerate(photographed):
        first = 1 + sum(m + 1 for m in photographed[:j])
        slots = [first + n] + list(range(first, first + n))            # target first
        st_slot = 0 if j == 0 else first - 1          # the previous target
        sv = np.array(slots)
        # alignment frame of every point, reference camera at S + h
        cE, cN = E[:, st_slot], N[:, st_slot]
        cH = H[:, st_slot] + h[:, j]
        ee, nn = E[:, sv] - cE[:, None], N[:, sv] - cN[:, None]
        X = ee * rE[:, j:j + 1] + nn * rN[:, j:j + 1]
        Y = ee * aE[:, j:j + 1] + nn * aN[:, j:j + 1]
        Z = H[:, sv] - cH[:, None]
        sx = (dE[:, sv] * rE[:, j:j + 1] + dN[:, sv] * rN[:, j:j + 1]) / 1e3
        sy = (dE[:, sv] * aE[:, j:j + 1] + dN[:, sv] * aN[:, j:j + 1]) / 1e3
        sz = dH[:, sv] / 1e3
        Cx = (dE[:, st_slot] * rE[:, j] + dN[:, st_slot] * rN[:, j]) / 1e3
        Cy = (dE[:, st_slot] * aE[:, j] + dN[:, st_slot] * aN[:, j]) / 1e3
        Cz = dH[:, st_slot] / 1e3 + dh[:, j] / 1e3
        x0, z0 = F * X / Y, F * Z / Y
        X1, Y1, Z1 = X + sx - Cx[:, None], Y + sy - Cy[:, None], Z + sz - Cz[:, None]
        al = np.arctan2(X1[:, 0], Y1[:, 0])[:, None]
        den = X1 * np.sin(al) + Y1 * np.cos(al)
        xc = F * (X1 * np.cos(al) - Y1 * np.sin(al)) / den
        zc = F * Z1 / den
        G = len(slots)
        # [P, plates, G, 2 passes]
        t = rng.uniform(-2.0, 2.0, (P, plates, 1, 1, 2))
        shape = (P, plates, G, 2)
        px = np.broadcast_to((xc - x0)[:, None, :, None] + t[..., 0], shape)
        pz = np.broadcast_to((zc - z0)[:, None, :, None] + t[..., 1], shape)
        xr = np.broadcast_to((x0 - x0[:, :1])[:, None, :, None], px.shape)
        zr = np.broadcast_to((z0 - z0[:, :1])[:, None, :, None], px.shape)
        prof = np.broadcast_to(np.arange(P)[:, None, None, None], shape)
        plate = np.broadcast_to(np.arange(1, plates + 1)[None, :, None, None], shape)
        slot = np.broadcast_to(sv[None, None, :, None], shape)
        fwd = np.broadcast_to(np.array([True, False])[None, None, None, :], shape)
        rows.append(dict(profile=prof.ravel(), al=np.full(px.size, j), plate=plate.ravel(),
                         slot=slot.ravel(), fwd=fwd.ravel(), x=xr.ravel(), z=zr.ravel(),
                         px=px.ravel(), pz=pz.ravel(), g=G))
    base = {k: np.concatenate([r[k] for r in rows]) for k in rows[0] if k != "g"}
    # order: profile, alignment, plate (already plate, point, pass within each block)
    order = np.argsort(base["profile"] * nal + base["al"], kind="stable")
    base = {k: v[order] for k, v in base.items()}
    reps = rng.choice([2, 3], size=len(order), p=[0.36, 0.64])
    par = {k: np.repeat(v, reps) for k, v in base.items()}
    m = len(par["px"])
    noise = rng.normal(0.0, 0.0015, (4, m))
    par["x"] = par["x"] + noise[0]
    par["z"] = par["z"] + noise[1]
    par["px"] = par["px"] + noise[2]
    par["pz"] = par["pz"] + noise[3]
    if empty_xz:
        par["empty"] = rng.random(m) < empty_xz

    # ---- the tables ----------------------------------------------------------------
    slot_all = np.tile(np.arange(per), P)
    prof_all = np.repeat(np.arange(P), per)
    al_code = np.where(slot_t[slot_all] | (slot_al[slot_all] < 0), -1,
                       prof_all * nal + slot_al[slot_all])
    geo_b = np.flatnonzero(small[slot_all])
    tap_b = np.flatnonzero(~small[slot_all] | slot_ctl[slot_all])
    tap_b = np.flatnonzero((al_code >= 0) & ~slot_ctl[slot_all])
    # taped along-line shift: the along component in the benchmark's alignment frame
    jj = slot_al[slot_all[tap_b]]
    pp = prof_all[tap_b]
    along = (dE.ravel()[tap_b] * aE[pp, jj] + dN.ravel()[tap_b] * aN[pp, jj])
    m_along = 1.0 + 0.1 * d_of.ravel()[tap_b]
    along = along + rng.normal(0, 1, along.size) * m_along * 0.3
    alignments, profiles = [], []
    for p_ in range(P):
        profiles.append(dict(id=f"P{p_}", common_line=[f"P{p_}R0", f"P{p_}R{per - 1}"]))
    first = 1
    al_rows = []
    for j, n in enumerate(photographed):
        al_rows.append((j, 0 if j == 0 else first - 1, first + n, first))
        first += n + 1
    for p_ in range(P):
        for j, st, tg, ctl in al_rows:
            alignments.append(dict(
                id=f"P{p_}A{j + 1}", profile=f"P{p_}", station=f"P{p_}R{st}",
                target=f"P{p_}R{tg}", controls=[f"P{p_}R{ctl}"],
                instrument_height_m=round(float(h[p_, j]), 3),
                instrument_height_change_mm=round(float(dh[p_, j]), 1)))
    return dict(P=P, per=per, nal=nal, E=E.ravel(), N=N.ravel(), H=H.ravel(),
                dE=dE.ravel(), dN=dN.ravel(), dH=dH.ravel(), al_code=al_code,
                prof=prof_all, geo_b=geo_b, tap_b=tap_b, along=along, m_along=m_along,
                par=par, alignments=alignments, profiles=profiles)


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
