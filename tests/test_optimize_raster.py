"""The differentiable rasterizer: agrees with the reference renderer, tiles without seams, and its gradients
match finite differences."""

import numpy as np
import pytest
import torch

from lowpoly.mesh import Mesh
from lowpoly.optimize.raster import rasterize
from lowpoly.render import render
from lowpoly.sampling import border_points
from lowpoly.triangulate import delaunay


def _mesh(n=20, size=24, seed=0):
    rng = np.random.default_rng(seed)
    pts = np.concatenate([border_points(size, size, 12), rng.uniform(2, size - 2, (n, 2))])
    return Mesh(pts, delaunay(pts), size, size)


def test_matches_reference_renderer_and_sums_to_one():
    m = _mesh()
    rng = np.random.default_rng(1)
    cols = rng.random((m.n_faces, 3))
    v = torch.tensor(m.vertices)
    out = rasterize(v, torch.tensor(m.faces), torch.tensor(cols), 24, 24).numpy()
    ref = render(m.replace(colors=cols), supersample=16)
    assert np.abs(out - ref).mean() < 0.02
    ones = rasterize(v, torch.tensor(m.faces), torch.ones(m.n_faces, 1, dtype=torch.float64), 24, 24)
    assert torch.allclose(ones, torch.ones_like(ones))  # a tiling covers every pixel exactly once
    # a flat color everywhere renders flat: no seams along the edges
    flat = rasterize(v, torch.tensor(m.faces), torch.full((m.n_faces, 3), 0.3, dtype=torch.float64), 24, 24)
    assert torch.allclose(flat, torch.full_like(flat, 0.3))


def test_interior_pixels_take_the_face_color():
    v = torch.tensor([[0.0, 0.0], [16.0, 0.0], [16.0, 16.0], [0.0, 16.0]])
    f = torch.tensor([[0, 1, 2], [0, 2, 3]])
    img = rasterize(v, f, torch.tensor([[1.0, 0, 0], [0, 0, 1.0]]), 16, 16)
    assert torch.equal(img[2, 12], torch.tensor([1.0, 0, 0]))  # above the diagonal (y down): face 0
    assert torch.equal(img[12, 2], torch.tensor([0, 0, 1.0]))
    assert 0 < float(img[5, 5, 0]) < 1  # on the diagonal: a mix


@pytest.mark.parametrize("seed", [0, 1])
def test_gradients_match_finite_differences(seed):
    m = _mesh(n=12, size=20, seed=seed)
    rng = np.random.default_rng(seed + 10)
    cols = torch.tensor(rng.random((m.n_faces, 3)), requires_grad=True)
    wts = torch.tensor(rng.standard_normal((20, 20, 3)))
    f = torch.tensor(m.faces)
    v = torch.tensor(m.vertices, requires_grad=True)

    def loss(vv, cc):
        return (rasterize(vv, f, cc, 20, 20) * wts).sum()

    loss(v, cols).backward()
    inner = np.flatnonzero(~np.isin(np.arange(m.n_vertices), m.boundary_vertices))
    eps = 1e-6
    checked = 0
    for i in inner[:8]:
        for k in range(2):
            vp, vm = v.detach().clone(), v.detach().clone()
            vp[i, k] += eps
            vm[i, k] -= eps
            fd = (loss(vp, cols.detach()) - loss(vm, cols.detach())).item() / (2 * eps)
            assert abs(fd - v.grad[i, k].item()) <= 1e-4 * max(1.0, abs(fd)), (i, k, fd, v.grad[i, k].item())
            checked += 1
    assert checked >= 8
    for j in range(3):
        cp, cm = cols.detach().clone(), cols.detach().clone()
        cp[j, 0] += eps
        cm[j, 0] -= eps
        fd = (loss(v.detach(), cp) - loss(v.detach(), cm)).item() / (2 * eps)
        assert abs(fd - cols.grad[j, 0].item()) <= 1e-5 * max(1.0, abs(fd))


def test_moving_a_vertex_changes_the_render_smoothly():
    m = _mesh()
    f = torch.tensor(m.faces)
    cols = torch.tensor(np.random.default_rng(2).random((m.n_faces, 3)))
    v = torch.tensor(m.vertices)
    i = int(np.setdiff1d(np.arange(m.n_vertices), m.boundary_vertices)[0])
    a = rasterize(v, f, cols, 24, 24)
    v2 = v.clone()
    v2[i, 0] += 0.05
    b = rasterize(v2, f, cols, 24, 24)
    assert 0 < float((a - b).abs().max()) < 0.2
