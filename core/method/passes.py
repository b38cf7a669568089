"""The stereocomparator record per point and plate: pass means, tolerance, precision.

* :func:`pass_means`: means of the forward and backward passes, their
  differences and the pass tolerance, as dense ``[point g, plate k]`` arrays;
* :func:`usable_plates`: plates whose target pointing passed;
* :func:`pooled_pass_precision`: the pointing precision m = 1/2 sqrt([d^2]/n)
  per alignment;
* :func:`plate_mean`, :func:`student_factor`: the combination over plates.
"""

import functools

import numpy as np

__all__ = ["pass_means", "usable_plates", "pooled_pass_precision", "plate_mean",
           "student_factor"]


def pass_means(survey):
    """Means of the forward and backward passes per point and plate.

    Returns
    -------
    dict of ndarray, each ``[G, P]``
        ``px``, ``pz`` (mean of the pass means, mm), ``dpx``, ``dpz`` (pass
        differences F - B, NaN where a pass is missing), ``x``, ``z`` (mean
        reference image coordinates, NaN where not measured), ``present``,
        ``rejected``, ``valid`` (bool).
    """
    po = survey.pointings
    G, P = len(survey.ap_role), survey.n_plates_max
    n = G * P
    # one bincount per quantity over a doubled key: even = forward, odd = backward
    key2 = po.key2 if po.key2 is not None else (po.g * P + po.k) * 2 + (~po.forward)
    c2 = np.bincount(key2, minlength=2 * n).reshape(n, 2).astype(float)
    sx2 = np.bincount(key2, po.px, 2 * n).reshape(n, 2)
    sz2 = np.bincount(key2, po.pz, 2 * n).reshape(n, 2)
    cf, cb = c2[:, 0], c2[:, 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        pxf, pxb = sx2[:, 0] / cf, sx2[:, 1] / cb
        pzf, pzb = sz2[:, 0] / cf, sz2[:, 1] / cb
        both = (cf > 0) & (cb > 0)
        present = (cf + cb) > 0
        if np.array_equal(both, present):      # the usual record: every point in both passes
            px, pz = 0.5 * (pxf + pxb), 0.5 * (pzf + pzb)
            dpx, dpz = pxf - pxb, pzf - pzb
        else:
            px = np.where(both, 0.5 * (pxf + pxb), np.where(cf > 0, pxf, pxb))
            pz = np.where(both, 0.5 * (pzf + pzb), np.where(cf > 0, pzf, pzb))
            dpx = np.where(both, pxf - pxb, np.nan)
            dpz = np.where(both, pzf - pzb, np.nan)
        coords = {}
        key = key2 >> 1
        for name, v in (("x", po.x), ("z", po.z)):
            ok = ~np.isnan(v)
            if ok.all():
                coords[name] = np.bincount(key, v, n) / (cf + cb)
            else:
                coords[name] = (np.bincount(key[ok], v[ok], n)
                                / np.bincount(key[ok], minlength=n))
    tol = survey.pass_tolerance_mm
    rejected = both & ((np.abs(dpx) > tol) | (np.abs(dpz) > tol))
    valid = present & ~rejected
    out = dict(px=px, pz=pz, dpx=dpx, dpz=dpz, x=coords["x"], z=coords["z"],
               present=present, rejected=rejected, valid=valid)
    return {k: v.reshape(G, P) for k, v in out.items()}



def usable_plates(survey, pm, tg):
    """Plates that exist and whose target pointing passed the tolerance.

    Returns ``plate_exists``, ``plate_ok`` (bool ``[A, P]``) and the warnings
    naming every plate dropped because of its target.
    """
    P = pm["valid"].shape[1]
    nplates = np.array([len(p) for p in survey.plates])
    plate_exists = np.arange(P)[None, :] < nplates[:, None]
    plate_ok = plate_exists & pm["valid"][tg]
    warnings = []
    for a in np.flatnonzero((plate_exists & ~pm["valid"][tg]).any(axis=1)):
        ks = np.flatnonzero(plate_exists[a] & ~pm["valid"][tg[a]])
        warnings.append(f"{survey.alignments[a].id}: plate(s) "
                        f"{', '.join(str(survey.plates[a][k]) for k in ks)} dropped: the "
                        f"target's pass difference exceeds the tolerance")
    return plate_exists, plate_ok, warnings


def pooled_pass_precision(survey, pm, ga, A):
    """m = 1/2 sqrt([d^2]/n) from accepted pass differences, per alignment, [A, 2]."""
    ok = pm["valid"] & ~np.isnan(pm["dpx"])
    ones = np.ones(ok.shape[1])
    n = np.bincount(ga, ok @ ones, A)
    sx = np.bincount(ga, np.where(ok, pm["dpx"], 0.0) ** 2 @ ones, A)
    sz = np.bincount(ga, np.where(ok, pm["dpz"], 0.0) ** 2 @ ones, A)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = 0.5 * np.sqrt(np.stack([sx, sz], -1) / n[:, None])
    override = survey.options.get("parallax_sigma_mm")
    if override is not None:
        out[:] = float(override)
    return out


def plate_mean(v):
    """Mean over the plates (axis 1) of ``[n, P]``, NaN plates skipped where needed."""
    m = v.mean(axis=1)
    bad = np.isnan(m)
    if bad.any():
        m[bad] = np.nanmean(v[bad], axis=1)
    return m


@functools.lru_cache(maxsize=128)
def student_factor(n, prob=0.683):
    """t_{(1+prob)/2, n-1} / sqrt(n): the 0.683 half-width of a plate mean per unit s."""
    from ..statistics.distributions import t_halfwidth
    return float(t_halfwidth(1.0, n, prob))

