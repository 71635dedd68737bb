"""Choosing a method's guidance: the image guidance it built, score distillation (SDS), or both.

A method builds its own image guidance (whatever target it uses) and hands it to `build_guidance` together with
what the user asked for: None keeps the image guidance; a `GuidancePlan` (made by `guidance_plan`, models
already loaded and checked) becomes `SDSGuidance` or `MixedGuidance`; any other callable is used as it is.
`GUIDANCE_OPTIONS` are the CLI flags (``--guidance sds --prompt ... --model ...``) and `guidance_options` turns
them into a plan, so a method needs two lines for all of it.

Examples
--------
>>> import torch
>>> from lowpoly.optimize.guidance import ImageGuidance
>>> g = ImageGuidance(torch.rand(8, 8, 3))
>>> build_guidance(None, g, steps=10, device="cpu") is g
True
>>> guidance_options(None, {"steps": 5}, None)
{'steps': 5}
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..options import Option, with_default
from .config import SDSConfig

KINDS = ("image", "sds", "image+sds")

# the `--guidance` flags; `GUIDANCE_OPTIONS` (below `guidance_plan`) are these with its defaults filled in
_GUIDANCE_FLAGS = (
    Option(
        "--guidance",
        "guidance_kind",
        str,
        "image",
        "what steers the optimizer: image, sds (a text prompt through a diffusion model) or image+sds",
        choices=KINDS,
    ),
    Option("--prompt", "prompt", str, None, "text prompt for --guidance sds / image+sds", metavar="TEXT"),
    Option(
        "--negative-prompt",
        "negative_prompt",
        str,
        None,
        "unconditional text of CFG (None: empty)",
        metavar="TEXT",
    ),
    Option(
        "--model",
        "model",
        str,
        None,
        "diffusion model: diffusers folder, .safetensors checkpoint or cached hub id (never downloaded)",
        metavar="PATH",
    ),
    Option(
        "--controlnet",
        "controlnet",
        str,
        None,
        "depth ControlNet folder or cached hub id (default: the model folder's controlnet/)",
        metavar="PATH",
    ),
    Option("--depth", "depth", str, None, "depth map image for the ControlNet (white = near)", metavar="MAP"),
    Option(
        "--depth-model",
        "depth_model",
        str,
        None,
        "transformers depth-estimation model (DPT, Depth Anything) run on the input",
        metavar="PATH",
    ),
    Option("--cfg", "cfg_scale", float, SDSConfig.guidance_scale, "classifier-free guidance scale"),
    Option(
        "--controlnet-scale",
        "controlnet_scale",
        float,
        SDSConfig.controlnet_scale,
        "ControlNet conditioning scale",
    ),
    Option(
        "--sds-size",
        "sds_size",
        int,
        SDSConfig.size,
        "image side the diffusion model sees (None: its own)",
        metavar="PX",
    ),
    Option(
        "--sds-weight", "sds_weight", float, help="image+sds: SDS gradient strength relative to the image's"
    ),
    Option("--image-weight", "image_weight", float, help="image+sds: weight of the image guidance"),
    Option(
        "--no-augment", "no_augment", None, False, "SDS without render augmentations", action="store_true"
    ),
)


@dataclass
class GuidancePlan:
    """What the user asked for, checked, with the diffusion models loaded; `build` makes the guidance."""

    kind: str
    models: object
    prompt: str
    depth: np.ndarray | None = None
    config: object = None
    image_weight: float = 1.0
    sds_weight: float = 1.0
    seed: int = 0
    meta: dict = field(default_factory=dict)

    def build(self, image_guidance, *, steps: int, device=None):
        from .sds import SDSGuidance

        sds = SDSGuidance(self.models, self.prompt, self.depth, self.config, steps=steps, seed=self.seed)
        self.models.drop_text_encoders()  # the prompt is encoded: free their (GPU) memory; a plan builds once
        if self.kind == "sds":
            return sds
        return MixedGuidance(image_guidance, sds, self.image_weight, self.sds_weight)


def build_guidance(guidance, image_guidance, *, steps: int, device=None):
    """The guidance a method runs with: `image_guidance` (None), a built `GuidancePlan`, or `guidance` itself."""
    if guidance is None:
        return image_guidance
    if isinstance(guidance, GuidancePlan):
        return guidance.build(image_guidance, steps=steps, device=device)
    return guidance


class MixedGuidance:
    """Image guidance and SDS together (``--guidance image+sds``).

    The two losses live on unrelated scales, so the weights act on gradients: on the render, the combined
    gradient is ``image_weight·∇L_img + sds_weight·‖∇L_img‖·∇L_sds/‖∇L_sds‖`` — the SDS direction at
    `sds_weight` times the image gradient's strength, and the overall scale that of the image guidance, for
    which the regularizer weights are tuned. The reported value is the loss with that gradient. `image` (the
    image guidance's target) is kept for the argmax refinement."""

    def __init__(self, image_guidance, sds, image_weight: float = 1.0, sds_weight: float = 1.0):
        self.image_guidance = image_guidance
        self.sds = sds
        self.image_weight = float(image_weight)
        self.sds_weight = float(sds_weight)
        self.image = getattr(image_guidance, "image", None)

    def __call__(self, image):
        import torch

        li = self.image_guidance(image)
        ls = self.sds(image)
        if not image.requires_grad:
            return self.image_weight * li + self.sds_weight * ls
        gi = torch.autograd.grad(li, image, allow_unused=True)[0]
        gs = torch.autograd.grad(ls, image, allow_unused=True)[0]
        gi = torch.zeros_like(image) if gi is None else gi
        gs = torch.zeros_like(image) if gs is None else gs
        k = float(gi.norm()) / max(float(gs.norm()), 1e-30)
        g = self.image_weight * gi + self.sds_weight * k * gs
        value = self.image_weight * li.detach() + self.sds_weight * k * ls.detach()
        surrogate = (image * g.detach()).sum()
        return surrogate - surrogate.detach() + value


def _check_device(device) -> None:
    import torch

    dev = str(device or "cpu")
    if dev.startswith("cuda") and not torch.cuda.is_available():
        raise InputError(f"`device` {dev}: no CUDA GPU is available here (use `device` cpu)")


def load_depth(image, depth=None, depth_model=None, device="cpu"):
    """The depth map (H, W in [0, 1]) from a map image or file, a depth model run on `image`, or None."""
    if depth is not None and depth_model is not None:
        raise InputError("give either `depth` MAP or `depth_model` PATH, not both")
    from ..models import estimate_depth, normalize_depth

    if depth is not None:
        if isinstance(depth, np.ndarray):
            return normalize_depth(depth)
        from ..image import load_image

        return normalize_depth(load_image(depth))
    if depth_model is not None:
        if image is None:
            raise InputError("`depth_model` needs an input image to estimate depth from")
        return estimate_depth(image, depth_model, device)
    return None


def guidance_plan(
    kind: str,
    *,
    prompt,
    model,
    image=None,
    controlnet=None,
    depth=None,
    depth_model=None,
    config=None,
    image_weight: float = 1.0,
    sds_weight: float = 1.0,
    device="cpu",
    seed: int = 0,
) -> GuidancePlan:
    """Check an SDS request and load its models (before any other work, so a bad path fails at once)."""
    if kind not in ("sds", "image+sds"):
        raise InputError(f"unknown guidance {kind!r}: use one of {', '.join(KINDS)}")
    if not prompt or not str(prompt).strip():
        raise InputError(f"`guidance_kind` {kind} needs a text prompt: add `prompt` TEXT")
    if model is None:
        raise InputError(
            f"`guidance_kind` {kind} needs a diffusion model: add `model` PATH (a local folder or file)"
        )
    for name, w in (("image_weight", image_weight), ("sds_weight", sds_weight)):
        if not np.isfinite(w) or w < 0:
            raise InputError(f"`{name}` must be a number >= 0, got {w!r}")
    _check_device(device)
    from ..models import load_diffusion

    cfg = config or SDSConfig()
    if cfg.size is not None and (not isinstance(cfg.size, int) or cfg.size < 8):
        raise InputError(f"`sds_size` must be a whole number of pixels >= 8, got {cfg.size!r}")
    models = load_diffusion(model, controlnet, device)
    d = load_depth(image, depth, depth_model, device)
    if d is not None and models.controlnet is None:
        raise InputError(
            f"a depth map needs a depth ControlNet: add --controlnet PATH (the model {str(model)!r} has none)"
        )
    meta = {"guidance": kind, "prompt": prompt, "model": str(model), "controlnet": controlnet}
    return GuidancePlan(kind, models, str(prompt), d, cfg, image_weight, sds_weight, seed, meta)


# `sds_weight` and `image_weight` default to `guidance_plan`'s keywords (written once, there)
GUIDANCE_OPTIONS = tuple(with_default(o, guidance_plan) for o in _GUIDANCE_FLAGS)
_SDS_ONLY = [o for o in GUIDANCE_OPTIONS if o.dest != "guidance_kind"]


def guidance_options(image, options: dict, rng) -> dict:
    """A method's keyword options with the `GUIDANCE_OPTIONS` replaced by ``guidance=GuidancePlan`` (or
    removed, for image guidance). An SDS flag without ``--guidance sds`` is an InputError."""
    opts = dict(options)
    kind = opts.pop("guidance_kind", None) or "image"
    given = {o.dest: opts.pop(o.dest) for o in _SDS_ONLY if o.dest in opts}
    if kind == "image":
        extra = [f"`{o.dest}`" for o in _SDS_ONLY if given.get(o.dest) not in (None, False, "")]
        if extra:
            raise InputError(
                f"{', '.join(extra)}: for `guidance_kind` sds or image+sds (add `guidance_kind` sds)"
            )
        return opts
    d = {o.dest: o.default for o in _SDS_ONLY}
    d.update({k: v for k, v in given.items() if v is not None})
    cfg = SDSConfig(
        guidance_scale=float(d["cfg_scale"]),
        controlnet_scale=float(d["controlnet_scale"]),
        size=d["sds_size"],
        augment=not d["no_augment"],
        negative_prompt=d["negative_prompt"] or "",
    )
    seed = int(rng.integers(2**31)) if rng is not None else 0
    opts["guidance"] = guidance_plan(
        kind,
        prompt=d["prompt"],
        model=d["model"],
        image=image,
        controlnet=d["controlnet"],
        depth=d["depth"],
        depth_model=d["depth_model"],
        config=cfg,
        image_weight=float(d["image_weight"]),
        sds_weight=float(d["sds_weight"]),
        device=opts.get("device", "cpu"),
        seed=seed,
    )
    return opts
