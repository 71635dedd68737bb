"""Issue 11's reproducers: every accepted input gives a valid result or a clear refusal (`InputError`), and
every bad CLI input exits 2 with one line, no traceback and no file left behind."""

import json
import struct
import subprocess
import sys
import zlib

import numpy as np
import pytest
from PIL import Image

import lowpoly
from lowpoly import InputError
from lowpoly.cli import main


def _valid(mesh, faces):
    mesh.validate()
    assert mesh.n_faces == faces
    return mesh


def _strip(h, w):
    y, x = np.mgrid[0:h, 0:w]
    return np.stack([x / (w - 1), y / (h - 1), 0.5 + 0 * x], -1).astype(np.float32)


# -- thinning ---------------------------------------------------------------------------------------------
def test_thinning_on_a_thin_image_with_few_superpixels_no_segfault():
    """OpenCV's SLIC wrote out of bounds (exit 139) when a region was over twice the image's short side."""
    _valid(lowpoly.stylize(_strip(4, 900), method="thinning", faces=100, n_superpixels=10), 100)


@pytest.mark.parametrize("h, w, faces", [(4, 400, 300), (8, 900, 576)])
def test_thinning_raises_its_candidates_or_refuses_with_what_would_work(h, w, faces):
    try:
        _valid(lowpoly.stylize(_strip(h, w), method="thinning", faces=faces, n_superpixels=10), faces)
    except InputError as e:
        assert "at most" in str(e) and "faces" in str(e)


def test_thinning_finds_more_candidates_itself(photo):
    """Too few superpixels for F: more are asked for instead of a refusal."""
    _valid(lowpoly.stylize(photo, method="thinning", faces=400, n_superpixels=20), 400)


def test_slic_never_gets_a_region_over_the_short_side():
    from lowpoly.sampling.superpixels import slic_labels

    for shape in [(2, 50), (4, 900), (900, 4), (3, 3)]:
        lab = slic_labels(np.random.default_rng(0).random((*shape, 3)), 4)
        assert lab.shape == shape


# -- alps -------------------------------------------------------------------------------------------------
def test_alps_steps_zero_gives_exactly_f():
    img = np.random.default_rng(0).random((64, 64, 3))
    _valid(lowpoly.stylize(img, method="alps", faces=64, steps=0), 64)


def test_alps_on_a_two_pixel_strip():
    img = np.random.default_rng(0).random((2, 96, 3))
    _valid(lowpoly.stylize(img, method="alps", faces=181, seed=7, steps=8, refine_steps=0), 181)


def test_alps_circle_on_a_small_canvas_valid_or_refused():
    img = np.full((35, 20, 3), 0.3, np.float32)
    try:
        _valid(
            lowpoly.stylize(img, method="alps", faces=128, palette="borkfest", seed=7, steps=1, circle=True),
            128,
        )
    except InputError as e:
        assert "`circle`" in str(e) and "at least" in str(e)
    _valid(
        lowpoly.stylize(img, method="alps", faces=140, palette="borkfest", seed=7, steps=1, circle=True), 140
    )


def test_alps_density_on_a_small_image():
    img = np.full((35, 20, 3), 0.3, np.float32)
    dens = np.random.default_rng(1).random((9, 7))
    _valid(lowpoly.stylize(img, method="alps", faces=128, seed=7, steps=2, refine_steps=0, density=dens), 128)


@pytest.mark.parametrize("faces", [2, 3, 5])
def test_alps_symmetry_refuses_too_few_or_odd_faces_up_front(faces, monkeypatch):
    """Fuzz case 7063: symmetry with F = 2 asked the half mesh for 1 face (a plain ValueError). Refused before
    the color plan or the field fit is made."""
    import lowpoly.methods.alps as alps_mod

    def no_plan(*args, **kwargs):
        raise AssertionError("the refusal must come before the color plan")

    monkeypatch.setattr(alps_mod, "color_plan", no_plan)
    img = np.random.default_rng(0).random((70, 85, 3))
    with pytest.raises(InputError, match="symmetry. needs an even face count of at least 4"):
        lowpoly.stylize(img, method="alps", faces=faces, palette="#e85667", steps=0, symmetry=True)


@pytest.mark.parametrize("faces", [14, 18])
def test_alps_symmetry_on_a_tiny_image_is_refused(faces):
    """Found by tests/test_fuzz.py in CI: a 3 x 3 image halved into 1.5-px meshes gave a non-manifold mirror
    (F = 14) or a half mesh one face off its count (F = 18)."""
    img = np.random.default_rng(4).integers(0, 256, (3, 3, 4), dtype=np.uint8)
    with pytest.raises(InputError, match="symmetry. needs an image of at least 16 x 8 pixels"):
        lowpoly.stylize(img, method="alps", faces=faces, seed=4, steps=0, refine_steps=0, symmetry=True)


