"""Benchmark of method `artistic` (Gai & Wang): speed at 512², 1 MP and 12 MP, and quality at equal faces
against `delaunay` (and `thinning` when that method is registered) on the gallery images.

Run ``python -m benchmarks.bench_artistic`` (``--quick`` for a short run, ``--sheet PATH`` to write the
contact sheet: input, constrained edges, flow field, result).
"""

from __future__ import annotations

import statistics
import sys

import cv2
import numpy as np

from benchmarks.common import gallery_images, table, timed
from lowpoly import stylize
from lowpoly.image import load_image
from lowpoly.methods import METHODS
from lowpoly.methods.artistic import artistic_mesh
from lowpoly.metrics import fidelity, mesh_quality

PLAIN = dict(noise=0.0, saturation=1.0)  # geometry only: no color post-processing


def _speed(quick: bool) -> tuple[list[list], dict]:
    imgs = gallery_images()
    src = load_image(imgs.get("fox", next(iter(imgs.values()))))
    src = cv2.resize(src, (512, 512), interpolation=cv2.INTER_AREA) if src.shape[:2] != (512, 512) else src
    mp1 = np.clip(cv2.resize(src, (1000, 1000), interpolation=cv2.INTER_CUBIC), 0, 1)
    rep = 3 if quick else 7
    rows = []
    for label, img, faces in (
        ("512²", src, 512),
        ("512²", src, None),
        ("1000² (1 MP)", mp1, 512),
        ("1000² (1 MP)", mp1, None),
    ):
        kw = {} if faces else {"points": 0}
        ta, _, ma = timed(stylize, img, method="artistic", faces=faces, size=None, repeat=rep, **kw)
        td, _, _ = timed(stylize, img, method="delaunay", faces=ma.n_faces, size=None, repeat=rep)
        rows.append([label, "paper N" if faces is None else faces, ma.n_faces, ta, td, ta / td])
    # stage breakdown at 512² (geometry only; coloring is the rest of the end-to-end time)
    stages: dict[str, list[float]] = {}
    for k in range(rep):
        _, parts = artistic_mesh(src, None, np.random.default_rng(k))
        for name, t in parts.timings.items():
            stages.setdefault(name, []).append(t)
    med = {k: statistics.median(v) for k, v in stages.items()}
    # 12 MP: a bounded working resolution (--size), the mesh returned at full size
    big = np.clip(cv2.resize(src, (4000, 3000), interpolation=cv2.INTER_CUBIC), 0, 1)
    for size in (1024, 2048):
        r12 = 1 if quick else 3
        ta, _, m = timed(stylize, big, method="artistic", faces=2000, size=size, repeat=r12, warmup=0)
        td, _, _ = timed(stylize, big, method="delaunay", faces=2000, size=size, repeat=r12, warmup=0)
        ok = m.width == 4000 and m.height == 3000 and m.is_valid() and m.n_faces == 2000
        rows.append([f"4000×3000 (12 MP), --size {size}", 2000, m.n_faces, ta, td, ta / td])
        med[f"12MP size {size} valid at full size"] = float(ok)
        if quick:
            break
    return rows, med


def _quality(quick: bool, faces: int = 512) -> tuple[list[list], list[str]]:
    methods = [
        ("delaunay", "delaunay", {}),
        ("artistic (plain)", "artistic", PLAIN),
        ("artistic (default)", "artistic", {}),
    ]
    if "thinning" in METHODS:
        methods.insert(1, ("thinning", "thinning", {}))
    imgs = list(gallery_images().items())[: 3 if quick else None]
    per: dict[str, list[tuple[float, float, float]]] = {m[0]: [] for m in methods}
    rows = []
    for name, path in imgs:
        img = load_image(path)
        row = [name]
        for label, meth, kw in methods:
            m = stylize(img, method=meth, faces=faces, size=512, seed=0, **kw)
            assert m.n_faces == faces and m.is_valid()
            q, f = mesh_quality(m), fidelity(m, img)
            per[label].append((f["psnr"], q["fairness"], q["sa10"]))
            row += [f["psnr"], q["fairness"]]
        rows.append(row)
    mean = ["**mean**"]
    for label, *_ in methods:
        a = np.array(per[label])
        mean += [float(a[:, 0].mean()), float(a[:, 1].mean())]
    rows.append(mean)
    sa = ["**SA<10° (%)**"]
    for label, *_ in methods:
        sa += [float(np.mean([x[2] for x in per[label]])), ""]
    rows.append(sa)
    header = ["image"]
    for label, *_ in methods:
        header += [f"{label} PSNR", f"{label} fairness"]
    d, a = np.array(per["delaunay"]), np.array(per["artistic (plain)"])
    summary = (
        f"`artistic` (plain) has a higher PSNR than `delaunay` on {int((a[:, 0] > d[:, 0]).sum())} of "
        f"{len(a)} images (mean {a[:, 0].mean() - d[:, 0].mean():+.2f} dB) and fairer triangles on "
        f"{int((a[:, 1] > d[:, 1]).sum())} of {len(a)} (mean {a[:, 1].mean():.3f} vs {d[:, 1].mean():.3f}; "
        f"SA<10° {a[:, 2].mean():.1f} % vs {d[:, 2].mean():.1f} %)."
    )
    return rows, header, summary


