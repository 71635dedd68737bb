"""Method `alps` end to end, on small images with few steps: exact face count, validity after every step,
palette membership, reproducibility, and the structural modes."""

import subprocess
import sys

import numpy as np
import pytest
import torch

from lowpoly import stylize
from lowpoly.color.palette import parse_palette
from lowpoly.errors import InputError
from lowpoly.methods.alps import alps
from lowpoly.metrics import overlaps, palette_membership
from lowpoly.optimize.modes import vertex_degrees

PAL = parse_palette("slowly")


def _image(size=64, seed=0):
    yy, xx = np.mgrid[0:size, 0:size] / size
    img = np.zeros((size, size, 3), np.float32)
    img[..., 0] = np.hypot(xx - 0.4, yy - 0.5) < 0.25  # a red disk left of centre
    img[..., 2] = yy
    img += 0.05 * np.random.default_rng(seed).random(img.shape).astype(np.float32)
    return np.clip(img, 0, 1)


def test_exact_faces_valid_and_in_palette_after_every_step():
    seen = []

    def check(step, mesh):
        mesh.validate()
        seen.append(mesh.n_faces)

    m = alps(
        _image(), 60, palette=PAL, steps=16, refine_steps=6, rng=np.random.default_rng(0), callback=check
    )
    assert m.n_faces == 60 and m.is_valid()
    # fine to coarse, ending at F, then the argmax refinement at F
    assert len(seen) == 16 + 6 and seen[0] > 60 and seen[-1] == 60
    assert palette_membership(m) == 1.0
    assert overlaps(m.vertices, m.faces) == 0
    assert m.meta["alps"]["faces_under_min_angle"] >= 0


def test_softmax_colors_are_palette_mixes():
    m = alps(_image(), 40, palette=PAL, colors="softmax", steps=6, rng=np.random.default_rng(1))
    assert m.n_faces == 40
    lab_hull_ok = (m.colors >= PAL.colors.min(0) - 1e-9) & (m.colors <= PAL.colors.max(0) + 1e-9)
    assert lab_hull_ok.all()


class _Adversary:
    """A guidance that rewards wild images: huge gradients in every direction."""

    def __call__(self, image):
        return -1e4 * (image[1:] - image[:-1]).abs().sum() - 1e4 * (image[:, 1:] - image[:, :-1]).abs().sum()


def test_adversarial_guidance_never_breaks_the_mesh():
    def check(step, mesh):
        mesh.validate(min_area=0.49)

    m = alps(
        _image(),
        50,
        palette=PAL,
        steps=20,
        refine_steps=10,  # the adversary has no target image: the refinement keeps the field's argmax
        rng=np.random.default_rng(2),
        guidance=_Adversary(),
        callback=check,
    )
    assert m.n_faces == 50 and m.is_valid()


def test_same_seed_same_result_and_other_seed_differs():
    a = stylize(_image(), method="alps", faces=40, palette="slowly", seed=3, steps=6, refine_steps=8)
    b = stylize(_image(), method="alps", faces=40, palette="slowly", seed=3, steps=6, refine_steps=8)
    c = stylize(_image(), method="alps", faces=40, palette="slowly", seed=4, steps=6, refine_steps=8)
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.colors, b.colors)
    assert not np.array_equal(a.vertices, c.vertices)


def test_symmetry_is_exact():
    m = alps(
        _image(), 60, palette=PAL, steps=10, refine_steps=10, symmetry=True, rng=np.random.default_rng(0)
    )
    m.validate()
    assert m.n_faces == 60
    W = m.width
    keys = {(round(x, 9), y) for x, y in m.vertices.tolist()}
    assert all((round(W - x, 9), y) in keys for x, y in m.vertices.tolist())
    F = 30
    a, b = m.vertices[m.faces[:F]], m.vertices[m.faces[F:]][:, [0, 2, 1]]
    assert np.array_equal(b[..., 0], W - a[..., 0]) and np.array_equal(a[..., 1], b[..., 1])
    assert np.array_equal(m.colors[:F], m.colors[F:])
    with pytest.raises(InputError):
        alps(_image(), 61, palette=PAL, steps=2, symmetry=True)