def test_alps_symmetry_smallest_face_count():
    img = np.random.default_rng(0).random((70, 85, 3))
    _valid(
        lowpoly.stylize(img, method="alps", faces=4, colors="mean", steps=0, refine_steps=3, symmetry=True), 4
    )


def test_alps_more_faces_than_pixels_can_seed():
    """'cannot draw 411 distinct pixels from a 13x13 image': the coarse start is capped by the pixel count."""
    _valid(lowpoly.stylize(np.zeros((13, 13, 3), np.float32), method="alps", faces=300, steps=2), 300)


@pytest.mark.parametrize(
    "options, name",
    [({"fairness": "cuda"}, "fairness"), ({"device": "nan"}, "device"), ({"steps": 2.5}, "steps")],
)
def test_api_options_are_type_checked_by_name(options, name):
    img = np.random.default_rng(0).random((16, 16, 3))
    with pytest.raises(InputError, match=name):
        lowpoly.stylize(img, method="alps", faces=16, **options)


def test_api_option_types_other_methods():
    img = np.random.default_rng(0).random((16, 16, 3))
    with pytest.raises(InputError, match="n_superpixels"):
        lowpoly.stylize(img, method="thinning", faces=16, n_superpixels="many")
    with pytest.raises(InputError, match="cell"):
        lowpoly.stylize(img, method="gh98", faces=16, cell=float("nan"))
    with pytest.raises(InputError, match="flips"):
        lowpoly.stylize(img, method="lawonn", faces=16, flips="none")
    m = lowpoly.stylize(img, method="gh98", faces=16, cell=np.int64(2))  # a NumPy number is a number
    assert m.meta["options"]["cell"] == 2.0


def test_alps_cuda_without_cuda_is_refused():
    import torch

    from lowpoly._check import check_device

    if torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    with pytest.raises(InputError, match="no CUDA device"):
        check_device("cuda")
    assert check_device("cpu") == "cpu"


# -- artistic and gh98 ------------------------------------------------------------------------------------
def test_artistic_border_crowded_by_feature_edges(tmp_path):
    """'8 sample points could not be separated by 1.82 px': border points now go to free stretches."""
    a = np.ones((151, 601, 3))
    a[::7, :] = 0
    a[:, ::11] = [1, 0, 0]
    p = tmp_path / "grid.png"
    Image.fromarray((a * 255).astype(np.uint8)).convert("P", palette=Image.ADAPTIVE, colors=8).save(p)
    m = lowpoly.stylize(
        p, method="artistic", faces=3570, seed=2043720425, eta=0.5, iterations=17, max_constrained=0.0788
    )
    _valid(m, 3570)


def test_artistic_border_slot_keeps_the_gap():
    from lowpoly.methods.artistic import _border_slot

    rng = np.random.default_rng(0)
    p = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0], [0.0, 5.0], [0.0, 5.2]])
    side = _border_slot(p, 5, 1.5, rng, 10.0, 10.0)
    assert side is not None
    others = np.delete(p, 5, axis=0)
    assert np.linalg.norm(others - p[5], axis=1).min() >= 1.5
    assert p[5, 0] in (0.0, 10.0) or p[5, 1] in (0.0, 10.0)


def test_gh98_flat_image_keeps_small_stars():
    """On a flat image every quadric cost is 0; ties used to go to the lowest-index vertex, which gathered a
    huge star (31 s instead of 0.3 s). With the length tie-break no vertex gathers one."""
    m = _valid(lowpoly.stylize(np.full((155, 99, 3), 0.4, np.float32), method="gh98", faces=273), 273)
    assert np.bincount(m.faces.ravel()).max() <= 24


# -- images -----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("dtype", [np.int32, np.int64, np.uint32])
def test_integer_arrays_are_scaled_by_their_range(dtype):
    from lowpoly._check import check_image

    u8 = np.random.default_rng(0).integers(0, 256, (8, 8, 3)).astype(np.uint8)
    assert np.array_equal(check_image(u8.astype(dtype)), check_image(u8))
    u16 = (u8.astype(np.uint16) * 257) + 1
    assert np.allclose(check_image(u16.astype(dtype)), check_image(u16))
    with pytest.raises(InputError, match="0..255"):
        check_image(np.full((4, 4, 3), -3, dtype if dtype != np.uint32 else np.int32))


def test_integer_photo_gives_the_same_mesh_as_uint8():
    u8 = (np.random.default_rng(0).random((32, 32, 3)) * 255).astype(np.uint8)
    a = lowpoly.stylize(u8, faces=40)
    b = lowpoly.stylize(u8.astype(np.int64), faces=40)
    assert np.array_equal(a.colors, b.colors) and np.array_equal(a.vertices, b.vertices)


