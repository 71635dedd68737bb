"""Input checks shared by every public entry point, so all of them fail the same way."""

from __future__ import annotations

import numbers
import os
import re

import numpy as np

from .errors import InputError

MAX_PIXELS = 200_000_000  # largest image read (200 MP: a 16k x 12k photo; 2.4 GB as float32 RGB)


def check_image(image: np.ndarray, name: str = "image", copy: bool = True) -> np.ndarray:
    """Return `image` as a float32 (H, W, 3) array in [0, 1], or raise InputError. With ``copy=False`` a
    float32 array already in range is returned as it is (for arrays the caller owns: no second copy of a
    large photo)."""
    image = np.asarray(image)
    if image.ndim == 2:
        image = np.repeat(image[:, :, None], 3, axis=2)
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise InputError(f"{name} must be an (H, W, 3) RGB array, got shape {image.shape}")
    if image.shape[2] == 4:
        image = image[:, :, :3]
    h, w = image.shape[:2]
    check_pixels(w, h, name)
    if h < 2 or w < 2:
        raise InputError(f"{name} is {w}x{h} pixels; at least 2x2 is needed")
    if image.dtype == np.bool_:
        image = image.astype(np.float32)
    elif np.issubdtype(image.dtype, np.integer):
        image = _scaled_integers(image)
    elif np.issubdtype(image.dtype, np.floating):
        image = image.astype(np.float32, copy=copy)
    else:
        raise InputError(f"{name} must hold numbers (integers or floats), got dtype {image.dtype}")
    if not np.all(np.isfinite(image)):
        raise InputError(f"{name} contains NaN or infinite values")
    if image.min() < 0.0 or image.max() > 1.0:
        image = np.clip(image, 0.0, 1.0)
    return image


def _scaled_integers(image: np.ndarray) -> np.ndarray:
    """Integers to [0, 1] by their dtype's range: uint8 by 255, uint16 by 65535. Wider integer types
    (int32, int64, uint32, ...) are what NumPy gives for plain Python lists, so they are read as 8-bit
    values when they fit in 0..255, as 16-bit when they fit in 0..65535; anything else is refused."""
    if image.dtype in (np.uint8, np.uint16):
        return image.astype(np.float32) / float(np.iinfo(image.dtype).max)
    lo, hi = (int(image.min()), int(image.max())) if image.size else (0, 0)
    for top in (255, 65535):
        if lo >= 0 and hi <= top:
            return (image.astype(np.float64) / top).astype(np.float32)
    raise InputError(
        f"integer image values must lie in 0..255 (8-bit) or 0..65535 (16-bit), got {lo}..{hi}; "
        "pass floats in [0, 1] for other ranges"
    )


def check_pixels(width: int, height: int, name: str = "image") -> None:
    """Refuse images beyond MAX_PIXELS before they are decoded (a decompression bomb would fill memory)."""
    if int(width) * int(height) > MAX_PIXELS:
        raise InputError(
            f"{name} is {width}x{height} = {int(width) * int(height) / 1e6:.0f} megapixels, more than the "
            f"{MAX_PIXELS // 1_000_000} megapixels lowpoly reads; shrink it first"
        )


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
            "ask for fewer faces or a larger `size`"
        )
    return faces


def check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise InputError(f"the seed must be a non-negative whole number, got {seed!r}")
    return int(seed)


def check_options(method, options: dict) -> dict:
    """Check the keyword options of a method (`lowpoly.methods.Method`) against the types its `Option`s
    declare, naming the parameter: an int option takes a whole number, a float option a finite number, a
    str option a string (or, where the option is a file, a path or an array), a flag a bool, and an option
    with choices one of them. Returns the options with numbers converted (an int where a float is asked)."""
    declared = {o.dest: o for o in method.options}
    out = {}
    for key, value in options.items():
        opt = declared[key]
        if value is None:
            out[key] = value
            continue
        what = f"option {key}= ({opt.flag}) of method {method.name!r}"
        if opt.action == "store_true" or opt.type is None:
            if not isinstance(value, bool | np.bool_):
                raise InputError(f"{what} must be True or False, got {value!r}")
            value = bool(value)
        elif opt.type is int:
            if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
                raise InputError(f"{what} must be a whole number, got {value!r}")
            value = int(value)
        elif opt.type is float:
            if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
                raise InputError(f"{what} must be a number, got {value!r}")
            if not np.isfinite(float(value)):
                raise InputError(f"{what} must be a finite number, got {value!r}")
            value = float(value)
        elif opt.type is str and not isinstance(value, str):
            if opt.metavar is None or not isinstance(value, os.PathLike | np.ndarray):
                raise InputError(f"{what} must be a string, got {value!r}")
        if opt.choices is not None and value not in opt.choices:
            raise InputError(f"{what} must be one of {', '.join(map(str, opt.choices))}, got {value!r}")
        out[key] = value
    return out


def check_device(device) -> str:
    """A torch device name that exists on this machine ('cpu', 'cuda', 'cuda:N'), or InputError. Imports
    torch only for a CUDA name."""
    if not isinstance(device, str) or not re.fullmatch(r"cpu|cuda(:\d+)?", device):
        raise InputError(f"`device` must be cpu, cuda or cuda:N, got {device!r}")
    if device.startswith("cuda"):
        import torch

        n = torch.cuda.device_count() if torch.cuda.is_available() else 0
        k = int(device.split(":")[1]) if ":" in device else 0
        if k >= n:
            have = f"{n} CUDA device(s)" if n else "no CUDA device"
            raise InputError(f"`device` {device}: this machine has {have}; use `device` cpu")
    return device
