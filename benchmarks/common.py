"""Shared helpers for the benchmark suites: the ALPS gallery (when present), timing, markdown tables.

The gallery lives in ``shared/bench/alps-gallery`` beside the repository (as in CI); without it the suites
fall back to scikit-image's bundled photos.
"""

from __future__ import annotations

import json
import statistics
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
GALLERY = REPO.parent / "shared" / "bench" / "alps-gallery"
FALLBACK = ("astronaut", "chelsea", "coffee", "rocket", "camera")


def have_gallery() -> bool:
    return (GALLERY / "inputs").is_dir()


def gallery_images() -> dict[str, str]:
    """name → image source (a path in the gallery, or example:NAME)."""
    if have_gallery():
        return {p.stem: str(p) for p in sorted((GALLERY / "inputs").glob("*.jpg"))}
    return {n: f"example:{n}" for n in FALLBACK}


PALETTES = [
    "bootleg-by-pixelshift",
    "borkfest",
    "eulbink",
    "imperial",
    "mushroom",
    "neon-space",
    "sirens-at-night",
    "slowly",
]  # the 8 ALPS palettes, in the order the blind judging pairs them with the sorted photos


def gallery_palettes() -> dict[str, list[str]]:
    """name → hex list (the 8 ALPS palettes; they are also built into lowpoly under these names)."""
    if have_gallery():
        return json.loads((GALLERY / "palettes.json").read_text())
    from lowpoly.color.palette import builtin_palettes

    return {n: builtin_palettes()[n].hex for n in PALETTES}


def alps_result(image: str, palette: str) -> Path | None:
    """ALPS' own 512-face softmax SVG for an input and palette, if the gallery has it."""
    p = GALLERY / "alps-results" / image / f"{image}_{palette}.svg"
    return p if p.exists() else None


def timed(fn, *args, repeat: int = 5, warmup: int = 1, **kwargs):
    """(median seconds, all seconds, last result) of `repeat` calls after `warmup` uncounted ones."""
    for _ in range(warmup):
        fn(*args, **kwargs)
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn(*args, **kwargs)
        times.append(time.perf_counter() - t)
    return statistics.median(times), times, out


def table(header: list[str], rows: list[list]) -> str:
    """A markdown table; floats get 4 significant digits."""

    def fmt(x):
        if isinstance(x, float | np.floating):
            return f"{x:.4g}"
        return str(x)

    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(fmt(x) for x in r) + " |" for r in rows]
    return "\n".join(out)
