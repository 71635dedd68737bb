"""Benchmark of the `thinning` method: candidate extraction, ranking and new-K mesh times, and PSNR against
the `delaunay` baseline at equal face counts, on the gallery's 512² photos.

Run: ``PYTHONPATH=src python -m benchmarks.bench_thinning`` (``--quick`` for one image, fewer repeats).
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np

from benchmarks.common import gallery_images, table
from lowpoly.image import load_image, resize, working_size
from lowpoly.metrics import fidelity
from lowpoly.pipeline import stylize
from lowpoly.sampling.superpixels import superpixel_junctions
from lowpoly.thinning import rank

KS = (100, 300, 1000, 2000)
FACES = (512, 2000)


def _work_image(src: str) -> np.ndarray:
    img = load_image(src)
    w, h = working_size(img.shape[1], img.shape[0], 512)
    return resize(img, w, h)


def _both(fn, *args, repeat: int = 3, **kwargs):
    """(median wall seconds, median CPU seconds of this process, last result) over `repeat` calls; the CPU
    time shows what an idle machine would take when other jobs share the cores."""
    wall, cpu, out = [], [], None
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        out = fn(*args, **kwargs)
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return statistics.median(wall), statistics.median(cpu), out


def _mesh_times(ranking, contrast: float, check: bool, repeat: int) -> tuple[float, float]:
    """Median wall and CPU seconds of `ranking.mesh(k)` over the K values (each K timed `repeat` times)."""
    wall, cpu = [], []
    for k in KS:
        k = min(k, ranking.n_candidates)
        ranking.mesh(k, contrast=contrast, check=check)
        w, c, _ = _both(ranking.mesh, k, contrast=contrast, check=check, repeat=repeat)
        wall.append(w)
        cpu.append(c)
    return statistics.median(wall), statistics.median(cpu)


def run(quick: bool = False) -> str:
    images = gallery_images()
    if quick:
        images = dict(list(images.items())[:1])
    repeat = 1 if quick else 3
    rank(_work_image(next(iter(images.values())))[::4, ::4], n_superpixels=200)  # compile the kernels
    speed, quality = [], []
    for name, src in images.items():
        img = _work_image(src)
        t_slic, _, pts = _both(superpixel_junctions, img, 3000, repeat=repeat)
        t_rank, c_rank, r = _both(rank, img, points=pts, repeat=repeat)
        t_exact, c_exact, _ = _both(rank, img, points=pts, min_pixels=0, repeat=1)
        t_mesh, c_mesh = _mesh_times(r, 8.0, False, 2 if quick else 5)
        t_checked, _ = _mesh_times(r, 8.0, True, 1 if quick else 3)
        speed.append(
            [
                name,
                len(pts),
                t_slic,
                t_rank,
                c_rank,
                t_exact,
                c_exact,
                1000 * t_mesh,
                1000 * c_mesh,
                1000 * t_checked,
            ]
        )
        row = [name]
        for f in FACES:
            ours = fidelity(stylize(img, method="thinning", faces=f, size=None), img)["psnr"]
            base = fidelity(stylize(img, method="delaunay", faces=f, size=None, seed=0), img)["psnr"]
            row += [base, ours, ours - base]
        quality.append(row)
    med = ["median", int(statistics.median(r[1] for r in speed))] + [
        statistics.median(r[i] for r in speed) for i in range(2, 10)
    ]
    speed_tab = table(
        [
            "image",
            "M",
            "SLIC + junctions s",
            "ranking s",
            "ranking CPU s",
            "every pixel s",
            "every pixel CPU s",
            "new K mesh ms",
            "new K mesh CPU ms",
            "new K mesh + validate ms",
        ],
        speed + [med],
    )
    wins = {f: sum(r[3 + 3 * i] > 0 for r in quality) for i, f in enumerate(FACES)}
    qmed = ["median"] + [statistics.median(r[i] for r in quality) for i in range(1, 1 + 3 * len(FACES))]
    head = ["image"]
    for f in FACES:
        head += [f"delaunay F={f} dB", f"thinning F={f} dB", "gain dB"]
    quality_tab = table(head, quality + [qmed])
    lead = (
        f"Gallery photos at 512 px, N_init = 3000 SLIC superpixels, M candidates after merging; times are "
        f"medians of {repeat} runs, wall clock and this process CPU time (the 2 cores are shared with other "
        "jobs; the kernels are single-threaded, so the CPU time is what an idle machine takes). `ranking` is "
        "the adaptive thinning of all M candidates (Delaunay, error levels, greedy removal) without the SLIC "
        "step; `every pixel` measures the error on every pixel to the end (min_pixels=0, one run). `new K "
        f"mesh` is `Ranking.mesh(k, contrast=8, check=False)` (Delaunay + band colors + contrast) for K in "
        f"{KS}, median; `+ validate` adds `Mesh.validate()`."
    )
    versus = (
        f"PSNR of the render against the photo at equal face counts (thinning: band colors, no contrast; "
        f"delaunay: seed 0). thinning is ahead on {wins[FACES[0]]}/{len(quality)} images at F={FACES[0]} "
        f"and {wins[FACES[1]]}/{len(quality)} at F={FACES[1]}."
    )
    verdict = (
        f"Interpretation: the ranking takes a median {med[3]:.3g} s wall ({med[4]:.3g} s CPU) for "
        f"M ≈ {med[1]} candidates (the paper: 3.5 s for M = 2000), and any new K is meshed, colored and "
        f"contrasted in {med[7]:.3g} ms wall ({med[8]:.3g} ms CPU), so a slider over K, L_min or the weight "
        "map redraws at once."
    )
    return "\n".join(
        [
            "## Adaptive thinning (`thinning`)",
            "",
            lead,
            "",
            speed_tab,
            "",
            versus,
            "",
            quality_tab,
            "",
            verdict,
        ]
    )


if __name__ == "__main__":
    print(run(quick="--quick" in sys.argv))
