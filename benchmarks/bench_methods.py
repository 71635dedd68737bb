"""Every registered method on the gallery, ALPS' own SVGs measured by the same code, the paper's Table 2
triangle-quality columns for the baselines, quality-vs-F curves (Fig. 10) and time-vs-image-size plots.

All figures come from `lowpoly.metrics.evaluate` (PSNR, SSIM and ΔE against the input image at 512 px).
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import numpy as np  # noqa: E402

from benchmarks.common import REPO, alps_result, gallery_images, gallery_palettes, have_gallery, table  # noqa: E402

IMG_DIR = REPO / "docs" / "img"
FACES = 512
CURVE_FACES = (128, 256, 512, 1024, 2048)


def img_dir(quick: bool) -> Path:
    """docs/img for the full run; a scratch folder for --quick, so a quick run never replaces the committed
    figures."""
    import tempfile

    d = IMG_DIR if not quick else Path(tempfile.gettempdir()) / "lowpoly-bench-quick"
    d.mkdir(parents=True, exist_ok=True)
    return d


SLOW_S = 15.0  # a method slower than this per image is measured on fewer images and sizes


def _methods() -> list[str]:
    from lowpoly.methods import METHODS

    return list(METHODS)


def _mean(rows, key):
    vals = [r[key] for r in rows if key in r and np.isfinite(r[key])]
    return float(np.mean(vals)) if vals else float("nan")


def _summary(label, rows, times):
    return [
        label,
        len(rows),
        statistics.median(times) if times else float("nan"),
        _mean(rows, "faces"),
        _mean(rows, "fairness"),
        _mean(rows, "sa10"),
        min(r["min_angle"] for r in rows),
        sum(r["overlaps"] for r in rows),
        f"{sum(r['valid'] for r in rows)}/{len(rows)}",
        _mean(rows, "psnr"),
        _mean(rows, "ssim"),
        _mean(rows, "delta_e"),
    ]


HEAD = [
    "method",
    "images",
    "time s (median)",
    "faces",
    "fairness",
    "SA<10° %",
    "min angle °",
    "overlapping faces",
    "valid",
    "PSNR dB",
    "SSIM",
    "ΔE Oklab",
]


# -- 1. every method on the gallery ----------------------------------------------------------------------
def gallery_table(quick: bool, scorer=None) -> tuple[str, dict]:
    from lowpoly.image import load_image
    from lowpoly.metrics import evaluate, load_result
    from lowpoly.pipeline import stylize
    from lowpoly.render.raster import render

    images = list(gallery_images().items())[: 2 if quick else 10]
    palettes = list(gallery_palettes())
    pairs = [(name, src, palettes[i % len(palettes)]) for i, (name, src) in enumerate(images)]
    per_method, lines, results = {}, [], {}
    for method in _methods():
        rows, times, todo = [], [], list(pairs)
        k = 0
        while k < len(todo):
            name, src, pal = todo[k]
            img = load_image(src)
            t = time.perf_counter()
            try:
                mesh = stylize(img, method=method, faces=FACES, palette=pal, colors="softmax", seed=0)
            except Exception as e:  # one broken method must not hide the others
                lines.append(f"- `{method}` failed on {name}: {type(e).__name__}: {e}")
                break
            times.append(time.perf_counter() - t)
            r = evaluate(mesh, img)
            if scorer is not None:
                r.update(scorer.scores(render(mesh, img.shape[1], img.shape[0]), img))
            rows.append(r)
            results[(method, name)] = mesh
            if k == 0 and times[0] > SLOW_S and len(todo) > 3 and not quick:
                todo = todo[:3]
                lines.append(f"- `{method}` takes {times[0]:.0f} s per image: measured on 3 images only")
            k += 1
        if rows:
            per_method[method] = (rows, times)
    # ALPS' published results for the same (image, palette) pairs, and all of them
    alps_rows, alps_all = [], []
    if have_gallery():
        from lowpoly.image import load_image as _li

        for name, src, pal in pairs:
            p = alps_result(name, pal)
            if p is not None:
                alps_rows.append(evaluate(load_result(p), _li(src)))
        if not quick:
            for name, src in images:
                img = _li(src)
                for pal in palettes:
                    p = alps_result(name, pal)
                    if p is not None:
                        alps_all.append(evaluate(load_result(p), img))
    rows = [_summary(m, r, t) for m, (r, t) in per_method.items()]
    if alps_rows:
        rows.append(_summary("ALPS (published SVGs, same pairs)", alps_rows, []))
    if alps_all:
        rows.append(_summary(f"ALPS (all {len(alps_all)} published SVGs)", alps_all, []))
    head = list(HEAD)
    if scorer is not None:
        head += ["CLIP", "aesthetic"]
        for row, (r, _) in zip(rows, per_method.values(), strict=False):
            row += [_mean(r, "clip"), _mean(r, "aesthetic")]
        for row in rows[len(per_method) :]:
            row += ["", ""]
    text = "### Every method on the gallery (F = 512, each image with one ALPS palette, softmax colors)\n\n"
    text += table(head, rows)
    text += (
        f"\n\n{len(pairs)} images at 512 px, paired with the 8 ALPS palettes in turn (softmax colors, as "
        "ALPS' published SVGs); fidelity is against the unpaletted input, so it also reflects how far the "
        "palette is from the photo. Time is the median over the images (one run each) of "
        "`lowpoly.stylize`. ALPS' SVGs are parsed (`lowpoly.metrics.load_result`: vertices welded "
        "within 0.005 px, boundary vertices snapped within 0.25 px) and measured by the same code; *valid* "
        "counts meshes that pass "
        "`Mesh.validate()` — ALPS' files store 3-decimal coordinates, and their near-degenerate slivers "
        "collapse or flip at that precision."
    )
    if lines:
        text += "\n\n" + "\n".join(lines)
    return text + "\n", {"per_method": per_method, "results": results, "pairs": pairs}


# -- 2. Table 2's triangle-quality columns, under the paper's protocol ------------------------------------
def _plain(method):
    """The plain (unchecked) variant of a baseline as a callable (image, faces, rng, **options) -> dict or
    Mesh, or None: the module's `plain_overlaps` (lawonn), else its `<method>_mesh` called with
    ``safe=False`` (gh98's `gh98_mesh`)."""
    import importlib
    import inspect

    try:
        mod = importlib.import_module(f"lowpoly.methods.{method}")
    except ImportError:
        return None
    if callable(getattr(mod, "plain_overlaps", None)):
        return mod.plain_overlaps
    make = getattr(mod, f"{method}_mesh", None)
    if callable(make) and "safe" in inspect.signature(make).parameters:
        takes_rng = "rng" in inspect.signature(make).parameters

        def plain(image, faces, rng, **options):
            extra = {"rng": rng} if takes_rng else {}
            return make(image, faces, safe=False, **extra, **options)

        return plain
    return None


def table2(quick: bool, configs=None) -> str:
    from lowpoly.color.palette import auto_palette
    from lowpoly.image import load_image
    from lowpoly.metrics import mesh_quality, overlaps
    from lowpoly.pipeline import stylize

    paper = {
        "gh98": (0.5829, 22.08, "15/15, 22 faces"),
        "lawonn": (0.6335, 14.41, "8/15, 10 faces"),
        "triangula": (0.6588, 8.36, "0/15"),
        "alps": (0.8208, 1.39, "0/15"),
    }
    images = list(gallery_images().items())[: 2 if quick else 10]
    default = [("lawonn", {}), ("lawonn", {"flips": "delaunay"}), ("lawonn", {"smooth": 0.0})]
    configs = list(configs or default)
    from lowpoly.methods import METHODS

    if "gh98" in METHODS:
        configs.insert(0, ("gh98", {}))
    rows = []
    for method, opts in configs:
        plain = _plain(method)
        qs, folds, slow = [], [], False
        # the defaults on every image; the variants, which only show the direction of a change, on half
        for k, (_name, src) in enumerate(images if not opts else images[: max(2, len(images) // 2)]):
            if k == 3 and slow:
                break
            t0 = time.perf_counter()
            img = load_image(src)
            pal = auto_palette(img, 16, 0)
            mapped = pal.map_image(img, "soft")  # the paper soft-maps the input to the palette first
            mesh = stylize(mapped, method=method, faces=FACES, palette=pal, colors="argmax", seed=0, **opts)
            qs.append(mesh_quality(mesh))
            if plain is not None:
                out = plain(mapped, FACES, np.random.default_rng(0), **opts)
                if isinstance(out, dict):
                    folds.append(int(out.get("overlapping", 0)))
                else:
                    folds.append(overlaps(out.vertices, out.faces))
            if k == 0:  # a slow baseline (gh98 on a pixel grid) is measured on 3 images only
                slow = time.perf_counter() - t0 > 2 * SLOW_S
        n_bad = sum(f > 0 for f in folds)
        mean_bad = np.mean([f for f in folds if f > 0]) if n_bad else 0.0
        label = method + (
            " (" + ", ".join(f"{k}={v}" for k, v in opts.items()) + ")" if opts else " (defaults)"
        )
        fair_p, sa_p, inter_p = paper.get(method, ("", "", ""))
        rows.append(
            [
                label,
                len(qs),
                float(np.mean([q["fairness"] for q in qs])),
                fair_p,
                float(np.mean([q["sa10"] for q in qs])),
                sa_p,
                f"{n_bad}/{len(folds)}, {mean_bad:.0f} faces" if folds else "n/a",
                inter_p,
            ]
        )
    text = (
        "### Table 2, triangle quality (paper protocol: k-means-16 palette, input soft-mapped, F = 512)\n\n"
    )
    text += table(
        [
            "ours",
            "images",
            "fairness",
            "paper",
            "SA<10° %",
            "paper",
            "plain algorithm: meshes with overlaps, mean overlapping faces",
            "paper",
        ],
        rows,
    )
    text += (
        "\n\nOur results are always valid (the registered methods hold back folding steps); the overlap "
        "column runs the *plain* algorithm (no fold check) on the same inputs. See docs/evaluation.md for "
        "why the fairness lands where it does."
    )
    if "gh98" not in METHODS:
        text += " `gh98` is not registered in this build, so its row is missing."
    return text + "\n"


# -- 3. quality vs face count (Fig. 10) ---------------------------------------------------------------
def curves(quick: bool, speed: dict | None = None) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lowpoly.image import load_image
    from lowpoly.metrics import evaluate, load_result
    from lowpoly.pipeline import stylize

    images = list(gallery_images().items())[: 1 if quick else 2]
    fs = (128, 512, 2048) if quick else CURVE_FACES
    data, reduced = {}, []
    for method in _methods():
        slow = (speed or {}).get(method, 0.0) > SLOW_S / 3
        if slow and not quick:
            reduced.append(method)
        for F in fs if not slow else (128, 512, 2048):
            vals = []
            for _name, src in images[:1] if slow else images:
                img = load_image(src)
                try:
                    mesh = stylize(img, method=method, faces=F, seed=0)
                except Exception:
                    vals = []
                    break
                vals.append(evaluate(mesh, img))
            if vals:
                data.setdefault(method, {})[F] = {k: _mean(vals, k) for k in ("psnr", "fairness", "sa10")}
    alps = []
    for name, src in images:
        img = load_image(src)
        for pal in gallery_palettes():
            p = alps_result(name, pal) if have_gallery() else None
            if p is not None:
                alps.append(evaluate(load_result(p), img))
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.2), dpi=100)
    for method, d in data.items():
        x = sorted(d)
        for ax, key in zip(axes, ("psnr", "fairness", "sa10"), strict=True):
            ax.plot(x, [d[f][key] for f in x], "o-", label=method, ms=3)
    if alps:
        for ax, key in zip(axes, ("psnr", "fairness", "sa10"), strict=True):
            ax.plot([512], [_mean(alps, key)], "k*", ms=9, label="ALPS SVGs (palette)")
    for ax, lab in zip(axes, ("PSNR dB (mean colors)", "fairness", "SA<10° %"), strict=True):
        ax.set_xscale("log", base=2)
        ax.set_xlabel("faces F")
        ax.set_title(lab, fontsize=10)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    path = img_dir(quick) / "quality_vs_faces.png"
    fig.savefig(path)
    plt.close(fig)
    rows = [
        [m] + [f"{d[f]['psnr']:.2f} / {d[f]['fairness']:.3f}" if f in d else "" for f in fs]
        for m, d in data.items()
    ]
    text = "### Quality vs face count (Fig. 10's 128…2048)\n\n"
    text += table(["method (PSNR dB / fairness)"] + [f"F={f}" for f in fs], rows)
    if reduced:
        text += (
            f"\n\n{', '.join(reduced)}: over {SLOW_S / 3:g} s per image, so measured on one image at "
            "F = 128, 512, 2048."
        )
    text += (
        f"\n\n![quality vs faces](img/quality_vs_faces.png)\n\nMean over {len(images)} gallery image(s), "
        "unpaletted (mean colors), so PSNR measures geometry alone. ALPS' star is its palette-constrained "
        "512-face SVGs (their PSNR is lower because of the palette, not the mesh)."
    )
    return text + "\n"


# -- 4. time vs image size ---------------------------------------------------------------------------
def time_vs_size(quick: bool) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from benchmarks.common import timed
    from lowpoly.image import load_image, resize
    from lowpoly.pipeline import stylize

    src = next(iter(gallery_images().values()))
    base = load_image(src)
    sizes = (128, 256, 512) if quick else (128, 256, 512, 1024)
    data = {}
    for method in _methods():
        for s in sizes:
            img = resize(base, s, s)
            try:
                t0 = time.perf_counter()
                stylize(img, method=method, faces=FACES, seed=0, size=None)
                first = time.perf_counter() - t0
                if quick or first > SLOW_S / 3:
                    med = first  # one run: the slow ones would take minutes
                else:
                    med, _, _ = timed(
                        stylize, img, method=method, faces=FACES, seed=0, size=None, repeat=3, warmup=0
                    )
            except Exception:
                break
            data.setdefault(method, {})[s] = med
            if first > SLOW_S:
                break  # the next size would take four times as long
    fig, ax = plt.subplots(figsize=(5, 3.4), dpi=100)
    for method, d in data.items():
        x = sorted(d)
        ax.plot(x, [d[s] for s in x], "o-", label=method, ms=3)
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xlabel("image side (px), F = 512")
    ax.set_ylabel("seconds (median)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(img_dir(quick) / "time_vs_size.png")
    plt.close(fig)
    rows = [[m] + [d.get(s, "") for s in sizes] for m, d in data.items()]
    text = "### Time vs image size (F = 512, seconds, median of 3 runs; 1 run where one takes over 5 s)\n\n"
    text += table(["method"] + [f"{s}²" for s in sizes], rows)
    text += "\n\n![time vs size](img/time_vs_size.png)\n"
    return text


# -- 5. a contact sheet of the gallery's first image ----------------------------------------------------
def sheet(state: dict, quick: bool = False) -> str:
    from lowpoly.compare import contact_sheet
    from lowpoly.image import load_image
    from lowpoly.metrics import evaluate, load_result

    if not state["pairs"]:
        return ""
    name, src, pal = state["pairs"][0]
    img = load_image(src)
    rows = []
    for method in state["per_method"]:
        mesh = state["results"].get((method, name))
        if mesh is not None:
            rows.append({"method": method, "mesh": mesh, **evaluate(mesh, img)})
    p = alps_result(name, pal) if have_gallery() else None
    if p is not None:
        m = load_result(p)
        rows.append({"method": "ALPS (published)", "mesh": m, **evaluate(m, img)})
    contact_sheet(
        img,
        rows,
        img_dir(quick) / "compare_gallery.png",
        title=f"{name} · F = 512 · palette {pal} (softmax)",
        panel_px=220,
    )
    return "![contact sheet](img/compare_gallery.png)\n"


def run(quick: bool = False) -> str:
    from lowpoly.semantic import Scorer

    scorer, skipped = Scorer.from_paths(
        os.environ.get("LOWPOLY_CLIP_MODEL"), os.environ.get("LOWPOLY_AESTHETIC_MODEL")
    )
    t = time.perf_counter()
    g, state = gallery_table(quick, scorer)
    parts = [
        "## Methods: quality, fidelity, speed",
        g,
        sheet(state, quick),
        table2(quick),
        curves(quick, {m: statistics.median(t) for m, (_, t) in state["per_method"].items()}),
        time_vs_size(quick),
    ]
    parts.append(
        "Semantic scores: "
        + ("; ".join(skipped) if skipped else "CLIP and aesthetic computed from local models.")
        + "\n"
    )
    parts.append(f"(suite time {time.perf_counter() - t:.0f} s)\n")
    return "\n".join(p for p in parts if p)


if __name__ == "__main__":
    print(run(quick="--quick" in sys.argv))
