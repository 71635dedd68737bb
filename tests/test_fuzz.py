"""A bounded, hypothesis-driven version of the fuzz campaign (`benchmarks/fuzz.py`): any image, face count,
palette, color mode, method and options ends in a valid result with exactly F faces (argmax colors on the
palette) or an `InputError` with a one-line message — never another exception."""

import sys
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.fuzz import check_result, make_image  # noqa: E402

import lowpoly  # noqa: E402

FAST = ("delaunay", "thinning", "gh98", "lawonn", "artistic")


@st.composite
def cases(draw, methods=FAST):
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    w, h = draw(st.integers(1, 40)), draw(st.integers(1, 40))
    image, _ = make_image(rng, w, h)
    method = draw(st.sampled_from(methods))
    faces = draw(
        st.one_of(st.integers(-1, 2 * w * h + 2), st.integers(2, min(2 * w * h, 200) if w * h else 2))
    )
    palette = draw(
        st.one_of(
            st.none(),
            st.sampled_from(["borkfest", "gameboy", "black-white", "auto:1", "auto:5"]),
            st.lists(st.integers(0, 0xFFFFFF), min_size=1, max_size=12).map(
                lambda cs: ",".join(f"#{c:06x}" for c in cs)
            ),
        )
    )
    colors = draw(st.sampled_from([None, "argmax", "softmax", "mean"]))
    opts = {}
    if method == "lawonn":
        opts["iterations"] = draw(st.integers(0, 4))
    elif method == "artistic":
        opts["iterations"] = draw(st.integers(0, 4))
        opts["eta"] = draw(st.sampled_from([0.02, 0.1, 0.5]))
    elif method == "thinning":
        opts["n_superpixels"] = draw(st.integers(4, 300))
    elif method == "gh98":
        opts["cell"] = draw(st.sampled_from([1.0, 2.0, 4.0]))
    elif method == "alps":
        opts["steps"] = draw(st.integers(0, 2))
        opts["refine_steps"] = 0
        mode = draw(st.sampled_from([None, "symmetry", "grid", "circle"]))
        if mode:
            opts[mode] = True
    return dict(
        image=image, method=method, faces=faces, palette=palette, colors=colors, seed=seed % 1000, **opts
    )


def _check(case):
    try:
        mesh = lowpoly.stylize(**case, size=64)
    except lowpoly.InputError as e:
        assert str(e) and "\n" not in str(e)
        return
    assert check_result(mesh, case["faces"], case["colors"]) == []


@settings(
    max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large]
)
@given(cases())
def test_any_input_gives_a_valid_mesh_or_a_clear_refusal(case):
    _check(case)


@settings(
    max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large]
)
@given(cases(methods=("alps",)))
def test_alps_any_input_gives_a_valid_mesh_or_a_clear_refusal(case):
    _check(case)
