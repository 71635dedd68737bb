"""Uploads: the type read from the bytes themselves, the pixel count read from the header before decoding,
then the CLI's own loader (`lowpoly.image.load_image`) and working size.

A file's name is only ever shown back to the user (`display_name`); it never becomes a path.

Examples
--------
>>> sniff(b"\\x89PNG\\r\\n\\x1a\\n" + bytes(20))
'PNG'
>>> display_name("../../etc/passwd\\x00.png")
'passwd.png'
"""

from __future__ import annotations

import io
import re
import tempfile
import warnings
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..image import load_image, resize, working_size

# magic numbers of the formats we accept (content-based, whatever the name or the declared type says)
_MAGIC = (
    (b"\x89PNG\r\n\x1a\n", "PNG"),
    (b"\xff\xd8\xff", "JPEG"),
    (b"GIF87a", "GIF"),
    (b"GIF89a", "GIF"),
    (b"II*\x00", "TIFF"),
    (b"MM\x00*", "TIFF"),
    (b"BM", "BMP"),
)
_SUFFIX = {"PNG": ".png", "JPEG": ".jpg", "GIF": ".gif", "TIFF": ".tif", "BMP": ".bmp", "WEBP": ".webp"}


class UploadError(Exception):
    """An upload refused, with the HTTP status to answer and a message in plain words."""

    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status
        self.message = message


def display_name(name: str | None) -> str:
    """The last part of a user's file name, without control characters, at most 80 characters."""
    base = re.split(r"[\\/]", name or "")[-1]
    base = re.sub(r"[\x00-\x1f\x7f]", "", base).strip() or "upload"
    return base[:80]


def sniff(data: bytes) -> str:
    """The image format the bytes start with; UploadError 415 for anything else."""
    for magic, fmt in _MAGIC:
        if data.startswith(magic):
            return fmt
    if data[:4] == b"RIFF" and data[8:12] == b"WEBP":
        return "WEBP"
    if not data:
        raise UploadError(400, "the file is empty")
    head = data[:512]
    looks_text = all(32 <= b < 127 or b in (9, 10, 13) for b in head)
    what = "a text file" if looks_text else "not an image file"
    raise UploadError(
        415, f"this is {what}, whatever its name says: upload a JPEG, PNG, WebP, GIF, TIFF or BMP"
    )


def check_header(data: bytes, max_pixels: int) -> tuple[str, int, int]:
    """Format, width and height from the header alone; a picture over `max_pixels` is refused before a
    single pixel is decoded (a decompression bomb costs nothing)."""
    from PIL import Image, UnidentifiedImageError

    fmt = sniff(data)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # DecompressionBombWarning: we check the size ourselves
            with Image.open(io.BytesIO(data), formats=[fmt]) as im:
                w, h = im.size
    except Image.DecompressionBombError:
        raise UploadError(
            413,
            f"the {fmt} image is far too large (its header claims over "
            f"{Image.MAX_IMAGE_PIXELS * 2 / 1e6:.0f} megapixels); the limit is "
            f"{max_pixels / 1e6:.0f} megapixels",
        ) from None
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError):
        raise UploadError(415, f"the file starts like a {fmt} image but its header is broken") from None
    if w * h > max_pixels:
        raise UploadError(
            413,
            f"the image is {w} × {h} pixels ({w * h / 1e6:.0f} megapixels); the limit is "
            f"{max_pixels / 1e6:.0f} megapixels: shrink it first",
        )
    return fmt, w, h


def decode(data: bytes, max_pixels: int, work_size: int | None) -> np.ndarray:
    """The upload as a float32 sRGB (H, W, 3) array at working size, read by `lowpoly.image.load_image`."""
    fmt, _, _ = check_header(data, max_pixels)
    with tempfile.TemporaryDirectory(prefix="lowpoly-upload-") as tmp:
        path = Path(tmp) / f"upload{_SUFFIX[fmt]}"
        path.write_bytes(data)
        try:
            img = load_image(path)
        except InputError as e:
            raise UploadError(422, str(e).replace(repr(str(path)), "the upload")) from None
    h, w = img.shape[:2]
    wk, hk = working_size(w, h, work_size)
    return resize(img, wk, hk)
