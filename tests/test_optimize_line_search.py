"""The no-inversion line search (Eq. 6–7): no step, however adversarial, may break the mesh."""

import math

import numpy as np
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from lowpoly.mesh import Mesh
from lowpoly.optimize.line_search import face_areas, min_angles, safe_step
from lowpoly.optimize.state import State
from lowpoly.sampling import border_points
from lowpoly.triangulate import delaunay


def _mesh(seed, n=30, size=40.0):
    rng = np.random.default_rng(seed)
    pts = np.concatenate([border_points(size, size, 16), rng.uniform(3, size - 3, (n, 2))])
    return Mesh(pts, delaunay(pts), size, size)


def test_accepts_a_harmless_step_unchanged():
    m = _mesh(0)
    v = torch.tensor(m.vertices)
    new = v + 1e-4
    st_ = State(m, None, "cpu", False)
    new = st_.project(v, new)
    out = safe_step(v, new, torch.tensor(m.faces), 0.0, 0.0)
    assert torch.equal(out, new)


def test_a_single_inverting_vertex_is_held_and_the_rest_move():
    m = _mesh(1)
    v = torch.tensor(m.vertices)
    f = torch.tensor(m.faces)
    inner = np.setdiff1d(np.arange(m.n_vertices), m.boundary_vertices)
    new = v.clone()
    new[inner, 0] += 0.01
    new[inner[0]] += 100.0  # far outside its one-ring
    new[inner[0]] = new[inner[0]].clamp(0, 40)
    out = safe_step(v, new, f, 0.1, 0.0)
    assert bool((face_areas(out, f) > 0).all())
    moved = (out - v).abs().sum(1) > 0
    assert int(moved.sum()) >= len(inner) - 8  # the others still take (some of) their step


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    scale=st.floats(0.1, 50.0),
    min_area=st.floats(0.0, 2.0),
    min_angle=st.floats(0.0, 20.0),
)
def test_random_adversarial_steps_keep_the_mesh_valid(seed, scale, min_area, min_angle):
    m = _mesh(seed % 7)
    f = torch.tensor(m.faces)
    state = State(m, None, "cpu", False)
    v = torch.tensor(m.vertices)
    rng = np.random.default_rng(seed)
    thr_angle = math.radians(min_angle)
    for _ in range(5):
        prev = v
        new = state.project(prev, prev + torch.tensor(rng.standard_normal(prev.shape) * scale))
        v = safe_step(prev, new, f, min_area, thr_angle)
        mesh = m.replace(vertices=v.numpy())
        mesh.validate()
        a_prev, a = face_areas(prev, f), face_areas(v, f)
        assert bool((a >= torch.minimum(a_prev, torch.full_like(a, min_area))).all())
        ang_prev, ang = min_angles(prev, f), min_angles(v, f)
        assert bool((ang >= torch.minimum(ang_prev, torch.full_like(ang, thr_angle))).all())


def test_thresholds_hold_faces_that_would_shrink():
    m = _mesh(3)
    f = torch.tensor(m.faces)
    v = torch.tensor(m.vertices)
    centre = v.mean(0)
    new = State(m, None, "cpu", False).project(v, centre + (v - centre) * 0.9)  # pull everything inward
    out = safe_step(v, new, f, 4.0, 0.0)
    a = face_areas(out, f)
    assert bool((a >= torch.clamp(face_areas(v, f), max=4.0)).all())
    assert (out - v).abs().max() > 0  # some of the step was taken
