"""Image input: anything Pillow reads → float32 sRGB (H, W, 3) in [0, 1], plus the working-resolution policy.

Handled: JPEG, PNG (alpha is composited over white), 16-bit and 32-bit grayscale, palette mode, CMYK,
EXIF orientation. Bundled example photos (from scikit-image, public domain) are named ``example:NAME``.

Examples
--------
>>> img = load_image("example:astronaut")
>>> img.shape, img.dtype.name
((512, 512, 3), 'float32')
>>> working_size(4000, 3000, 1024)
(1024, 768)
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from PIL import Image, ImageOps, UnidentifiedImageError

from ._check import check_image
from .errors import InputError

EXAMPLES = ("astronaut", "chelsea", "coffee", "rocket", "camera")


def _example(name: str) -> np.ndarray:
    if name not in EXAMPLES:
        raise InputError(f"unknown example image {name!r}: choose one of {', '.join(EXAMPLES)}")
    from skimage import data

    return check_image(getattr(data, name)())


def _to_rgb_array(im: Image.Image) -> np.ndarray:
    im = ImageOps.exif_transpose(im)
    mode = im.mode
    if mode in ("I;16", "I;16B", "I;16L", "I;16N"):
        a = np.asarray(im, dtype=np.float32) / 65535.0
    elif mode == "I":
        a = np.asarray(im, dtype=np.float64)
        a = (a / (65535.0 if a.max() > 255 else 255.0)).astype(np.float32)
    elif mode == "F":
        a = np.asarray(im, dtype=np.float32)
        hi = float(np.nanmax(a)) if a.size else 1.0
        a = a / (hi if hi > 1.0 else 1.0)
    elif mode in ("RGBA", "LA", "PA", "P", "RGBa", "La") or "transparency" in im.info:
        rgba = np.asarray(im.convert("RGBA"), dtype=np.float32) / 255.0
        alpha = rgba[:, :, 3:4]
        a = rgba[:, :, :3] * alpha + (1.0 - alpha)  # over white, as a viewer shows it
    else:
        a = np.asarray(im.convert("RGB"), dtype=np.float32) / 255.0
    return a


def load_image(source) -> np.ndarray:
    """Read an image as float32 sRGB (H, W, 3): a file name, ``example:NAME``, an array (passed through), a
    PIL image, the file's bytes, or a binary file object."""
    if isinstance(source, np.ndarray):
        return check_image(source)
    if isinstance(source, Image.Image):
        return check_image(_to_rgb_array(source), "the PIL image")
    if isinstance(source, (bytes, bytearray, memoryview)) or hasattr(source, "read"):
        # image data or a file object: read by Pillow like a file (`-` on the command line is stdin)
        path = io.BytesIO(bytes(source)) if not hasattr(source, "read") else source
        s = "<image data>"
    else:
        s = str(source)
        if s.startswith("example:"):
            return _example(s[len("example:") :])
        path = Path(s)
        if not path.exists():
            raise InputError(f"input image {s!r} does not exist")
        if path.is_dir():
            raise InputError(f"input {s!r} is a folder, not an image file")
    try:
        with Image.open(path) as im:
            im.load()
            arr = _to_rgb_array(im)
    except UnidentifiedImageError:
        raise InputError(f"{s!r} is not an image Pillow can read (JPEG, PNG, TIFF, WebP, ...)") from None
    except (OSError, SyntaxError, ValueError) as e:
        raise InputError(f"cannot read image {s!r}: it is truncated or corrupt ({e})") from None
    return check_image(arr, f"image {s!r}")


def working_size(width: int, height: int, size: int | None) -> tuple[int, int]:
    """Size at which to work: the longer side bounded by `size` (None: unchanged), aspect kept."""
    if size is None or max(width, height) <= size:
        return width, height
    s = size / max(width, height)
    return max(2, int(round(width * s))), max(2, int(round(height * s)))


def resize(image: np.ndarray, width: int, height: int) -> np.ndarray:
    """Area-averaged resize (for shrinking) of a float image."""
    import cv2

    h, w = image.shape[:2]
    if (w, h) == (width, height):
        return image
    interp = cv2.INTER_AREA if width < w else cv2.INTER_LINEAR
    return np.clip(cv2.resize(image, (width, height), interpolation=interp), 0, 1)
