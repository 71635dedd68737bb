"""The abstraction control: `--detail` 0, 0.5 and 1 on one photo — the color plan (top) and the default
`lowpoly stylize` result (bottom).

python examples/plan_detail.py docs/img/plan_detail.png [--image fox] [--palette borkfest]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.common import gallery_images  # noqa: E402

from examples.sheet import contact_sheet  # noqa: E402
from lowpoly import load_image, render, stylize  # noqa: E402
from lowpoly.color.palette import parse_palette  # noqa: E402
from lowpoly.plan import color_plan  # noqa: E402

DETAILS = (0.0, 0.5, 1.0)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--image", default="fox")
    ap.add_argument("--palette", default="borkfest")
    a = ap.parse_args()
    src = gallery_images()[a.image]
    photo = load_image(src)
    pal = parse_palette(a.palette)
    plans = [color_plan(photo, pal, detail=d, seed=0).rgb for d in DETAILS]
    arts = [render(stylize(src, method="alps", palette=a.palette, detail=d, seed=0), 256) for d in DETAILS]
    rows = [[photo, *plans], [photo, *arts]]
    caps = [
        [a.image, *(f"plan, --detail {d}" for d in DETAILS)],
        [a.palette, *(f"result, --detail {d}" for d in DETAILS)],
    ]
    contact_sheet(rows, caps, tile=224).save(a.out)


if __name__ == "__main__":
    main()
