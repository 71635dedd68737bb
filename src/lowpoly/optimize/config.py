"""The optimizer's settings, without torch (a method's options and the CLI read their defaults from here
without loading it): `Weights` of the loss terms (Eq. 5) and `OptimizeConfig` for
`lowpoly.optimize.optimizer.optimize`.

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
