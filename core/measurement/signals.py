"""Signals on an image: found near a predicted position, centred to a fraction of a pixel.

* :func:`find_signal`: the strongest blob (a target disk, bright or dark)
  within the search radius: scale-normalised Laplacian of Gaussian over a
  range of scales (``scipy.ndimage.gaussian_laplace``) on the window, block
  averaged when the radius is large; its significance against the noise of
  the window.
* :func:`centre_fits`: the signal's centre from a least-squares fit of a
  blurred disk on a plane (Levenberg-Marquardt, ``scipy.optimize``):
  first on all pixels of a chip around the signal found, then, on a chip
  re-centred there, on each of the two checkerboard pixel sets.  The two
  half-set fits use disjoint pixels, so their noise is independent: they
  are the forward and backward passes.  Each fit reports its standard
  error from its residuals.
* :func:`correlation`: the normalised cross-correlation of the two epochs'
  background-subtracted signals, each on its own centre
  (``scipy.ndimage.map_coordinates``): the quality of the match.

Positions are (column, row) in pixels, pixel centres at integers.
"""

import functools
import math
from dataclasses import dataclass

import numpy as np

from .rasters import NEED_MESSAGE
from ..input.errors import SurveyError

__all__ = ["Found", "Centre", "find_signal", "centre_fits", "correlation", "need_scipy",
           "chip_around"]

COARSE_RADIUS = 40      # search radius in (block-averaged) pixels beyond which to block average
QUANTUM_NOISE = 12 ** -0.5
SCALE_STEP = 1.4        # ratio of successive LoG scales
MAX_RADIUS_PX = 24.0    # largest signal radius looked for (at least; the search radius if larger)


def need_scipy():
    """scipy.ndimage, or SurveyError saying how to install it."""
    try:
        from scipy import ndimage
    except ImportError:
        raise SurveyError(NEED_MESSAGE) from None
    return ndimage


@dataclass
class Found:
    """A signal found: position (px), radius (px), polarity (+1 bright, -1 dark),
    significance (peak response over its noise), strength (peak response) and the
    pixel noise of the window."""
    col: float
    row: float
    radius: float
    polarity: int
    significance: float
    strength: float
    noise: float = 0.0


@dataclass
class Centre:
    """Sub-pixel centres: ``half`` [(col, row), (col, row)] on the two checkerboard
    sets and ``c`` their mean; ``sigma_half`` and ``sigma`` their standard errors (px,
    per axis); ``noise`` the residual RMS and ``plane`` the background (a0, a1, a2 in
    image px) of the fit on all pixels; ``window`` the half-sets' chip half-size (px)."""
    c: tuple
    sigma: tuple
    half: list
    sigma_half: list
    noise: float
    window: float
    plane: tuple


