"""Palettes: parsing (hex lists, Lospec .hex, GIMP .gpl, JSON, built-in names, ``auto:K``) and mapping colors
onto a palette, hard (nearest in Oklab) or soft (softmax of Oklab distances).

Examples
--------
>>> p = parse_palette("#ff0000,#00ff00,#0000ff")
>>> len(p), p.hex[0]
(3, '#ff0000')
>>> import numpy as np
>>> int(p.nearest(np.array([[0.9, 0.1, 0.1]]))[0])
0
"""

from __future__ import annotations

import json
import re
from functools import cache, cached_property
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import InputError
from .space import oklab_to_srgb, srgb_to_oklab

_HEX = re.compile(r"^#?([0-9a-fA-F]{6}|[0-9a-fA-F]{3})$")


def is_hex(text: str) -> bool:
    """Whether `text` is exactly one hex color ('#rrggbb', 'rrggbb' or '#rgb'; no surrounding space)."""
    return _HEX.match(text) is not None


def hex_bytes(text: str) -> np.ndarray:
    """'#rrggbb', 'rrggbb' or '#rgb' → sRGB uint8 triple; InputError otherwise (the one hex parser)."""
    m = _HEX.match(text.strip())
    if not m:
        raise InputError(f"malformed hex color {text!r}: expected #rrggbb (e.g. #ff8800)")
    h = m.group(1)
    if len(h) == 3:
        h = "".join(ch * 2 for ch in h)
    return np.array([int(h[i : i + 2], 16) for i in (0, 2, 4)], dtype=np.uint8)


def parse_hex(text: str) -> np.ndarray:
    """'#rrggbb', 'rrggbb' or '#rgb' → sRGB float triple in [0, 1]; InputError otherwise."""
    return hex_bytes(text).astype(np.float64) / 255.0


def to_hex(rgb) -> str:
    r, g, b = (int(round(float(np.clip(x, 0, 1)) * 255)) for x in rgb)
    return f"#{r:02x}{g:02x}{b:02x}"