def test_grid_keeps_the_eulerian_property_and_moves():
    m = alps(_image(), 72, palette=PAL, steps=12, refine_steps=10, grid=True, rng=np.random.default_rng(0))
    m.validate()
    assert m.n_faces == 72
    odd = np.flatnonzero(vertex_degrees(m.faces, m.n_vertices) % 2)
    assert len(odd) == 2 and set(map(tuple, m.vertices[odd].tolist())) <= {(0, 0), (64, 0), (0, 64), (64, 64)}
    xs = np.unique(np.round(m.vertices[:, 0], 9))
    assert len(xs) > 7  # not the untouched 6×6 grid's 7 columns: vertices moved


def test_circle_ring_stays_fixed():
    from lowpoly.optimize.modes import circle_mesh, ring_size

    m0, locked = circle_mesh(64, 64, 200, np.random.default_rng(7))
    m = alps(_image(), 200, palette=PAL, steps=8, refine_steps=10, circle=True, rng=np.random.default_rng(0))
    m.validate()
    assert m.n_faces == 200
    r = np.hypot(m.vertices[:, 0] - 32, m.vertices[:, 1] - 32)
    ring = np.isclose(r, 0.99 * 32, atol=1e-12)
    assert int(ring.sum()) == ring_size(200) == 40
    assert {tuple(p) for p in m.vertices[ring].tolist()} == {
        tuple(p) for p in m0.vertices[locked].tolist() if abs(np.hypot(p[0] - 32, p[1] - 32) - 31.68) < 1e-9
    }


def test_density_map_and_bad_options(tmp_path):
    from PIL import Image

    d = np.zeros((32, 32), np.uint8)
    d[:, :16] = 255
    path = tmp_path / "d.png"
    Image.fromarray(d).save(path)
    m = alps(
        _image(), 50, palette=PAL, steps=4, refine_steps=2, density=str(path), rng=np.random.default_rng(0)
    )
    assert m.n_faces == 50
    left = (m.vertices[:, 0] < 32).sum()
    assert left > (m.vertices[:, 0] > 32).sum()
    with pytest.raises(InputError):
        alps(_image(), 50, palette=PAL, steps=2, grid=True, circle=True)
    with pytest.raises(InputError):
        alps(_image(), 50, palette=PAL, steps=2, density=str(tmp_path / "missing.png"))
    with pytest.raises(InputError, match="`refine_steps`"):
        alps(_image(), 50, palette=PAL, steps=2, refine_steps=-1)


def test_cli(tmp_path):
    img = tmp_path / "in.png"
    from PIL import Image

    Image.fromarray((_image() * 255).astype(np.uint8)).save(img)
    out = tmp_path / "out.svg"
    import os

    env = {**os.environ, "PYTHONPATH": "src"}
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "lowpoly",
            "stylize",
            str(img),
            "-o",
            str(out),
            "--method",
            "alps",
            "--faces",
            "40",
            "--steps",
            "4",
            "--refine-steps",
            "3",
            "--palette",
            "slowly",
            "-q",
        ],
        capture_output=True,
        text=True,
        env=env,
    )
    assert r.returncode == 0, r.stderr
    from lowpoly.export.svg import load

    assert load(out).n_faces == 40
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "lowpoly",
            "stylize",
            str(img),
            "-o",
            str(tmp_path / "x.svg"),
            "--method",
            "alps",
            "--faces",
            "41",
            "--steps",
            "2",
            "--symmetry",
            "-q",
        ],
        capture_output=True,
        text=True,
        env=env,
    )
    assert r.returncode == 2 and "even" in r.stderr and not (tmp_path / "x.svg").exists()


def test_rasterizer_runs_on_the_requested_device():
    from lowpoly.optimize.raster import rasterize

    dev = "cuda" if torch.cuda.is_available() else "cpu"
    v = torch.tensor([[0.0, 0], [4, 0], [4, 4], [0, 4]], device=dev)
    img = rasterize(v, torch.tensor([[0, 1, 2], [0, 2, 3]], device=dev), torch.ones(2, 3, device=dev), 4, 4)
    assert img.device.type == dev
