"""Geometry of the map layers as plain coordinate arrays (numpy only).

One formula in one place: the GeoPackage writer (:mod:`.gpkg`), the pictures
(:mod:`.pictures`) and the QGIS plugin (which has neither shapely nor
geopandas) all build their geometries from these functions.

Units: positions in metres of the survey's projected CRS (grid), shifts and
their covariances in millimetres (grid, as in the ``dE_mm``/``dN_mm``
result columns).  An *exaggeration* ``x`` draws a shift of ``d`` mm as a
line of ``x * d / 1000`` map metres: the tip of a vector is
``E + x * dE_mm / 1000, N + x * dN_mm / 1000``.
"""

import math

import numpy as np

from ..statistics.significance import error_ellipse

__all__ = ["vector_lines", "vector_tips", "choose_exaggeration", "nice_number",
           "error_ellipses", "ellipse_parameters", "alignment_lines", "profile_lines",
           "variance_along", "w_test_table", "shift_vectors", "ADJUSTMENT_FIELDS",
           "ONE_SIGMA_2D", "LAYER_NAMES"]

#: probability of the standard (1-sigma) error ellipse in two dimensions
ONE_SIGMA_2D = 0.3935

#: layer names, in drawing order (bottom first)
from .layer_names import LAYER_NAMES  # noqa: E402  (shared with the CLI)


def _f(a):
    return np.asarray(a, dtype=float)


def vector_tips(E, N, dE_mm, dN_mm, exaggeration):
    """Tips ``(E_tip, N_tip)`` of the exaggerated shift vectors (metres)."""
    x = _check_exaggeration(exaggeration)
    return _f(E) + x * _f(dE_mm) / 1000.0, _f(N) + x * _f(dN_mm) / 1000.0


def vector_lines(E, N, dE_mm, dN_mm, exaggeration):
    """Shift vectors as two-point lines.

    Parameters
    ----------
    E, N : array_like, shape (n,)
        Reference positions, map metres.
    dE_mm, dN_mm : array_like, shape (n,)
        Horizontal shifts (grid mm).
    exaggeration : float
        Drawing factor (> 0).

    Returns
    -------
    ndarray, shape (n, 2, 2)
        ``[i, 0] = (E, N)``, ``[i, 1] = (E, N) + exaggeration * shift / 1000``.
        Rows with a NaN shift contain NaN.
    """
    E, N = _f(E), _f(N)
    Et, Nt = vector_tips(E, N, dE_mm, dN_mm, exaggeration)
    out = np.empty((E.shape[0], 2, 2))
    out[:, 0, 0], out[:, 0, 1] = E, N
    out[:, 1, 0], out[:, 1, 1] = Et, Nt
    return out


def _check_exaggeration(x):
    x = float(x)
    if not (math.isfinite(x) and x > 0):
        raise ValueError(f"the exaggeration must be a finite number > 0, got {x!r}")
    return x


def nice_number(x):
    """The 1-2-5 number (..., 0.5, 1, 2, 5, 10, 20, ...) nearest to ``x`` in log scale."""
    x = float(x)
    if not (math.isfinite(x) and x > 0):
        raise ValueError(f"expected a positive number, got {x!r}")
    e = math.floor(math.log10(x))
    cands = [m * 10.0 ** k for k in (e - 1, e, e + 1) for m in (1.0, 2.0, 5.0)]
    best = min(cands, key=lambda c: abs(math.log(c / x)))
    return float(f"{best:.12g}")


def choose_exaggeration(E, N, d_horizontal_mm, fraction=0.07, min_extent_m=10.0):
    """Exaggeration that draws the largest shift as ``fraction`` of the site size.

    The site size is the larger side of the bounding box of ``E, N`` (at least
    ``min_extent_m``); the result is rounded to a 1-2-5 number, so the largest
    vector is drawn at about 5-10 % of the site (``fraction`` 0.07).  Without
    any finite non-zero shift the exaggeration is 1.
    """
    E, N, d = _f(E), _f(N), np.abs(_f(d_horizontal_mm))
    ok = np.isfinite(E) & np.isfinite(N)
    extent = min_extent_m
    if ok.any():
        extent = max(float(np.ptp(E[ok])), float(np.ptp(N[ok])), min_extent_m)
    dmax = float(np.nanmax(d)) if np.isfinite(d).any() else 0.0
    if not dmax > 0:
        return 1.0
    return nice_number(fraction * extent / (dmax / 1000.0))


