"""Method `thinning`: the interactive adaptive-thinning low poly (002_89e721a3c6d7de8c.txt).

SLIC junctions are ranked once by adaptive thinning (`lowpoly.thinning.rank`, Sec. 3); the mesh is the
Delaunay triangulation of the K most important of them (`--points K`), or of just enough to make exactly
`--faces F` faces, colored with the 40–60 % lightness band, given the lightness contrast of Eq. 3–4
(`--contrast L`) and shaped by a weight map (`--weights MASK.png`, Sec. 5).

Examples
--------
>>> import numpy as np
>>> from lowpoly.methods.thinning import run
>>> img = np.random.default_rng(0).random((48, 64, 3)).astype(np.float32)
>>> m = run(img, 80, rng=np.random.default_rng(0), n_superpixels=200)
>>> m.n_faces, m.is_valid()
(80, True)
"""

from __future__ import annotations

from ..errors import InputError
from ..options import DEFAULT_FACES
from ..thinning import rank
from ..thinning.ranking import CRITERIA
from .registry import Option, register


def _ranking(image, faces, points, n_superpixels, **kw):
    """`rank` with enough candidates for `faces` (or `points`): when the superpixels asked for give too few,
    more are asked for, up to SLIC's finest (2 px regions); the ranking with the most candidates is kept.
    Past that the image cannot hold the mesh (close junctions merge, so finer is not always more)."""
    h, w = image.shape[:2]
    finest = max(4, h * w // 4)
    n = n_superpixels
    best = None
    while True:
        r = rank(image, n_superpixels=n, **kw)
        best = r if best is None or r.n_candidates > best.n_candidates else best
        short = faces / best.max_faces() if points is None else points / best.n_candidates
        if short <= 1 or n >= finest:
            break
        n = min(finest, int(n * min(4.0, 1.5 * short)) + 1)
    if short > 1:  # at the finest superpixels and still too few candidates
        top = f"{best.max_faces()} faces" if points is None else f"{best.n_candidates} points"
        raise InputError(
            f"method 'thinning' can make at most {top} on this {w}x{h} image (its superpixels give at most "
            f"{best.n_candidates} candidates); ask for fewer, or a larger `size`"
        )
    return best


@register(
    "thinning",
    "SLIC junctions ranked by adaptive thinning; any --points K or exact --faces F; --contrast, --weights",
    options=(
        Option(
            "--points",
            "points",
            int,
            help="vertex count K, corners included (instead of --faces)",
            metavar="K",
        ),
        Option(
            "--contrast",
            "contrast",
            float,
            help="least CIELAB lightness difference L_min between adjacent faces, e.g. 8 (0: off)",
            metavar="L",
        ),
        Option(
            "--weights",
            "weights",
            str,
            help="weight-map image: white areas keep all their candidate vertices",
            metavar="MASK.png",
        ),
        Option(
            "--weight-mode",
            "weight_mode",
            str,
            help="keep: painted candidates all kept; scale: their "
            "importance x(1+4w); rank: their removal cost x(1+4w) in the ranking",
            choices=("keep", "scale", "rank"),
        ),
        Option(
            "--superpixels",
            "n_superpixels",
            int,
            help="SLIC superpixels whose junctions are the candidates",
            metavar="N",
        ),
        Option(
            "--criterion",
            "criterion",
            str,
            help="removal cost: error increase over the hole, or the hole's error after removal (Eq. 2 literally)",
            choices=CRITERIA,
        ),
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
    points=None,
    contrast=0.0,
    weights=None,
    weight_mode="keep",
    n_superpixels=3000,
    criterion="increment",
):
    if faces is not None and points is not None:
        raise InputError("give `points` K or `faces` F, not both")
    if faces is None and points is None:
        faces = DEFAULT_FACES
    if weight_mode not in ("keep", "scale", "rank"):
        raise InputError(f"unknown weight mode {weight_mode!r}: use keep, scale or rank")
    at_rank = weights if weight_mode == "rank" else None
    stat = coloring.stat
    ranking = _ranking(image, faces, points, n_superpixels, criterion=criterion, stat=stat, weights=at_rank)
    at_mesh = None if weight_mode == "rank" else weights
    mode = "keep" if weight_mode == "rank" else weight_mode
    return ranking.mesh(
        points,
        faces=faces if points is None else None,
        contrast=contrast,
        weights=at_mesh,
        weight_mode=mode,
        stat=stat,
        palette=coloring.palette,
        colors=coloring.colors,
    )
