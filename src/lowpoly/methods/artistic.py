"""Method `artistic`: Gai & Wang, "Artistic Low Poly rendering for images", The Visual Computer 2016.

The pipeline of the paper (Fig. 3), one stage per module:

1. feature edges, Sec. 4.1 — Edge Drawing (EDPF) chains → modified Douglas–Peucker → constrained points and
   segments, corners included (`lowpoly.sampling.edges`);
2. saliency sampling, Sec. 4.2 — the N − N_c free points split λ : (1 − λ) between the salient region and the
   background (Eq. for N_s, N_b), N = ⌊L_w/L_i⌋·⌊L_h/L_i⌋ by default;
3. feature flow field, Sec. 4.3 — lanes of width m = L_i/2 on the exact distance to the edges
   (`lowpoly.sampling.flow`);
4. weighted CVT, Sec. 4.4 — 10 Lloyd iterations with w = F(x)/255, constrained points fixed, border points
   sliding along their side (`lowpoly.sampling.cvt`);
5. constrained Delaunay triangulation, Sec. 4.5 (`lowpoly.triangulate.delaunay`, pythoncdt);
6. color, Sec. 4.6 — the 40–60 % lightness band, lightness noise and a saturation boost, then the palette.

Where the paper is silent or we differ (see docs/artistic.md): saliency is Hou et al.'s image signature
(the paper's Cheng et al. 2013 needs a graph segmentation we don't ship), thresholded by Otsu into the
salient region; the CVT weight also carries a density factor ρ so relaxation keeps the λ split instead of
evening it out (point density under a CVT goes as ρ^½); constraints fit a face budget so that `faces` is
exact: a triangulation of n points with h on the border has F = 2n − h − 2 faces whatever its constraints.

Examples
--------
>>> import numpy as np
>>> from lowpoly.methods.artistic import artistic_mesh
>>> img = np.zeros((96, 128, 3), np.float32); img[20:70, 30:90] = (0.9, 0.3, 0.2)
>>> m, parts = artistic_mesh(img, 300, np.random.default_rng(0))
>>> m.n_faces, m.is_valid(), len(parts.constraints.segments) > 0
(300, True, True)
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.spatial import cKDTree

from ..color.band import band_colors
from ..color.faces import apply_palette, face_colors
from ..color.space import lab_to_srgb, srgb_to_lab
from ..errors import InputError
from ..image import resize
from ..mesh import Mesh
from ..options import DEFAULT_FACES
from ..sampling import border_count, border_points, image_signature
from ..sampling.cvt import BOTTOM, FIXED, FREE, LEFT, RIGHT, TOP, relax
from ..sampling.edges import Constraints, constrained_edges, edge_chains, simplify_all
from ..sampling.flow import edge_distance, flow_field
from ..triangulate import delaunay
from .registry import Option, register

log = logging.getLogger(__name__)

GEOMETRY_MAX_SIDE = 2048  # the mesh is built at most this large; colors are read at full working size


@dataclass
class Parts:
    """What `artistic_mesh` computed on the way (for figures, tests and benchmarks)."""

    constraints: Constraints
    distance: np.ndarray  # D(x), px
    flow: np.ndarray  # F(x) in [0, 255]
    salient: np.ndarray  # bool mask of the salient region
    kind: np.ndarray  # per mesh vertex: FIXED / FREE / side
    n_salient: int = 0  # free points drawn in the salient region
    n_background: int = 0
    resampled: int = 0  # free points moved off near-collisions after the CVT
    constraints_dropped: int = 0  # constraint segments left out of the triangulation (CDT failure fallback)
    timings: dict = field(default_factory=dict)


def interval(width: float, height: float, eta: float = 0.02) -> float:
    """The sampling interval L_i = η (L_w + L_h) of Sec. 4.1."""
    return float(eta) * (float(width) + float(height))


def default_points(width: float, height: float, eta: float = 0.02) -> int:
    """The paper's default sample count N = ⌊L_w/L_i⌋ · ⌊L_h/L_i⌋ (Sec. 4.2)."""
    li = interval(width, height, eta)
    return int(np.floor(width / li + 1e-9) * np.floor(height / li + 1e-9))


