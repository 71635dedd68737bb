"""Score distillation (SDS; Poole et al. 2023) as a `Guidance`: ALPS' semantic guidance (Sec. 3.3).

One call: the render (H, W, 3) → resized to the diffusion model's size → (augmented) → VAE-encoded latents z
→ noised at a sampled t: z_t = √ᾱ_t·z + √(1 − ᾱ_t)·ε → the UNet (with a depth ControlNet when the model has
one) predicts the noise with and without the prompt, combined by classifier-free guidance
ε̂ = ε_u + s·(ε_c − ε_u) → the SDS gradient g = w(t)·(ε̂ − ε) is handed to z as the gradient of the scalar
loss ½‖z − sg(z − g)‖² (sg: stop-gradient), so that autograd carries it through the VAE encoder and the
rasterizer to the vertex positions and the color field. The loss value, ½‖g‖², is what the progress bar shows.

Defaults are SD-πXL's (Binninger & Sorkine-Hornung 2024; the ALPS authors' earlier code), all overridable
through `SDSConfig`: CFG scale 40, w(t) = 1 − ᾱ_t, t ~ U[0.02, t_max] with t_max falling linearly from 0.98
to 0.8 over the first half of the steps, and augmentations of the render before encoding (grayscale with
p = 0.2, horizontal flip p = 0.5, a random perspective of strength 0.3 with p = 0.5; the flip and perspective
move the depth map with the render). A prompt alone gets an all-zero depth map, as in ALPS.

Examples
--------
>>> cfg = SDSConfig()
>>> t_bounds(0, 100, cfg), t_bounds(50, 100, cfg), t_bounds(99, 100, cfg)
((0.02, 0.98), (0.02, 0.8), (0.02, 0.8))
>>> import torch
>>> classifier_free(torch.tensor([1.0]), torch.tensor([2.0]), 40.0).item()
41.0
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from .config import SDSConfig


def t_bounds(step: int, steps: int, cfg: SDSConfig) -> tuple[float, float]:
    """(lowest, highest) t of `step` out of `steps`, as fractions of the training timesteps."""
    span = cfg.anneal * steps
    frac = 1.0 if span <= 0 else min(1.0, step / span)
    return cfg.t_min, round(cfg.t_max + (cfg.t_max_end - cfg.t_max) * frac, 12)


def sample_timestep(step: int, steps: int, n_train: int, cfg: SDSConfig, generator: torch.Generator) -> int:
    """A training timestep drawn uniformly from the integer range of `t_bounds` (inclusive)."""
    lo, hi = t_bounds(step, steps, cfg)
    a = min(n_train - 1, max(0, int(round(lo * n_train))))
    b = min(n_train - 1, max(a, int(round(hi * n_train))))
    return int(torch.randint(a, b + 1, (1,), generator=generator))


def classifier_free(uncond: torch.Tensor, cond: torch.Tensor, scale: float) -> torch.Tensor:
    """ε̂ = ε_u + s·(ε_c − ε_u) (Ho & Salimans 2022)."""
    return uncond + scale * (cond - uncond)


def sds_weight(alphas_cumprod: torch.Tensor, t: int, weighting: str) -> float:
    """w(t): 1 − ᾱ_t ('one-minus-alpha') or 1 ('constant')."""
    if weighting == "constant":
        return 1.0
    if weighting == "one-minus-alpha":
        return float(1.0 - alphas_cumprod[t])
    raise ValueError(f"unknown SDS weighting {weighting!r}: use 'one-minus-alpha' or 'constant'")


def _homography(src: torch.Tensor, dst: torch.Tensor) -> torch.Tensor:
    """The 3×3 projective map taking the 4 points `src` to `dst` (rows of (x, y))."""
    rows, rhs = [], []
    for (x, y), (u, v) in zip(src.tolist(), dst.tolist(), strict=True):
        rows += [[x, y, 1, 0, 0, 0, -u * x, -u * y], [0, 0, 0, x, y, 1, -v * x, -v * y]]
        rhs += [u, v]
    h = torch.linalg.solve(torch.tensor(rows, dtype=torch.float64), torch.tensor(rhs, dtype=torch.float64))
    return torch.cat([h, torch.ones(1, dtype=torch.float64)]).reshape(3, 3)


def perspective_grid(height: int, width: int, scale: float, generator: torch.Generator) -> torch.Tensor:
    """A (1, H, W, 2) `grid_sample` grid of a random perspective warp: each output corner moves inward by up
    to `scale` of the half side and shows the input's corner there (torchvision's RandomPerspective)."""
    r = torch.rand(8, generator=generator, dtype=torch.float64) * scale
    corners = torch.tensor([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]], dtype=torch.float64)
    moved = corners - torch.sign(corners) * r.reshape(4, 2)
    H = _homography(moved, corners)  # output position → input position
    ys = (torch.arange(height, dtype=torch.float64) + 0.5) / height * 2 - 1
    xs = (torch.arange(width, dtype=torch.float64) + 0.5) / width * 2 - 1
    gy, gx = torch.meshgrid(ys, xs, indexing="ij")
    p = torch.stack([gx, gy, torch.ones_like(gx)], -1) @ H.T
    return (p[..., :2] / p[..., 2:]).float()[None]


class SDSGuidance:
    """Score distillation from a loaded `lowpoly.models.Diffusion`, as ``loss(render) -> scalar``.

    Parameters
    ----------
    models : lowpoly.models.Diffusion
        UNet, VAE, scheduler values and (optionally) a ControlNet.
    prompt : str
        The text condition.
    depth : (H, W) array in [0, 1], optional
        The ControlNet's depth map (near = 1); None = all zero (a prompt alone).
    config : SDSConfig
    steps : int
        Steps of the run (the t_max anneal is spread over them); each call is one step.
    seed : int
        Seeds t, the noise and the augmentations (drawn on the CPU, so CPU and CUDA runs see the same).
    """

    def __init__(self, models, prompt: str, depth=None, config: SDSConfig | None = None, steps=250, seed=0):
        self.models = models
        self.config = config or SDSConfig()
        self.steps = int(steps)
        self.step = 0
        self.generator = torch.Generator().manual_seed(int(seed))
        emb = models.encode(prompt, self.config.negative_prompt)
        self.text = torch.cat([emb["uncond"], emb["cond"]])
        self.pooled = torch.cat([emb["uncond_pooled"], emb["pooled"]]) if models.xl else None
        self.depth = None if depth is None else torch.as_tensor(np.asarray(depth, np.float32))
        self.last: dict = {}

    def size_for(self, height: int, width: int) -> tuple[int, int]:
        """(H, W) the model sees: longer side `config.size` (or native), both sides multiples the UNet needs."""
        m = self.models
        side = int(self.config.size or m.native_size)
        k = m.size_multiple
        s = side / max(height, width)
        return max(k, int(round(height * s / k)) * k), max(k, int(round(width * s / k)) * k)

    def control(self, height: int, width: int) -> torch.Tensor:
        """The ControlNet input: the depth map as a 1×3×H×W image in [0, 1] (zeros without one)."""
        m = self.models
        if self.depth is None:
            return torch.zeros(1, 3, height, width, device=m.device)
        d = self.depth.to(m.device)[None, None]
        d = F.interpolate(d, size=(height, width), mode="bilinear", align_corners=False, antialias=True)
        return d.clamp(0, 1).expand(1, 3, height, width).contiguous()

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """1×3×H×W sRGB in [0, 1] → scaled VAE latents (float32; differentiable)."""
        vae = self.models.vae
        post = vae.encode((2.0 * x - 1.0).to(self.models.vae_dtype)).latent_dist
        z = post.mean
        shift = getattr(vae.config, "shift_factor", None)
        if shift is not None:
            z = z - shift
        return (z * vae.config.scaling_factor).float()

    @torch.no_grad()
    def predictions(
        self, zt: torch.Tensor, t: int, control: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(ε_u, ε_c): the model's noise predictions without and with the prompt (v-prediction converted)."""
        m = self.models
        dt = m.dtype
        lat = torch.cat([zt, zt]).to(dt)
        ts = torch.full((2,), int(t), device=m.device, dtype=torch.long)
        emb = self.text.to(dt)
        extra = {}
        if m.xl:
            h, w = control.shape[-2:]
            ids = m.xl_time_ids(h, w).repeat(2, 1)
            extra["added_cond_kwargs"] = {"text_embeds": self.pooled.to(dt), "time_ids": ids}
        res = {}
        if m.controlnet is not None:
            down, mid = m.controlnet(
                lat,
                ts,
                encoder_hidden_states=emb,
                controlnet_cond=torch.cat([control, control]).to(dt),
                conditioning_scale=float(self.config.controlnet_scale),
                return_dict=False,
                **extra,
            )
            res = {"down_block_additional_residuals": down, "mid_block_additional_residual": mid}
        out = m.unet(lat, ts, encoder_hidden_states=emb, return_dict=False, **extra, **res)[0].float()
        if m.prediction_type == "v_prediction":
            a = m.alphas_cumprod[int(t)]
            out = a.sqrt() * out + (1 - a).sqrt() * torch.cat([zt, zt]).float()
        u, c = out.chunk(2)
        return u, c

    def augment(self, x: torch.Tensor, control: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The render's augmentations; the flip and the perspective move the depth map too."""
        cfg, g = self.config, self.generator
        if float(torch.rand(1, generator=g)) < cfg.hflip_p:
            x, control = x.flip(-1), control.flip(-1)
        if float(torch.rand(1, generator=g)) < cfg.perspective_p:
            grid = perspective_grid(x.shape[-2], x.shape[-1], cfg.perspective_scale, g).to(x.device)
            x = F.grid_sample(x, grid, mode="bilinear", padding_mode="border", align_corners=False)
            control = F.grid_sample(
                control, grid, mode="bilinear", padding_mode="border", align_corners=False
            )
        if float(torch.rand(1, generator=g)) < cfg.grayscale_p:
            lum = 0.299 * x[:, :1] + 0.587 * x[:, 1:2] + 0.114 * x[:, 2:3]
            x = lum.expand_as(x)
        return x, control

    def __call__(self, image: torch.Tensor, t: int | None = None, noise: torch.Tensor | None = None):
        """The SDS loss of an (H, W, 3) render; `t` and `noise` fix the draw (tests), else they are sampled."""
        m, cfg = self.models, self.config
        h, w = self.size_for(image.shape[0], image.shape[1])
        x = image.permute(2, 0, 1)[None].float().to(m.device)
        x = F.interpolate(x, size=(h, w), mode="bilinear", align_corners=False, antialias=True)
        control = self.control(h, w)
        if cfg.augment:
            x, control = self.augment(x, control)
        z = self.encode(x)
        n_train = len(m.alphas_cumprod)
        if t is None:
            t = sample_timestep(self.step, self.steps, n_train, cfg, self.generator)
        if noise is None:
            noise = torch.randn(z.shape, generator=self.generator)
        noise = noise.to(z)
        self.step += 1
        with torch.no_grad():
            a = m.alphas_cumprod[int(t)]
            zt = a.sqrt() * z.detach() + (1 - a).sqrt() * noise
            u, c = self.predictions(zt, t, control)
            eps = classifier_free(u, c, cfg.guidance_scale)
            g = cfg.grad_scale * sds_weight(m.alphas_cumprod, int(t), cfg.weighting) * (eps - noise)
            g = torch.nan_to_num(g, nan=0.0, posinf=0.0, neginf=0.0)
        self.last = {"t": int(t), "noise": noise, "grad": g, "latents": z.detach()}
        return 0.5 * ((z - (z - g).detach()) ** 2).sum()
