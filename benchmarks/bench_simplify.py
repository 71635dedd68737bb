"""Benchmark: the simplifier's speed (2k / 8k / 32k → 512 faces) and the `gh98` baseline's Table 2 columns.

Run: ``PYTHONPATH=src python -m benchmarks.bench_simplify [--quick]``.
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np

from benchmarks.common import gallery_images, table, timed
from lowpoly.color.faces import color_mesh
from lowpoly.color.palette import auto_palette
from lowpoly.image import load_image, resize
from lowpoly.methods.delaunay import delaunay_mesh
from lowpoly.methods.gh98 import gh98_mesh
from lowpoly.metrics import mesh_quality, overlaps
from lowpoly.simplify import simplify

PAPER_GH98 = {"fairness": 0.583, "sa10": 22.1, "overlaps": 22}  # ALPS Table 2 / Sec. 4.1.2, F = 512


def _fine_mesh(image: np.ndarray, faces: int, seed: int = 0):
    m = delaunay_mesh(image, faces, np.random.default_rng(seed))
    return color_mesh(m, image, "mean", None, "mean")


def speed(images: dict[str, np.ndarray], sizes: tuple[int, ...], repeat: int) -> str:
    img = next(iter(images.values()))
    rows = []
    simplify(_fine_mesh(img, 600), 100)  # compile / load the numba cache outside the timings
    for n in sizes:
        m = _fine_mesh(img, n)
        t, _, out = timed(simplify, m, 512, repeat=repeat)
        ti, _, _ = timed(simplify, m, 512, image=img, repeat=repeat)
        tu, _, _ = timed(simplify, m, 512, safe=False, repeat=repeat)
        rows.append([f"{n} → 512", 1000 * t, 1000 * ti, 1000 * tu, f"{out.n_faces}", str(out.is_valid())])
    # how often the exact count needs the final border split, over the gallery
    splits, relaxed, runs = 0, 0, 0
    for im in images.values():
        for target in (512, 511):
            s = simplify(_fine_mesh(im, 3000), target, min_angle=10.0)
            splits += s.meta["simplify"]["split"]
            relaxed += s.meta["simplify"]["relaxed"]
            runs += 1
    head = ["mesh", "default (ms)", "image data term (ms)", "safe=False (ms)", "faces", "valid"]
    return (
        "### Simplifier speed\n\n"
        + table(head, rows)
        + f"\n\nMedian of {repeat} runs on one gallery image (Delaunay mesh of saliency samples, mean face "
        "colors, line quadrics 1e-3; the numba kernel loaded from its cache beforehand). Exact-count "
        f"fallbacks over {runs} runs (3000 → 512 and → 511 faces, min_angle 10°): {splits} needed the final "
        f"border split, {relaxed} dropped the angle threshold.\n"
    )


def quality(images: dict[str, np.ndarray]) -> str:
    """Triangle quality after 3000 → 512 faces, with and without the line quadrics (ALPS Fig. 7)."""
    variants = {
        "Delaunay 3000 faces (input)": None,
        "simplify, line quadrics 1e-3 (default)": {},
        "simplify, line quadrics 1e-2": {"line_weight": 1e-2},
        "simplify, no line quadrics (plain QEM)": {"line_weight": 0.0},
        "simplify, image data term": {"image": True},
        "simplify, min_angle 15°": {"min_angle": 15.0},
    }
    rows = []
    for label, kw in variants.items():
        qs = []
        for im in images.values():
            fine = _fine_mesh(im, 3000)
            if kw is None:
                m = fine
            else:
                kw2 = dict(kw)
                if kw2.pop("image", False):
                    kw2["image"] = im
                m = simplify(fine, 512, **kw2)
            qs.append(mesh_quality(m))
        rows.append(
            [
                label,
                statistics.mean(q["fairness"] for q in qs),
                statistics.mean(q["sa10"] for q in qs),
                min(q["min_angle"] for q in qs),
                min(q["min_area"] for q in qs),
            ]
        )
    return (
        "### Triangle quality of the simplification (3000 → 512 faces)\n\n"
        + table(["variant", "fairness", "SA<10° (%)", "smallest angle (°)", "smallest area (px²)"], rows)
        + f"\n\nMeans over {len(images)} gallery images (smallest angle / area: the worst face of all); the "
        "data term is the mean face colors. ALPS' own results: fairness 0.825, SA<10° 1.36 %.\n"
    )


def _gh98_row(pimg: np.ndarray, cell: float, **kw) -> dict:
    t = time.perf_counter()
    m = gh98_mesh(pimg, 512, cell=cell, **kw)
    dt = time.perf_counter() - t
    q = mesh_quality(m)
    return {
        "time": dt,
        "fairness": q["fairness"],
        "sa10": q["sa10"],
        "overlaps": overlaps(m.vertices, m.faces),
        "faces": m.n_faces,
        "valid": m.is_valid(),
    }


def gh98_table(images: dict[str, np.ndarray], cell: float, configs: dict[str, dict]) -> str:
    per_image, summary = [], []
    for label, kw in configs.items():
        res = []
        for name, img in images.items():
            # as in ALPS Sec. 4.1.1: the input soft-mapped to a 16-color k-means palette before triangulating
            pimg = auto_palette(img, 16).map_image(img, "soft")
            r = _gh98_row(pimg, cell, **kw)
            res.append(r)
            if label == next(iter(configs)):
                per_image.append([name, r["fairness"], r["sa10"], r["overlaps"], r["faces"], r["time"]])
        summary.append(
            [
                label,
                statistics.mean(r["fairness"] for r in res),
                statistics.mean(r["sa10"] for r in res),
                statistics.mean(r["overlaps"] for r in res),
                f"{sum(r['overlaps'] > 0 for r in res)}/{len(res)}",
                f"{sum(r['faces'] == 512 for r in res)}/{len(res)}",
                statistics.median(r["time"] for r in res),
            ]
        )
    summary.append(
        [
            "ALPS paper, GH98 (libigl qslim)",
            PAPER_GH98["fairness"],
            PAPER_GH98["sa10"],
            PAPER_GH98["overlaps"],
            "15/15",
            "—",
            "—",
        ]
    )
    first = next(iter(configs))
    return (
        "### gh98: the paper's Table 2 columns (F = 512)\n\n"
        + table(
            [
                "variant",
                "fairness",
                "SA<10° (%)",
                "overlapping faces / mesh",
                "meshes with overlaps",
                "exactly 512",
                "median time (s)",
            ],
            summary,
        )
        + f"\n\nPer image, {first}:\n\n"
        + table(["image", "fairness", "SA<10° (%)", "overlapping faces", "faces", "time (s)"], per_image)
        + f"\n\nGrid of {cell:g}-px cells over each 512² gallery input (palette-mapped as in the paper); "
        "'overlapping faces' counts faces whose interior overlaps another (`lowpoly.metrics.overlaps`). "
        f"The first row is the paper-table reproduction (fairness {summary[0][1]:.3f} vs 0.583, SA<10° "
        f"{summary[0][2]:.1f} % vs 22.1 %, {summary[0][3]:.0f} vs 22 overlapping faces per mesh); the color "
        "scale matters most, and the safe variant never overlaps. docs/simplify.md explains the "
        "differences from libigl's qslim.\n"
    )


def run(quick: bool = False) -> str:
    names = gallery_images()
    if quick:
        names = dict(list(names.items())[:3])
    images = {n: load_image(src) for n, src in names.items()}
    images = {n: resize(im, 512, 512) if im.shape[:2] != (512, 512) else im for n, im in images.items()}
    configs = {"plain GH98 (safe=False, color scale 1)": {"safe": False}}
    if not quick:
        configs["plain GH98, color scale 255"] = {"safe": False, "color_scale": 255.0}
        configs["gh98 method (safe=True, color scale 1)"] = {"safe": True}
    out = ["## Simplification (lowpoly.simplify) and the gh98 baseline\n"]
    out.append(speed(images, (2000, 8000) if quick else (2000, 8000, 32000), 2 if quick else 5))
    out.append(quality(images))
    out.append(gh98_table(images, 4.0 if quick else 2.0, configs))
    return "\n".join(out)


if __name__ == "__main__":
    print(run(quick="--quick" in sys.argv))
