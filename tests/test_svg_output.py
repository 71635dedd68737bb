"""Our SVG as real renderers and editors see it: seamless in resvg, librsvg and Inkscape over any
background; metadata that survives a re-save; title, namespaces and units."""

import re
import shutil
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from lowpoly import export, stylize
from lowpoly.export import svg

from . import svg_render as R


@pytest.fixture(scope="module")
def art():
    return stylize("example:chelsea", faces=300, palette="mushroom", seed=2, size=160)


def _need(renderer):
    if not R.available(renderer):
        pytest.skip(f"{renderer} is not installed (.ci/run installs it)")


@pytest.mark.parametrize("renderer", R.RENDERERS)
@pytest.mark.parametrize("background", [None, "white", "black"])
def test_default_svg_has_no_seams(art, renderer, background):
    _need(renderer)
    s = R.seam_stats(art, svg.to_svg(art), renderer, background)
    assert s["pixels"] > 0.5 * art.width * art.height
    # every pixel inside a one-color region is opaque and exactly that color (±1 for the renderer's rounding)
    assert s["min_alpha"] == 255, s
    assert s["max_color_dev"] <= 1, s


@pytest.mark.parametrize("renderer", R.RENDERERS)
def test_cut_file_shows_the_seams_this_test_catches(art, renderer):
    """The exact-geometry SVG (--no-seams-fix) has the hairlines: the measurement above can fail."""
    _need(renderer)
    s = R.seam_stats(art, svg.to_svg(art, seams=False), renderer, None)
    assert s["min_alpha"] < 250 and s["alpha_under_255"] > 100
    s = R.seam_stats(art, svg.to_svg(art, seams=False), renderer, "black")
    assert s["max_color_dev"] > 10


def test_interiors_match_our_png(art):
    from lowpoly.render import render

    inside, expect = R.interiors(art)
    png = np.round(render(art) * 255).astype(np.int16)
    assert np.abs(png - expect).max(axis=2)[inside].max() <= 1


def test_structure_title_namespaces_units(art):
    text = svg.to_svg(art)
    root = ET.fromstring(text)
    ns = {"s": "http://www.w3.org/2000/svg", "sodipodi": "http://sodipodi.sourceforge.net/DTD/sodipodi-0.dtd"}
    assert "mushroom" in root.find("s:title", ns).text
    assert root.find("sodipodi:namedview", ns) is not None
    assert root.get("width") == f"{art.width:g}px" and root.get("height") == f"{art.height:g}px"
    layers = root.findall("s:g", ns)
    assert layers[0].get(f"{{{svg.LOWPOLY_NS}}}role") == "regions"
    assert len(layers) == 1 + len(np.unique(art.palette_index))
    assert sum(len(g) for g in layers[1:]) == art.n_faces  # one triangle path per face, editable
    assert "stroke" not in svg.to_svg(art, seams=False) and "regions" not in svg.to_svg(art, seams=False)


def test_mm_units_keep_the_mesh(art, tmp_path):
    p = export.save(art, tmp_path / "mm.svg", width_mm=200)
    root = ET.fromstring(p.read_text())
    assert root.get("width") == "200mm"
    assert float(root.get("height")[:-2]) == pytest.approx(200 * art.height / art.width, abs=1e-4)
    back = export.load(p)
    assert (back.width, back.height) == (art.width, art.height)
    assert np.abs(np.sort(back.vertices, axis=0) - np.sort(art.vertices, axis=0)).max() < 1e-3


def _inkscape_style(text: str) -> str:
    """What an editor's re-save does to a file: new prefixes (ElementTree writes ns0…), attributes in
    another order, fill moved into style, ids added, indentation and newlines inside tags."""
    root = ET.fromstring(text)
    for k, el in enumerate(root.iter()):
        if "fill" in el.attrib:
            el.set("style", f"fill:{el.attrib.pop('fill')};fill-opacity:1")
        el.set("id", f"path{k}")
        items = list(el.attrib.items())
        el.attrib.clear()
        for key, value in reversed(items):
            el.set(key, value)
    ET.indent(root)
    out = ET.tostring(root, encoding="unicode")
    return re.sub(r'" ([a-z])', '"\n     \\1', out)  # one attribute per line, as Inkscape writes


def test_palette_survives_an_inkscape_style_resave(art, tmp_path):
    text = _inkscape_style(svg.to_svg(art))
    assert re.findall(r"<(\w+):palette", text) not in ([], ["lowpoly"])  # another prefix
    (tmp_path / "r.svg").write_text(text)
    back = export.load(tmp_path / "r.svg")
    assert back.palette == art.palette and back.palette.name == "mushroom"
    assert np.array_equal(np.sort(back.palette_index), np.sort(art.palette_index))
    back.validate()


@pytest.mark.skipif(
    shutil.which("inkscape") is None, reason="Inkscape is not installed (.ci/run installs it)"
)
def test_inkscape_resave_and_export(art, tmp_path):
    """Inkscape itself: its re-saved SVG loads with the palette; its PNG export matches our raster."""
    resaved = R.inkscape(svg.to_svg(art), "svg").decode()
    (tmp_path / "ink.svg").write_text(resaved)
    back = export.load(tmp_path / "ink.svg")
    assert back.n_faces == art.n_faces and back.palette == art.palette
    assert np.array_equal(np.sort(back.palette_index), np.sort(art.palette_index))
    back.validate()
    from lowpoly.metrics import psnr
    from lowpoly.render import render

    png = R.render(svg.to_svg(art), "inkscape").astype(np.float32) / 255
    assert png.shape[:2] == (round(art.height), round(art.width))
    assert psnr(png[..., :3], render(art)) > 30


def test_cli_svg_print_size(tmp_path, capsys):
    from lowpoly.cli import main

    out = tmp_path / "a.svg"
    argv = ["stylize", "example:camera", "--faces", "40", "--size", "48", "-q", "-o", str(out)]
    assert main([*argv, "--svg-width-mm", "150"]) == 0
    root = ET.fromstring(out.read_text())
    assert (
        root.get("width") == "150mm"
        and root.get("height") == "150mm"
        and root.get("viewBox") == "0 0 512 512"
    )
    assert (
        main([*argv, "--svg-width-mm", "-3"]) == 2
        and "positive number of millimetres" in capsys.readouterr().err
    )