def _confidence_k(confidence, k_sigma):
    if confidence is None:
        return float(k_sigma)
    c = float(confidence)
    if not 0.0 < c < 1.0:
        raise ValueError(f"confidence must be a probability in (0, 1), got {confidence!r}")
    return float(k_sigma) * float(error_ellipse(np.eye(2), conf=c)[0])


def ellipse_parameters(cov_EE, cov_EN, cov_NN, confidence=None, k_sigma=1.0):
    """Semi-axes (mm) and major-axis grid azimuth (deg, [0, 180)) of error ellipses.

    ``confidence`` None gives the standard (1-sigma) ellipse times ``k_sigma``;
    a probability (e.g. 0.95) scales it by ``sqrt(chi2_p(2))`` (known variance).
    The eigen-decomposition is :func:`..statistics.significance.error_ellipse`.
    """
    Q = np.empty(np.shape(cov_EE) + (2, 2))
    Q[..., 0, 0], Q[..., 1, 1] = _f(cov_EE), _f(cov_NN)
    Q[..., 0, 1] = Q[..., 1, 0] = _f(cov_EN)
    bad = ~np.isfinite(Q).all(axis=(-2, -1))
    Q[bad] = 0.0
    a, b, az = error_ellipse(Q, conf=None)
    k = _confidence_k(confidence, k_sigma)
    a, b, az = k * np.asarray(a, float), k * np.asarray(b, float), np.asarray(az, float)
    a[bad] = b[bad] = az[bad] = np.nan
    return a, b, az


def error_ellipses(E_tip, N_tip, cov_EE, cov_EN, cov_NN, exaggeration, confidence=None,
                   k_sigma=1.0, n_vertices=64):
    """Error ellipses of the horizontal shifts, drawn at the vector tips.

    Parameters
    ----------
    E_tip, N_tip : array_like, shape (n,)
        Centres (the tips of the exaggerated vectors), map metres.
    cov_EE, cov_EN, cov_NN : array_like, shape (n,)
        Covariance of (dE, dN), mm^2.
    exaggeration : float
        The vectors' exaggeration: semi-axes are drawn ``exaggeration * a / 1000`` m.
    confidence, k_sigma : see :func:`ellipse_parameters`.
    n_vertices : int
        Vertices of each ring (the ring is closed: ``n_vertices + 1`` points).

    Returns
    -------
    rings : ndarray, shape (n, n_vertices + 1, 2)
        Closed rings (first point repeated last); NaN where the covariance is not finite.
    a_mm, b_mm : ndarray, shape (n,)
        Semi-major and semi-minor axes of the (true size) ellipse, mm.
    azimuth_deg : ndarray, shape (n,)
        Grid azimuth of the major axis, degrees clockwise from grid north, [0, 180).
    """
    x = _check_exaggeration(exaggeration)
    E_tip, N_tip = _f(E_tip), _f(N_tip)
    a, b, az = ellipse_parameters(cov_EE, cov_EN, cov_NN, confidence, k_sigma)
    t = np.linspace(0.0, 2.0 * np.pi, int(n_vertices) + 1)
    t[-1] = 0.0                                            # exact closure
    ct, st = np.cos(t), np.sin(t)
    th = np.radians(az)[:, None]
    uE, uN = np.sin(th), np.cos(th)                        # major axis (grid azimuth az)
    vE, vN = np.cos(th), -np.sin(th)                       # minor axis, az + 90
    sa, sb = (x * a / 1000.0)[:, None], (x * b / 1000.0)[:, None]
    rings = np.empty((E_tip.shape[0], t.shape[0], 2))
    rings[..., 0] = E_tip[:, None] + sa * ct * uE + sb * st * vE
    rings[..., 1] = N_tip[:, None] + sa * ct * uN + sb * st * vN
    return rings, a, b, az


