"""The compiled blend of the rasterizer and the Oklab autograd function: the same values and gradients as
their plain torch (autograd) formulations, and gradients that match finite differences."""

import numpy as np
import pytest
import torch

from lowpoly.mesh import Mesh
from lowpoly.optimize import raster
from lowpoly.optimize.fused import Blend
from lowpoly.optimize.guidance import _M1, _M2, ImageGuidance, srgb_to_oklab
from lowpoly.sampling import border_points
from lowpoly.triangulate import delaunay


def _mesh(n=60, size=40, seed=0):
    rng = np.random.default_rng(seed)
    pts = np.concatenate([border_points(size, size, 16), rng.uniform(1, size - 1, (n, 2))])
    return Mesh(pts, delaunay(pts), size, size)


def _render_grads(m, dtype, blend, size, seed=0):
    """(image, d/dvertices, d/dcolors) of a weighted sum of the render, through `blend`."""
    rng = np.random.default_rng(seed)
    v = torch.tensor(m.vertices, dtype=dtype, requires_grad=True)
    cols = torch.tensor(rng.random((m.n_faces, 3)), dtype=dtype, requires_grad=True)
    wts = torch.tensor(rng.standard_normal((size * size, 3)), dtype=dtype)
    tri = v.index_select(0, torch.tensor(m.faces).reshape(-1)).reshape(-1, 3, 2)
    n, o = raster._edge_lines(tri)
    coef = torch.cat([n.reshape(-1, 6), o], dim=1)
    pairs = raster._classified(tri.detach(), coef.detach(), size, size)
    img = blend(coef, cols, pairs, size * size, 0.0)
    (img * wts).sum().backward()
    return img.detach().double(), v.grad.double(), cols.grad.double()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_blend_equals_the_torch_formulation(seed):
    m = _mesh(seed=seed)
    # double: equal up to rounding
    ref = _render_grads(m, torch.float64, raster._blend, 40, seed)
    got = _render_grads(m, torch.float64, Blend.apply, 40, seed)
    for a, b in zip(got, ref, strict=True):
        assert torch.allclose(a, b, rtol=1e-10, atol=1e-10 * float(b.abs().max()))
    # single precision (what the optimizer renders in): as close to the double result as torch's own
    t32 = _render_grads(m, torch.float32, raster._blend, 40, seed)
    f32 = _render_grads(m, torch.float32, Blend.apply, 40, seed)
    for a, b, r in zip(f32, t32, ref, strict=True):
        err_torch = float((b - r).abs().max())
        assert float((a - r).abs().max()) <= 2 * err_torch + 1e-6 * float(r.abs().max())


def test_blend_on_a_partly_covered_image_keeps_the_background():
    # one triangle in the corner of a 12 x 12 image: uncovered pixels take the background, no gradient there
    v = torch.tensor([[0.0, 0.0], [6.0, 0.0], [0.0, 6.0]], dtype=torch.float64, requires_grad=True)
    f = torch.tensor([[0, 1, 2]])
    c = torch.tensor([[0.2, 0.4, 0.6]], dtype=torch.float64, requires_grad=True)
    img = raster.rasterize(v, f, c, 12, 12, background=0.7)
    assert torch.allclose(img[11, 11], torch.full((3,), 0.7, dtype=torch.float64))
    assert torch.allclose(img[1, 1], c.detach()[0])
    wts = torch.rand(12, 12, 3, dtype=torch.float64)
    (img * wts).sum().backward()
    eps = 1e-6
    for k in range(2):
        vp, vm = v.detach().clone(), v.detach().clone()
        vp[1, k] += eps
        vm[1, k] -= eps
        fd = float(
            (
                (
                    raster.rasterize(vp, f, c.detach(), 12, 12, 0.7)
                    - raster.rasterize(vm, f, c.detach(), 12, 12, 0.7)
                )
                * wts
            ).sum()
        )
        assert abs(fd / (2 * eps) - float(v.grad[1, k])) < 1e-5 * max(1.0, abs(fd / (2 * eps)))


def _oklab_autograd(rgb):
    c = rgb.clamp(0.0, 1.0)
    lin = torch.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055).clamp_min(1e-8) ** 2.4)
    lms = (lin @ _M1.to(rgb).T).clamp_min(1e-9) ** (1.0 / 3.0)
    return lms @ _M2.to(rgb).T


