"""Fabrication: time per kind and the figures each kind is built to improve (cut length, jumps, yarn changes).

PYTHONPATH=src python -m benchmarks.bench_fabricate [--quick]
"""

from __future__ import annotations

import statistics
import sys
import tempfile
from pathlib import Path

from benchmarks.common import gallery_images, table, timed

FACES = 512
SIZES = {"mosaic": 300, "stencil": 300, "patchwork": 600, "embroidery": 120, "crochet": 600}


def run(quick: bool = False) -> str:
    import lowpoly
    from lowpoly.fabricate import fabricate

    images = list(gallery_images().items())[: 2 if quick else 10]
    repeat = 1 if quick else 3
    times: dict[str, list[float]] = {k: [] for k in SIZES}
    rows = []
    cover = [0, 0]  # fill paths, lower bound (summed over images)
    tapestry = []
    for name, src in images:
        mesh = lowpoly.stylize(src, method="delaunay", faces=FACES, palette="auto:6")
        reps = {}
        with tempfile.TemporaryDirectory() as tmp:
            for kind, w in SIZES.items():
                out = Path(tmp) / kind
                med, _, rep = timed(
                    fabricate,
                    mesh,
                    kind,
                    w,
                    out,
                    image=src if kind == "crochet" else None,
                    repeat=repeat,
                    warmup=0 if quick else 1,
                )
                times[kind].append(med)
                reps[kind] = rep
        mo, st, em, cr = reps["mosaic"], reps["stencil"], reps["embroidery"], reps["crochet"]
        cover[0] += sum(em["fill_paths_per_color"].values())
        cover[1] += em["fill_paths_lower_bound"]
        tapestry.append(cr["tapestry"]["color_changes"])
        rows.append(
            [
                name,
                mo["pieces"],
                f"{mo['cut_length_mm'] / 1e3:.2f} / {mo['cut_length_if_pieces_cut_separately_mm'] / 1e3:.2f}",
                st["min_bridge_mm"],
                em["stitches"],
                f"{em['jumps']} / {em['jumps_if_faces_in_index_order']}",
                f"{sum(em['fill_paths_per_color'].values())} / {em['fill_paths_lower_bound']}",
                em["outline_trails"],
                f"{cr['yarn_changes_pieces_grouped_by_color']} / {cr['tapestry']['color_changes']}",
            ]
        )
    t_rows = [[k, f"{SIZES[k]} mm", statistics.median(v) * 1000, max(v) * 1000] for k, v in times.items()]
    return "\n\n".join(
        [
            "## Fabrication",
            f"{len(images)} gallery images, {FACES} faces, palette auto:6 (k-means, 6 colors); "
            f"{'1 run' if quick else f'median of {repeat} runs after a warm-up'} per kind, writing the files "
            "included.",
            table(["kind", "width", "median ms", "slowest image ms"], t_rows),
            table(
                [
                    "image",
                    "mosaic pieces",
                    "cut m: once / pieces cut separately",
                    "stencil min bridge mm",
                    "stitches",
                    "jumps: path cover / face order",
                    "fill paths / lower bound",
                    "outline trails",
                    "yarn changes: patches / tapestry",
                ],
                rows,
            ),
            "Cutting every shared edge once roughly halves the laser's path; ordering each color's faces "
            "by a path cover of the dual graph cuts the embroidery jumps well below sewing the faces in "
            "index order "
            f"(the greedy cover has {100 * (cover[0] / cover[1] - 1):.0f} % more paths than the lower bound "
            "max(1, ⌈leaves/2⌉) per piece, which is not always reachable); the patch-based crochet plan "
            f"needs only colors − 1 yarn changes against {min(tapestry)}–{max(tapestry)} for the pixel-grid "
            "tapestry of the same "
            "image and size (0.5 cm stitches).",
        ]
    )


if __name__ == "__main__":
    print(run(quick="--quick" in sys.argv))
