"""Image files as grey arrays (Pillow, imported lazily) and their SHA-256.

PNG, TIFF, JPEG and PGM; 8 or 16 bit; grey or RGB (RGB becomes its
luminance, ITU-R 601).  Pillow reads 16-bit grey images at full depth; 16-bit
RGB comes through Pillow as 8 bits per channel.
"""

import numpy as np

from ..input.errors import SurveyError
from ..input.files import sha256  # noqa: F401  (the images' SHA-256 in the lineage)

__all__ = ["load_grey", "sha256", "need_pillow", "NEED_MESSAGE"]

#: what a measurement without Pillow or SciPy says
NEED_MESSAGE = "measuring images needs Pillow and SciPy: pip install pillow scipy"


def need_pillow():
    """Import Pillow or raise SurveyError saying how to install it."""
    try:
        from PIL import Image
    except ImportError:
        raise SurveyError(NEED_MESSAGE) from None
    return Image


def load_grey(image, table_name):
    """The image of an :class:`~..input.images.ImageRow` as a 2-D array [rows, cols].

    Grey images keep their own integer type (a scanned plate of 200 megapixels stays
    400 MB at 16 bits); RGB becomes float32 luminance.  Consumers convert the small
    windows they work on to float64.

    SurveyError naming ``table_name``, the image's row and ``file`` when it
    cannot be read.
    """
    Image = need_pillow()
    try:
        with Image.open(image.path) as im:
            im.load()
            mode = im.mode
            if mode in ("I;16", "I;16B", "I;16L", "I", "F"):
                a = np.asarray(im)
                if a.dtype.byteorder not in ("=", "|"):
                    a = a.astype(a.dtype.newbyteorder("="))
            elif mode in ("L", "P", "1", "LA", "PA"):
                a = np.asarray(im.convert("L"))
            else:
                a = np.asarray(im.convert("RGB"), dtype=np.float32)
                a = a @ np.array([0.299, 0.587, 0.114], dtype=np.float32)
    except FileNotFoundError:
        raise SurveyError(f"image file '{image.file}' not found", table_name, image.row,
                          "file") from None
    except (OSError, ValueError, SyntaxError) as e:
        raise SurveyError(f"cannot read image '{image.file}' ({e})", table_name, image.row,
                          "file") from None
    if a.ndim != 2 or min(a.shape) < 8:
        raise SurveyError(f"image '{image.file}' is not a 2-D image of at least 8x8 pixels "
                          f"(shape {a.shape})", table_name, image.row, "file")
    return a


