"""The one `Registry` behind methods and fabrication kinds, and the head and coloring tail it owns."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lowpoly.color.faces import color_mesh
from lowpoly.color.palette import parse_palette
from lowpoly.errors import InputError
from lowpoly.fabricate import KINDS, get_kind
from lowpoly.methods import METHODS, Coloring, get_method
from lowpoly.methods.delaunay import delaunay_mesh
from lowpoly.methods.registry import register
from lowpoly.options import Option
from lowpoly.registry import Registry


def test_unknown_names_are_refused_with_the_known_ones():
    with pytest.raises(InputError, match="unknown method 'nope': choose one of alps, artistic, delaunay"):
        get_method("nope")
    with pytest.raises(InputError, match="choose one of mosaic, stencil, patchwork, embroidery, crochet"):
        get_kind("nope")


def test_order_puts_the_named_entries_first_whenever_they_register():
    reg = Registry(
        "thing", lambda name, fn, summary, options: type("E", (), {"name": name})(), order=("b", "a")
    )
    for name in ("c", "a", "b"):
        reg.register(name, "")(lambda: None)
    assert list(reg) == ["b", "a", "c"]


def test_methods_and_kinds_share_the_option_type():
    for entry in [*METHODS.values(), *KINDS.values()]:
        assert all(isinstance(o, Option) for o in entry.options), entry.name


def test_a_mesh_builder_gets_the_registry_coloring_tail():
    img = np.random.default_rng(1).random((40, 48, 3)).astype(np.float32)
    pal = parse_palette("slowly")
    m = METHODS["delaunay"]
    assert m.builds_mesh
    got = m.run(img, 60, palette=pal, colors="softmax", rng=np.random.default_rng(5))
    want = color_mesh(delaunay_mesh(img, 60, np.random.default_rng(5)), img, "mean", pal, "softmax")
    assert np.array_equal(got.vertices, want.vertices) and np.array_equal(got.colors, want.colors)


def test_a_full_method_gets_the_coloring_with_its_default_statistic():
    seen = {}
    try:

        @register("_probe", "test only")
        def run(image, faces, coloring, rng, progress, **options):
            seen.update(coloring=coloring, rng=rng, progress=progress, options=options)
            return "mesh"

        assert run(np.zeros((4, 4, 3)), 2, rng=7, size=3) == "mesh"  # the module name is the shared head
        assert seen == {
            "coloring": Coloring(None, "argmax", "mean"),
            "rng": 7,
            "progress": False,
            "options": {"size": 3},
        }
    finally:
        METHODS.pop("_probe", None)


def test_fabricate_does_not_import_the_method_registry():
    code = "import sys, lowpoly.fabricate; print('lowpoly.methods.registry' in sys.modules)"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1] / "src")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    assert out.stdout.strip() == "False"
