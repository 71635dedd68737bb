"""ALPS' settings: `AlpsConfig`, the one place where `lowpoly.methods.alps.alps`, its command-line options
and the optimizer's settings it passes on take their defaults from (no torch import, so registering the
method stays light).

Examples
--------
>>> cfg = AlpsConfig(steps=40, grid=True)
>>> cfg.steps, cfg.fairness, cfg.optimizer(min_area=1.0, refine_steps=0).steps
(40, 0.02, 40)
>>> AlpsConfig(steps=-1).check((64, 64, 3), 100)
Traceback (most recent call last):
...
lowpoly.errors.InputError: `steps` must be a whole number >= 0, got -1
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

from ..errors import InputError
from ..optimize.config import OptimizeConfig, Weights
from ..plan import DETAIL

SHARPEN = 0.3  # final softmax temperature: the softmax version reads as flat palette colors, as ALPS' do
# the faces' area floor: 1 px² on an image of REFERENCE_SIZE px on its longer side, scaled with the area,
# never under MIN_AREA px²
REFERENCE_SIZE = 512.0
MIN_AREA = 0.5
ANGLE_TOL = 1e-6  # degrees: a face at min_angle up to rounding does not count as under it


@dataclass(frozen=True)
class AlpsConfig:
    """The settings of an ALPS run (`lowpoly.methods.alps.alps` documents them; the CLI's flags default to
    these values).

    Structural modes: at most one of `symmetry`, `grid`, `circle`. `density` is None (saliency, or the
    plan's), an image path or an (H, W) array; `plan` True (make one from `detail` and `subject`), a
    `lowpoly.plan.Plan` or False (the paper's palette-mapped photo)."""

    steps: int = 250
    refine_steps: int = 100
    symmetry: bool = False
    grid: bool = False
    circle: bool = False
    density: object = None
    gamma: float = 1.0
    ratio: float = 3.0  # the initial mesh has this many times more faces than asked (Sec. 3.1)
    render_size: int = OptimizeConfig.render_size
    fairness: float = Weights.fairness
    min_angle: float = OptimizeConfig.min_angle
    device: str = "cpu"
    plan: object = True
    detail: float = DETAIL
    sharpen: float = SHARPEN
    subject: object = None

    @classmethod
    def of(cls, config: AlpsConfig | None = None, **settings) -> AlpsConfig:
        """`config` (default: the defaults) with the `settings` given as keywords; ``fairness=None`` is the
        default weight. An unknown keyword is a TypeError, as for any function."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(settings) - names)
        if unknown:
            raise TypeError(f"alps() got an unexpected keyword argument {unknown[0]!r}")
        if settings.get("fairness", 0) is None:
            del settings["fairness"]
        return replace(config or cls(), **settings)

    def check(self, shape: tuple[int, ...], faces: int) -> None:
        """InputError unless these settings can serve an image of `shape` (H, W, ...) with `faces` faces."""
        if sum(map(bool, (self.symmetry, self.grid, self.circle))) > 1:
            raise InputError("choose at most one of `symmetry`, `grid` and `circle`")
        h, w = shape[:2]
        if self.symmetry and (w < 16 or h < 8):  # each half gets a mesh of its own
            raise InputError(f"`symmetry` needs an image of at least 16 x 8 pixels, got {w} x {h}")
        if self.symmetry and (
            faces % 2 or faces < 4
        ):  # each face has a mirror twin, each half tiles its half
            raise InputError(
                f"`symmetry` needs an even face count of at least 4 (each face has a mirror twin), got {faces}"
            )
        for name in ("steps", "refine_steps"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 0:
                raise InputError(f"`{name}` must be a whole number >= 0, got {value!r}")

    def min_area(self, width: int, height: int) -> float:
        """The faces' area floor (px²) on a `width` × `height` image: the line search's, the simplifier's."""
        return max(MIN_AREA, 1.0 * (max(width, height) / REFERENCE_SIZE) ** 2)

    def optimizer(self, min_area: float, refine_steps: int) -> OptimizeConfig:
        """The optimizer's settings of this run (`refine_steps`: 0 when no argmax version is wanted)."""
        return OptimizeConfig(
            steps=self.steps,
            render_size=self.render_size,
            weights=Weights(fairness=self.fairness),
            min_area=min_area,
            min_angle=self.min_angle,
            refine_steps=refine_steps,
            sharpen=self.sharpen,
        )
