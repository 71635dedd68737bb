"""The issue's acceptance run: every gallery image × every palette at 512 faces, argmax colors, through the
CLI to SVG and back."""

from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
GALLERY = REPO.parent / "shared" / "bench" / "alps-gallery"


def _cases():
    if not (GALLERY / "inputs").is_dir():
        return []
    import json

    pals = json.loads((GALLERY / "palettes.json").read_text())
    return [
        (img, name, hexes)
        for img in sorted((GALLERY / "inputs").glob("*.jpg"))
        for name, hexes in pals.items()
    ]


@pytest.mark.skipif(
    not _cases(), reason="the ALPS gallery (shared/bench/alps-gallery) is not beside the repo"
)
@pytest.mark.parametrize(
    "image", sorted(p.name for p in (GALLERY / "inputs").glob("*.jpg")) if _cases() else []
)
def test_every_gallery_image_and_palette_gives_512_palette_triangles(image, tmp_path):
    from lowpoly.cli import main
    from lowpoly.export.svg import load
    from lowpoly.metrics import overlaps

    for img, name, hexes in [c for c in _cases() if c[0].name == image]:
        out = tmp_path / f"{img.stem}_{name}.svg"
        assert (
            main(
                [
                    "stylize",
                    str(img),
                    "-o",
                    str(out),
                    "--method",
                    "delaunay",
                    "--faces",
                    "512",
                    "--palette",
                    name,
                    "--colors",
                    "argmax",
                    "-q",
                ]
            )
            == 0
        )
        m = load(out)
        assert m.n_faces == 512
        m.validate()  # tiles the canvas: no gap, no overlap
        assert overlaps(m.vertices, m.faces) == 0
        assert np.isclose(m.areas.sum(), 512 * 512)
        allowed = np.array([[int(h[i : i + 2], 16) for i in (1, 3, 5)] for h in hexes])
        got = np.round(m.colors * 255).astype(int)
        assert (np.abs(got[:, None] - allowed[None]).max(axis=2).min(axis=1) == 0).all()
