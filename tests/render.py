"""Rendered plates of known truth for the image-measurement tests (numpy and scipy only;
imports nothing from the package).

Signals are disks drawn by area coverage (each pixel the mean of ``ss x ss``
sub-pixel samples), blurred with a Gaussian, seen under an illumination of
gain, offset and gradient, with Gaussian noise.  Positions are (column, row)
in pixels, pixel centres at integers.
"""

import numpy as np
from scipy import ndimage


def render(shape, signals, *, background=120.0, gain=1.0, offset=0.0, gradient=(0.0, 0.0),
           blur=0.8, noise=0.0, rng=None, ss=8, patches=()):
    """A grey image (float) of ``shape`` (rows, cols).

    ``signals``: iterable of (col, row, radius_px, amplitude); ``patches``:
    (col, row, half_size_px, level) squares painted over everything (a hidden
    signal); ``gradient`` per pixel in (col, row).
    """
    img = np.full(shape, float(background))
    off = (np.arange(ss) + 0.5) / ss - 0.5
    for col, row, radius, amp in signals:
        h = int(np.ceil(radius)) + 2
        c0, r0 = int(round(col)), int(round(row))
        rows = np.arange(max(r0 - h, 0), min(r0 + h + 1, shape[0]))
        cols = np.arange(max(c0 - h, 0), min(c0 + h + 1, shape[1]))
        if not len(rows) or not len(cols):
            continue
        yy = rows[:, None, None, None] + off[None, None, :, None] - row
        xx = cols[None, :, None, None] + off[None, None, None, :] - col
        cover = ((xx ** 2 + yy ** 2) <= radius ** 2).mean(axis=(2, 3))
        img[np.ix_(rows, cols)] += amp * cover
    for col, row, hs, level in patches:
        img[max(int(row - hs), 0):int(row + hs), max(int(col - hs), 0):int(col + hs)] = level
    if blur:
        img = ndimage.gaussian_filter(img, blur, mode="nearest")
    rr, cc = np.mgrid[0:shape[0], 0:shape[1]]
    img = gain * img + offset + gradient[0] * cc + gradient[1] * rr
    if noise:
        rng = rng if rng is not None else np.random.default_rng(0)
        img = img + rng.normal(size=shape) * noise
    return img


def save(path, img, bits=16):
    """Write a grey image as 8- or 16-bit (PNG/TIFF/PGM by the extension), clipped."""
    from PIL import Image
    if bits == 8:
        a = np.clip(np.round(img), 0, 255).astype(np.uint8)
        Image.fromarray(a, "L").save(path, **({"quality": 92} if str(path).endswith(".jpg")
                                              else {}))
    else:
        a = np.clip(np.round(img), 0, 65535).astype(np.uint16)
        Image.fromarray(a).save(path)
