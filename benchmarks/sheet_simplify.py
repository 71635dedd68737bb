"""Contact sheet docs/img/simplify.png: a fine Delaunay mesh, `simplify` with and without line quadrics, plain
GH98 (overlapping faces in red) and the safe gh98 method, on one gallery image.

Run: ``PYTHONPATH=src python -m benchmarks.sheet_simplify``.
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

from benchmarks.common import REPO, gallery_images  # noqa: E402
from lowpoly.color.faces import color_mesh  # noqa: E402
from lowpoly.color.palette import auto_palette  # noqa: E402
from lowpoly.geometry import overlapping_pairs  # noqa: E402
from lowpoly.image import load_image  # noqa: E402
from lowpoly.methods.delaunay import delaunay_mesh  # noqa: E402
from lowpoly.methods.gh98 import gh98_mesh  # noqa: E402
from lowpoly.metrics import mesh_quality  # noqa: E402
from lowpoly.render import render  # noqa: E402
from lowpoly.simplify import simplify  # noqa: E402

imgs = gallery_images()
img = load_image(imgs.get("toucan", next(iter(imgs.values()))))
pimg = auto_palette(img, 16).map_image(img, "soft")
fine = color_mesh(delaunay_mesh(img, 3000, np.random.default_rng(0)), img, "mean", None, "mean")
ours = color_mesh(simplify(fine, 512), img, "mean", None, "mean")
flat = color_mesh(simplify(fine, 512, line_weight=0.0), img, "mean", None, "mean")
plain = gh98_mesh(pimg, 512, cell=2)
safe = gh98_mesh(pimg, 512, cell=2, safe=True)
panels = [
    ("input", None),
    ("Delaunay, 3000 faces", fine),
    ("simplify → 512 (line quadrics 1e-3)", ours),
    ("simplify → 512, no line quadrics", flat),
    ("plain GH98 (safe=False), overlaps red", plain),
    ("gh98 method (safe=True)", safe),
]
fig, axes = plt.subplots(2, 3, figsize=(12, 8.4))
for ax, (title, m) in zip(axes.ravel(), panels, strict=True):
    if m is None:
        ax.imshow(img)
    else:
        ax.imshow(np.clip(render(m, 256, 256), 0, 1), extent=(0, 512, 512, 0))
        ax.triplot(m.vertices[:, 0], m.vertices[:, 1], m.faces, lw=0.25, color="k")
        pairs = overlapping_pairs(m.vertices, m.faces)
        if len(pairs):
            bad = np.unique(pairs)
            ax.triplot(m.vertices[:, 0], m.vertices[:, 1], m.faces[bad], lw=0.8, color="red")
        q = mesh_quality(m)
        title += f"\nfairness {q['fairness']:.3f}, SA<10° {q['sa10']:.1f} %"
    ax.set_title(title, fontsize=9)
    ax.set_axis_off()
    ax.set_xlim(0, 512)
    ax.set_ylim(512, 0)
fig.tight_layout()
out = REPO / "docs" / "img" / "simplify.png"
fig.savefig(out, dpi=60)
Image.open(out).convert("RGB").quantize(256).save(out, optimize=True)  # keep the PNG small
