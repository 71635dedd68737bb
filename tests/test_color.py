import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lowpoly.color import space
from lowpoly.color.palette import Palette, auto_palette, builtin_palettes, parse_hex, parse_palette, to_hex
from lowpoly.errors import InputError

from .test_gallery import GALLERY


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(0, 1), min_size=3, max_size=3))
def test_oklab_round_trip(rgb):
    c = np.array(rgb)
    # 1e-7: the sRGB standard's two branches differ by 3e-8 at their 0.04045 junction, so a 1e-16 wobble
    # from the Oklab matrices can switch branch there
    np.testing.assert_allclose(space.oklab_to_srgb(space.srgb_to_oklab(c)), c, atol=1e-7)


def test_oklab_reference_values():
    np.testing.assert_allclose(space.srgb_to_oklab(np.array([1.0, 1.0, 1.0])), [1, 0, 0], atol=1e-6)
    np.testing.assert_allclose(space.srgb_to_oklab(np.zeros(3)), [0, 0, 0], atol=1e-9)
    # Ottosson's reference: sRGB red → L 0.6280, a 0.2249, b 0.1258
    np.testing.assert_allclose(
        space.srgb_to_oklab(np.array([1.0, 0, 0])), [0.62796, 0.22486, 0.12585], atol=1e-4
    )


def test_linear_round_trip_and_lab():
    c = np.random.default_rng(0).random((100, 3))
    np.testing.assert_allclose(space.linear_to_srgb(space.srgb_to_linear(c)), c, atol=1e-12)
    lab = space.srgb_to_lab(c)
    np.testing.assert_allclose(space.lab_to_srgb(lab), c, atol=1e-6)
    assert np.isclose(space.srgb_to_lab(np.array([1.0, 1.0, 1.0]))[0], 100.0)


def test_parse_hex_forms():
    np.testing.assert_allclose(parse_hex("#ff8000"), [1, 128 / 255, 0])
    np.testing.assert_allclose(parse_hex("F80"), [1, 136 / 255, 0])
    for bad in ["#ff80", "#gg0000", "red", "", "#1234567"]:
        with pytest.raises(InputError, match="malformed hex"):
            parse_hex(bad)


@settings(max_examples=50, deadline=None)
@given(
    st.lists(
        st.tuples(st.integers(0, 255), st.integers(0, 255), st.integers(0, 255)), min_size=1, max_size=20
    )
)
def test_hex_list_round_trip(cols):
    spec = ",".join(f"#{r:02x}{g:02x}{b:02x}" for r, g, b in cols)
    p = parse_palette(spec)
    assert ",".join(p.hex) == spec
    assert [to_hex(c) for c in p.colors] == p.hex


def test_builtin_palettes_include_the_alps_eight():
    pals = builtin_palettes()
    if GALLERY.exists():
        alps = json.loads((GALLERY / "palettes.json").read_text())
        for name, hexes in alps.items():
            assert pals[name].hex == [h.lower() for h in hexes]
    assert len(pals) >= 8


def test_palette_files(tmp_path):
    (tmp_path / "a.hex").write_text("ff0000\n00ff00\n0000ff\n")
    (tmp_path / "b.gpl").write_text(
        "GIMP Palette\nName: test\nColumns: 2\n#\n255   0   0\tRed\n  0 255   0\tGreen\n"
    )
    (tmp_path / "c.json").write_text('["#ff0000", "#00ff00"]')
    (tmp_path / "d.json").write_text('{"colors": ["#ff0000"]}')
    assert parse_palette(str(tmp_path / "a.hex")).hex == ["#ff0000", "#00ff00", "#0000ff"]
    assert parse_palette(str(tmp_path / "b.gpl")).hex == ["#ff0000", "#00ff00"]
    assert parse_palette(str(tmp_path / "c.json")).hex == ["#ff0000", "#00ff00"]
    assert parse_palette(str(tmp_path / "d.json")).hex == ["#ff0000"]
    (tmp_path / "e.json").write_text("[]")
    with pytest.raises(InputError, match="empty"):
        parse_palette(str(tmp_path / "e.json"))
    (tmp_path / "f.gpl").write_text("not a palette")
    with pytest.raises(InputError, match="GIMP"):
        parse_palette(str(tmp_path / "f.gpl"))
    with pytest.raises(InputError, match="does not exist"):
        parse_palette(str(tmp_path / "missing.hex"))


