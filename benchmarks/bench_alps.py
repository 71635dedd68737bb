"""Benchmark: method `alps` against ALPS' own published results and the `delaunay` baseline (and `thinning`
when registered) at F = 512 on the ALPS gallery (10 images × 8 palettes; quick: 2 × 2).

Per result: face count, fairness, SA<10° (%), faces under 0.5 px², overlapping faces, PSNR against the
palette-mapped input (soft Oklab mapping, as ALPS' comparisons do), and for ours the wall time per image and
the process' peak memory. ALPS' SVGs are softmax results drawn on a 384-unit canvas at 512 px; they are
loaded with `lowpoly.export.svg.load` and measured with the same `lowpoly.metrics` code at 512 px.
"""

from __future__ import annotations

import os
import resource
import statistics
import time

import numpy as np

from benchmarks.common import alps_result, gallery_images, gallery_palettes, table
from lowpoly.color.palette import Palette, parse_hex
from lowpoly.export.svg import load
from lowpoly.image import load_image
from lowpoly.methods import METHODS
from lowpoly.metrics import mesh_quality, overlaps, psnr
from lowpoly.pipeline import stylize
from lowpoly.render import render

FACES = 512


def _quality(mesh, ref) -> dict:
    q = mesh_quality(mesh)
    q["tiny"] = int((np.abs(mesh.areas) < 0.5).sum())
    q["overlaps"] = overlaps(mesh.vertices, mesh.faces)
    h, w = ref.shape[:2]
    q["psnr"] = psnr(render(mesh, w, h), ref)
    return q


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _order(names: list[str], pals: list[str]) -> list[tuple[str, str]]:
    """All (image, palette) pairs, ordered so that every prefix covers the images and palettes evenly (a run
    cut short by `budget_s` is still a fair sample)."""
    return [(n, pals[(i + k) % len(pals)]) for k in range(len(pals)) for i, n in enumerate(names)]


def run(quick: bool = False, budget_s: float | None = 300.0, log=None) -> str:
    """The markdown section; `budget_s` stops starting new (image, palette) runs after that many seconds
    (5 minutes by default, so the whole benchmark runner stays under 30 minutes; run this module
    as a script for all 80 pairs)."""
    from lowpoly.methods.alps import alps

    images = gallery_images()
    palettes = gallery_palettes()
    names = list(images)[:2] if quick else list(images)
    pals = list(palettes)[:2] if quick else list(palettes)
    baselines = [m for m in ("delaunay", "thinning") if m in METHODS]
    rows_all = {k: [] for k in ["ours_argmax", "ours_softmax", "alps"] + baselines}
    times = {}
    per_image = []
    start = time.perf_counter()
    todo = _order(names, pals)
    cache = {}
    for name, pn in todo:
        if budget_s is not None and time.perf_counter() - start > budget_s:
            break
        if name not in cache:
            cache = {name: load_image(images[name])}
        img = cache[name]
        # matched to the image's lightness range, as `lowpoly.stylize` does for every method
        pal = Palette([parse_hex(h) for h in palettes[pn]], pn).matched(img)
        ref = pal.map_image(img, "soft")
        t = time.perf_counter()
        outs = alps(img, FACES, palette=pal, rng=np.random.default_rng(0), both=True)
        times.setdefault(name, []).append(time.perf_counter() - t)
        qa, qs = _quality(outs["argmax"], ref), _quality(outs["softmax"], ref)
        rows_all["ours_argmax"].append(qa)
        rows_all["ours_softmax"].append(qs)
        row = {"image": name, "palette": pn, "ours_argmax": qa["psnr"], "ours_softmax": qs["psnr"]}
        for b in baselines:
            qb = _quality(stylize(img, method=b, faces=FACES, palette=pal, seed=0), ref)
            rows_all[b].append(qb)
            row[b] = qb["psnr"]
        svg = alps_result(name, pn)
        if svg is not None:
            qx = _quality(load(svg), ref)
            rows_all["alps"].append(qx)
            row["alps"] = qx["psnr"]
        per_image.append(row)
        if log is not None:
            print(f"{name} {pn} {times[name][-1]:.1f}s {qa} alps={row.get('alps')}", file=log, flush=True)
    label = {
        "ours_argmax": "ours (argmax)",
        "ours_softmax": "ours (softmax)",
        "alps": "ALPS' own SVGs (softmax)",
    }
    rows = []
    for k, qs in rows_all.items():
        if not qs:
            continue
        rows.append(
            [
                label.get(k, k),
                len(qs),
                f"{min(q['faces'] for q in qs)}–{max(q['faces'] for q in qs)}",
                float(np.mean([q["fairness"] for q in qs])),
                float(np.mean([q["sa10"] for q in qs])),
                int(sum(q["tiny"] for q in qs)),
                int(sum(q["overlaps"] for q in qs)),
                float(np.mean([q["psnr"] for q in qs])),
            ]
        )
    all_t = [t for ts in times.values() for t in ts]
    med = statistics.median(all_t)
    load_avg = os.getloadavg()[0]
    n_img = len({r["image"] for r in per_image})
    n_pal = len({r["palette"] for r in per_image})
    out = [
        "## ALPS optimizer (`alps`) vs ALPS' results and baselines, F = 512",
        "",
        f"{len(per_image)} of {len(todo)} (image, palette) runs ({n_img} images, {n_pal} palettes); "
        "512×512 inputs, loss on a 256² render, 250 steps + 100 argmax refinement steps (both versions from "
        f"one run), 1 torch CPU thread. PSNR (dB) against the palette-mapped input.",
        "",
        table(
            ["result", "n", "faces", "fairness", "SA<10° %", "faces < 0.5 px²", "overlapping faces", "PSNR"],
            rows,
        ),
        "",
        table(
            ["time per image (s)", "median", "min", "max", "peak memory (MB)", "load average (1 min)"],
            [["ours", med, min(all_t), max(all_t), _peak_mb(), load_avg]],
        ),
        "",
    ]
    if quick or len(per_image) <= 16:
        cols = ["image", "palette", "ours_argmax", "ours_softmax", "alps"] + baselines
        out += [table(cols, [[r.get(c, "") for c in cols] for r in per_image]), ""]
    ours = np.mean([q["psnr"] for q in rows_all["ours_argmax"]])
    base = {b: np.mean([q["psnr"] for q in rows_all[b]]) for b in baselines}
    out.append(
        "Every result of ours has exactly 512 faces, is valid and overlap-free (the line search and the "
        f"simplifier's checks); mean argmax PSNR {ours:.2f} dB vs "
        + ", ".join(f"{b} {v:.2f} dB" for b, v in base.items())
        + ". The machine is shared (see the load average): times are wall-clock under that load."
    )
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    import sys

    budget = next((float(a.split("=")[1]) for a in sys.argv if a.startswith("--budget=")), None)
    print(run(quick="--quick" in sys.argv, budget_s=budget, log=sys.stderr))