@functools.lru_cache(maxsize=64)
def _log_noise_gain(sigma):
    """RMS of the scale-normalised LoG response to unit white noise."""
    ndi = need_scipy()
    n = int(2 * math.ceil(4 * sigma) + 1)
    d = np.zeros((n, n))
    d[n // 2, n // 2] = 1.0
    k = sigma ** 2 * ndi.gaussian_laplace(d, sigma, truncate=3.0)
    return float(np.sqrt((k ** 2).sum()))


def _noise(win):
    """Robust pixel noise of a window: MAD of horizontal differences."""
    if win.shape[1] < 2:
        return 0.0
    d = np.diff(win, axis=1).ravel()
    return float(1.4826 * np.median(np.abs(d - np.median(d))) / math.sqrt(2.0))


def _block_mean(a, q):
    if q == 1:
        return a
    h, w = (a.shape[0] // q) * q, (a.shape[1] // q) * q
    return a[:h, :w].reshape(h // q, q, w // q, q).mean(axis=(1, 3))


def find_signal(img, col, row, radius_px, polarity=0, radius_hint=None, min_significance=6.0,
                max_radius_px=None):
    """The strongest blob within ``radius_px`` of (``col``, ``row``), or None.

    Parameters
    ----------
    img : ndarray [rows, cols]
    col, row : float
        Predicted position, px.
    radius_px : float
        Search radius, px.
    polarity : {0, 1, -1}
        0: bright or dark; 1: bright only; -1: dark only.
    radius_hint : float, optional
        The signal's radius on the other epoch (px): scales within a factor
        1.6 of it only.
    min_significance : float
        Peak response over its noise below which nothing is found.
    max_radius_px : float, optional
        Largest signal radius looked for (default: the search radius).
    """
    ndi = need_scipy()
    H, W = img.shape
    R = float(radius_px)
    q = max(1, int(math.ceil(R / COARSE_RADIUS)))
    rmax = float(max_radius_px or max(R, MAX_RADIUS_PX))
    smax = max(1.0, rmax / math.sqrt(2.0) / q)
    sigmas = [0.8]
    while sigmas[-1] * SCALE_STEP <= smax:
        sigmas.append(sigmas[-1] * SCALE_STEP)
    if radius_hint:
        s0 = radius_hint / math.sqrt(2.0) / q
        sigmas = [s for s in sigmas if s0 / 1.6 <= s <= s0 * 1.6] or [max(0.8, s0)]
    if radius_hint and len(sigmas) < 3:
        sigmas = [sigmas[0] / SCALE_STEP, sigmas[0], sigmas[0] * SCALE_STEP]
    m = int(math.ceil(3 * max(sigmas))) * q + q
    c0, r0 = int(round(col)), int(round(row))
    half = int(math.ceil(R)) + m
    lo_c, hi_c = max(0, c0 - half), min(W, c0 + half + 1)
    lo_r, hi_r = max(0, r0 - half), min(H, r0 + half + 1)
    if hi_c - lo_c < 4 or hi_r - lo_r < 4:
        return None
    full = img[lo_r:hi_r, lo_c:hi_c].astype(np.float64)
    win = _block_mean(full, q)
    win = win - win.mean()      # scipy's truncated LoG kernel does not sum to zero exactly
    noise = _noise(win)
    # the noise is at least that of the grey levels' rounding (1 / sqrt 12)
    floor = max(QUANTUM_NOISE, 1e-6 * float(np.ptp(full)))
    signed = np.stack([-s * s * ndi.gaussian_laplace(win, s, truncate=3.0)
                       / max(noise * _log_noise_gain(s), floor) for s in sigmas])
    # bright blobs positive; either polarity where none is asked for
    resp = signed * polarity if polarity else np.abs(signed)
    rr, cc = np.mgrid[0:win.shape[0], 0:win.shape[1]]
    pc = lo_c + (cc + 0.5) * q - 0.5
    pr = lo_r + (rr + 0.5) * q - 0.5
    inside = (pc - col) ** 2 + (pr - row) ** 2 <= R * R
    inside &= (pc >= 0) & (pc <= W - 1) & (pr >= 0) & (pr <= H - 1)
    if not inside.any():
        return None
    resp = np.where(inside[None], resp, -np.inf)
    k, i, j = np.unravel_index(int(np.argmax(resp)), resp.shape)
    best = float(resp[k, i, j])
    if not np.isfinite(best) or best < min_significance:
        return None
    s = sigmas[k]
    if 0 < k < len(sigmas) - 1:     # parabola in log sigma
        y0, y1, y2 = resp[k - 1, i, j], best, resp[k + 1, i, j]
        den = y0 - 2 * y1 + y2
        if den < 0:
            s = s * SCALE_STEP ** (0.5 * (y0 - y2) / den)
    sign = polarity or (1 if signed[k, i, j] > 0 else -1)
    return Found(float(pc[i, j]), float(pr[i, j]), math.sqrt(2.0) * s * q, int(sign), best,
                 best * max(noise, floor), max(_noise(full), QUANTUM_NOISE))


def chip_around(img, col, row, half):
    """Integer-bounded chip (float64) of half-size ``half`` around (col, row) and its
    origin, or None where it leaves the image."""
    c0, r0 = int(round(col)), int(round(row))
    lo_c, lo_r = c0 - half, r0 - half
    if lo_c < 0 or lo_r < 0 or c0 + half + 1 > img.shape[1] or r0 + half + 1 > img.shape[0]:
        return None
    return img[lo_r:r0 + half + 1, lo_c:c0 + half + 1].astype(np.float64), lo_c, lo_r


_SQRT2, _SQRTPI = math.sqrt(2.0), math.sqrt(math.pi)


def _disk_model(p, dx, dy, want_jac):
    """Blurred disk on a plane: p = (cx, cy, R, s, A, a0, a1, a2), offsets dx, dy from the
    chip's centre pixel; the disk's edge profile 0.5 erfc((rho - R) / (sqrt2 s))."""
    from scipy.special import erfc
    cx, cy, R, s, A, a0, a1, a2 = p
    s = abs(s) + 1e-6
    ex, ey = dx - cx, dy - cy
    rho = np.sqrt(ex * ex + ey * ey) + 1e-9
    u = (rho - R) / (_SQRT2 * s)
    D = 0.5 * erfc(u)
    f = a0 + a1 * dx + a2 * dy + A * D
    if not want_jac:
        return f
    g = -A * np.exp(-u * u) / (_SQRTPI * _SQRT2 * s)      # A dD/drho
    J = np.empty((len(dx), 8))
    J[:, 0] = -g * ex / rho
    J[:, 1] = -g * ey / rho
    J[:, 2] = -g
    J[:, 3] = -g * (rho - R) / s * np.sign(p[3] or 1.0)
    J[:, 4] = D
    J[:, 5] = 1.0
    J[:, 6] = dx
    J[:, 7] = dy
    return f, J


def _fit_one(chip, lo_c, lo_r, start, radius, polarity, parity):
    """Least-squares blurred-disk fit on one pixel set of ``chip`` (parity None: all).

    Returns ((col, row), (sigma_col, sigma_row), noise, plane, parameters) or None:
    the centre in image px, its standard errors, the residual RMS, the plane
    (a0, a1, a2) in image px and the fitted parameters of :func:`_disk_model`.
    """
    from scipy.optimize import least_squares
    yy, xx = np.mgrid[0:chip.shape[0], 0:chip.shape[1]]
    sel = np.ones(chip.shape, bool) if parity is None else ((xx + yy + lo_c + lo_r) % 2 == parity)
    hc, hr = (chip.shape[1] - 1) / 2.0, (chip.shape[0] - 1) / 2.0
    dx, dy, v = (xx - hc)[sel].astype(float), (yy - hr)[sel].astype(float), chip[sel]
    border = np.concatenate([chip[0], chip[-1], chip[:, 0], chip[:, -1]])
    bg = float(np.median(border))
    c0, r0 = start[0] - lo_c - hc, start[1] - lo_r - hr
    ci, ri = int(round(start[0])) - lo_c, int(round(start[1])) - lo_r
    A0 = float(chip[ri, ci]) - bg
    if polarity * A0 <= 0:
        A0 = polarity * max(float(np.ptp(chip)), 1e-9) * 0.5
    p0 = np.array([c0, r0, radius, 1.0, A0, bg, 0.0, 0.0])
    fun = lambda p: _disk_model(p, dx, dy, False) - v
    jac = lambda p: _disk_model(p, dx, dy, True)[1]
    try:
        sol = least_squares(fun, p0, jac=jac, method="lm", x_scale="jac", max_nfev=200)
    except (ValueError, np.linalg.LinAlgError):
        return None
    p = sol.x
    if (not sol.success or polarity * p[4] <= 0 or not 0.3 < p[2] < 4 * radius + 3
            or math.hypot(p[0] - c0, p[1] - r0) > max(radius, 2.0)):
        return None
    n = len(v)
    noise = math.sqrt(2 * sol.cost / max(n - 8, 1))
    J = sol.jac
    try:
        cov = np.linalg.inv(J.T @ J) * noise ** 2
    except np.linalg.LinAlgError:
        return None
    centre = (lo_c + hc + p[0], lo_r + hr + p[1])
    plane = (p[5] - p[6] * (hc + lo_c) - p[7] * (hr + lo_r), p[6], p[7])   # in image px
    return centre, (math.sqrt(cov[0, 0]), math.sqrt(cov[1, 1])), noise, plane, p


def centre_fits(img, found, window=None):
    """Centres of a found signal on all pixels and on the two checkerboard sets.

    A blurred disk on a plane is fitted by least squares (Levenberg-Marquardt,
    ``scipy.optimize.least_squares``) to the pixels of a square chip of
    half-size ``window`` (default: the radius plus 6 px).  Returns a
    :class:`Centre` (``c`` the mean of the two half-set centres), or None
    where a fit leaves the image or finds no disk.
    """
    half = int(math.ceil(window or found.radius + 6.0))
    got = chip_around(img, found.col, found.row, half)
    if got is None:
        return None
    chip, lo_c, lo_r = got
    full = _fit_one(chip, lo_c, lo_r, (found.col, found.row), found.radius, found.polarity, None)
    if full is None:
        return None
    # re-centre the chip on the fitted signal, then the two independent fits
    radius = abs(full[4][2]) + 3 * abs(full[4][3])
    half = int(math.ceil(window or radius + 4.0))
    got = chip_around(img, full[0][0], full[0][1], half)
    if got is None:
        return None
    chip, lo_c, lo_r = got
    halves = [_fit_one(chip, lo_c, lo_r, full[0], abs(full[4][2]), found.polarity, p)
              for p in (0, 1)]
    if any(h is None for h in halves):
        return None
    c = tuple(0.5 * (halves[0][0][i] + halves[1][0][i]) for i in range(2))
    sig = tuple(0.5 * math.hypot(halves[0][1][i], halves[1][1][i]) for i in range(2))
    return Centre(c, sig, [h[0] for h in halves], [h[1] for h in halves], full[2],
                  float(half), full[3])


def correlation(ref, cref, cur, ccur):
    """Normalised cross-correlation of the two epochs' signals within the window of
    ``cref`` (a :class:`Centre`), the current image sampled at the same offsets from
    its own centre ``ccur`` (cubic spline)."""
    ndi = need_scipy()
    rw = cref.window
    half = int(math.ceil(rw)) + 1
    got = chip_around(ref, cref.c[0], cref.c[1], half)
    if got is None:
        return float("nan")
    chip, lo_c, lo_r = got
    yy, xx = np.mgrid[lo_r:lo_r + chip.shape[0], lo_c:lo_c + chip.shape[1]].astype(float)
    dx, dy = xx - cref.c[0], yy - cref.c[1]
    inside = np.hypot(dx, dy) <= rw
    a = chip[inside] - (cref.plane[0] + cref.plane[1] * dx[inside] + cref.plane[2] * dy[inside])
    pad = half + 4
    got = chip_around(cur, ccur.c[0], ccur.c[1], pad)
    if got is None:
        return float("nan")
    cchip, clo_c, clo_r = got
    sx = ccur.c[0] + dx[inside] - clo_c
    sy = ccur.c[1] + dy[inside] - clo_r
    b = ndi.map_coordinates(cchip, [sy, sx], order=3, mode="nearest")
    b = b - (ccur.plane[0] + ccur.plane[1] * dx[inside] + ccur.plane[2] * dy[inside])
    a = a - a.mean()
    b = b - b.mean()
    den = math.sqrt((a * a).sum() * (b * b).sum())
    return float((a * b).sum() / den) if den > 0 else 0.0
