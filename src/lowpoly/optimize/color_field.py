"""The palette color field of ALPS (Sec. 3.2, Eq. 1–4): λ(x) = W·g_ψ(PE(x)).

A sinusoidal positional encoding of the 2D position feeds a small MLP g_ψ with q outputs; a P×q matrix W of
palette embeddings turns them into P logits. Softmax gives convex palette weights (Eq. 1–2), argmax an exact
palette color. `palette_loss` is Eq. 4. The field is evaluated at face barycenters, so it survives every
change of the mesh topology.

Examples
--------
>>> import torch
>>> field = ColorField(torch.rand(5, 3), seed=0)
>>> x = torch.rand(10, 2)
>>> tuple(field.logits(x).shape), tuple(field.colors(x).shape)
((10, 5), (10, 3))
>>> bool(field.palette_loss() > -10)
True
"""

from __future__ import annotations

import math

import torch
from torch import nn


class ColorField(nn.Module):
    """λ(x) = W·g_ψ(PE(x)) over positions x in [0, 1]² (Eq. 3).

    Parameters
    ----------
    palette : (P, 3) tensor
        sRGB palette colors.
    frequencies : int
        Octaves of the positional encoding (sin and cos of 2^k·π·x for k < frequencies).
    hidden, q : int
        MLP width and the size of the palette embeddings.
    seed : int
        Seeds the initial weights (the field is reproducible on its own).
    """

    def __init__(
        self, palette: torch.Tensor, frequencies: int = 6, hidden: int = 64, q: int = 32, seed: int = 0
    ):
        super().__init__()
        gen = torch.Generator().manual_seed(int(seed))
        self.register_buffer("palette", palette.float().clone())
        self.register_buffer("freqs", (2.0 ** torch.arange(frequencies)).float() * math.pi)
        P = len(palette)
        d_in = 2 + 4 * frequencies
        self.mlp = nn.Sequential(
            nn.Linear(d_in, hidden), nn.SiLU(), nn.Linear(hidden, hidden), nn.SiLU(), nn.Linear(hidden, q)
        )
        with torch.no_grad():
            for layer in self.mlp:
                if isinstance(layer, nn.Linear):
                    bound = 1.0 / math.sqrt(layer.in_features)
                    layer.weight.copy_(torch.rand(layer.weight.shape, generator=gen) * 2 * bound - bound)
                    layer.bias.copy_(torch.rand(layer.bias.shape, generator=gen) * 2 * bound - bound)
        w = torch.randn(P, q, generator=gen)
        self.W = nn.Parameter(w / w.norm(dim=1, keepdim=True))
        self.temperature = 1.0  # softmax temperature: below 1 sharpens the mixes towards flat palette colors

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """Sinusoidal positional encoding PE(x) of (N, 2) positions in [0, 1]²."""
        a = x[:, :, None] * self.freqs  # N×2×L
        return torch.cat([x, torch.sin(a).flatten(1), torch.cos(a).flatten(1)], dim=1)

    def logits(self, x: torch.Tensor) -> torch.Tensor:
        """(N, P) logits λ(x) (Eq. 3)."""
        return self.mlp(self.encode(x)) @ self.W.T

    def weights(self, x: torch.Tensor) -> torch.Tensor:
        """(N, P) softmax palette coefficients s_k(x) (Eq. 1), at the field's `temperature`."""
        return torch.softmax(self.logits(x) / self.temperature, dim=1)

    def colors(self, x: torch.Tensor) -> torch.Tensor:
        """(N, 3) convex palette mixes c(x) = Σ_k s_k(x) p_k (Eq. 2)."""
        return self.weights(x) @ self.palette

    def argmax(self, x: torch.Tensor) -> torch.Tensor:
        """(N,) index of the palette color with the highest logit."""
        return self.logits(x).argmax(dim=1)

    def palette_loss(self) -> torch.Tensor:
        """L_palette = −log det(WWᵀ) + mean_k (‖w_k‖ − 1)² (Eq. 4)."""
        W = self.W
        gram = W @ W.T + 1e-6 * torch.eye(len(W), device=W.device)
        return -torch.logdet(gram) + ((W.norm(dim=1) - 1.0) ** 2).mean()


def fit_field(
    field: ColorField,
    target: torch.Tensor,
    steps: int = 100,
    lr: float = 0.01,
    batch: int = 2048,
    seed: int = 0,
) -> ColorField:
    """Initialise the field by fitting its softmax colors to an (H, W, 3) target image with Adam (MSE).

    Each step draws `batch` random pixel positions (a seeded generator)."""
    h, w = target.shape[:2]
    dev = target.device
    gen = torch.Generator().manual_seed(int(seed))
    opt = torch.optim.Adam(field.parameters(), lr=lr)
    flat = target.reshape(-1, 3)
    for _ in range(steps):
        idx = torch.randint(0, h * w, (batch,), generator=gen).to(dev)
        jit = torch.rand(batch, 2, generator=gen).to(dev)
        pos = torch.stack([(idx % w).float() + jit[:, 0], (idx // w).float() + jit[:, 1]], 1)
        pos = pos / torch.tensor([w, h], dtype=torch.float32, device=dev)
        loss = ((field.colors(pos) - flat[idx]) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    return field
