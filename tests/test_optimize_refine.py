"""The argmax refinement (`lowpoly.optimize.refine`): least-squares palette assignment (brute force over
each face's pixels, mirrored twins), fidelity gain over the paper's plain argmax, the fairness floor, and the
paper's path with 0 refinement steps."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lowpoly.color.palette import parse_palette
from lowpoly.methods.alps import alps
from lowpoly.methods.delaunay import delaunay_mesh
from lowpoly.metrics import mesh_quality, palette_membership, psnr
from lowpoly.optimize.modes import mirror
from lowpoly.optimize.refine import palette_assignment
from lowpoly.render import render
from lowpoly.render.raster import face_ids


def _brute(mesh, target, pal):
    """Index minimising Σ‖t − p‖² over the pixels of each face (its centroid's pixel when it has none)."""
    h, w = target.shape[:2]
    ids = face_ids(mesh, w, h)
    out = []
    for f in range(mesh.n_faces):
        pix = target[ids == f].astype(np.float64)
        if len(pix) == 0:
            c = mesh.centroids[f] * [w / mesh.width, h / mesh.height]
            pix = target[min(int(c[1]), h - 1), min(int(c[0]), w - 1)][None].astype(np.float64)
        out.append(min(range(len(pal)), key=lambda k: ((pix - pal[k]) ** 2).sum()))
    return np.array(out)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.integers(4, 40), st.integers(2, 6))
def test_assignment_is_the_least_squares_palette_color(seed, faces, k):
    rng = np.random.default_rng(seed)
    target = rng.random((24, 32, 3)).astype(np.float32)
    pal = rng.random((k, 3))
    m = delaunay_mesh(target, faces, rng=rng)
    idx = palette_assignment(m.vertices, m.faces, m.width, m.height, target, pal)
    best = _brute(m, target, pal)
    # ties aside (equal errors), the choice is the brute-force optimum
    h, w = target.shape[:2]
    ids = face_ids(m, w, h)
    for f in np.flatnonzero(idx != best):
        pix = target[ids == f].astype(np.float64)
        assert np.isclose(((pix - pal[idx[f]]) ** 2).sum(), ((pix - pal[best[f]]) ** 2).sum())


def test_mirrored_twins_share_the_color_of_both_halves():
    rng = np.random.default_rng(3)
    half = delaunay_mesh(np.zeros((32, 16, 3), np.float32), 30, rng=rng)
    target = rng.random((32, 32, 3)).astype(np.float32)
    pal = rng.random((5, 3))
    idx = palette_assignment(half.vertices, half.faces, 16, 32, target, pal, mirror=True)
    full = mirror(half.replace(colors=pal[idx]), palette_index=idx)
    h, w = target.shape[:2]
    ids = face_ids(full, w, h)
    F = half.n_faces
    for f in range(F):
        pix = np.concatenate([target[ids == f], target[ids == f + F]]).astype(np.float64)
        errs = [((pix - p) ** 2).sum() for p in pal]
        assert np.isclose(errs[idx[f]], min(errs), rtol=0.05)  # twins' pixel counts differ by a pixel or so


def _photo(size=96):
    yy, xx = np.mgrid[0:size, 0:size] / size
    img = np.zeros((size, size, 3), np.float32)
    img[..., 0] = (np.hypot(xx - 0.35, yy - 0.5) < 0.22) | ((xx > 0.6) & (yy > 0.2) & (yy < 0.45))
    img[..., 1] = 0.5 * (yy > 0.7)
    img[..., 2] = 0.8 * (xx < 0.2)
    return img


def test_refinement_raises_argmax_fidelity_and_keeps_the_fairness_floor():
    img = _photo()
    pal = parse_palette("#000000,#ff0000,#00ff00,#0000ff,#ff8080,#ffffff").matched(img)
    ref = pal.map_image(img, "soft")
    kw = dict(palette=pal, steps=40, both=True, plan=False)  # the paper's target: the palette-mapped photo
    plain = alps(img, 80, refine_steps=0, rng=np.random.default_rng(0), **kw)
    refined = alps(img, 80, refine_steps=60, rng=np.random.default_rng(0), **kw)
    # 0 steps: the paper's argmax, on the softmax geometry
    assert np.array_equal(plain["argmax"].vertices, plain["softmax"].vertices)
    # the refinement moves the argmax version only
    assert np.array_equal(refined["softmax"].vertices, plain["softmax"].vertices)
    assert not np.array_equal(refined["argmax"].vertices, refined["softmax"].vertices)
    a, b = (psnr(render(o["argmax"], 96, 96), ref) for o in (plain, refined))
    assert b > a + 0.5, (a, b)
    m = refined["argmax"]
    m.validate()
    assert m.n_faces == 80 and palette_membership(m) == 1.0
    q0 = mesh_quality(plain["softmax"])["fairness"]
    assert mesh_quality(m)["fairness"] >= min(0.905, q0) - 0.02
    assert m.meta["alps"]["refine_steps"] == 60


def test_without_a_target_image_the_refinement_keeps_the_fields_argmax():
    import torch

    from lowpoly.optimize.color_field import ColorField
    from lowpoly.optimize.modes import grid_mesh
    from lowpoly.optimize.optimizer import optimize

    target = torch.zeros(32, 32, 3)
    target[:, 16:] = 1.0

    def guidance(img):  # a plain callable: no `image` attribute to pick colors from
        return ((img - target) ** 2).mean()

    field = ColorField(torch.tensor([[0.0, 0, 0], [1.0, 1, 1], [1.0, 0, 0]]), seed=0)
    seen = []
    res = optimize(
        grid_mesh(32, 32, 32),
        guidance,
        field,
        faces=32,
        steps=4,
        render_size=32,
        refine_steps=6,
        callback=lambda k, m: seen.append(m.validate().n_faces),
    )
    assert len(seen) == 10
    m = res.hard_mesh
    m.validate()
    bc = torch.tensor(m.centroids / [m.width, m.height], dtype=torch.float32)
    assert np.array_equal(res.hard_index, field.argmax(bc).numpy())
    assert not np.array_equal(m.vertices, res.mesh.vertices)  # the refinement moved the vertices


def test_result_old_field_names_still_read_with_a_deprecation_warning():
    import pytest

    from lowpoly.optimize.modes import grid_mesh
    from lowpoly.optimize.optimizer import Result

    mesh = grid_mesh(8, 8, 8)
    r = Result(mesh, np.zeros((8, 3)), np.arange(8), [], mesh, np.ones(8, int))
    for old, new in (
        ("softmax", "soft_colors"),
        ("argmax", "hard_index"),
        ("argmax_mesh", "hard_mesh"),
        ("field_argmax", "soft_index"),
    ):
        with pytest.warns(DeprecationWarning, match=f"Result.{old} is deprecated; use Result.{new}"):
            assert getattr(r, old) is getattr(r, new)
