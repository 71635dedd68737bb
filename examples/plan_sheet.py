"""Contact sheet of the color plan: photo | color plan | ours (the default command) | ALPS' own result, one
row per gallery photo, each with one of two palettes (the judging pairs: photo i takes palettes 2i and 2i+1
of the 8, in name order).

python examples/plan_sheet.py docs/img/plan_sheet.png [--ours DIR]

With --ours, our results are read from DIR/IMAGE_PALETTE.png (e.g. the folder the blind judging used);
otherwise they are made here with the default `lowpoly stylize` settings.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.common import alps_result, gallery_images, gallery_palettes  # noqa: E402

from examples.sheet import contact_sheet  # noqa: E402
from lowpoly import load_image, render, stylize  # noqa: E402
from lowpoly.color.palette import parse_palette  # noqa: E402
from lowpoly.export.svg import load as load_svg  # noqa: E402
from lowpoly.plan import color_plan  # noqa: E402


def judging_pairs() -> list[tuple[str, str]]:
    """The 20 (image, palette) pairs of the blind judging: photo i with palettes 2i and 2i+1 (mod 8)."""
    names, pals = sorted(gallery_images()), sorted(gallery_palettes())
    return [(n, pals[(2 * i + k) % len(pals)]) for i, n in enumerate(names) for k in (0, 1)]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--ours", default=None, help="folder with IMAGE_PALETTE.png results")
    ap.add_argument(
        "--which", type=int, default=0, choices=(0, 1), help="first or second palette of each photo"
    )
    a = ap.parse_args()
    imgs = gallery_images()
    rows, caps = [], []
    subset = None if a.images is None else set(a.images.split(","))
    for name, pal in judging_pairs()[a.which :: 2]:
        if subset is not None and name not in subset:
            continue
        photo = load_image(imgs[name])
        plan = color_plan(photo, parse_palette(pal), seed=0)
        if a.ours:
            ours = load_image(str(Path(a.ours) / f"{name}_{pal}.png"))
        else:
            ours = render(stylize(imgs[name], palette=pal, seed=0), 256)
        row, cap = [photo, plan.rgb, ours], [name, f"color plan ({pal})", "ours (default command)"]
        ref = alps_result(name, pal)
        if ref is not None:
            row.append(render(load_svg(ref), 256))
            cap.append("ALPS (paper's result)")
        rows.append(row)
        caps.append(cap)
    contact_sheet(rows, caps, tile=192).save(a.out)


if __name__ == "__main__":
    main()
