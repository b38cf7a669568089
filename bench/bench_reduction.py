"""Speed of the reduction: 10^6 benchmark-plate records.

Prints, measured in this one run (machines here are noisy, so only ratios
from the same run mean anything):

* the vectorised reduction (``reduce_survey``, rigorous, with orientation from
  one control per alignment, pass means, plate means, a-priori errors and all
  frames) against a straightforward per-record pure-Python implementation of
  the same reduction (goal: >= 30x faster); the pure-Python one runs on a
  subset of alignments and is scaled per record (it is linear in the records);
  its numbers are checked against the vectorised ones;
* against one fused numpy evaluation of the rigorous ray formulas on the same
  records (goal: <= 3x slower);
* the start-up time of ``profileshift --help`` (goal < 0.5 s).

Usage: ``.venv/bin/python bench/bench_reduction.py [--benchmarks 125000]``
"""

import argparse
import math
import os
import subprocess
import sys
import time

import numpy as np

from profileshift import reduce_survey
from profileshift import build_survey
from profileshift import RawTable

F = 190.0


def make_survey(n_align, n_bench, n_plates, seed=0):
    """A synthetic survey: straight alignments, exact ideal images, 1 um noise."""
    rng = np.random.default_rng(seed)
    bm_rows, geo_rows, tap_rows, par = [], [], [], []
    alignments = []
    for a in range(n_align):
        az = rng.uniform(0, 2 * np.pi)
        aE, aN = np.sin(az), np.cos(az)
        rE, rN = aN, -aE
        E0, N0, H0 = 300000 + 5000 * (a % 20), 5400000 + 5000 * (a // 20), 500.0
        D = rng.uniform(150, 300)
        h = 1.5
        d = np.concatenate([[D], [12.0], np.sort(rng.uniform(15, 0.95 * D, n_bench))])
        off = np.concatenate([[0.0], rng.uniform(-2, 2, n_bench + 1)])
        Z = -0.06 * d + rng.uniform(-1, 1, d.size) - h          # relative to the camera
        ids = [f"A{a}T", f"A{a}C"] + [f"A{a}B{i}" for i in range(n_bench)]
        bm_rows.append([f"A{a}S", "P", "", E0, N0, H0])
        for i, bid in enumerate(ids):
            bm_rows.append([bid, "P", "" if i == 0 else f"A{a}",
                            E0 + d[i] * aE + off[i] * rE, N0 + d[i] * aN + off[i] * rN,
                            H0 + h + Z[i]])
        sh = rng.uniform(-0.2, 0.2, (d.size, 3))                 # m: across, along, up
        sh[0] = rng.uniform(-0.03, 0.03, 3)
        sh[1] = rng.uniform(-0.005, 0.005, 3)
        S = rng.uniform(-0.02, 0.02, 3)
        for bid, s in ((f"A{a}S", S), (ids[0], sh[0]), (ids[1], sh[1])):
            dE = (s[0] * rE + s[1] * aE) * 1e3
            dN = (s[0] * rN + s[1] * aN) * 1e3
            geo_rows.append([bid, dE, dN, s[2] * 1e3, 0.5, 0.5])
        for i in range(2, d.size):
            tap_rows.append([ids[i], sh[i, 1] * 1e3, ""])
        # ideal images (current camera aimed at the moved target)
        X0, Y0 = off, d
        x0, z0 = F * X0 / Y0, F * Z / Y0
        C = np.array([S[0], S[1], S[2]])
        X1, Y1, Z1 = X0 + sh[:, 0] - C[0], Y0 + sh[:, 1] - C[1], Z + sh[:, 2] - C[2]
        al = math.atan2(X1[0], Y1[0])
        xc = F * (X1 * math.cos(al) - Y1 * math.sin(al)) / (X1 * math.sin(al) + Y1 * math.cos(al))
        zc = F * Z1 / (X1 * math.sin(al) + Y1 * math.cos(al))
        for k in range(1, n_plates + 1):
            t = rng.uniform(-2, 2, 2)
            for ps in ("F", "B"):
                e = rng.normal(0, 0.001, (d.size, 2))
                px = xc - x0 + t[0] + e[:, 0]
                pz = zc - z0 + t[1] + e[:, 1]
                par.append(np.stack([np.full(d.size, a), np.full(d.size, k),
                                     np.arange(d.size), np.full(d.size, ps == "F"),
                                     x0 - x0[0], z0 - z0[0], px, pz], -1))
        alignments.append(dict(id=f"A{a}", profile="P", station=f"A{a}S", target=ids[0],
                               controls=[ids[1]], instrument_height_m=h,
                               instrument_height_change_mm=0.0))
    par = np.concatenate(par)
    a_ids = np.array([f"A{a}" for a in range(n_align)], dtype=object)
    p_rows = [[a_ids[int(r[0])], int(r[1]),
               (f"A{int(r[0])}T" if r[2] == 0 else f"A{int(r[0])}C" if r[2] == 1
                else f"A{int(r[0])}B{int(r[2]) - 2}"),
               "F" if r[3] else "B", r[4], r[5], r[6], r[7]] for r in par]
    meta = {"format": "profileshift/1", "name": "bench", "crs": "EPSG:32635",
            "epochs": {"reference": "2000-01-01", "current": "2001-01-01"},
            "camera": {"focal_length_mm": F}, "profile": [{"id": "P"}],
            "alignment": alignments, "options": {"pass_tolerance_mm": 0.015}}
    tables = {
        "benchmarks": RawTable("benchmarks", ["id", "profile", "alignment", "E_m", "N_m", "H_m"],
                               bm_rows),
        "geodetic": RawTable("geodetic", ["id", "dE_mm", "dN_mm", "dH_mm", "m_plan_mm",
                                          "m_H_mm"], geo_rows),
        "taping": RawTable("taping", ["id", "d_along_mm", "m_along_mm"], tap_rows),
        "parallaxes": RawTable("parallaxes", ["alignment", "plate", "id", "pass", "x_mm", "z_mm",
                                              "px_mm", "pz_mm"], p_rows),
    }
    return build_survey(meta, tables, source="bench")


# ---------------------------------------------------------------------------
# the same reduction, one record at a time, in plain Python

def _rot(al, ka, om):
    ca, sa, ck, sk, co, so = (math.cos(al), math.sin(al), math.cos(ka), math.sin(ka),
                              math.cos(om), math.sin(om))
    Ra = [[ca, sa, 0.0], [-sa, ca, 0.0], [0.0, 0.0, 1.0]]
    Rx = [[1.0, 0.0, 0.0], [0.0, co, -so], [0.0, so, co]]
    Ry = [[ck, 0.0, sk], [0.0, 1.0, 0.0], [-sk, 0.0, ck]]

    def mul(A, B):
        return [[sum(A[i][k] * B[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    return mul(mul(Ra, Rx), Ry)


def _proj(P, C, R, f):
    d = [P[i] - C[i] for i in range(3)]
    q = [sum(R[i][j] * d[i] for i in range(3)) for j in range(3)]
    return f * q[0] / q[1], f * q[2] / q[1]


def pure_python(survey, geo, alignments):
    """Per-record reduction of the alignments given (indices); returns {g: (dX, dZ)}."""
    po = survey.pointings
    acc = {}
    sel_g = set(np.flatnonzero(np.isin(survey.ap_alignment, alignments)).tolist())
    g_list, k_list, fw_list = po.g.tolist(), po.k.tolist(), po.forward.tolist()
    px_l, pz_l, x_l, z_l = po.px.tolist(), po.pz.tolist(), po.x.tolist(), po.z.tolist()
    for i in range(len(g_list)):
        g = g_list[i]
        if g not in sel_g:
            continue
        key = (g, k_list[i])
        a = acc.setdefault(key, [0, 0.0, 0.0, 0, 0.0, 0.0, 0.0, 0.0, 0])
        if fw_list[i]:
            a[0] += 1; a[1] += px_l[i]; a[2] += pz_l[i]
        else:
            a[3] += 1; a[4] += px_l[i]; a[5] += pz_l[i]
        a[6] += x_l[i]; a[7] += z_l[i]; a[8] += 1
    mean = {}
    tol = survey.pass_tolerance_mm
    for key, a in acc.items():
        pf, zf, pb, zb = a[1] / a[0], a[2] / a[0], a[4] / a[3], a[5] / a[3]
        ok = abs(pf - pb) <= tol and abs(zf - zb) <= tol
        mean[key] = (0.5 * (pf + pb), 0.5 * (zf + zb), a[6] / a[8], a[7] / a[8], ok)
    out = {}
    f = geo.f
    for a in alignments:
        gs = np.flatnonzero(survey.ap_alignment == a).tolist()
        og, cg, bgs = gs[0], gs[1], gs[2:]
        S, O, O0 = geo.S[a].tolist(), geo.O[a].tolist(), geo.O0[a].tolist()
        C1 = [S[0], S[1], S[2] + geo.dh[a]]
        O1 = [O0[i] + O[i] for i in range(3)]
        al = math.atan2(O1[0] - C1[0], O1[1] - C1[1])
        zO = f * O0[2] / O0[1]
        f1 = geo.f1[a]
        per = {g: [] for g in bgs}
        for k in range(len(survey.plates[a])):
            mo, mc = mean[(og, k)], mean[(cg, k)]
            xcm = mc[2] + mc[0] - mo[0]
            zcm = mc[3] + mc[1] - mo[1]
            Yc = geo.Y[cg]
            sh = geo.shift[cg].tolist()
            Pc = [Yc * mc[2] / f + sh[0], Yc + sh[1], Yc * (mc[3] + zO) / f + sh[2]]
            ka = om = 0.0
            for _ in range(6):
                def pred(ka, om):
                    R = _rot(al, ka, om)
                    xc, zc = _proj(Pc, C1, R, f1)
                    xo, zo = _proj(O1, C1, R, f1)
                    return xc - xo, zc - zo
                p0 = pred(ka, om)
                h = 1e-6
                pk, pw = pred(ka + h, om), pred(ka, om + h)
                J = [[(pk[0] - p0[0]) / h, (pw[0] - p0[0]) / h],
                     [(pk[1] - p0[1]) / h, (pw[1] - p0[1]) / h]]
                r = [xcm - p0[0], zcm - p0[1]]
                lam = (0.002 / 0.05) ** 2
                n00 = J[0][0] ** 2 + J[1][0] ** 2 + lam
                n01 = J[0][0] * J[0][1] + J[1][0] * J[1][1]
                n11 = J[0][1] ** 2 + J[1][1] ** 2 + lam
                u0 = J[0][0] * r[0] + J[1][0] * r[1] - lam * ka
                u1 = J[0][1] * r[0] + J[1][1] * r[1] - lam * om
                det = n00 * n11 - n01 * n01
                s0, s1 = (n11 * u0 - n01 * u1) / det, (n00 * u1 - n01 * u0) / det
                ka, om = ka + s0, om + s1
                if max(abs(s0), abs(s1)) < 1e-12:
                    break
            R = _rot(al, ka, om)
            xo, zo = _proj(O1, C1, R, f1)
            for g in bgs:
                m = mean[(g, k)]
                if not m[4]:
                    continue
                Y = geo.Y[g]
                X0, Z0 = Y * m[2] / f, Y * (m[3] + zO) / f
                xr, zr = m[2] + m[0] - mo[0] + xo, m[3] + m[1] - mo[1] + zo
                dx = R[0][0] * xr + R[0][1] * f1 + R[0][2] * zr
                dy = R[1][0] * xr + R[1][1] * f1 + R[1][2] * zr
                dz = R[2][0] * xr + R[2][1] * f1 + R[2][2] * zr
                t = (Y + geo.shift[g][1] - C1[1]) / dy
                per[g].append((C1[0] + t * dx - X0, C1[2] + t * dz - Z0))
        for g, v in per.items():
            n = len(v)
            mx = sum(p[0] for p in v) / n
            mz = sum(p[1] for p in v) / n
            sx = math.sqrt(sum((p[0] - mx) ** 2 for p in v) / (n - 1))
            sz = math.sqrt(sum((p[1] - mz) ** 2 for p in v) / (n - 1))
            out[g] = (mx, mz, sx / math.sqrt(n), sz / math.sqrt(n))
    return out


def fused(po, G, P, o_of_g, b, a_b, x0, z0, Y, dY, C1, Rel, f1, xo, zo, zO):
    """One fused numpy evaluation of the rigorous formulas.

    Pass means by bincount, pseudo-parallaxes relative to O, the ray of the
    current camera (full rotation with the per-plate swing and tilt, ``Rel``:
    its 9 elements per alignment and plate) cut by the benchmark's along-line
    plane, plate mean and Bessel's standard deviation.  The least a vectorised
    reduction must compute; no validation, no a-priori errors, no frames.
    """
    key = po.g * P + po.k                # the grouping key of point and plate
    n = np.bincount(key, minlength=G * P).reshape(G, P)
    pxm = np.bincount(key, po.px, G * P).reshape(G, P) / n
    pzm = np.bincount(key, po.pz, G * P).reshape(G, P) / n
    xr = x0 + pxm[b] - pxm[o_of_g[b]] + xo[a_b]
    zr = z0 + pzm[b] - pzm[o_of_g[b]] + zo[a_b]
    R = [[Rel[i][j][a_b] for j in range(3)] for i in range(3)]
    fb = f1[a_b][:, None]
    dx = R[0][0] * xr + R[0][1] * fb + R[0][2] * zr
    dy = R[1][0] * xr + R[1][1] * fb + R[1][2] * zr
    dz = R[2][0] * xr + R[2][1] * fb + R[2][2] * zr
    C = C1[a_b]
    t = (Y + dY - C[:, 1, None]) / dy
    dX = C[:, 0, None] + t * dx - Y * x0 / f1[a_b][:, None]
    dZ = C[:, 2, None] + t * dz - Y * (z0 + zO[a_b][:, None]) / f1[a_b][:, None]
    mX, mZ = dX.mean(axis=1), dZ.mean(axis=1)
    sX = np.sqrt(((dX - mX[:, None]) ** 2).sum(axis=1) / (P - 1))
    sZ = np.sqrt(((dZ - mZ[:, None]) ** 2).sum(axis=1) / (P - 1))
    return mX, mZ, sX, sZ


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--alignments", type=int, default=125)
    ap.add_argument("--benchmarks", type=int, default=1000, help="per alignment")
    ap.add_argument("--plates", type=int, default=8)
    ap.add_argument("--python-alignments", type=int, default=6,
                    help="alignments reduced by the pure-Python implementation")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    s = make_survey(args.alignments, args.benchmarks, args.plates)
    n_rec = args.alignments * args.benchmarks * args.plates
    print(f"survey: {args.alignments} alignments x {args.benchmarks} benchmarks x "
          f"{args.plates} plates = {n_rec:,} benchmark-plate records, "
          f"{len(s.pointings):,} pointings (built in {time.perf_counter() - t0:.1f} s)")

    reduce_survey(s)                              # warm-up
    res = reduce_survey(s)

    from profileshift.method import camera as R
    from profileshift.method.geometry import geometry
    from profileshift.method.passes import pass_means
    geo = geometry(s)
    pm = pass_means(s)
    tg = np.flatnonzero(s.ap_role == 0)
    b = np.flatnonzero(s.ap_role == 2)
    ga = s.ap_alignment
    C1 = geo.S.copy(); C1[:, 2] += geo.dh
    O1 = geo.O0 + geo.O
    alpha = np.arctan2(O1[:, 0] - C1[:, 0], O1[:, 1] - C1[:, 1])
    Rot = R.rotation(alpha[:, None], res.plates["kappa"], res.plates["omega"])
    xo, zo = R.project(O1[:, None, :], C1[:, None, :], Rot, geo.f1[:, None])
    Rel = [[np.ascontiguousarray(Rot[:, :, i, j]) for j in range(3)] for i in range(3)]
    zO = geo.f * geo.Z[tg] / geo.Y[tg]
    a_b = ga[b]
    args_f = (s.pointings, len(s.ap_role), s.n_plates_max, tg[ga], b, a_b,
              pm["x"][b], pm["z"][b], geo.Y[b][:, None], geo.shift[b, 1][:, None],
              C1, Rel, geo.f1, xo, zo, zO)
    fX, fZ, _, _ = fused(*args_f)
    rows = s.ap_benchmark[b]
    err_f = max(np.abs(res["dX_mm"][rows] - fX).max(), np.abs(res["dZ_mm"][rows] - fZ).max())
    # interleaved, best of 5 each: both see the same machine load
    t_vec, t_full, t_fused = np.inf, np.inf, np.inf
    for _ in range(5):
        t_vec = min(t_vec, _time(lambda: reduce_survey(s, significance=False)))
        t_full = min(t_full, _time(lambda: reduce_survey(s)))
        t_fused = min(t_fused, _time(lambda: fused(*args_f)))

    sub = list(range(args.python_alignments))
    t_py_sub = np.inf
    for _ in range(3):                  # best of three, like the vectorised timings
        t1 = time.perf_counter()
        py = pure_python(s, geo, sub)
        t_py_sub = min(t_py_sub, time.perf_counter() - t1)
    n_sub = args.python_alignments * args.benchmarks * args.plates
    t_py = t_py_sub * n_rec / n_sub
    # the two implementations agree
    ids = {g: i for i, g in enumerate(b)}
    err = 0.0
    for g, (mx, mz, _, _) in py.items():
        row = int(np.flatnonzero(res["id"] == s.benchmarks.id[s.ap_benchmark[g]])[0])
        err = max(err, abs(res["dX_mm"][row] - mx), abs(res["dZ_mm"][row] - mz))
    del ids

    t2 = time.perf_counter()
    subprocess.run([os.path.join(os.path.dirname(sys.executable), "profileshift"), "--help"],
                   check=True, stdout=subprocess.DEVNULL)
    t_help = time.perf_counter() - t2

    print(f"vectorised reduce_survey          {t_vec:8.3f} s   (the reduction of issue 2: "
          "a-priori errors and all frames included)")
    print(f"  ... with the significance tests {t_full:8.3f} s   (issue 5's columns on top)")
    print(f"fused numpy ray formulas          {t_fused:8.3f} s")
    print(f"pure Python, per record           {t_py:8.3f} s  (measured on {n_sub:,} records: "
          f"{t_py_sub:.2f} s, scaled linearly)")
    print(f"pure Python vs vectorised agree to {err:.2e} mm, fused vs vectorised to "
          f"{err_f:.2e} mm")
    print(f"ratio pure-Python / vectorised    {t_py / t_vec:8.1f} x   (goal >= 30; the "
          "pure-Python one omits the a-priori errors and frames, so this understates it)")
    print(f"ratio vectorised / fused numpy    {t_vec / t_fused:8.2f} x   (goal <= 3)")
    print(f"profileshift --help               {t_help:8.3f} s   (goal < 0.5)")


def _time(fn):
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


if __name__ == "__main__":
    main()
