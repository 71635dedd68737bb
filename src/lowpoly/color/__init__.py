"""Color: spaces (`space`), palettes (`palette`) and per-face coloring (`faces`)."""

from .palette import Palette, builtin_palettes, parse_palette
from .space import lab_to_srgb, oklab_to_srgb, srgb_to_lab, srgb_to_oklab

__all__ = [
    "Palette",
    "builtin_palettes",
    "parse_palette",
    "srgb_to_oklab",
    "oklab_to_srgb",
    "srgb_to_lab",
    "lab_to_srgb",
]