def shift_vectors(E, N, dE_mm, dN_mm, cov=None, exaggeration=None, confidence=None,
                  n_vertices=64, ellipses=True):
    """The vectors and error ellipses of horizontal shifts at points: the
    geometry and the columns the vectors and ellipses layers add.

    Parameters
    ----------
    E, N : array_like, shape (n,)
        Positions, map metres.
    dE_mm, dN_mm : array_like, shape (n,)
        Horizontal shifts, grid mm.
    cov : (cov_EE, cov_EN, cov_NN) of array_like, optional
        Their covariance, mm^2; no ellipses without it.
    exaggeration : float, optional
        Default :func:`choose_exaggeration`.
    confidence : float, optional
        Probability of the ellipses (default the 1-sigma ellipse, probability
        :data:`ONE_SIGMA_2D`).
    ellipses : bool
        False: the vectors alone.

    Returns
    -------
    dict
        ``exaggeration``; ``vectors``: (rows, columns, lines [m, 2, 2]) of the
        points with a position and a shift, columns ``dE_mm, dN_mm,
        d_horizontal_mm, azimuth_deg`` (grid), ``exaggeration``,
        ``drawn_length_m``; ``ellipses``: (rows, columns, rings) of those with a
        finite covariance, columns ``semi_major_mm, semi_minor_mm,
        major_azimuth_deg, confidence, exaggeration`` (None without ``cov``).
    """
    from ..method.frames import grid_azimuth
    E, N, dE, dN = _f(E), _f(N), _f(dE_mm), _f(dN_mm)
    d_h = np.hypot(dE, dN)
    x = float(choose_exaggeration(E, N, d_h) if exaggeration is None else exaggeration)
    idx = np.flatnonzero(np.isfinite(E) & np.isfinite(N) & np.isfinite(dE) & np.isfinite(dN))
    lines = vector_lines(E[idx], N[idx], dE[idx], dN[idx], x)
    vec = {"dE_mm": dE[idx], "dN_mm": dN[idx], "d_horizontal_mm": d_h[idx],
           "azimuth_deg": grid_azimuth(dE[idx], dN[idx]), "exaggeration": np.full(len(idx), x),
           "drawn_length_m": np.hypot(lines[:, 1, 0] - lines[:, 0, 0],
                                      lines[:, 1, 1] - lines[:, 0, 1])}
    out = {"exaggeration": x, "vectors": (idx, vec, lines), "ellipses": None}
    if cov is None or not ellipses:
        return out
    rings, a, b, az = error_ellipses(lines[:, 1, 0], lines[:, 1, 1], *(_f(c)[idx] for c in cov),
                                     x, confidence=confidence, n_vertices=n_vertices)
    good = np.isfinite(a) & np.isfinite(b)
    m = int(good.sum())
    ell = {"semi_major_mm": a[good], "semi_minor_mm": b[good], "major_azimuth_deg": az[good],
           "confidence": np.full(m, ONE_SIGMA_2D if confidence is None else float(confidence)),
           "exaggeration": np.full(m, x)}
    out["ellipses"] = (idx[good], ell, rings[good])
    return out


def variance_along(cov_EE, cov_EN, cov_NN, azimuth_deg):
    """Variance of the shift component along the grid azimuth ``azimuth_deg`` (mm^2)."""
    t = np.radians(_f(azimuth_deg))
    s, c = np.sin(t), np.cos(t)
    return _f(cov_EE) * s * s + 2.0 * _f(cov_EN) * s * c + _f(cov_NN) * c * c


def _lines(items, keys):
    coords = np.array([[[it["E"][0], it["N"][0]], [it["E"][1], it["N"][1]]] for it in items],
                      dtype=float).reshape(len(items), 2, 2)
    attrs = {k: [it.get(k) for it in items] for k in keys}
    return coords, attrs


def alignment_lines(meta):
    """Partial alignments S -> O from ``Results.meta``.

    Returns
    -------
    coords : ndarray, shape (n, 2, 2)
        Station and target positions (map metres).
    attrs : dict of lists
        ``id, profile, station, target, controls`` (";"-joined),
        ``length_m`` (ground), ``grid_length_m``, ``azimuth_deg`` (grid),
        ``grid_scale``, ``orientation``, ``sigma_px_mm``, ``sigma_pz_mm``, and
        ``convergence_deg``/``true_azimuth_deg`` where the CLI/plugin put the
        meridian convergence into ``meta["crs_site"]``.
    """
    items = meta.get("alignments", [])
    coords, attrs = _lines(items, ["id", "profile", "station", "target", "length_m",
                                   "azimuth_deg", "grid_scale", "orientation",
                                   "sigma_px_mm", "sigma_pz_mm"])
    attrs["controls"] = [";".join(it.get("controls", [])) for it in items]
    attrs["grid_length_m"] = list(np.hypot(coords[:, 1, 0] - coords[:, 0, 0],
                                           coords[:, 1, 1] - coords[:, 0, 1]))
    _true_azimuth(meta, attrs, [it.get("convergence_deg") for it in items])
    if items and all("adjustment" in it for it in items):
        attrs.update(_adjustment_attrs(items))
    return coords, attrs


