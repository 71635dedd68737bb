"""Faithful low poly side by side: Triangula (60 s and, from the same run, its 10 s state), primitive and our
`fit` (default, and with a 1 s budget) on the gallery photos at 512², at Triangula's face count, mean colors,
PSNR against the photo — all in one run on the same machine (issue 14).

Triangula runs with 2 threads (`-t 2`, 260 points, the stock CLI stopped after 60 s; its JSON copied at 10 s
and at 60 s and rendered by `triangula render`); primitive with 2 workers and as many triangles as
Triangula's faces; ours single-threaded (`fit` sets 1 torch and numba thread; run this with
``OMP_NUM_THREADS=1``). Every result is measured by `benchmarks.peers.measure_svg` / `lowpoly.metrics.evaluate`:
our rasterizer at the photo's size. The 1-minute load average is logged around each run: the machine is
shared.

Building the peers (no Go module proxy is needed; Debian's Go 1.19 in GOPATH mode), outside the repository::

    apt-get install -y golang-go golang-github-fogleman-gg-dev golang-github-golang-freetype-dev \\
        golang-github-nfnt-resize-dev golang-golang-x-image-dev golang-github-fatih-color-dev \\
        golang-github-urfave-cli-v2-dev
    # sources (public snapshots) under $GOPATH/src/github.com/OWNER/NAME:
    #   RH12503/triangula v1.2.0 (as RH12503/Triangula, its import path), RH12503/Triangula-CLI,
    #   fogleman/primitive, fogleman/delaunay, dgryski/go-pcgr, panjf2000/ants v2.4.3 (as panjf2000/ants/v2)
    GO111MODULE=off GOPROXY=off GOPATH=$PWD/gopath:/usr/share/gocode \\
        go build -o bin/triangula github.com/RH12503/Triangula-CLI/triangula
    GO111MODULE=off GOPROXY=off GOPATH=$PWD/gopath:/usr/share/gocode \\
        go build -o bin/primitive github.com/fogleman/primitive

then put ``bin`` on PATH and run ``OMP_NUM_THREADS=1 python -m benchmarks.bench_faithful [--figure PNG]``.
Without the binaries the section says it was skipped.
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from benchmarks.common import gallery_images, table  # noqa: E402
from benchmarks.peers import find_peer, measure_svg, run_primitive, run_triangula_snapshots  # noqa: E402

POINTS = 260  # Triangula's points: 488-489 faces at 512², the paper's F ≈ 512
TIMES = (10.0, 60.0)
ONE_SECOND = 1.0
PRIMITIVE_PHOTOS = 2  # primitive takes minutes per photo at this face count on a busy 2-core machine


def _load() -> float:
    return os.getloadavg()[0]


def _ours(img, faces, **options):
    from lowpoly.metrics import evaluate
    from lowpoly.optimize.fit import mean_colors
    from lowpoly.pipeline import stylize

    t, c = time.perf_counter(), time.process_time()
    m = stylize(img, method="fit", faces=faces, size=None, **options)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    e = evaluate(m, img)
    mean = evaluate(m.replace(colors=mean_colors(m, img)), img)["psnr"]
    return m, {"wall": wall, "cpu": cpu, "psnr": e["psnr"], "psnr_mean": mean, "valid": e["valid"]}


def _figure(rows, path: Path) -> None:
    """photo | Triangula 60 s | ours, one row per photo."""
    from PIL import Image, ImageDraw

    tiles = [[(photo, "photo"), (tri, "Triangula 60 s"), (ours, "fit")] for photo, tri, ours in rows]
    s = 256
    sheet = Image.new("RGB", (3 * s, len(tiles) * s + 18), "white")
    draw = ImageDraw.Draw(sheet)
    for j, label in enumerate(("photo", "Triangula, 60 s (2 threads)", "lowpoly fit")):
        draw.text((j * s + 4, 2), label, fill="black")
    for i, row in enumerate(tiles):
        for j, (arr, _) in enumerate(row):
            im = Image.fromarray((arr.clip(0, 1) * 255 + 0.5).astype("uint8")).resize((s, s), Image.LANCZOS)
            sheet.paste(im, (j * s, 18 + i * s))
    path.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(path)


def run(quick: bool = False, figure: Path | None = None) -> str:
    from PIL import Image

    from lowpoly.image import load_image
    from lowpoly.metrics import load_result
    from lowpoly.pipeline import stylize
    from lowpoly.render import render

    head = "## Faithful low poly: `fit` vs Triangula and primitive (issue 14)\n\n"
    tri_bin, prim_bin = find_peer("triangula"), find_peer("primitive")
    if not tri_bin:
        return (
            head + "Skipped: `triangula` is not on PATH (see `benchmarks/bench_faithful.py` to build it).\n"
        )
    names = list(gallery_images().items())[: 1 if quick else None]
    times = (2.0, 5.0) if quick else TIMES
    # warm up our imports and compiled kernels on a small image, so the first photo is not charged for them
    stylize(load_image(names[0][1])[:96, :96], method="fit", faces=40, size=None, steps=3)
    rows, pics, loads = [], [], []
    for name, src in names:
        img = load_image(src)
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            path = tmp / "input.png"
            Image.fromarray((img * 255 + 0.5).astype("uint8")).save(path)
            l0 = _load()
            tri_cpu = {}
            svgs = run_triangula_snapshots(tri_bin, path, POINTS, times, tmp, threads=2, cpu_out=tri_cpu)
            tri = {t: measure_svg(svg, img, tiling=True) for t, svg in svgs.items()}
            tri_mesh = load_result(svgs[times[-1]])
            l1 = _load()
            faces = tri[times[-1]]["faces"]
            prim = None
            if prim_bin and len(rows) < PRIMITIVE_PHOTOS:
                svg, used = run_primitive(prim_bin, path, faces, img.shape[1], tmp, threads=2)
                prim = (used, measure_svg(svg, img, tiling=False)["psnr"])
            l2 = _load()
            ours, o = _ours(img, faces)
            _, o1 = _ours(img, faces, seconds=ONE_SECOND)
            thin = stylize(img, method="thinning", faces=faces, size=None, colors="mean", stat="mean")
            from lowpoly.metrics import evaluate

            thin_psnr = evaluate(thin, img)["psnr"]
            l3 = _load()
        loads += [l0, l1, l2, l3]
        rows.append(
            [
                name,
                faces,
                tri[times[0]]["psnr"],
                tri[times[-1]]["psnr"],
                tri_cpu.get(times[-1], float("nan")),
                prim[1] if prim else float("nan"),
                prim[0] if prim else float("nan"),
                thin_psnr,
                o1["psnr"],
                o1["wall"],
                o["psnr"],
                o["psnr_mean"],
                o["wall"],
                o["cpu"],
                o["psnr"] - tri[times[-1]]["psnr"],
                o1["psnr"] - tri[times[0]]["psnr"],
                f"{l0:.1f}–{l3:.1f}",
            ]
        )
        if len(pics) < 4:
            h, w = img.shape[:2]
            pics.append(
                (img, render(tri_mesh.scaled(w, h) if tri_mesh.width != w else tri_mesh, w, h), render(ours))
            )
    t0, t1 = (f"{t:g} s" for t in times)
    cols = [
        "photo",
        "F",
        f"Triangula {t0}",
        f"Triangula {t1}",
        f"Triangula CPU s in {t1}",
        "primitive",
        "primitive s",
        "thinning",
        f"fit {ONE_SECOND:g} s",
        f"fit {ONE_SECOND:g} s: s",
        "fit",
        "fit, mean colors",
        "fit s",
        "fit CPU s",
        f"fit − Triangula {t1}",
        f"fit {ONE_SECOND:g} s − Triangula {t0}",
        "load",
    ]
    med = ["median", ""] + [statistics.median(r[k] for r in rows) for k in range(2, len(cols) - 1)] + [""]
    text = head + table(cols, rows + [med])
    text += (
        f"\n\nPSNR in dB against the 512² photo (our renderer), at Triangula's face count (its {POINTS} points "
        f"after {t1}). Triangula: 2 threads, its {t0} column is the same run's state at {t0}; its CPU column "
        f"is the CPU time it got in its {t1} of wall time. primitive: 2 workers, on the first "
        f"{PRIMITIVE_PHOTOS} photos only, as many triangles as F (overlapping translucent shapes, rendered "
        "from its SVG by resvg). "
        "thinning: `--colors mean --stat mean` (fit's start). fit: the default `--method fit` (120 steps, "
        f"least-squares colors; 'mean colors' re-colors the same mesh with pixel means); fit {ONE_SECOND:g} s: "
        f"`--seconds {ONE_SECOND:g}`. Times are wall seconds of the whole method call (warm process, 1 torch "
        f"thread); load is the 1-minute load average before Triangula and after ours (2 cores). "
        f"Load over the run: {min(loads):.1f}–{max(loads):.1f}.\n"
    )
    if figure is not None and pics:
        _figure(pics, figure)
    return text


if __name__ == "__main__":
    fig = None
    if "--figure" in sys.argv:
        fig = Path(sys.argv[sys.argv.index("--figure") + 1])
    print(run(quick="--quick" in sys.argv, figure=fig))
