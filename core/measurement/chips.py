"""Image chips for checking: both epochs of one point on one plate, side by side.

Each chip is a small PNG: the reference image on the left, the current one on
the right, each cut around the point, contrast-stretched and enlarged, with
the measured centre marked by a cross (green when both epochs were measured,
red on the epoch that failed) and a caption naming the point, the plate and
the correlation or the rejection.  A mismatch shows at a glance: the two
halves do not look alike, or a cross is off its signal.  Pillow, imported
lazily.
"""

import io
import math

import numpy as np

from .rasters import need_pillow

__all__ = ["chip_png", "chip_name"]

SIDE = 160          # px of each half of a chip


def chip_name(alignment, plate, point):
    """File name of a chip."""
    safe = "".join(ch if ch.isalnum() or ch in "-_." else "_"
                   for ch in f"{alignment}_plate{plate}_{point}")
    return safe + ".png"


def _half(img, where, half):
    """An 8-bit crop of ``img`` of half-size ``half`` around ``where`` (col, row), and
    the position of ``where`` in it."""
    col, row = where[0], where[1]
    c0, r0 = int(round(col)), int(round(row))
    out = np.zeros((2 * half + 1, 2 * half + 1))
    lo_c, lo_r = c0 - half, r0 - half
    sc = slice(max(lo_c, 0), min(c0 + half + 1, img.shape[1]))
    sr = slice(max(lo_r, 0), min(r0 + half + 1, img.shape[0]))
    crop = img[sr, sc].astype(np.float64)
    if crop.size:
        lo, hi = np.percentile(crop, (1, 99))
        out[sr.start - lo_r:sr.stop - lo_r, sc.start - lo_c:sc.stop - lo_c] = (
            np.clip((crop - lo) / max(hi - lo, 1e-9), 0, 1) * 255)
    return out.astype(np.uint8), (col - lo_c, row - lo_r)


def chip_png(alignment, plate, point, imgs, where, status):
    """PNG bytes of the chip of ``point`` on ``plate``: ``imgs`` (reference, current
    arrays), ``where`` per epoch (col, row, radius px, measured) or None, ``status``
    the caption's last part."""
    Image = need_pillow()
    from PIL import ImageDraw
    radius = max([w[2] for w in where if w is not None] or [10.0])
    half = int(max(12, math.ceil(1.6 * radius)))
    scale = SIDE / (2 * half + 1)
    canvas = Image.new("RGB", (2 * SIDE + 6, SIDE + 34), (255, 255, 255))
    draw = ImageDraw.Draw(canvas)
    for e, name in enumerate(("reference", "current")):
        x0 = e * (SIDE + 6)
        w = where[e]
        if w is None:
            draw.text((x0 + 8, SIDE // 2), "not searched: the reference failed",
                      fill=(120, 120, 120))
            continue
        a, (cx, cy) = _half(imgs[e], w, half)
        im = Image.fromarray(a, "L").resize((SIDE, SIDE), Image.NEAREST).convert("RGB")
        canvas.paste(im, (x0, 0))
        px, py = x0 + (cx + 0.5) * scale, (cy + 0.5) * scale
        ok = w[3]
        colour = (0, 200, 0) if ok and not status.startswith("REJECTED") else (230, 0, 0)
        arm = 10 if ok else 16
        draw.line([(px - arm, py), (px - 3, py)], fill=colour, width=2)
        draw.line([(px + 3, py), (px + arm, py)], fill=colour, width=2)
        draw.line([(px, py - arm), (px, py - 3)], fill=colour, width=2)
        draw.line([(px, py + 3), (px, py + arm)], fill=colour, width=2)
        if not ok:
            draw.ellipse([px - arm, py - arm, px + arm, py + arm], outline=colour)
        draw.rectangle([x0, 0, x0 + 8 + 7 * len(name), 13], fill=(0, 0, 0))
        draw.text((x0 + 4, 1), name, fill=(255, 255, 0))
    draw.text((4, SIDE + 3), f"{point}  {alignment} plate {plate}", fill=(0, 0, 0))
    draw.text((4, SIDE + 18), status[:60], fill=(200, 0, 0) if status.startswith("REJ")
              else (0, 0, 0))
    buf = io.BytesIO()
    canvas.save(buf, "PNG")
    return buf.getvalue()
