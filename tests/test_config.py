"""Settings written once: `AlpsConfig` behind `alps()` and its CLI options, `OptimizeConfig` behind
`optimize()`, the shared face count and working size behind every entry point."""

import dataclasses
import inspect

import numpy as np
import pytest

from lowpoly.color.palette import parse_palette
from lowpoly.errors import InputError
from lowpoly.methods import get_method
from lowpoly.methods.alps_config import AlpsConfig
from lowpoly.optimize.config import OptimizeConfig, Weights
from lowpoly.options import DEFAULT_FACES, DEFAULT_SIZE


def test_alps_options_default_to_the_config():
    fields = {f.name for f in dataclasses.fields(AlpsConfig)}
    own = [o for o in get_method("alps").options if o.dest in fields]
    assert {o.dest for o in own} >= {
        "steps",
        "refine_steps",
        "symmetry",
        "grid",
        "circle",
        "fairness",
        "plan",
    }
    cfg = AlpsConfig()
    for o in own:
        assert o.default == getattr(cfg, o.dest), o.flag
    # the shared ones come from the optimizer's settings, not a copy of them
    assert cfg.fairness == Weights().fairness
    assert (cfg.render_size, cfg.min_angle) == (OptimizeConfig().render_size, OptimizeConfig().min_angle)


def test_alps_config_is_frozen_checked_and_passed_on():
    cfg = AlpsConfig.of(
        steps=7, fairness=None
    )  # None: the default weight, as alps(fairness=None) always took
    assert (cfg.steps, cfg.fairness) == (7, Weights().fairness)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.steps = 3
    with pytest.raises(TypeError, match="unexpected keyword argument 'stepz'"):
        AlpsConfig.of(stepz=3)
    opt = AlpsConfig(steps=9, fairness=0.5, sharpen=0.7).optimizer(min_area=2.0, refine_steps=4)
    assert (opt.steps, opt.weights.fairness, opt.sharpen, opt.min_area, opt.refine_steps) == (
        9,
        0.5,
        0.7,
        2.0,
        4,
    )
    for bad, msg in (
        (dict(grid=True, circle=True), "at most one of `symmetry`, `grid` and `circle`"),
        (dict(steps=-1), "`steps` must be a whole number >= 0"),
        (dict(refine_steps=1.5), "`refine_steps` must be a whole number >= 0"),
        (dict(symmetry=True), "even face count"),
    ):
        with pytest.raises(InputError, match=msg):
            AlpsConfig(**bad).check((64, 64, 3), 41)
    with pytest.raises(InputError, match="at least 16 x 8 pixels, got 12 x 40"):
        AlpsConfig(symmetry=True).check((40, 12, 3), 40)
    # the area floor: 1 px² at 512 px, scaled with the area, never under 0.5 px²
    assert AlpsConfig().min_area(512, 300) == 1.0 and AlpsConfig().min_area(1024, 10) == 4.0
    assert AlpsConfig().min_area(64, 64) == 0.5


def test_alps_config_and_keywords_give_the_same_mesh():
    from lowpoly.methods.alps import alps

    img = np.random.default_rng(0).random((40, 40, 3)).astype(np.float32)
    pal = parse_palette("slowly")
    kw = dict(palette=pal, plan=False, refine_steps=2)
    a = alps(img, 32, steps=3, grid=True, rng=np.random.default_rng(1), **kw)
    b = alps(img, 32, config=AlpsConfig(steps=3, grid=True), rng=np.random.default_rng(1), **kw)
    c = alps(img, 32, config=AlpsConfig(steps=50), steps=3, grid=True, rng=np.random.default_rng(1), **kw)
    for m in (b, c):  # a keyword overrides the config's field
        assert np.array_equal(m.vertices, a.vertices) and np.array_equal(m.palette_index, a.palette_index)
    assert a.meta["alps"]["steps"] == 3


def test_optimize_config_and_keywords_give_the_same_result():
    import torch

    from lowpoly.optimize.color_field import ColorField
    from lowpoly.optimize.guidance import ImageGuidance
    from lowpoly.optimize.modes import grid_mesh
    from lowpoly.optimize.optimizer import optimize

    target = torch.zeros(32, 32, 3)
    target[:, 16:] = 1

    def run(**kw):
        field = ColorField(torch.tensor([[0.0, 0, 0], [1.0, 1, 1]]), seed=0)
        return optimize(grid_mesh(32, 32, 32), ImageGuidance(target), field, faces=32, **kw)

    a = run(steps=4, render_size=32, lr=0.3)
    b = run(config=OptimizeConfig(steps=4, render_size=32, lr=0.3))
    assert np.array_equal(a.mesh.vertices, b.mesh.vertices) and len(a.history) == len(b.history) == 4
    with pytest.raises(TypeError):
        run(stepz=4)


def test_one_default_face_count_and_working_size_everywhere():
    from lowpoly import pipeline
    from lowpoly.batching.jobs import DEFAULTS
    from lowpoly.cli import build_parser
    from lowpoly.compare import compare
    from lowpoly.serve.limits import Limits

    sig = inspect.signature(pipeline.stylize).parameters
    assert (sig["faces"].default, sig["size"].default) == (DEFAULT_FACES, DEFAULT_SIZE)
    sig = inspect.signature(compare).parameters
    assert (sig["faces"].default, sig["size"].default) == (DEFAULT_FACES, DEFAULT_SIZE)
    assert DEFAULTS["size"] == DEFAULT_SIZE and Limits().work_size == DEFAULT_SIZE
    args = build_parser().parse_args(["compare", "x.png", "-o", "s.png"])
    assert (args.faces, args.size) == (DEFAULT_FACES, DEFAULT_SIZE)
    assert build_parser().parse_args(["stylize", "x.png", "-o", "x.svg"]).size == DEFAULT_SIZE


def test_cli_flags_of_the_api_parameters():
    from lowpoly._flags import to_flags

    assert to_flags("use `formats` with any of svg") == "use --format with any of svg"
    assert to_flags("`plan` is an option of `method` alps") == "--no-plan is an option of --method alps"
    assert to_flags("`flips` must be delaunay or energy") == "--flips must be delaunay or energy"
    assert to_flags("`guidance_kind` sds needs `sds_size`") == "--guidance sds needs --sds-size"