#: fields the adjusted method adds to the alignments layer (one value per alignment)
ADJUSTMENT_FIELDS = ("variance_factor", "sigma0", "redundancy", "vtpv", "chi2_p_value",
                     "chi2_passed", "chi2_alpha", "w_critical", "w_max", "w_max_point",
                     "snooping_rejects", "iterations")


def _w_rows(item):
    """(point id, role, component, w, redundancy number) of one alignment's w-tests:
    its station, target and controls, components across, along, up."""
    info = item["adjustment"]
    out = []
    for name, t in info.get("w_test", {}).items():
        pid = item["station"] if name == "station" else item["target"] if name == "target" \
            else name
        role = name if name in ("station", "target") else "control"
        for j, comp in enumerate(("across", "along", "up")):
            w = t.get(comp)
            r = t.get("redundancy", [None] * 3)[j]
            out.append((pid, role, comp, np.nan if w is None else float(w),
                        np.nan if r is None else float(r)))
    return out


def _adjustment_attrs(items):
    """Variance factor, its chi-square test and the largest w-test per alignment."""
    a = {k: [] for k in ADJUSTMENT_FIELDS}
    for it in items:
        info = it["adjustment"]
        rows = [r for r in _w_rows(it) if np.isfinite(r[3])]
        worst = max(rows, key=lambda r: abs(r[3])) if rows else None
        a["variance_factor"].append(info.get("variance_factor"))
        a["sigma0"].append(info.get("sigma0"))
        a["redundancy"].append(info.get("redundancy"))
        a["vtpv"].append(info.get("vtpv"))
        a["chi2_p_value"].append(info.get("global_test_p_value"))
        a["chi2_passed"].append(info.get("global_test_passed"))
        a["chi2_alpha"].append(info.get("global_test_alpha"))
        a["w_critical"].append(info.get("w_critical"))
        a["w_max"].append(abs(worst[3]) if worst else np.nan)
        a["w_max_point"].append(worst[0] if worst else "")
        a["snooping_rejects"].append(info.get("snooping_rejects") or "")
        a["iterations"].append(info.get("iterations"))
    return a


def w_test_table(meta):
    """Baarda's w-tests of the adjusted method, one row per alignment, base
    point (station, target, controls) and component (across, along, up).

    Returns
    -------
    dict of lists ``alignment``, ``id``, ``role``, ``component``, ``w``
    (standardised residual of the geodetic shift; NaN where it has no
    redundancy), ``redundancy_number``, ``w_critical`` and ``rejected``
    (|w| above the critical value); empty lists for the other methods.
    """
    cols = {k: [] for k in ("alignment", "id", "role", "component", "w", "redundancy_number",
                            "w_critical", "rejected")}
    for it in meta.get("alignments", []):
        if "adjustment" not in it:
            continue
        crit = float(it["adjustment"].get("w_critical", np.nan))
        for pid, role, comp, w, r in _w_rows(it):
            for k, v in zip(cols, (it["id"], pid, role, comp, w, r, crit,
                                   bool(np.isfinite(w) and abs(w) > crit))):
                cols[k].append(v)
    return cols


def profile_lines(meta):
    """Common lines of the profiles from ``Results.meta``.

    Returns
    -------
    coords : ndarray, shape (n, 2, 2)
    attrs : dict of lists
        ``id, first, last, length_m`` (ground length of the common line, m),
        ``grid_length_m``,
        ``azimuth_deg`` (grid) and, with the convergence known,
        ``convergence_deg``/``true_azimuth_deg``.
    """
    items = meta.get("profiles", [])
    coords, attrs = _lines(items, ["id", "length_m", "grid_length_m", "azimuth_deg"])
    attrs["first"] = [it["common_line"][0] for it in items]
    attrs["last"] = [it["common_line"][1] for it in items]
    _true_azimuth(meta, attrs, [None] * len(items))
    return coords, attrs


def _true_azimuth(meta, attrs, own):
    site = meta.get("crs_site") or {}
    g = site.get("convergence_deg")
    if g is None and all(v is None for v in own):
        return
    conv = [float(v if v is not None else g) for v in own]
    attrs["convergence_deg"] = conv
    # true (geodetic) azimuth = grid azimuth + convergence (PROJ's sign: the angle
    # from true north to grid north, clockwise positive)
    attrs["true_azimuth_deg"] = [(float(a) + c) % 360.0 for a, c in zip(attrs["azimuth_deg"],
                                                                        conv)]