def test_check_image_does_not_alias_a_callers_array():
    from lowpoly._check import check_image

    a = np.random.default_rng(0).random((4, 4, 3)).astype(np.float32)
    assert check_image(a) is not a


# -- the CLI ----------------------------------------------------------------------------------------------
def _png_header(path, w, h):
    """A PNG whose header claims w×h pixels (Pillow reads the size before any pixel)."""

    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)

    ihdr = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", ihdr)
        + chunk(b"IDAT", zlib.compress(b"\0" * 10))
        + chunk(b"IEND", b"")
    )


@pytest.fixture
def work(tmp_path):
    Image.fromarray((np.random.default_rng(0).random((40, 60, 3)) * 255).astype(np.uint8)).save(
        tmp_path / "in.png"
    )
    _png_header(tmp_path / "bomb.png", 30000, 30000)
    (tmp_path / "bin.hex").write_bytes(bytes(range(256)) * 4)
    m = lowpoly.stylize(tmp_path / "in.png", faces=24)
    lowpoly.save(m, tmp_path / "good.json")
    d = json.loads((tmp_path / "good.json").read_text())
    d["faces"][0][0] = 999
    (tmp_path / "badindex.json").write_text(json.dumps(d))
    d["faces"], d["colors"], d["palette_index"] = [], [], None
    (tmp_path / "nofaces.json").write_text(json.dumps(d))
    return tmp_path


CLI_CASES = [
    (["stylize", "bomb.png", "-o", "a.svg"], "megapixels"),
    (["stylize", "in.png", "-o", "b.svg", "--palette", "bin.hex"], "not text"),
    (
        ["stylize", "in.png", "-o", "c.svg", "--method", "alps", "--steps", "1", "--device", "bogus"],
        "--device",
    ),
    (["stylize", "in.png", "-o", "e.png", "--png-width", "0"], "png width"),
    (["stylize", "in.png", "-o", "x.svg", "-o", "x.png", "--png-width", "300000"], "megapixels"),
    (["info", "badindex.json"], "face indices"),
    (["info", "nofaces.json"], "no faces"),
]


@pytest.mark.parametrize("argv, needle", CLI_CASES)
def test_cli_bad_input_one_line_exit_2_nothing_left(work, capsys, monkeypatch, argv, needle):
    monkeypatch.chdir(work)
    before = set(p.name for p in work.iterdir())
    try:
        rc = main(argv)
    except SystemExit as e:
        rc = e.code
    err = capsys.readouterr().err
    assert rc == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert needle.lower() in err.lower(), err
    assert set(p.name for p in work.iterdir()) == before  # no output, no temporary left


def test_cli_cuda_without_cuda(work, capsys, monkeypatch):
    import torch

    if torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    monkeypatch.chdir(work)
    rc = main(["stylize", "in.png", "-o", "c.svg", "--method", "alps", "--steps", "1", "--device", "cuda"])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "no CUDA device" in err
    assert not (work / "c.svg").exists()


def test_output_set_is_all_or_nothing(work, monkeypatch):
    """A failure writing any file of `-o A -o B` leaves none of them (every file is renamed at the end)."""
    from lowpoly import export
    from lowpoly.export import png

    mesh = lowpoly.load(work / "good.json")

    def broken(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(png, "save", broken)
    before = set(p.name for p in work.iterdir())
    with pytest.raises(OSError):
        export.save_all(mesh, [work / "x.svg", work / "x.json", work / "x.png"])
    assert set(p.name for p in work.iterdir()) == before
    monkeypatch.undo()
    export.save_all(mesh, [work / "x.svg", work / "x.png"])
    assert (work / "x.svg").exists() and (work / "x.png").exists()


def test_array_over_the_pixel_limit_is_refused_before_work(monkeypatch):
    from lowpoly import _check

    monkeypatch.setattr(_check, "MAX_PIXELS", 100)
    with pytest.raises(InputError, match="megapixels"):
        lowpoly.stylize(np.zeros((20, 20, 3), np.uint8), faces=8)


# -- start-up ---------------------------------------------------------------------------------------------
def _modules_after(code):
    r = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys; print(' '.join(sorted(sys.modules)))"],
        capture_output=True,
        text=True,
        check=True,
    )
    return set(r.stdout.split())


def test_version_imports_nothing_heavy():
    mods = _modules_after("from lowpoly.cli import main; main(['--version'])")
    assert not {"numpy", "numba", "torch", "scipy", "cv2"} & mods


def test_classical_methods_never_import_torch():
    code = (
        "import numpy as np, lowpoly\n"
        "img = np.random.default_rng(0).random((32, 32, 3))\n"
        "for m in ('delaunay', 'thinning', 'gh98', 'lawonn', 'artistic'):\n"
        "    lowpoly.stylize(img, method=m, faces=20, palette='borkfest')"
    )
    assert "torch" not in _modules_after(code)
