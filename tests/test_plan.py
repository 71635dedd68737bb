"""The color plan (lowpoly.plan): determinism, palette membership, subject/background contrast, lightness
order, user subject masks, island merging, and the alps results steered by it."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lowpoly.color.palette import parse_palette
from lowpoly.color.space import srgb_to_oklab
from lowpoly.errors import InputError
from lowpoly.plan import color_plan
from lowpoly.plan.assign import assign_colors
from lowpoly.plan.islands import merge_islands


def disc_on_ground(size=128, seed=0, color=(0.85, 0.3, 0.1), ground=(0.35, 0.55, 0.3)):
    """A colored disc on a textured (noisy, striped) ground: a clear figure."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[:size, :size]
    img = np.empty((size, size, 3), np.float32)
    img[:] = ground
    img += 0.08 * np.sin(xx / 3.0)[..., None] + 0.06 * rng.standard_normal((size, size, 1))
    disc = (yy - size / 2) ** 2 + (xx - size / 2) ** 2 < (size / 4) ** 2
    img[disc] = color
    return np.clip(img, 0, 1), disc


def striped_subject(size=128):
    """A light disc with a dark band across it on a mid-gray ground: the band must stay darker."""
    yy, xx = np.mgrid[:size, :size]
    img = np.full((size, size, 3), 0.45, np.float32)
    disc = (yy - size / 2) ** 2 + (xx - size / 2) ** 2 < (size / 3) ** 2
    img[disc] = [0.95, 0.85, 0.6]
    band = disc & (np.abs(yy - size / 2) < size / 10)
    img[band] = [0.3, 0.15, 0.1]
    return img, disc & ~band, band


@pytest.mark.parametrize("palette", ["borkfest", "eulbink", "imperial", "slowly"])
def test_subject_stands_out_from_its_ground(palette):
    img, disc = disc_on_ground()
    plan = color_plan(img, parse_palette(palette), seed=0)
    inner = np.zeros_like(disc)
    c = disc.shape[0] // 2
    inner[c - 10 : c + 10, c - 10 : c + 10] = True
    ring = ~disc
    ring[c // 4 : -c // 4, c // 4 : -c // 4] &= False  # the ground near the border, well away from the disc
    fg = np.bincount(plan.index[inner]).argmax()
    bg = np.bincount(plan.index[ring]).argmax()
    assert fg != bg
    assert (plan.subject[inner]).mean() > 0.9 and (plan.subject[ring]).mean() < 0.1


def test_plan_uses_only_palette_colors_and_is_deterministic():
    img, _ = disc_on_ground(seed=3)
    pal = parse_palette("neon-space")
    a = color_plan(img, pal, seed=5)
    b = color_plan(img, pal, seed=5)
    assert np.array_equal(a.index, b.index)
    assert a.index.min() >= 0 and a.index.max() < len(pal)
    cols = np.unique(a.rgb.reshape(-1, 3), axis=0)
    assert all(np.abs(pal.colors - c).max(axis=1).min() < 1e-6 for c in cols)


@pytest.mark.parametrize("palette", ["borkfest", "mushroom", "slowly", "sirens-at-night"])
def test_lightness_order_inside_the_subject_is_kept(palette):
    img, light, band = striped_subject()
    pal = parse_palette(palette)
    plan = color_plan(img, pal, seed=0)
    L = srgb_to_oklab(pal.colors)[:, 0]
    lit = L[np.bincount(plan.index[light]).argmax()]
    dark = L[np.bincount(plan.index[band]).argmax()]
    assert dark < lit


def test_user_subject_mask_overrides_the_estimate():
    img, disc = disc_on_ground()
    # the user says: the subject is the top-left quarter, not the disc
    mask = np.zeros(disc.shape, np.float32)
    mask[:48, :48] = 1.0
    plan = color_plan(img, parse_palette("borkfest"), subject=mask, seed=0)
    assert plan.subject[:48, :48].all()
    assert not plan.subject[64, 64]
    gray = np.full(disc.shape, 0.5, np.float32)  # all gray: the estimate decides
    auto = color_plan(img, parse_palette("borkfest"), seed=0)
    assert np.array_equal(
        color_plan(img, parse_palette("borkfest"), subject=gray, seed=0).subject, auto.subject
    )


@pytest.mark.parametrize("bad", [-0.1, 1.5, "high", True, float("nan")])
def test_bad_detail_is_refused(bad):
    img, _ = disc_on_ground(size=48)
    with pytest.raises(InputError, match="detail"):
        color_plan(img, parse_palette("borkfest"), detail=bad)


def test_more_detail_gives_more_regions():
    img = np.random.default_rng(0).random((8, 8, 3)).astype(np.float32)
    img = np.kron(img, np.ones((16, 16, 1), np.float32))
    pal = parse_palette("auto:12", img)
    n = [len(np.unique(color_plan(img, pal, detail=d, seed=0).index)) for d in (0.0, 1.0)]
    assert n[0] < n[1]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    k=st.integers(1, 6),
    p=st.integers(1, 8),
    seed=st.integers(0, 1000),
)
def test_assignment_is_a_local_minimum(k, p, seed):
    """No single region can change its color and lower the energy (ICM's fixed point), and indices are valid."""
    from lowpoly.plan.assign import energy_terms, total_energy

    rng = np.random.default_rng(seed)
    means = np.column_stack([rng.random(k), 0.2 * rng.random((k, 2)) - 0.1])
    area = rng.random(k) + 0.05
    border = rng.random((k, k)) * (rng.random((k, k)) < 0.5)
    border = border + border.T
    np.fill_diagonal(border, 0)
    is_bg = rng.random(k) < 0.3
    pal = np.column_stack([rng.random(p), 0.2 * rng.random((p, 2)) - 0.1])
    lab = assign_colors(means, area, border, is_bg, pal, restarts=4, seed=seed)
    assert lab.shape == (k,) and lab.min() >= 0 and lab.max() < p
    unary, pair = energy_terms(means, area, border, is_bg, pal)
    e = total_energy(lab, unary, pair)
    for i in range(k):
        for c in range(p):
            alt = lab.copy()
            alt[i] = c
            assert total_energy(alt, unary, pair) >= e - 1e-9


