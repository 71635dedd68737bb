"""Side by side: gallery input, lowpoly's methods and ALPS' own 512-face result, one row per image.

python examples/alps_side_by_side.py docs/img/side_by_side.png [--methods delaunay,...] [--palette NAME]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.common import alps_result, gallery_images  # noqa: E402

from examples.sheet import contact_sheet  # noqa: E402
from lowpoly import load_image, render, stylize  # noqa: E402
from lowpoly.export.svg import load as load_svg  # noqa: E402
from lowpoly.metrics import mesh_quality  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--methods", default="delaunay")
    ap.add_argument("--palette", default="borkfest")
    ap.add_argument("--images", default="fox,panda,toucan,vespa")
    ap.add_argument("--faces", type=int, default=512)
    a = ap.parse_args()
    imgs = gallery_images()
    rows, caps = [], []
    for name in a.images.split(","):
        src = imgs[name]
        row, cap = [load_image(src)], [name]
        for method in a.methods.split(","):
            m = stylize(src, method=method, faces=a.faces, palette=a.palette, seed=0)
            q = mesh_quality(m)
            row.append(render(m, 256))
            cap.append(f"{method} F={q['faces']} fair {q['fairness']:.2f}")
        ref = alps_result(name, a.palette)
        if ref is not None:
            m = load_svg(ref)
            q = mesh_quality(m)
            row.append(render(m, 256))
            cap.append(f"ALPS F={q['faces']} fair {q['fairness']:.2f}")
        rows.append(row)
        caps.append(cap)
    contact_sheet(rows, caps).save(a.out)


if __name__ == "__main__":
    main()
