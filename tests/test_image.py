import numpy as np
import pytest
from PIL import Image

from lowpoly.errors import InputError
from lowpoly.image import load_image, resize, working_size


def _save(tmp_path, name, im, **kw):
    p = tmp_path / name
    im.save(p, **kw)
    return p


def test_modes(tmp_path):
    rng = np.random.default_rng(0)
    rgb = (rng.random((12, 20, 3)) * 255).astype(np.uint8)
    base = Image.fromarray(rgb)
    for name, im in [
        ("a.jpg", base),
        ("b.png", base),
        ("g.png", base.convert("L")),
        ("p.png", base.convert("P")),
        ("c.tif", base.convert("CMYK")),
        ("w.webp", base),
    ]:
        a = load_image(_save(tmp_path, name, im))
        assert a.shape == (12, 20, 3) and a.dtype == np.float32 and 0 <= a.min() and a.max() <= 1, name


def test_16bit_grayscale(tmp_path):
    a16 = (np.linspace(0, 65535, 30 * 10).reshape(10, 30)).astype(np.uint16)
    p = _save(tmp_path, "g16.png", Image.fromarray(a16))
    a = load_image(p)
    np.testing.assert_allclose(a[..., 0], a16 / 65535.0, atol=1e-4)


def test_alpha_composited_over_white(tmp_path):
    rgba = np.zeros((4, 4, 4), np.uint8)
    rgba[..., 0] = 255
    rgba[:2, :, 3] = 255  # top half opaque red, bottom half transparent
    a = load_image(_save(tmp_path, "t.png", Image.fromarray(rgba, "RGBA")))
    np.testing.assert_allclose(a[0, 0], [1, 0, 0], atol=1e-6)
    np.testing.assert_allclose(a[3, 0], [1, 1, 1], atol=1e-6)


def test_exif_rotation_applied(tmp_path):
    im = Image.fromarray(np.zeros((10, 30, 3), np.uint8))
    exif = Image.Exif()
    exif[0x0112] = 6  # rotate 90° clockwise to display
    p = _save(tmp_path, "r.jpg", im, exif=exif)
    assert load_image(p).shape == (30, 10, 3)


def test_bad_files(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        load_image(tmp_path / "nope.jpg")
    (tmp_path / "x.jpg").write_bytes(b"this is not a jpeg")
    with pytest.raises(InputError, match="not an image"):
        load_image(tmp_path / "x.jpg")
    good = _save(tmp_path, "ok.png", Image.fromarray(np.zeros((50, 50, 3), np.uint8)))
    (tmp_path / "trunc.png").write_bytes(good.read_bytes()[:60])
    with pytest.raises(InputError):
        load_image(tmp_path / "trunc.png")
    tiny = _save(tmp_path, "one.png", Image.fromarray(np.zeros((1, 1, 3), np.uint8)))
    with pytest.raises(InputError, match="at least 2x2"):
        load_image(tiny)
    with pytest.raises(InputError, match="folder"):
        load_image(tmp_path)
    with pytest.raises(InputError, match="example"):
        load_image("example:nothing")


def test_examples_load_offline():
    assert load_image("example:astronaut").shape == (512, 512, 3)
    assert load_image("example:camera").shape == (512, 512, 3)


def test_working_size_policy():
    assert working_size(4000, 3000, 1024) == (1024, 768)
    assert working_size(300, 200, 1024) == (300, 200)
    assert working_size(5000, 10, 100) == (100, 2)
    img = np.random.default_rng(0).random((40, 60, 3)).astype(np.float32)
    assert resize(img, 30, 20).shape == (20, 30, 3)