def run(quick: bool = False) -> str:
    """The markdown section of this suite."""
    speed, stages = _speed(quick)
    qrows, qhead, qsummary = _quality(quick)
    out = ["## Method `artistic` (Gai & Wang)", ""]
    out.append(
        "End-to-end `stylize` time (input given as an array; edges, saliency, flow field, CVT, CDT, band "
        "color, validation), medians, with `delaunay` at the same face count in the same run:"
    )
    out.append("")
    out.append(table(["image", "faces asked", "faces", "artistic s", "delaunay s", "ratio"], speed))
    out.append("")
    out.append(
        "Geometry stages at 512² with the paper's N (medians, s): "
        + ", ".join(f"{k} {v:.4f}" for k, v in stages.items() if not k.startswith("12MP"))
        + "."
    )
    out.append("")
    out.append(
        "Quality at 512 faces on the gallery images (PSNR in dB of the render against the "
        "input, mean fairness; *plain* = no lightness noise and no saturation boost, *default* = the "
        "paper's color post-processing, which costs PSNR on purpose):"
    )
    out.append("")
    out.append(table(qhead, qrows))
    out.append("")
    if "thinning" not in METHODS:
        out.append("`thinning` is not registered in this build, so it is left out of the table.")
        out.append("")
    out.append(
        qsummary + " The paper reports 3.4 s at 512² (CVT 1.6 s); here each Lloyd step is one labelled "
        "distance transform and three bincounts on a grid bounded by the point count, and the 40–60 % band "
        "coloring is one compiled pass (`color/band.py`)."
    )
    return "\n".join(out)


def contact_sheet(path: str, names=("fox", "origami_crane", "the_scream"), faces: int = 800, tile: int = 256):
    """Write a PNG: one row per image with the input, its constrained edges, the flow field and the result."""
    from lowpoly.color.faces import face_colors
    from lowpoly.methods.artistic import post_colors
    from lowpoly.render.raster import render

    imgs = gallery_images()
    rows = []
    for name in names:
        if name not in imgs:
            continue
        img = load_image(imgs[name])
        rng = np.random.default_rng(0)
        m, parts = artistic_mesh(img, faces, rng)
        m = m.replace(colors=post_colors(face_colors(m, img, "band"), rng, 3.0, 1.15))
        h, w = img.shape[:2]
        edges = (img * 0.35 + 0.65).astype(np.float32)
        c = parts.constraints
        for a, b in c.segments:
            p, q = (c.points[a] - 0.5).round().astype(int), (c.points[b] - 0.5).round().astype(int)
            cv2.line(edges, tuple(p.tolist()), tuple(q.tolist()), (0.85, 0.1, 0.1), 2, cv2.LINE_AA)
        for p in c.points:
            cv2.circle(
                edges, tuple((p - 0.5).round().astype(int).tolist()), 3, (0.1, 0.6, 0.1), -1, cv2.LINE_AA
            )
        flow = np.repeat((parts.flow / 255.0)[:, :, None], 3, axis=2)
        res = render(m, w, h)
        row = [
            cv2.resize(x.astype(np.float32), (tile, tile * h // w), interpolation=cv2.INTER_AREA)
            for x in (img, edges, flow, res)
        ]
        rows.append(np.concatenate(row, axis=1))
    sheet = (np.clip(np.concatenate(rows, axis=0), 0, 1) * 255).round().astype(np.uint8)
    from PIL import Image

    # 256 adaptive colors keep the PNG small (the photos would otherwise dominate its size)
    Image.fromarray(sheet).quantize(256, dither=Image.Dither.NONE).save(path, optimize=True)


if __name__ == "__main__":
    if "--sheet" in sys.argv:
        contact_sheet(sys.argv[sys.argv.index("--sheet") + 1])
    else:
        print(run(quick="--quick" in sys.argv))