def test_merge_islands_leaves_no_unkept_one_face_island():
    from lowpoly.mesh import Mesh
    from lowpoly.triangulate import delaunay

    rng = np.random.default_rng(1)
    pts = np.concatenate([[[0, 0], [64, 0], [0, 64], [64, 64]], rng.random((60, 2)) * 62 + 1])
    m = Mesh(pts, delaunay(pts), 64, 64)
    idx = rng.integers(0, 3, m.n_faces)
    keep = np.zeros(m.n_faces, bool)
    keep[:3] = True
    out = merge_islands(m, idx, keep=keep, passes=10)
    a, b = m.face_adjacency.T
    same = np.zeros(m.n_faces, int)
    np.add.at(same, a, out[a] == out[b])
    np.add.at(same, b, out[a] == out[b])
    assert ((same > 0) | keep).all()
    assert np.array_equal(out[keep], idx[keep])


def test_alps_with_plan_is_valid_exact_and_palette_only(tmp_path):
    from lowpoly import stylize

    img, disc = disc_on_ground(size=96)
    out = tmp_path / "plan.png"
    for colors in ("argmax", "softmax"):
        m = stylize(
            img,
            method="alps",
            faces=96,
            palette="borkfest",
            colors=colors,
            steps=30,
            refine_steps=10,
            seed=2,
            plan_out=str(out),
        )
        m.validate()
        assert m.n_faces == 96
        assert m.fairness.mean() > 0.8 and np.degrees(m.angles.min()) >= 10 - 1e-6
        if colors == "argmax":
            assert set(np.unique(m.palette_index)) <= set(range(len(m.palette)))
            assert np.abs(m.palette.colors[m.palette_index] - m.colors).max() < 1e-9
    assert out.exists()


@pytest.mark.parametrize("method", ["delaunay", "thinning"])
def test_plan_colors_for_any_method(method, tmp_path):
    from lowpoly import stylize

    img, disc = disc_on_ground(size=96)
    m = stylize(
        img,
        method=method,
        faces=120,
        palette="borkfest",
        colors="plan",
        seed=1,
        plan_out=str(tmp_path / "p.png"),
    )
    m.validate()
    assert m.n_faces == 120 and (tmp_path / "p.png").exists()
    assert np.abs(m.palette.colors[m.palette_index] - m.colors).max() < 1e-9
    # the faces over the disc's centre and those over the ground's corners differ in color
    c = m.centroids
    centre = np.hypot(c[:, 0] - 48, c[:, 1] - 48) < 12
    corner = (np.minimum(c[:, 0], 96 - c[:, 0]) < 12) & (np.minimum(c[:, 1], 96 - c[:, 1]) < 12)
    assert np.bincount(m.palette_index[centre]).argmax() != np.bincount(m.palette_index[corner]).argmax()


def test_plan_out_without_a_palette_is_refused(tmp_path):
    from lowpoly import stylize

    img, _ = disc_on_ground(size=48)
    with pytest.raises(InputError, match="plan"):
        stylize(img, method="delaunay", faces=40, plan_out=str(tmp_path / "p.png"))
    assert not (tmp_path / "p.png").exists()


