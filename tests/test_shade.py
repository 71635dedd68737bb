"""Faceted shading (`lowpoly.plan.shade`): tones of a part's hue family by the photo's lightness, never across
the silhouette, palette-only."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lowpoly.color.palette import parse_palette
from lowpoly.mesh import Mesh
from lowpoly.plan.shade import ramp_of, shade
from lowpoly.triangulate import delaunay


def grid_mesh(n=8, size=64):
    t = np.linspace(0, size, n + 1)
    pts = np.stack(np.meshgrid(t, t), -1).reshape(-1, 2)
    return Mesh(pts, delaunay(pts), size, size)


def oranges():
    # dark orange, orange, light orange (one hue family), a blue and a white
    return parse_palette("#7a3010,#c8642a,#f4a860,#2050c0,#ffffff")


def test_ramp_stays_in_the_hue_family():
    pal = oranges()
    ramp = ramp_of(pal.oklab)
    assert ramp[1].tolist() == [0, 2]  # orange: darker and lighter orange
    assert ramp[3].tolist() == [-1, -1]  # the blue has no tones of its own hue
    for c, (dn, up) in enumerate(ramp):
        if dn >= 0:
            assert pal.oklab[dn, 0] < pal.oklab[c, 0]
        if up >= 0:
            assert pal.oklab[up, 0] > pal.oklab[c, 0]


def lit_from_left(size=64):
    """An orange square lit from the left (light → dark), on a blue ground."""
    img = np.zeros((size, size, 3), np.float32)
    img[:] = [0.15, 0.3, 0.75]
    xx = np.arange(size)[None, :, None]
    shade_ = 1.25 - 0.9 * xx / size
    img[8:56, 8:56] = np.clip(np.array([0.8, 0.4, 0.15]) * shade_, 0, 1)[0, 8:56]
    return img


def test_shading_follows_the_light_and_keeps_the_divide():
    m = grid_mesh()
    pal = oranges()
    img = lit_from_left()
    c = m.vertices[m.faces].mean(axis=1)
    subject = (c[:, 0] > 8) & (c[:, 0] < 56) & (c[:, 1] > 8) & (c[:, 1] < 56)
    base = np.where(subject, 1, 3)  # the plan: orange part on a blue ground
    out = shade(m, base, img, pal.oklab, subject)
    assert out.shape == base.shape and set(np.unique(out)) <= set(range(len(pal)))
    assert np.array_equal(out[~subject], base[~subject])  # the flat ground has nothing to shade
    assert set(np.unique(out[subject])) <= {0, 1, 2}  # tones of the orange only, never the ground's blue
    left, right = subject & (c[:, 0] < 24), subject & (c[:, 0] > 40)
    assert (out[left] == 2).mean() > 0.5 and (out[right] == 0).mean() > 0.5  # lit side light, shade dark


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**16), n_colors=st.integers(2, 9))
def test_shading_is_palette_only_and_respects_kept_faces(seed, n_colors):
    rng = np.random.default_rng(seed)
    m = grid_mesh(6, 48)
    hexes = ("#" + "".join(f"{v:02x}" for v in rng.integers(0, 256, 3)) for _ in range(n_colors))
    pal = parse_palette(",".join(hexes))
    img = rng.random((48, 48, 3)).astype(np.float32)
    base = rng.integers(0, len(pal), m.n_faces)
    subject = rng.random(m.n_faces) < 0.5
    keep = rng.random(m.n_faces) < 0.3
    out = shade(m, base, img, pal.oklab, subject, keep=keep)
    assert out.dtype.kind == "i" and ((out >= 0) & (out < len(pal))).all()
    assert np.array_equal(out[keep], base[keep])
    # a changed face took a tone of its own color's ramp
    ramp = ramp_of(pal.oklab)
    changed = out != base
    assert ((out[changed] == ramp[base[changed], 0]) | (out[changed] == ramp[base[changed], 1])).all()


def test_the_finishing_is_flat_unless_shading_is_asked():
    """`Plan.finished_index` keeps the plan's flat colors (the judged default); `shading=True` adds the
    facets, the lit side of the orange square lighter and the shaded side darker."""
    from lowpoly.plan import color_plan

    pal, img, m = oranges(), lit_from_left(), grid_mesh()
    plan = color_plan(img, pal, seed=0)
    flat = plan.finished_index(m, img)
    faceted = plan.finished_index(m, img, shading=True)
    assert set(np.unique(flat)) <= set(np.unique(plan.face_index(m)))
    c = m.vertices[m.faces].mean(axis=1)
    square = (c[:, 0] > 12) & (c[:, 0] < 52) & (c[:, 1] > 12) & (c[:, 1] < 52)
    assert len(np.unique(flat[square])) < len(np.unique(faceted[square]))