def salient_region(image: np.ndarray, blur: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """(saliency map, salient mask): Hou et al. 2012 image signature, thresholded by Otsu's method.

    `blur` is the Gaussian σ as a share of the 64 px thumbnail: Hou et al.'s 0.045 predicts eye fixations;
    a wider blur joins them into object regions, which is what the λ split needs."""
    from skimage.filters import threshold_otsu

    sal = image_signature(image, 64, blur)
    if float(sal.max()) <= float(sal.min()):
        return sal, np.zeros(sal.shape, bool)
    return sal, sal > threshold_otsu(sal)


def _draw(region: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """`n` points at distinct pixels of `region`, uniformly, jittered inside their pixel."""
    if n <= 0:
        return np.empty((0, 2))
    idx = np.flatnonzero(region.ravel())
    pick = rng.choice(idx, size=n, replace=False)
    y, x = np.divmod(pick, region.shape[1])
    off = rng.uniform(-0.3, 0.3, size=(n, 2))
    return np.stack([x + 0.5 + off[:, 0], y + 0.5 + off[:, 1]], axis=1)


def _blur(a: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian blur with a large σ, done on a grid coarse enough for σ to span 4 cells (fast at any size)."""
    h, w = a.shape
    k = min(1.0, 4.0 / sigma)
    if k >= 0.5:
        return cv2.GaussianBlur(a, (0, 0), sigma)
    small = cv2.resize(a, (max(2, round(w * k)), max(2, round(h * k))), interpolation=cv2.INTER_AREA)
    return cv2.resize(cv2.GaussianBlur(small, (0, 0), sigma * k), (w, h), interpolation=cv2.INTER_LINEAR)


def _sides(points: np.ndarray, width: float, height: float) -> np.ndarray:
    k = np.full(len(points), FREE)
    k[points[:, 1] == height] = BOTTOM
    k[points[:, 0] == width] = RIGHT
    k[points[:, 1] == 0] = TOP
    k[points[:, 0] == 0] = LEFT
    return k


def _separate(p, kind, distance, gap, rng, allowed, width, height, rounds=30) -> int:
    """Move free points that ended within `gap` of an edge or of another point to fresh places (in place).

    Returns how many moves were made."""
    moved = 0
    h, w = distance.shape
    for _ in range(rounds):
        movable = kind != FIXED
        xi = np.clip(p[:, 0].astype(int), 0, w - 1)
        yi = np.clip(p[:, 1].astype(int), 0, h - 1)
        bad = (kind == FREE) & (distance[yi, xi] < gap)
        pairs = cKDTree(p).query_pairs(gap, output_type="ndarray")
        if len(pairs):
            a, b = pairs[:, 0], pairs[:, 1]
            pick = np.where(movable[b], b, a)
            bad[pick[movable[pick]]] = True
        bad &= movable
        if not bad.any():
            return moved
        moved += int(bad.sum())
        inner = np.flatnonzero(bad & (kind == FREE))
        if len(inner):
            p[inner] = _draw(allowed, len(inner), rng)  # uniform: a weighted draw can hit the same spot again
        for i in np.flatnonzero(bad & (kind >= LEFT)):
            side = _border_slot(p, i, gap, rng, width, height)
            if side is not None:
                kind[i] = side
    # every free stretch of the border taken (feature edges meeting it every few px): no even spacing exists
    raise InputError(
        f"method 'artistic' cannot keep {int(bad.sum())} of its points {gap:.3g} px apart on this image "
        "(its feature edges crowd it); ask for fewer faces or a lower `max_constrained`"
    )


def _border_slot(p, i, gap, rng, width, height):
    """Move border point i to a place on the border at least `gap` from every other point: drawn uniformly
    from the free stretches of all four sides (it may change side; the number of border points, and so the
    face count, stays). Returns its new side, or None when no stretch is free."""
    q = np.delete(p, i, axis=0)
    stretches = []
    for side, along, across, at, length in (
        (LEFT, 1, 0, 0.0, height),
        (TOP, 0, 1, 0.0, width),
        (RIGHT, 1, 0, width, height),
        (BOTTOM, 0, 1, height, width),
    ):
        near = np.abs(q[:, across] - at) < gap  # on this side, or close enough to crowd it
        t = np.sort(np.concatenate([[0.0, length], q[near, along]]))  # its corners bound every side
        lo, hi = t[:-1] + gap, t[1:] - gap
        stretches += [(side, along, across, at, a, b) for a, b in zip(lo, hi, strict=True) if b > a]
    if not stretches:
        return None
    sizes = np.array([b - a for *_, a, b in stretches])
    side, along, across, at, a, b = stretches[rng.choice(len(stretches), p=sizes / sizes.sum())]
    p[i, along], p[i, across] = rng.uniform(a, b), at
    return side


def _counts(faces, points, width, height, li, cons: Constraints) -> tuple[int, int]:
    """(free border points, free interior points) for an exact face count or a total point count."""
    h_c = int(cons.on_border.sum())
    n_ci = len(cons.points) - h_c
    if faces is not None:
        limit = faces + 2 - 2 * n_ci  # F = 2n − h − 2 with n ≥ h + n_ci
        h = max(border_count(width, height, faces), h_c)
        if (h - faces) % 2:
            h += 1
        h = min(h, limit)
        n = (faces + h + 2) // 2
    else:
        h = max(int(round(2 * (width + height) / li)), h_c)
        n = max(int(points), h + n_ci)
    return h - h_c, n - h - n_ci


def _free_points(image, n_free, dist, gap, lam, li, rho_blur, rng):
    """Sec. 4.2: the free points drawn λ : 1 − λ inside and outside the salient region (off the border and
    a gap away from the constrained edges where there is room), and the CVT weight ρ keeping that split.
    Returns (free points, ρ, salient mask, allowed mask, n salient, n background)."""
    hgt, wid = image.shape[:2]
    _, sal = salient_region(image)
    inside = np.zeros((hgt, wid), bool)
    inside[1:-1, 1:-1] = True  # free points keep a pixel off the border
    if np.count_nonzero(inside) < n_free:
        raise InputError(
            f"method 'artistic' needs {n_free} points inside the {wid}x{hgt} image, which has room for "
            f"{np.count_nonzero(inside)}; ask for fewer faces or a larger `size`"
        )
    allowed = inside & (dist >= gap)
    if np.count_nonzero(allowed) < n_free:
        allowed = inside
    fg, bg = allowed & sal, allowed & ~sal
    n_s = int(round(lam * n_free)) if fg.any() and bg.any() else 0
    n_s = min(n_s, int(fg.sum()))
    n_b = n_free - n_s
    if n_b > bg.sum():
        n_s, n_b = n_free - int(bg.sum()), int(bg.sum())
    free = np.concatenate([_draw(fg, n_s, rng), _draw(bg, n_b, rng)]) if n_free else np.empty((0, 2))
    # CVT density under weight ρ goes as ρ^½: weight the salient region by r² so relaxation keeps the split
    rho = np.ones((hgt, wid), np.float32)
    if n_s and n_b:
        r = (n_s / fg.sum()) / (n_b / bg.sum())
        rho[sal] = float(np.clip(r * r, 1e-3, 1e3))
        if rho_blur > 0:  # a gradual density step: a hard one leaves long spikes around the salient region
            rho = _blur(rho, rho_blur * li)
    return free, rho, sal, allowed, n_s, n_b


def artistic_mesh(
    image: np.ndarray,
    faces: int | None,
    rng: np.random.Generator,
    eta: float = 0.02,
    lam: float = 0.7,
    iterations: int = 10,
    points: int | None = None,
    max_constrained: float = 0.5,
    dp_epsilon: float | None = None,
    rho_blur: float = 1.0,
    progress: bool = False,
) -> tuple[Mesh, Parts]:
    """An uncolored artistic low-poly mesh of `image` and what was computed on the way.

    Parameters
    ----------
    image : (H, W, 3) float array
        sRGB in [0, 1].
    faces : int or None
        Exact face count; None uses `points` (or the paper's default N) and takes the faces that follow.
    rng : numpy Generator
    eta : float
        η of L_i = η (L_w + L_h): sampling interval, longest constrained segment and (½ L_i) lane width.
    lam : float
        λ: share of the free points drawn in the salient region (0.5: no saliency, 1: none in the background).
    iterations : int
        Lloyd iterations of the weighted CVT.
    points : int, optional
        The paper's N (all points, constrained ones included) when `faces` is None; None or 0: the paper's
        default N = ⌊L_w/L_i⌋·⌊L_h/L_i⌋.
    max_constrained : float
        Largest share of the faces the constrained points may take (their chains are kept longest first).
    dp_epsilon : float, optional
        Douglas–Peucker tolerance in px (default L_i / 10, at least 1 px).
    rho_blur : float
        Gaussian σ, in units of L_i, smoothing the CVT density factor ρ across the salient region's edge.

    Returns
    -------
    (Mesh, Parts)"""
    hgt, wid = image.shape[:2]
    t0 = time.perf_counter()
    tm = {}
    li = interval(wid, hgt, eta)
    eps = max(1.0, li / 10) if dp_epsilon is None else float(dp_epsilon)
    gap = max(1.5, 0.1 * li)
    n_target = points if faces is None else (faces + 2) // 2
    if not n_target:  # None or 0: the paper's default N
        n_target = default_points(wid, hgt, eta)
    most = max(wid * hgt // 4, 4)
    if n_target > most:
        raise InputError(
            f"method 'artistic' places at most one point per 4 pixels ({most} points, about "
            f"{max(2 * most - 6, 2)} faces at {wid}x{hgt}); ask for fewer faces or a larger `size`"
        )
    spacing = np.sqrt(wid * hgt / max(n_target, 1))
    gap = min(gap, 0.3 * spacing)
    budget = int(max_constrained * (faces + 2)) if faces is not None else int(max_constrained * 2 * n_target)

    # 4.1 feature edges → constrained points and segments
    chains = edge_chains(image)
    # chains far beyond the budget could never be kept: don't simplify them
    lines = simplify_all(chains, li, eps, wid, hgt, min_length=0.5 * li, max_points=2 * budget + 64)
    snap = min(0.2 * li, 0.45 * spacing)
    cons = constrained_edges(lines, wid, hgt, snap=snap, gap=gap, budget=budget, border_snap=max(snap, 2.0))
    tm["edges"] = time.perf_counter() - t0

    # 4.3 feature flow field on the exact distance to the constrained segments
    t = time.perf_counter()
    seg_xy = cons.points[cons.segments] if len(cons.segments) else np.empty((0, 2, 2))
    dist = edge_distance(seg_xy, wid, hgt)
    flow = flow_field(dist, li / 2)
    tm["flow"] = time.perf_counter() - t

    # 4.2 saliency: split the free points λ : 1 − λ
    t = time.perf_counter()
    n_border, n_free = _counts(faces, n_target, wid, hgt, li, cons)
    free, rho, sal, allowed, n_s, n_b = _free_points(image, n_free, dist, gap, lam, li, rho_blur, rng)
    weight = flow * np.float32(1 / 255) * rho
    border = border_points(wid, hgt, n_border + 4)
    border = border[
        ~(((border[:, 0] == 0) | (border[:, 0] == wid)) & ((border[:, 1] == 0) | (border[:, 1] == hgt)))
    ]
    tm["saliency"] = time.perf_counter() - t

    # 4.4 weighted CVT: constrained points fixed, border points slide, free points relax
    t = time.perf_counter()
    pts = np.concatenate([cons.points, border, free])
    kind = np.concatenate(
        [np.full(len(cons.points), FIXED), _sides(border, wid, hgt), np.full(len(free), FREE)]
    )
    pts = relax(pts, kind, weight, iterations, progress=progress)
    resampled = _separate(pts, kind, dist, gap, rng, allowed, wid, hgt)
    tm["cvt"] = time.perf_counter() - t

    # 4.5 constrained Delaunay triangulation
    t = time.perf_counter()
    dropped = 0
    try:
        tri = delaunay(pts, cons.segments)
    except Exception as e:  # pythoncdt refused the constraints: keep the exact count without them
        log.warning(
            "constrained Delaunay failed (%s); triangulating without %d constraints", e, len(cons.segments)
        )
        dropped = len(cons.segments)
        tri = delaunay(pts)
    tm["cdt"] = time.perf_counter() - t
    tm["total"] = time.perf_counter() - t0
    if cons.n_dropped:
        log.info(
            "artistic: %d constraint segments dropped (crossing, overlapping or nearly touching)",
            cons.n_dropped,
        )
    meta = dict(
        constrained_points=len(cons.points),
        constrained_segments=len(cons.segments) - dropped,
        segments_dropped=cons.n_dropped + dropped,
        salient_points=n_s,
        background_points=n_b,
    )
    mesh = Mesh(pts, tri, wid, hgt, meta=meta)
    parts = Parts(cons, dist, flow, sal, kind, n_s, n_b, resampled, dropped, tm)
    return mesh, parts


def post_colors(
    colors: np.ndarray, rng: np.random.Generator, noise: float = 0.0, saturation: float = 1.0
) -> np.ndarray:
    """Sec. 4.6 post-processing: uniform noise in [−noise, noise] on CIELAB L*; chroma × `saturation`."""
    if noise <= 0 and saturation == 1.0:
        return np.asarray(colors, float)
    lab = srgb_to_lab(np.asarray(colors, float))
    if noise > 0:
        lab[:, 0] = np.clip(lab[:, 0] + rng.uniform(-noise, noise, len(lab)), 0, 100)
    lab[:, 1:] *= saturation
    return np.clip(lab_to_srgb(lab), 0, 1)


def _check(eta, lam, iterations, noise, saturation, points, max_constrained):
    if not 0.001 <= eta <= 0.5:
        raise InputError(f"`eta` must be between 0.001 and 0.5 (the paper uses 0.02), got {eta}")
    if not 0.0 <= lam <= 1.0:
        raise InputError(f"`lam` must be between 0 and 1 (the paper uses 0.7), got {lam}")
    if iterations < 0:
        raise InputError(f"`iterations` must be 0 or more (the paper uses 10), got {iterations}")
    if not 0.0 <= noise < 10.0:
        raise InputError(f"`noise` must be in [0, 10) (L* units; the paper: less than 10), got {noise}")
    if not 0.0 <= saturation <= 4.0:
        raise InputError(f"`saturation` must be a factor between 0 and 4 (1 keeps colors), got {saturation}")
    if points is not None and (points < 0 or 0 < points < 4):
        raise InputError(f"`points` must be 0 (the paper's N) or at least 4 (the corners), got {points}")
    if not 0.0 <= max_constrained <= 1.0:
        raise InputError(f"`max_constrained` must be a share between 0 and 1, got {max_constrained}")


@register(
    "artistic",
    "Gai & Wang: Edge Drawing constraints, saliency split, flow-field CVT, constrained Delaunay",
    options=(
        Option(
            "--eta", "eta", float, help="η: sampling interval L_i = η(W+H), also the longest edge segment"
        ),
        Option("--lambda", "lam", float, help="λ: share of the free points in the salient region"),
        Option("--iterations", "iterations", int, help="Lloyd iterations of the flow-weighted CVT"),
        Option("--noise", "noise", float, help="lightness noise amplitude in L* units (< 10; 0: off)"),
        Option("--saturation", "saturation", float, help="chroma factor after coloring (1: off)"),
        Option(
            "--points",
            "points",
            int,
            help="total points N instead of --faces; 0: the paper's N = ⌊W/L_i⌋·⌊H/L_i⌋",
            metavar="N",
        ),
        Option("--max-constrained", "max_constrained", float, help="largest share of faces for edge points"),
    ),
    faces_optional=True,
    default_stat="band",
)
def run(
    image,
    faces,
    coloring,
    rng,
    progress,
    eta=0.02,
    lam=0.7,
    iterations=10,
    noise=3.0,
    saturation=1.15,
    points=None,
    max_constrained=0.5,
):
    _check(eta, lam, iterations, noise, saturation, points, max_constrained)
    if faces is None and points is None:
        faces = DEFAULT_FACES
    hgt, wid = image.shape[:2]
    geo = image
    if max(wid, hgt) > GEOMETRY_MAX_SIDE:  # bounded working size for the geometry
        s = GEOMETRY_MAX_SIDE / max(wid, hgt)
        geo = resize(image, max(2, int(round(wid * s))), max(2, int(round(hgt * s))))
    mesh, _ = artistic_mesh(geo, faces, rng, eta, lam, iterations, points, max_constrained, progress=progress)
    if geo is not image:
        mesh = mesh.scaled(wid, hgt)
    # the band statistic through the compiled path (same colors as face_colors(..., "band"), ~2× faster)
    stat, palette = coloring.stat, coloring.palette
    cols = band_colors(mesh, image) if stat == "band" else face_colors(mesh, image, stat)
    cols = post_colors(cols, rng, noise, saturation)
    cols, idx = apply_palette(cols, palette, coloring.colors)
    return mesh.replace(colors=cols, palette=palette if idx is not None else None, palette_index=idx)
