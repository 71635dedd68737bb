"""`compare`: run several methods on one image and lay the results out as a contact sheet (matplotlib), each
with its metrics under it — the visual half of ALPS' comparisons (Sec. 4.1.1, Fig. 2, 8, 9).

Every result is measured by `lowpoly.metrics.evaluate`, the same code as the benchmarks.

Examples
--------
>>> from lowpoly.compare import compare
>>> rows = compare("example:astronaut", ["delaunay"], faces=64, size=64)
>>> rows[0]["method"], rows[0]["faces"], rows[0]["valid"]
('delaunay', 64, True)
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from .errors import InputError
from .options import DEFAULT_FACES, DEFAULT_SIZE

SHEET_FORMATS = (".png", ".jpg", ".jpeg", ".pdf", ".svg")


def check_methods(names) -> list[str]:
    """The method names, each registered; otherwise one InputError naming the missing ones."""
    from .methods import METHODS

    names = [n.strip() for n in names if n.strip()]
    if not names:
        raise InputError("`methods` is empty: give a comma-separated list such as delaunay,lawonn")
    missing = [n for n in names if n not in METHODS]
    if missing:
        raise InputError(
            f"method{'s' if len(missing) > 1 else ''} {', '.join(missing)} "
            f"{'are' if len(missing) > 1 else 'is'} not registered in this build "
            f"(available: {', '.join(sorted(METHODS))})"
        )
    return names


def compare(
    image,
    methods,
    faces: int = DEFAULT_FACES,
    palette=None,
    colors: str | None = None,
    seed: int = 0,
    size: int | None = DEFAULT_SIZE,
    scorer=None,
    prompt: str | None = None,
    progress: bool = False,
) -> list[dict]:
    """Run each method on `image` and measure it.

    Returns one dict per method: ``method``, ``mesh``, ``seconds`` and every `evaluate` metric (against the
    image at the mesh's size), plus ``clip`` / ``aesthetic`` when a `lowpoly.semantic.Scorer` is given."""
    from .image import load_image
    from .metrics import evaluate
    from .pipeline import stylize
    from .render.raster import render

    names = check_methods(methods)
    img = load_image(image)
    rows = []
    for name in names:
        t = time.perf_counter()
        mesh = stylize(
            img,
            method=name,
            faces=faces,
            palette=palette,
            colors=colors,
            seed=seed,
            size=size,
            progress=progress,
        )
        row = {"method": name, "mesh": mesh, "seconds": time.perf_counter() - t}
        row.update(evaluate(mesh, img))
        if scorer is not None:
            row.update(scorer.scores(render(mesh, img.shape[1], img.shape[0]), img, prompt))
        rows.append(row)
    return rows


def caption(row: dict) -> str:
    """Two or three short lines of metrics for a sheet panel."""
    lines = [
        f"F {row['faces']} · fair {row['fairness']:.3f} · SA<10° {row['sa10']:.1f}% · "
        f"overlaps {row['overlaps']}",
        f"PSNR {row['psnr']:.2f} dB · SSIM {row['ssim']:.3f} · ΔE {row['delta_e']:.2f}"
        + (f" · {row['seconds']:.1f} s" if "seconds" in row else ""),
    ]
    sem = [f"{k} {row[k]:.3f}" for k in ("clip", "clip_text", "aesthetic") if k in row]
    if sem:
        lines.append(" · ".join(sem))
    return "\n".join(lines)


def check_matplotlib() -> None:
    """InputError (one line, before any work) when matplotlib, which draws the sheet, cannot be imported."""
    try:
        import matplotlib  # noqa: F401
    except ImportError as e:
        raise InputError(
            f"lowpoly compare draws its contact sheet with matplotlib, which cannot be imported ({e}); "
            "install it: pip install matplotlib"
        ) from None


def contact_sheet(
    image: np.ndarray,
    rows: list[dict],
    path,
    title: str | None = None,
    panel_px: int = 300,
    columns: int | None = None,
) -> Path:
    """Write a contact sheet: the input, then each result (rendered at the input's aspect) with `caption`."""
    check_matplotlib()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .export import atomic_path, check_writable
    from .render.raster import render

    p = Path(path)
    if p.suffix.lower() not in SHEET_FORMATS:
        raise InputError(f"contact sheet {str(p)!r}: use one of {', '.join(SHEET_FORMATS)}")
    check_writable(p)
    h, w = image.shape[:2]
    pw = panel_px
    ph = max(1, round(pw * h / w))
    panels = [("input", np.asarray(image), "")] + [
        (r["method"], r.get("render", None), caption(r)) for r in rows
    ]
    n = len(panels)
    cols = columns or min(n, 4)
    nrow = -(-n // cols)
    dpi = 100
    # each row: the panel, its title above (25 px) and a caption of up to three lines below (55 px)
    head_px, cap_px = (40 if title else 10), 55
    fig_w, fig_h = cols * (pw + 20) / dpi, (nrow * (ph + 25 + cap_px) + head_px) / dpi
    fig, axes = plt.subplots(nrow, cols, figsize=(fig_w, fig_h), dpi=dpi, squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for k, (name, pix, cap) in enumerate(panels):
        ax = axes.ravel()[k]
        if pix is None:
            pix = render(rows[k - 1]["mesh"], pw, ph)
        ax.imshow(np.clip(pix, 0, 1), interpolation="lanczos" if k == 0 else "nearest")
        ax.set_title(name, fontsize=10, fontweight="bold")
        ax.text(0.5, -0.03, cap, transform=ax.transAxes, ha="center", va="top", fontsize=6.5)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.subplots_adjust(
        left=0.01,
        right=0.99,
        top=1 - (head_px + 25) / (fig_h * dpi),
        bottom=cap_px / (fig_h * dpi),
        wspace=0.05,
        hspace=(25 + cap_px) / ph,
    )
    with atomic_path(p) as tmp:
        fig.savefig(tmp, format=p.suffix.lower().lstrip(".").replace("jpg", "jpeg"), dpi=dpi)
    plt.close(fig)
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(p, 0o666 & ~mask)  # the temporary file was private; the sheet is an ordinary file
    return p
