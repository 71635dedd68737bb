"""The palette color field (Eq. 1–4) and the image guidance."""

import numpy as np
import torch

from lowpoly.color.space import srgb_to_oklab as np_oklab
from lowpoly.optimize.color_field import ColorField, fit_field
from lowpoly.optimize.guidance import ImageGuidance, srgb_to_oklab

PAL = torch.tensor([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 1.0, 1.0]])


def test_softmax_colors_are_convex_palette_mixes_and_argmax_picks_the_largest():
    f = ColorField(PAL, seed=3)
    x = torch.rand(50, 2)
    w = f.weights(x)
    assert torch.allclose(w.sum(1), torch.ones(50))
    assert bool((w >= 0).all())
    assert torch.allclose(f.colors(x), w @ PAL)
    assert torch.equal(f.argmax(x), f.logits(x).argmax(1))


def test_palette_loss_is_eq4():
    f = ColorField(PAL, q=8, seed=0)
    W = f.W.detach()
    expect = -torch.logdet(W @ W.T + 1e-6 * torch.eye(4)) + ((W.norm(dim=1) - 1) ** 2).mean()
    assert torch.allclose(f.palette_loss(), expect, atol=1e-5)
    # orthonormal embeddings minimise it (log det = 0, unit norms)
    with torch.no_grad():
        f.W.copy_(torch.eye(8)[:4])
    assert abs(float(f.palette_loss().detach())) < 1e-4


def test_fit_learns_a_two_color_image():
    target = torch.zeros(32, 32, 3)
    target[:, 16:, 0] = 1.0  # left black, right red
    f = fit_field(ColorField(PAL, seed=0), target, steps=150, lr=0.02)
    left = f.argmax(torch.tensor([[0.2, 0.5], [0.1, 0.1]]))
    right = f.argmax(torch.tensor([[0.8, 0.5], [0.9, 0.9]]))
    assert left.tolist() == [0, 0] and right.tolist() == [1, 1]


def test_field_is_reproducible_for_a_seed():
    a, b = ColorField(PAL, seed=5), ColorField(PAL, seed=5)
    x = torch.rand(10, 2)
    assert torch.equal(a.logits(x), b.logits(x))
    assert not torch.equal(a.logits(x), ColorField(PAL, seed=6).logits(x))


def test_oklab_matches_the_numpy_version():
    rgb = np.random.default_rng(0).random((100, 3))
    assert np.allclose(srgb_to_oklab(torch.tensor(rgb)).numpy(), np_oklab(rgb), atol=1e-6)


def test_image_guidance_prefers_the_closer_image_and_has_gradients():
    rng = np.random.default_rng(0)
    target = torch.tensor(rng.random((32, 32, 3)), dtype=torch.float32)
    g = ImageGuidance(target)
    near = (target + 0.05 * torch.tensor(rng.standard_normal((32, 32, 3)), dtype=torch.float32)).clamp(0, 1)
    far = torch.full((32, 32, 3), 0.5)
    assert float(g(target)) < 1e-10 < float(g(near)) < float(g(far))
    x = far.clone().requires_grad_(True)
    g(x).backward()
    assert float(x.grad.abs().sum()) > 0
