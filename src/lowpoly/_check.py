"""Input checks shared by every public entry point, so all of them fail the same way."""

from __future__ import annotations

import numbers

import numpy as np

from .errors import InputError


def check_image(image: np.ndarray, name: str = "image") -> np.ndarray:
    """Return `image` as a float32 (H, W, 3) array in [0, 1], or raise InputError."""
    image = np.asarray(image)
    if image.ndim == 2:
        image = np.repeat(image[:, :, None], 3, axis=2)
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise InputError(f"{name} must be an (H, W, 3) RGB array, got shape {image.shape}")
    if image.shape[2] == 4:
        image = image[:, :, :3]
    h, w = image.shape[:2]
    if h < 2 or w < 2:
        raise InputError(f"{name} is {w}x{h} pixels; at least 2x2 is needed")
    if image.dtype == np.uint8:
        image = image.astype(np.float32) / 255.0
    elif image.dtype == np.uint16:
        image = image.astype(np.float32) / 65535.0
    else:
        image = image.astype(np.float32)
    if not np.all(np.isfinite(image)):
        raise InputError(f"{name} contains NaN or infinite values")
    return np.clip(image, 0.0, 1.0)


def max_faces(width: int, height: int) -> int:
    """The most faces an image of this size can hold: two per pixel (a mesh with a vertex on every pixel corner)."""
    return 2 * int(width) * int(height)


def check_faces(faces, width: int, height: int) -> int:
    """Return `faces` as an int in [2, max_faces(width, height)], or raise InputError."""
    if isinstance(faces, bool) or not isinstance(faces, numbers.Integral):
        raise InputError(f"the face count must be a whole number, got {faces!r}")
    faces = int(faces)
    top = max_faces(width, height)
    if faces < 2:
        raise InputError(f"the face count must be at least 2 (two triangles tile a rectangle), got {faces}")
    if faces > top:
        raise InputError(
            f"{faces} faces is more than a {width}x{height} image can hold (at most {top}: two per pixel); "
            "ask for fewer faces or a larger --size"
        )
    return faces


def check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise InputError(f"the seed must be a non-negative whole number, got {seed!r}")
    return int(seed)