class Palette:
    """An ordered list of P sRGB colors with a name.

    `source_range` (set by `matched`) is the lightness range of the image being mapped: colors are then
    compared with their Oklab lightness stretched from that range onto the palette's own lightness range,
    so the image's darkest and brightest areas take the palette's darkest and brightest colors even when
    the palette's hues have nothing to do with the image's. The colors themselves never change."""

    def __init__(self, colors, name: str = "custom", source_range: tuple[float, float] | None = None):
        colors = np.asarray(colors, dtype=np.float64).reshape(-1, 3)
        if len(colors) == 0:
            raise InputError(
                "the palette is empty: give at least one color, e.g. `palette` '#000000,#ffffff'"
            )
        if not np.all(np.isfinite(colors)) or colors.min() < 0 or colors.max() > 1:
            raise InputError("palette colors must be sRGB values in [0, 1]")
        self.colors = colors
        self.colors.setflags(write=False)
        self.name = name
        self.source_range = source_range

    def __len__(self) -> int:
        return len(self.colors)

    def __repr__(self) -> str:
        return f"<Palette {self.name!r}: {' '.join(self.hex)}>"

    def __eq__(self, other) -> bool:
        return isinstance(other, Palette) and np.array_equal(self.colors, other.colors)

    def __hash__(self):
        return hash(self.colors.tobytes())

    @cached_property
    def hex(self) -> list[str]:
        return [to_hex(c) for c in self.colors]

    @cached_property
    def oklab(self) -> np.ndarray:
        return srgb_to_oklab(self.colors)

    def matched(self, image: np.ndarray, sample: int = 20000) -> Palette:
        """The same colors, mapping `image`'s 2nd–98th percentile lightness onto the palette's range."""
        flat = np.asarray(image, dtype=np.float64).reshape(-1, 3)
        step = max(1, len(flat) // sample)
        lo, hi = np.percentile(srgb_to_oklab(flat[::step])[:, 0], [2, 98])
        pl = self.oklab[:, 0]
        if hi - lo < 1e-3 or pl.max() - pl.min() < 1e-3:
            return Palette(self.colors, self.name)  # nothing to stretch
        return Palette(self.colors, self.name, (float(lo), float(hi)))

    def distances(self, colors: np.ndarray) -> np.ndarray:
        """Squared Oklab distances (..., P) from sRGB colors (..., 3) to each palette color (lightness
        stretched first when the palette is `matched` to an image)."""
        lab = srgb_to_oklab(np.asarray(colors, dtype=np.float64))
        if self.source_range is not None:
            lo, hi = self.source_range
            pl = self.oklab[:, 0]
            t = np.clip((lab[..., 0] - lo) / (hi - lo), 0.0, 1.0)
            lab = np.concatenate([(pl.min() + t * (pl.max() - pl.min()))[..., None], lab[..., 1:]], axis=-1)
        return ((lab[..., None, :] - self.oklab) ** 2).sum(axis=-1)

    def nearest(self, colors: np.ndarray) -> np.ndarray:
        """Index of the nearest palette color (Oklab) for each sRGB color."""
        return np.argmin(self.distances(colors), axis=-1)

    def soft_weights(self, colors: np.ndarray, temperature: float = 0.01) -> np.ndarray:
        """Softmax over −d²/temperature: convex weights (..., P) over the palette.

        `temperature` is in squared Oklab units; 0.01 ≈ a just-noticeable blend radius of 0.1."""
        logits = -self.distances(colors) / max(float(temperature), 1e-12)
        logits -= logits.max(axis=-1, keepdims=True)
        w = np.exp(logits)
        return w / w.sum(axis=-1, keepdims=True)

    def snap(self, colors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(palette colors, indices) of the nearest palette entry for each color."""
        idx = self.nearest(colors)
        return self.colors[idx], idx

    def blend(self, colors: np.ndarray, temperature: float = 0.01) -> np.ndarray:
        """Soft palette mapping: each color becomes a convex mix of the palette (lightness-preserving)."""
        return np.clip(self.soft_weights(colors, temperature) @ self.colors, 0.0, 1.0)

    def map_image(self, image: np.ndarray, mode: str = "soft", temperature: float = 0.01) -> np.ndarray:
        """Map every pixel of an (H, W, 3) image onto the palette, 'soft' (blend) or 'hard' (nearest)."""
        flat = np.asarray(image, dtype=np.float64).reshape(-1, 3)
        out = self.blend(flat, temperature) if mode == "soft" else self.colors[self.nearest(flat)]
        return out.reshape(np.shape(image)).astype(np.float32)


# -- built-in palettes -----------------------------------------------------------------------------------
@cache
def builtin_palettes() -> dict[str, Palette]:
    """Named palettes shipped with lowpoly (the 8 Lospec palettes of the ALPS paper and a few classics)."""
    text = resources.files("lowpoly").joinpath("data/palettes.json").read_text()
    return {name: Palette([parse_hex(h) for h in hexes], name) for name, hexes in json.loads(text).items()}


# -- files -----------------------------------------------------------------------------------------------
def _read_hex_file(text: str) -> list[np.ndarray]:
    return [parse_hex(line) for line in text.split() if line.strip()]


def _read_gpl(text: str) -> list[np.ndarray]:
    lines = text.splitlines()
    if not lines or not lines[0].strip().startswith("GIMP Palette"):
        raise InputError("not a GIMP palette: the first line of a .gpl file must be 'GIMP Palette'")
    out = []
    for line in lines[1:]:
        s = line.strip()
        if not s or s.startswith("#") or ":" in s.split()[0]:
            continue
        parts = s.split()
        try:
            rgb = [int(x) for x in parts[:3]]
        except ValueError:
            continue
        if len(rgb) < 3 or min(rgb) < 0 or max(rgb) > 255:
            raise InputError(f"bad GIMP palette line {line!r}: expected three numbers 0-255")
        out.append(np.array(rgb, float) / 255.0)
    return out


def _read_json(text: str) -> list[np.ndarray]:
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise InputError(f"palette JSON does not parse: {e.msg} at line {e.lineno}") from None
    if isinstance(data, dict):
        data = data.get("colors", data.get("palette", next(iter(data.values()), [])))
    if not isinstance(data, list) or not all(isinstance(h, str) for h in data):
        raise InputError('palette JSON must be a list of hex strings, e.g. ["#000000", "#ffffff"]')
    return [parse_hex(h) for h in data]


def read_palette_file(path: str | Path) -> Palette:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise InputError(f"cannot read palette file {str(path)!r}: {e.strerror}") from None
    except UnicodeDecodeError:
        raise InputError(
            f"palette file {str(path)!r} is not text (a .hex file lists one rrggbb a line)"
        ) from None
    readers = {".hex": _read_hex_file, ".txt": _read_hex_file, ".gpl": _read_gpl, ".json": _read_json}
    reader = readers.get(path.suffix.lower())
    if reader is None:
        raise InputError(f"unknown palette file type {path.suffix!r}: use .hex, .gpl or .json")
    return Palette(reader(text), path.stem)


# -- automatic palettes ----------------------------------------------------------------------------------
def auto_palette(image: np.ndarray, k: int, seed: int = 0, sample: int = 20000) -> Palette:
    """k colors by k-means in Oklab on a pixel subsample, ordered dark to light."""
    from sklearn.cluster import KMeans

    flat = np.asarray(image, dtype=np.float64).reshape(-1, 3)
    rng = np.random.default_rng(seed)
    pick = flat if len(flat) <= sample else flat[rng.choice(len(flat), sample, replace=False)]
    lab = srgb_to_oklab(pick)
    distinct = len(np.unique(np.round(lab, 6), axis=0))
    k_eff = max(1, min(k, distinct))
    km = KMeans(n_clusters=k_eff, n_init=4, random_state=seed).fit(lab)
    centers = km.cluster_centers_[np.argsort(km.cluster_centers_[:, 0])]
    return Palette(np.clip(oklab_to_srgb(centers), 0, 1), f"auto:{k}")


# -- the one entry point -----------------------------------------------------------------------------------
def parse_palette(spec, image: np.ndarray | None = None, seed: int = 0) -> Palette | None:
    """Turn a user's palette spec into a Palette.

    `spec` is None, a Palette, a built-in name (``lowpoly palettes`` lists them), ``auto:K`` (k-means on
    `image`), a comma-separated hex list, a path to a .hex/.gpl/.json file, or a sequence of hex strings or
    RGB triples."""
    if spec is None or isinstance(spec, Palette):
        return spec
    if not isinstance(spec, str):
        items = list(spec)
        if all(isinstance(h, str) for h in items):
            return Palette([parse_hex(h) for h in items])
        return Palette(np.asarray(items, float))
    s = spec.strip()
    if not s:
        raise InputError("the palette is empty: give a name (see `lowpoly palettes`), hex colors or auto:K")
    named = builtin_palettes()
    if s.lower() in named:
        return named[s.lower()]
    if s.lower().startswith("auto:"):
        try:
            k = int(s[5:])
        except ValueError:
            k = 0
        if k < 1 or k > 256:
            raise InputError(f"bad automatic palette {s!r}: use auto:K with K from 1 to 256, e.g. auto:16")
        if image is None:
            raise InputError("auto:K palettes need an image to cluster")
        return auto_palette(image, k, seed)
    if "," in s or _HEX.match(s):
        return Palette([parse_hex(h) for h in s.split(",") if h.strip()] or [])
    p = Path(s)
    if p.suffix.lower() in (".hex", ".gpl", ".json", ".txt"):
        if not p.exists():
            raise InputError(f"palette file {s!r} does not exist")
        return read_palette_file(p)
    raise InputError(
        f"unknown palette {s!r}: use a built-in name ({', '.join(sorted(named))}), hex colors like "
        "'#ff0000,#00ff00', a .hex/.gpl/.json file, or auto:K"
    )