def test_oklab_equals_autograd_in_and_out_of_gamut():
    gen = torch.Generator().manual_seed(0)
    x = (torch.rand(32, 32, 3, generator=gen, dtype=torch.float64) * 1.4 - 0.2).requires_grad_()
    x.data[0, :4] = torch.tensor([0.0, 0.04045, 1.0, 0.5], dtype=torch.float64)[:, None]
    wts = torch.randn(32, 32, 3, generator=gen, dtype=torch.float64)
    (srgb_to_oklab(x) * wts).sum().backward()
    g = x.grad.clone()
    x.grad = None
    (_oklab_autograd(x) * wts).sum().backward()
    assert torch.allclose(srgb_to_oklab(x), _oklab_autograd(x), atol=1e-12)
    assert torch.allclose(g, x.grad, rtol=1e-9, atol=1e-9)
    assert torch.autograd.gradcheck(
        srgb_to_oklab, ((torch.rand(4, 3, dtype=torch.float64) * 0.9 + 0.05).requires_grad_(),)
    )


def test_guidance_gradient_matches_finite_differences():
    gen = torch.Generator().manual_seed(1)
    g = ImageGuidance(torch.rand(16, 16, 3, generator=gen, dtype=torch.float64))
    img = (torch.rand(16, 16, 3, generator=gen, dtype=torch.float64) * 0.8 + 0.1).requires_grad_()
    g(img).backward()
    eps = 1e-6
    for i, j, c in [(0, 0, 0), (5, 7, 1), (15, 3, 2), (9, 9, 0)]:
        p, q = img.detach().clone(), img.detach().clone()
        p[i, j, c] += eps
        q[i, j, c] -= eps
        fd = (float(g(p)) - float(g(q))) / (2 * eps)
        assert abs(fd - float(img.grad[i, j, c])) < 1e-6 * max(1.0, abs(fd))


@pytest.mark.parametrize("size", [(32, 32), (27, 40), (9, 5), (3, 3)])
def test_compiled_guidance_loss_equals_the_torch_formulation(size):
    # odd sizes: the pyramid's last blocks are partial (avg_pool2d with ceil_mode, no padding counted)
    h, w = size
    gen = torch.Generator().manual_seed(h * w)
    g = ImageGuidance(torch.rand(h, w, 3, generator=gen, dtype=torch.float64))
    img = torch.rand(h, w, 3, generator=gen, dtype=torch.float64, requires_grad=True)
    assert g._fused  # the edge term's level (2 x 2 blocks) has at least 2 x 2 values
    a = g(img)
    a.backward()
    ga = img.grad.clone()
    img.grad = None
    g._fused = False
    b = g(img)
    b.backward()
    assert abs(float(a) - float(b)) <= 1e-12 * abs(float(b))
    assert torch.allclose(ga, img.grad, rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_compiled_oklab_equals_the_torch_formulation(dtype):
    from lowpoly.optimize.fused import oklab, oklab_backward
    from lowpoly.optimize.guidance import _oklab_torch

    gen = torch.Generator().manual_seed(3)
    rgb = torch.rand(400, 3, generator=gen, dtype=dtype) * 1.4 - 0.2  # out of gamut too
    rgb[100:200] = rgb[100]  # runs of equal pixels (the compiled kernel copies those)
    rgb[200:220] = 0.0  # black: the cube root's clamp
    rgb[220, :] = torch.tensor([0.04045, 1.0, 0.5])
    rgb[300:320] = rgb[280:300]  # equal to the pixel 20 before (the one above, in rows of 20)
    m1, m2 = _M1.to(dtype), _M2.to(dtype)
    tol = 1e-12 if dtype == torch.float64 else 1e-5
    for width in (1, 20):
        got = oklab(rgb.numpy(), m1.numpy(), m2.numpy(), width)
        for a, b in zip(got, _oklab_torch(rgb, m1, m2), strict=True):
            assert np.allclose(a, b.numpy(), rtol=tol, atol=tol)
    # and the compiled backward is the two products of the torch one
    grad = torch.randn(400, 3, generator=gen, dtype=dtype)
    _, dlin, dcube = _oklab_torch(rgb, m1, m2)
    ref = ((grad @ m2) * dcube) @ m1 * dlin
    got = oklab_backward(grad.numpy(), dlin.numpy(), dcube.numpy(), m1.numpy(), m2.numpy())
    assert np.allclose(got, ref.numpy(), rtol=tol, atol=tol)
