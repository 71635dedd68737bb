"""The optimizer's settings, without torch (a method's options and the CLI read their defaults from here
without loading it): `Weights` of the loss terms (Eq. 5), `OptimizeConfig` for
`lowpoly.optimize.optimizer.optimize` and `SDSConfig` for score distillation (`lowpoly.optimize.sds`).

Examples
--------
>>> OptimizeConfig(steps=50).steps, OptimizeConfig().weights.fairness
(50, 0.02)
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Weights:
    """Loss weights of Eq. 5 (the guidance has weight 1)."""

    fairness: float = 0.02
    border: float = 1.0
    palette: float = 1e-4


@dataclass(frozen=True)
class OptimizeConfig:
    """The settings of `lowpoly.optimize.optimizer.optimize` (ALPS' `AlpsConfig` takes those it shares from here).

    steps : int
        Gradient steps.
    render_size : int
        Longer side of the render the loss sees (of the full mirrored image in mirror mode).
    lr, field_lr : float
        Adam step sizes for the positions (working pixels) and the field.
    weights : Weights
        λ_fairness, λ_border, λ_palette of Eq. 5.
    rounds, until : int, float
        Simplification rounds and the share of the steps over which they are spread (Sec. 3.4).
    min_area, min_angle : float
        Line-search thresholds (px² of the working image, degrees; Sec. 3.3).
    flips : bool
        Delaunay edge flips after each simplification round (`lowpoly.optimize.flips`; beyond the paper).
    refine_steps, refine_fairness : int, float
        Steps of the argmax refinement after the main loop (`lowpoly.optimize.refine`; 0: the argmax
        version is the field's argmax on the softmax geometry, as in the paper) and its mean-fairness target.
    sharpen : float
        Final softmax temperature of the color field, reached linearly over the main loop (1: the paper's
        softmax; lower values make the softmax version read as flat palette colors).
    """

    steps: int = 300
    render_size: int = 256
    lr: float = 0.5
    field_lr: float = 0.003
    weights: Weights = field(default_factory=Weights)
    rounds: int = 6
    until: float = 0.6
    min_area: float = 1.0
    min_angle: float = 10.0
    flips: bool = True
    refine_steps: int = 0
    refine_fairness: float = 0.905
    sharpen: float = 1.0


@dataclass
class SDSConfig:
    """Score-distillation settings (SD-πXL's defaults); `lowpoly.optimize.sds` uses them, the CLI flags read
    their defaults from here (no torch needed).

    guidance_scale : classifier-free guidance scale s.
    t_min, t_max, t_max_end, anneal : t ~ U[t_min, t_max(step)] as fractions of the training timesteps;
        t_max falls linearly from `t_max` to `t_max_end` over the first `anneal` share of the steps.
    weighting : 'one-minus-alpha' (w(t) = 1 − ᾱ_t) or 'constant' (w = 1).
    controlnet_scale : ControlNet conditioning scale (SD-πXL's for its depth ControlNet).
    size : longer side of the image the diffusion model sees (None: the model's native size).
    grayscale_p, hflip_p, perspective_p, perspective_scale : the augmentations; `augment` turns them off.
    negative_prompt : the unconditional text of CFG.
    grad_scale : a factor on the gradient g.
    """

    guidance_scale: float = 40.0
    t_min: float = 0.02
    t_max: float = 0.98
    t_max_end: float = 0.8
    anneal: float = 0.5
    weighting: str = "one-minus-alpha"
    controlnet_scale: float = 0.15
    size: int | None = None
    augment: bool = True
    grayscale_p: float = 0.2
    hflip_p: float = 0.5
    perspective_p: float = 0.5
    perspective_scale: float = 0.3
    negative_prompt: str = ""
    grad_scale: float = 1.0
