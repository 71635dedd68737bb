"""Core benchmarks: the rasterizer and the `delaunay` method, at 512² and at 12 MP.

Targets (issue 2): render 512² with 5 000 faces in ≤ 20 ms.
"""

from __future__ import annotations

import numpy as np

from benchmarks.common import gallery_images, table, timed


def _mesh(width: int, height: int, faces: int, seed: int = 0):
    from lowpoly.methods.delaunay import delaunay_mesh

    img = np.random.default_rng(seed).random((min(height, 512), min(width, 512), 3)).astype(np.float32)
    m = delaunay_mesh(img, faces, np.random.default_rng(seed)).scaled(width, height)
    return m.replace(colors=np.random.default_rng(seed + 1).random((faces, 3)))


def raster_rows(quick: bool) -> list[list]:
    from lowpoly.render import face_ids, render

    rows = []
    cases = [(512, 512, 512), (512, 512, 5000), (4000, 3000, 5000)]
    for w, h, f in cases:
        m = _mesh(w, h, f)
        rep = 3 if (quick or w * h > 1e6) else 15
        t_rgb, _, _ = timed(render, m, repeat=rep)
        t_ids, _, _ = timed(face_ids, m, repeat=rep)
        rows.append([f"{w}×{h}", f, t_rgb * 1e3, t_ids * 1e3])
    return rows


def delaunay_rows(quick: bool) -> list[list]:
    from lowpoly import stylize
    from lowpoly.image import load_image, resize

    rows = []
    src = next(iter(gallery_images().values()))
    img512 = resize(load_image(src), 512, 512)
    big = resize(load_image(src), 4000, 3000)  # a 12 MP photo (upscaled gallery image)
    rep = 3 if quick else 7
    for label, img, size, faces in [
        ("512²", img512, 512, 512),
        ("512²", img512, 512, 5000),
        ("12 MP, working size 512", big, 512, 512),
        ("12 MP, working size 1024", big, 1024, 5000),
    ]:
        t, _, m = timed(stylize, img, faces=faces, palette="borkfest", size=size, repeat=rep)
        rows.append([label, faces, t * 1e3, f"{m.width:g}×{m.height:g}"])
    return rows


def run(quick: bool = False) -> str:
    r = raster_rows(quick)
    d = delaunay_rows(quick)
    return "\n\n".join(
        [
            "## Core: rasterizer and the `delaunay` method",
            "Rasterizer: anti-aliased RGB render (4×4 supersampling on edge pixels) and face-id map; median of "
            "repeated calls in one process after a warm-up (numba compiled).",
            table(["output", "faces", "render ms", "face ids ms"], r),
            "`delaunay` end to end (`lowpoly.stylize`: density, sampling, Delaunay, face colors, palette "
            "`borkfest`, validation), median of runs; the 12 MP input is worked at a bounded size and the mesh "
            "is returned at full size.",
            table(["input", "faces", "ms", "output size"], d),
            f"Target: 512² with 5 000 faces rendered in ≤ 20 ms — measured {r[1][2]:.1f} ms.",
        ]
    )


if __name__ == "__main__":
    import sys

    print(run("--quick" in sys.argv))