def test_bad_specs():
    with pytest.raises(InputError, match="unknown palette"):
        parse_palette("no-such-palette")
    with pytest.raises(InputError, match="empty"):
        parse_palette("")
    with pytest.raises(InputError, match="empty"):
        parse_palette(",")
    with pytest.raises(InputError, match="auto:K"):
        parse_palette("auto:0", image=np.zeros((4, 4, 3)))
    with pytest.raises(InputError, match="need an image"):
        parse_palette("auto:4")


def test_auto_palette_is_deterministic_and_sized(photo):
    a = parse_palette("auto:6", image=photo, seed=1)
    b = parse_palette("auto:6", image=photo, seed=1)
    assert len(a) == 6 and a == b
    L = space.srgb_to_oklab(a.colors)[:, 0]
    assert np.all(np.diff(L) >= 0)  # ordered dark to light
    # a flat image has one distinct color: k is capped rather than failing
    assert len(auto_palette(np.full((8, 8, 3), 0.3), 5)) == 1


def test_nearest_soft_and_blend():
    p = Palette([[0, 0, 0], [1, 1, 1], [1, 0, 0]])
    c = np.array([[0.1, 0.1, 0.1], [0.9, 0.9, 0.95], [0.8, 0.1, 0.1]])
    assert p.nearest(c).tolist() == [0, 1, 2]
    w = p.soft_weights(c)
    np.testing.assert_allclose(w.sum(axis=1), 1.0)
    assert np.all(w >= 0) and w.argmax(axis=1).tolist() == [0, 1, 2]
    # low temperature → hard snap; blended colors are convex mixes (inside the palette's box)
    np.testing.assert_allclose(p.blend(c, 1e-6), p.colors[[0, 1, 2]], atol=1e-6)
    img = p.map_image(c.reshape(1, 3, 3), "hard")
    np.testing.assert_allclose(img.reshape(3, 3), p.colors[[0, 1, 2]])


def test_matched_palette_spans_the_palette_lightness():
    """A dark-and-mid image mapped to a light-and-dark palette: plain nearest sends everything to the dark
    color; the lightness-matched palette gives the image's brightest part the palette's light color."""
    pal = Palette([[0.05, 0.05, 0.2], [1.0, 1.0, 1.0]])
    img = np.concatenate([np.full((10, 10, 3), 0.05), np.full((10, 10, 3), 0.35)]).astype(np.float32)
    assert set(pal.nearest(img.reshape(-1, 3)).tolist()) == {0}
    m = pal.matched(img)
    assert m == pal and m.source_range is not None  # same colors
    assert m.nearest(img[:10].reshape(-1, 3)).tolist() == [0] * 100
    assert m.nearest(img[10:].reshape(-1, 3)).tolist() == [1] * 100
    # a flat image (no lightness range) is left as plain nearest
    assert pal.matched(np.full((4, 4, 3), 0.3)).source_range is None


def test_the_one_hex_parser():
    from lowpoly.color.palette import hex_bytes, is_hex, parse_hex

    assert hex_bytes("#ff8800").tolist() == [255, 136, 0] and hex_bytes("f80").tolist() == [255, 136, 0]
    assert np.array_equal(parse_hex(" #FF8800 "), np.array([255, 136, 0]) / 255.0)
    assert is_hex("#abc") and is_hex("a0b1c2") and not is_hex("#abcd") and not is_hex(" #abc")
    with pytest.raises(InputError, match="malformed hex color"):
        hex_bytes("#ff88zz")
