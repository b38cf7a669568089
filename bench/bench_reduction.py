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

from profileshift import build_survey, reduce_survey
from profileshift.input.tables import RawTable, TextCodes

F = 190.0


def make_tables(n_align, n_bench, n_plates, seed=0):
    """A synthetic survey's metadata and tables (whole columns, as a bulk reader
    hands them over): straight alignments, exact ideal images, 1 um noise."""
    rng = np.random.default_rng(seed)
    A, n = n_align, n_bench + 2                      # points: target, control, benchmarks
    az = rng.uniform(0, 2 * np.pi, A)
    aE, aN = np.sin(az), np.cos(az)
    rE, rN = aN, -aE
    a = np.arange(A)
    E0, N0, H0 = 300000.0 + 5000 * (a % 20), 5400000.0 + 5000 * (a // 20), 500.0
    D = rng.uniform(150, 300, A)
    h = 1.5
    d = np.concatenate([D[:, None], np.full((A, 1), 12.0),
                        np.sort(rng.uniform(15, 0.95 * D[:, None], (A, n_bench)), axis=1)], 1)
    off = np.concatenate([np.zeros((A, 1)), rng.uniform(-2, 2, (A, n - 1))], axis=1)
    Z = -0.06 * d + rng.uniform(-1, 1, d.shape) - h          # relative to the camera
    sh = rng.uniform(-0.2, 0.2, (A, n, 3))                   # m: across, along, up
    sh[:, 0] = rng.uniform(-0.03, 0.03, (A, 3))
    sh[:, 1] = rng.uniform(-0.005, 0.005, (A, 3))
    S = rng.uniform(-0.02, 0.02, (A, 3))
    # benchmarks: per alignment its station, then target, control, benchmarks
    names = [[f"A{j}S", f"A{j}T", f"A{j}C"] + [f"A{j}B{i}" for i in range(n_bench)]
             for j in range(A)]
    labels = [x for row in names for x in row]
    per = n + 1
    E = np.concatenate([E0[:, None], E0[:, None] + d * aE[:, None] + off * rE[:, None]], 1)
    N = np.concatenate([N0[:, None], N0[:, None] + d * aN[:, None] + off * rN[:, None]], 1)
    H = np.concatenate([np.full((A, 1), H0), H0 + h + Z], 1)
    al_code = np.concatenate([np.full((A, 2), A), np.repeat(a[:, None], n - 1, 1)], 1)
    bench = {"id": TextCodes(np.arange(A * per), labels), "profile": TextCodes(
        np.zeros(A * per, np.int64), ["P"]), "alignment": TextCodes(
        al_code.ravel(), [f"A{j}" for j in range(A)] + [""]),
        "E_m": E.ravel(), "N_m": N.ravel(), "H_m": H.ravel()}
    # geodetic shifts of station, target and control (map frame, mm)
    s3 = np.stack([S, sh[:, 0], sh[:, 1]], axis=1)            # [A, 3, 3]
    dE = (s3[..., 0] * rE[:, None] + s3[..., 1] * aE[:, None]) * 1e3
    dN = (s3[..., 0] * rN[:, None] + s3[..., 1] * aN[:, None]) * 1e3
    geo = {"id": TextCodes((a[:, None] * per + np.arange(3)).ravel(), labels),
           "dE_mm": dE.ravel(), "dN_mm": dN.ravel(), "dH_mm": s3[..., 2].ravel() * 1e3,
           "m_plan_mm": np.full(3 * A, 0.5), "m_H_mm": np.full(3 * A, 0.5)}
    tap = {"id": TextCodes((a[:, None] * per + 3 + np.arange(n_bench)).ravel(), labels),
           "d_along_mm": sh[:, 2:, 1].ravel() * 1e3,
           "m_along_mm": np.ma.masked_all(A * n_bench)}
    par = _pointing_columns(rng, d, off, Z, sh, S, n_plates, per, labels)
    alignments = [dict(id=f"A{j}", profile="P", station=f"A{j}S", target=f"A{j}T",
                       controls=[f"A{j}C"], instrument_height_m=h,
                       instrument_height_change_mm=0.0) for j in range(A)]
    meta = {"format": "profileshift/1", "name": "bench", "crs": "EPSG:32635",
            "epochs": {"reference": "2000-01-01", "current": "2001-01-01"},
            "camera": {"focal_length_mm": F}, "profile": [{"id": "P"}],
            "alignment": alignments, "options": {"pass_tolerance_mm": 0.015}}
    tables = {k: RawTable.from_columns(k, v) for k, v in (
        ("benchmarks", bench), ("geodetic", geo), ("taping", tap), ("parallaxes", par))}
    return meta, tables


def _pointing_columns(rng, d, off, Z, sh, S, n_plates, per, labels):
    """The stereocomparator record: per alignment, plate and pass every point once;
    ideal images of the current camera aimed at the moved target, a comparator offset
    per plate and 1 um pointing noise."""
    A, n = d.shape
    X0, Y0 = off, d
    x0, z0 = F * X0 / Y0, F * Z / Y0
    X1, Y1, Z1 = (X0 + sh[..., 0] - S[:, 0:1], Y0 + sh[..., 1] - S[:, 1:2],
                  Z + sh[..., 2] - S[:, 2:3])
    al = np.arctan2(X1[:, 0], Y1[:, 0])[:, None]
    den = X1 * np.sin(al) + Y1 * np.cos(al)
    xc, zc = F * (X1 * np.cos(al) - Y1 * np.sin(al)) / den, F * Z1 / den
    shape = (A, n_plates, 2, n)
    t = rng.uniform(-2, 2, (A, n_plates, 1, 1, 2))
    e = rng.normal(0, 0.001, shape + (2,))
    px = (xc - x0)[:, None, None, :] + t[..., 0] + e[..., 0]
    pz = (zc - z0)[:, None, None, :] + t[..., 1] + e[..., 1]
    point = np.arange(A)[:, None] * per + 1 + np.arange(n)[None, :]     # rows of the ids
    return {"alignment": TextCodes(np.broadcast_to(np.arange(A)[:, None, None, None],
                                                   shape).ravel(), [f"A{j}" for j in range(A)]),
            "plate": np.broadcast_to(np.arange(1, n_plates + 1)[None, :, None, None],
                                     shape).ravel().astype(float),
            "id": TextCodes(np.broadcast_to(point[:, None, None, :], shape).ravel(), labels),
            "pass": TextCodes(np.broadcast_to(np.arange(2)[None, None, :, None],
                                              shape).ravel(), ["F", "B"]),
            "x_mm": np.broadcast_to((x0 - x0[:, :1])[:, None, None, :], shape).ravel(),
            "z_mm": np.broadcast_to((z0 - z0[:, :1])[:, None, None, :], shape).ravel(),
            "px_mm": px.ravel(), "pz_mm": pz.ravel()}


def make_survey(n_align, n_bench, n_plates, seed=0):
    """:func:`make_tables` validated into a survey (``build_survey``)."""
    meta, tables = make_tables(n_align, n_bench, n_plates, seed)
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


def _pass_means_py(survey, sel_g):
    """Per (point, plate): mean of the pass means of px, pz, mean x, z, and whether
    the passes agree within the tolerance."""
    po = survey.pointings
    acc = {}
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
    return mean


def _orient_py(geo, mean, og, cg, k, al, C1, O1, zO, f1):
    """Swing and tilt of plate k from the control (Gauss-Newton, weak prior)."""
    f = geo.f
    mo, mc = mean[(og, k)], mean[(cg, k)]
    xcm = mc[2] + mc[0] - mo[0]
    zcm = mc[3] + mc[1] - mo[1]
    Yc = geo.Y[cg]
    sh = geo.shift[cg].tolist()
    Pc = [Yc * mc[2] / f + sh[0], Yc + sh[1], Yc * (mc[3] + zO) / f + sh[2]]

    def pred(ka, om):
        R = _rot(al, ka, om)
        xc, zc = _proj(Pc, C1, R, f1)
        xo, zo = _proj(O1, C1, R, f1)
        return xc - xo, zc - zo
    ka = om = 0.0
    for _ in range(6):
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
    return ka, om


def _benchmark_py(geo, m, mo, R, C1, xo, zo, zO, f1, Y, dY):
    """dX, dZ of one benchmark on one plate: its ray cut by its along-line plane."""
    f = geo.f
    X0, Z0 = Y * m[2] / f, Y * (m[3] + zO) / f
    xr, zr = m[2] + m[0] - mo[0] + xo, m[3] + m[1] - mo[1] + zo
    dx = R[0][0] * xr + R[0][1] * f1 + R[0][2] * zr
    dy = R[1][0] * xr + R[1][1] * f1 + R[1][2] * zr
    dz = R[2][0] * xr + R[2][1] * f1 + R[2][2] * zr
    t = (Y + dY - C1[1]) / dy
    return C1[0] + t * dx - X0, C1[2] + t * dz - Z0


def pure_python(survey, geo, alignments):
    """Per-record reduction of the alignments given (indices); returns {g: (dX, dZ)}."""
    sel_g = set(np.flatnonzero(np.isin(survey.ap_alignment, alignments)).tolist())
    mean = _pass_means_py(survey, sel_g)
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
            ka, om = _orient_py(geo, mean, og, cg, k, al, C1, O1, zO, f1)
            R = _rot(al, ka, om)
            xo, zo = _proj(O1, C1, R, f1)
            for g in bgs:
                m = mean[(g, k)]
                if m[4]:
                    per[g].append(_benchmark_py(geo, m, mean[(og, k)], R, C1, xo, zo, zO,
                                                f1, geo.Y[g], geo.shift[g][1]))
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
    meta, tables = make_tables(args.alignments, args.benchmarks, args.plates)
    t_build = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        s = build_survey(meta, tables, source="bench")
        t_build = min(t_build, time.perf_counter() - t0)
    n_rec = args.alignments * args.benchmarks * args.plates
    print(f"survey: {args.alignments} alignments x {args.benchmarks} benchmarks x "
          f"{args.plates} plates = {n_rec:,} benchmark-plate records, "
          f"{len(s.pointings):,} pointings")
    reduce_survey(s)                              # warm-up
    res = reduce_survey(s)
    args_f, rows = _fused_inputs(s, res)
    fX, fZ, _, _ = fused(*args_f)
    err_f = max(np.abs(res["dX_mm"][rows] - fX).max(), np.abs(res["dZ_mm"][rows] - fZ).max())
    # interleaved, best of 5 each: both see the same machine load
    t_vec, t_full, t_fused = np.inf, np.inf, np.inf
    for _ in range(5):
        t_vec = min(t_vec, _time(lambda: reduce_survey(s, significance=False)))
        t_full = min(t_full, _time(lambda: reduce_survey(s)))
        t_fused = min(t_fused, _time(lambda: fused(*args_f)))
    t_py, t_py_sub, n_sub, err = _pure_python_timing(s, res, args)
    t2 = time.perf_counter()
    subprocess.run([os.path.join(os.path.dirname(sys.executable), "profileshift"), "--help"],
                   check=True, stdout=subprocess.DEVNULL)
    t_help = time.perf_counter() - t2
    print(f"build_survey (validation)         {t_build:8.3f} s   (best of 3; "
          f"{t_build / t_vec:.2f} x the reduction)")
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


def _fused_inputs(s, res):
    """The arguments of :func:`fused` from the survey and its geometry, and the
    benchmark rows they give."""
    from profileshift.method import camera as R
    from profileshift.method.geometry import geometry
    from profileshift.method.passes import pass_means
    geo = geometry(s)
    pm = pass_means(s)
    tg = np.flatnonzero(s.ap_role == 0)
    b = np.flatnonzero(s.ap_role == 2)
    ga = s.ap_alignment
    C1 = geo.S.copy()
    C1[:, 2] += geo.dh
    O1 = geo.O0 + geo.O
    alpha = np.arctan2(O1[:, 0] - C1[:, 0], O1[:, 1] - C1[:, 1])
    Rot = R.rotation(alpha[:, None], res.plates["kappa"], res.plates["omega"])
    xo, zo = R.project(O1[:, None, :], C1[:, None, :], Rot, geo.f1[:, None])
    Rel = [[np.ascontiguousarray(Rot[:, :, i, j]) for j in range(3)] for i in range(3)]
    zO = geo.f * geo.Z[tg] / geo.Y[tg]
    a_b = ga[b]
    return ((s.pointings, len(s.ap_role), s.n_plates_max, tg[ga], b, a_b,
             pm["x"][b], pm["z"][b], geo.Y[b][:, None], geo.shift[b, 1][:, None],
             C1, Rel, geo.f1, xo, zo, zO), s.ap_benchmark[b])


def _pure_python_timing(s, res, args):
    """Best of three of the pure-Python reduction of a few alignments, scaled to all
    records; and how far it is from the vectorised one (mm)."""
    from profileshift.method.geometry import geometry
    geo = geometry(s)
    sub = list(range(args.python_alignments))
    t_py_sub = np.inf
    for _ in range(3):
        t1 = time.perf_counter()
        py = pure_python(s, geo, sub)
        t_py_sub = min(t_py_sub, time.perf_counter() - t1)
    n_sub = args.python_alignments * args.benchmarks * args.plates
    n_rec = args.alignments * args.benchmarks * args.plates
    row = {bid: i for i, bid in enumerate(res["id"].tolist())}
    err = 0.0
    for g, (mx, mz, _, _) in py.items():
        i = row[s.benchmarks.id[s.ap_benchmark[g]]]
        err = max(err, abs(res["dX_mm"][i] - mx), abs(res["dZ_mm"][i] - mz))
    return t_py_sub * n_rec / n_sub, t_py_sub, n_sub, err


def _time(fn):
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


if __name__ == "__main__":
    main()