def test_cli_plan_flags(capsys, tmp_path):
    from PIL import Image

    from lowpoly.cli import main

    img, disc = disc_on_ground(size=64)
    src = tmp_path / "in.png"
    Image.fromarray((img * 255).astype(np.uint8)).save(src)
    mask = tmp_path / "mask.png"
    Image.fromarray(np.where(disc, 255, 0).astype(np.uint8)).save(mask)
    out, plan = tmp_path / "out.svg", tmp_path / "plan.png"
    argv = ["stylize", src, "-o", out, "--method", "thinning", "--colors", "plan", "--faces", "60"]
    rc = main([str(a) for a in [*argv, "--palette", "borkfest", "--subject", mask, "--plan-out", plan, "-q"]])
    assert rc == 0 and out.exists() and plan.exists()
    got = np.asarray(Image.open(plan).convert("RGB")) / 255.0
    pal = parse_palette("borkfest").colors
    assert (
        np.abs(got.reshape(-1, 1, 3) - pal[None]).max(axis=2).min(axis=1).max() < 0.01
    )  # palette colors only
    for bad in ("--detail", "--subject"):
        value = "2" if bad == "--detail" else str(tmp_path / "missing.png")
        o = tmp_path / "bad.svg"
        try:
            rc = main([str(a) for a in [*argv[:3], o, *argv[4:], "--palette", "borkfest", bad, value, "-q"]])
        except SystemExit as e:
            rc = e.code
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and "Traceback" not in err[0], err
        assert not o.exists()


def eared_disc(size=256, seed=0):
    """A disc with two pointed ears, on a textured ground: the ears are what a coarse estimate rounds off.
    Their tips stand 0.15 of the radius (under the refinement's band) outside the disc."""
    img, disc = disc_on_ground(size=size, seed=seed)
    yy, xx = np.mgrid[:size, :size].astype(np.float64)
    c, r = size / 2, size / 4
    ears = np.zeros_like(disc)
    for a in np.radians([-35.0, 35.0]):
        u = np.array([np.sin(a), -np.cos(a)])  # from the centre towards the tip
        along = (xx - c) * u[0] + (yy - c) * u[1]
        across = np.abs(-(xx - c) * u[1] + (yy - c) * u[0])
        ears |= (along > 0.85 * r) & (along < 1.15 * r) & (across < 0.12 * r * (1.15 * r - along) / (0.3 * r))
    ears &= ~disc
    img[ears] = img[size // 2, size // 2]
    return img, disc, ears


def test_the_silhouette_is_redrawn_along_the_photo():
    from lowpoly.plan.subject import refine_silhouette

    img, disc, ears = eared_disc()
    mask = refine_silhouette(img, disc, seed=0)  # the coarse mask: the disc alone, no ears
    ground = ~(disc | ears)
    assert mask[ears].mean() > 0.8
    assert mask[disc].mean() > 0.98 and mask[ground].mean() < 0.01
    assert np.array_equal(mask, refine_silhouette(img, disc, seed=0))


def test_the_region_smoothing_keeps_the_silhouette():
    from lowpoly.plan.regions import mode_filter

    rng = np.random.default_rng(1)
    subject = np.zeros((40, 40), bool)
    subject[10:30, 10:30] = True
    subject[2:10, 18:20] = True  # a thin ear that a 5 × 5 majority would erase
    labels = np.where(subject, 1 + (rng.random(subject.shape) < 0.3), 0)
    is_bg = np.array([True, False, False])
    out = mode_filter(labels, 3, 2, allowed=subject[None] != is_bg[:, None, None])
    assert np.array_equal(is_bg[out], ~subject)
    assert not np.array_equal(is_bg[mode_filter(labels, 3, 2)], ~subject)  # without it the ear goes


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**16),
    w=st.integers(8, 80),
    h=st.integers(8, 80),
    cover=st.floats(0.0, 1.0),
)
def test_any_refined_silhouette_is_a_mask_without_new_holes(seed, w, h, cover):
    import cv2

    from lowpoly.plan.subject import refine_silhouette

    rng = np.random.default_rng(seed)
    img = rng.random((h, w, 3)).astype(np.float32)
    coarse = cv2.GaussianBlur(rng.random((h, w)), (0, 0), 3) < np.quantile(rng.random((h, w)), cover)
    out = refine_silhouette(img, coarse, seed=seed)
    assert out.shape == (h, w) and out.dtype == bool
    assert np.array_equal(out, refine_silhouette(img, coarse, seed=seed))
    # every background pixel it gives joins the coarse background: no hole opens inside the figure
    if (~out).any():
        _, comp = cv2.connectedComponents((~out).astype(np.uint8), connectivity=4)
        assert set(np.unique(comp[~out])) <= set(np.unique(comp[(~out) & ~coarse]))
