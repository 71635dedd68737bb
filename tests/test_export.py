import json

import numpy as np
import pytest

from lowpoly import export, stylize
from lowpoly.errors import InputError
from lowpoly.export import json as jsonx
from lowpoly.export import svg
from lowpoly.metrics import psnr
from lowpoly.render import render


@pytest.fixture(scope="module")
def art():
    return stylize("example:chelsea", faces=150, palette="mushroom", seed=2, size=120)


def test_json_round_trip_is_exact(art, tmp_path):
    p = export.save(art, tmp_path / "m.json")
    back = export.load(p)
    assert np.array_equal(back.vertices, art.vertices)
    assert np.array_equal(back.faces, art.faces)
    assert np.array_equal(back.colors, art.colors)
    assert np.array_equal(back.palette_index, art.palette_index)
    assert back.palette == art.palette and back.palette.name == "mushroom"
    d = json.loads(p.read_text())
    assert d["version"] and d["parameters"]["method"] == "delaunay" and d["parameters"]["seed"] == 2


def test_svg_round_trip(art, tmp_path):
    p = export.save(art, tmp_path / "m.svg")
    back = export.load(p)
    back.validate()
    assert back.n_faces == art.n_faces and back.n_vertices == art.n_vertices
    # every vertex comes back within 1e-4 px, and the same triangles connect them
    from scipy.spatial import cKDTree

    dist, match = cKDTree(art.vertices).query(back.vertices)
    assert dist.max() < 1e-4 and len(set(match.tolist())) == art.n_vertices
    assert {tuple(sorted(f)) for f in match[back.faces].tolist()} == {
        tuple(sorted(f)) for f in art.faces.tolist()
    }
    assert back.palette == art.palette
    np.testing.assert_array_equal(np.sort(back.palette_index), np.sort(art.palette_index))
    assert sorted(map(tuple, back.colors)) == sorted(map(tuple, art.colors))


def test_svg_layers_and_seams(art):
    text = svg.to_svg(art)
    n_layers = text.count('inkscape:groupmode="layer"')
    assert n_layers == 1 + len(np.unique(art.palette_index))  # the seam underlay, then one per color
    n_regions = text.count('lowpoly:role="region"')
    assert n_regions == len(np.unique(art.palette_index))  # one merged path per color
    assert text.count("<path") == art.n_faces + n_regions and "stroke=" in text
    cut = svg.to_svg(art, seams=False)
    assert "stroke" not in cut and cut.count("<path") == art.n_faces


def test_svg_renders_like_our_rasterizer(art):
    resvg = pytest.importorskip("resvg_py")
    png = resvg.svg_to_bytes(svg_string=svg.to_svg(art, seams=False))
    from io import BytesIO

    from PIL import Image

    theirs = np.asarray(Image.open(BytesIO(bytes(png))).convert("RGB"), np.float32) / 255
    ours = render(art)
    assert theirs.shape == ours.shape
    assert psnr(theirs, ours) > 30


def test_png_export(art, tmp_path):
    from PIL import Image

    p = export.save(art, tmp_path / "m.png", width=240)
    im = Image.open(p)
    assert im.size == (240, round(240 * art.height / art.width))


def test_unknown_format_and_atomicity(art, tmp_path):
    with pytest.raises(InputError, match="unknown output format"):
        export.save(art, tmp_path / "m.bmp")
    with pytest.raises(InputError, match="does not exist"):
        export.save(art, tmp_path / "nowhere" / "m.svg")

    # a failure while writing leaves no file behind
    class Boom(Exception):
        pass

    with pytest.raises(Boom):
        with export.atomic_path(tmp_path / "x.svg") as tmp:
            tmp.write_text("partial")
            raise Boom
    assert list(tmp_path.iterdir()) == []


def test_load_rejects_other_json(tmp_path):
    (tmp_path / "x.json").write_text('{"hello": 1}')
    with pytest.raises(InputError, match="not a lowpoly mesh"):
        export.load(tmp_path / "x.json")
    assert jsonx.FORMAT == "lowpoly-mesh"
