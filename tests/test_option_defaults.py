"""Each registered option's default has one home: the registered function's keyword (or, for alps, `AlpsConfig`,
checked in test_config), so a method's or kind's `Option` and its Python API cannot drift apart."""

import inspect

import pytest

from lowpoly.fabricate import KINDS
from lowpoly.methods import METHODS
from lowpoly.options import FROM_SIGNATURE, Option, with_default
from lowpoly.registry import Registry

# the one option whose default is a rule the help describes, not a value: the signature's None means "pick it"
DESCRIBED = {("gh98", "cell"): "2, halved until the grid has 4x the faces"}


def _entries():
    for entry in METHODS.values():
        yield entry.name, entry.fn, entry.options
    for entry in KINDS.values():
        yield entry.name, entry.run, entry.options


def test_every_option_default_is_its_functions_default():
    checked = 0
    for name, fn, options in _entries():
        parameters = inspect.signature(fn).parameters
        takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values())
        for o in options:
            assert o.default is not FROM_SIGNATURE, (name, o.flag)
            if (name, o.dest) in DESCRIBED:
                assert o.default == DESCRIBED[name, o.dest]
                assert parameters[o.dest].default is None
                continue
            if o.dest not in parameters:  # alps' settings and guidance, taken by **options
                assert takes_any, (name, o.flag)
                continue
            default = parameters[o.dest].default
            assert default is not inspect.Parameter.empty, (name, o.flag)
            assert o.default == default and type(o.default) is type(default), (name, o.flag)
            checked += 1
    assert checked >= 40  # every non-alps method and kind has its options checked here


def _registry():
    return Registry(
        "thing", lambda name, fn, summary, options: type("E", (), {"name": name, "options": options})
    )


def test_an_option_without_a_default_takes_the_functions():
    reg = _registry()

    @reg.register("t", "", options=(Option("--gap-mm", "gap_mm", float), Option("--n", "n", int, 3)))
    def run(mesh, *, gap_mm=2.5, n=7):
        return mesh

    gap, n = reg["t"].options
    assert gap == Option("--gap-mm", "gap_mm", float, 2.5)
    assert n.default == 3  # a default given explicitly is kept
    assert run(1) == 1  # the function itself is returned unchanged


@pytest.mark.parametrize(
    "fn",
    [lambda mesh, *, gap_mm: mesh, lambda mesh, **options: mesh, lambda mesh: mesh],
    ids=["no default", "only **options", "no such keyword"],
)
def test_an_option_with_no_default_anywhere_is_refused_at_registration(fn):
    reg = _registry()
    with pytest.raises(TypeError, match="option --gap-mm has no default"):
        reg.register("t", "", options=(Option("--gap-mm", "gap_mm", float),))(fn)
    assert "t" not in reg
    with pytest.raises(TypeError, match="has no default"):
        with_default(Option("--gap-mm", "gap_mm"), fn)


def test_a_batch_job_without_export_settings_writes_what_save_writes_by_default():
    from lowpoly.batching.jobs import make_jobs
    from lowpoly.batching.worker import run_job
    from lowpoly.export.svg import dumps
    from lowpoly.pipeline import stylize

    sweeps = {"method": ["delaunay"], "faces": [16], "size": [32], "palette": ["slowly"]}
    for export, seams in (({"formats": ["svg"]}, True), ({"formats": ["svg"], "seams": False}, False)):
        (job,) = make_jobs(["example:astronaut"], sweeps, export=export)
        result = run_job(job, None)
        assert result["status"] == "ok", result["error"]
        mesh = stylize("example:astronaut", **job.params)
        assert result["files"][f"{job.key}.svg"] == dumps(mesh, seams=seams)


def test_the_guidance_options_take_their_defaults_from_sds_config_and_guidance_plan():
    from lowpoly.optimize.config import SDSConfig
    from lowpoly.optimize.factory import GUIDANCE_OPTIONS, guidance_plan
    from lowpoly.optimize.sds import SDSConfig as FromSds

    assert FromSds is SDSConfig  # still importable where it was
    defaults = {o.dest: o.default for o in GUIDANCE_OPTIONS}
    assert defaults["cfg_scale"] == SDSConfig().guidance_scale
    assert defaults["controlnet_scale"] == SDSConfig().controlnet_scale
    assert defaults["sds_size"] == SDSConfig().size
    plan = inspect.signature(guidance_plan).parameters
    for dest in ("sds_weight", "image_weight"):
        assert defaults[dest] == plan[dest].default
