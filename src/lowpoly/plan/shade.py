"""Faceted shading: the plan's flat regions become low-poly facets that carry the subject's form.

A plan region of one palette color reads as a flat cut-out; what makes low-poly art read as *form* is that
neighbouring facets of one part take a lighter or darker tone of the part's color where the photo is lighter
or darker (the lit side of a face, the shadow under an ear). `shade` gives each face of a colored mesh, inside
the part its plan color made, the part's color or its palette *ramp* neighbour — the nearest lighter or darker
palette color of the same hue family — by the face's own photo lightness against its part's. Shading never
crosses the subject/background divide (a subject facet never takes a color the background uses, nor the other
way round), the background is shaded more sparingly than the subject (it stays calm), and kept features are
left alone. One-face shades are then merged like any island (`merge_islands`), so tones come in facet groups.

It is not part of the default finishing any more (`Plan.finished_index(..., shading=True)` asks for it): judged
blind, the flat results won 40 of 60 verdicts against the shaded ones ("one clean shape", "muddy patches";
docs/alps.md, eighth round).

Examples
--------
>>> import numpy as np
>>> pal = np.array([[0.3, 0.1, 0.05], [0.55, 0.12, 0.08], [0.8, 0.1, 0.1], [0.6, -0.1, -0.1]])  # Oklab
>>> ramp_of(pal)[1].tolist()  # the orange's darker and lighter tones (the blue is another hue)
[0, 2]
"""

from __future__ import annotations

import numpy as np

from ..color.space import srgb_to_oklab
from .assign import CHROMA_WEIGHT, HUE_WEIGHT, chroma_hue2
from .islands import pieces

FAMILY = 0.12  # largest chroma-and-hue difference (weighted Oklab) between two tones of one ramp
RAMP_STEP = (0.04, 0.32)  # lightness difference a ramp neighbour may have from its color
SUBJECT_SWITCH = 0.55  # share of the step to a ramp neighbour a face's lightness must reach to take it
BACKGROUND_SWITCH = 0.95  # the same for the background: it is shaded sparingly


def _hue_chroma2(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    dc2, dh2, _ = chroma_hue2(x, y)
    return CHROMA_WEIGHT * dc2 + HUE_WEIGHT * dh2


def ramp_of(palette: np.ndarray) -> np.ndarray:
    """(P, 2) for each Oklab palette color its darker and lighter tone of the same hue family (-1: none):
    the family member nearest in lightness on each side, `RAMP_STEP` apart."""
    p = len(palette)
    fam = np.sqrt(_hue_chroma2(palette[:, None], palette[None])) <= FAMILY
    dl = palette[None, :, 0] - palette[:, None, 0]  # dl[c, j] = L_j - L_c
    out = np.full((p, 2), -1, np.int64)
    for c in range(p):
        for side, sign in ((0, -1.0), (1, 1.0)):
            ok = fam[c] & (sign * dl[c] >= RAMP_STEP[0]) & (sign * dl[c] <= RAMP_STEP[1])
            if ok.any():
                cand = np.flatnonzero(ok)
                out[c, side] = cand[np.argmin(np.abs(dl[c, cand]))]
    return out


def _face_stats(ids: np.ndarray, lightness: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    flat, ok = ids.ravel(), ids.ravel() >= 0
    count = np.bincount(flat[ok], minlength=n).astype(np.float64)
    total = np.bincount(flat[ok], weights=lightness.ravel()[ok], minlength=n)
    return total / np.maximum(count, 1), count


def shade(
    mesh,
    index: np.ndarray,
    image: np.ndarray,
    palette_oklab: np.ndarray,
    subject: np.ndarray,
    keep: np.ndarray | None = None,
) -> np.ndarray:
    """(F,) palette indices with faceted shading (see the module docstring).

    `index` (F,) the faces' plan colors, `image` the (H, W, 3) sRGB photo the mesh covers, `subject` (F,)
    bool faces on the subject, `keep` (F,) bool faces never to change (features)."""
    from ..render.raster import face_ids

    index = np.asarray(index).copy()
    h, w = image.shape[:2]
    lum = srgb_to_oklab(np.clip(image, 0, 1).astype(np.float64))[..., 0]
    light, count = _face_stats(face_ids(mesh, w, h), lum, mesh.n_faces)
    parts = pieces(mesh.edge_faces, index, mesh.n_faces)[0]  # each face's part: its connected color
    n_parts = int(parts.max()) + 1
    wsum = np.bincount(parts, weights=count, minlength=n_parts)
    part_light = np.bincount(parts, weights=count * light, minlength=n_parts) / np.maximum(wsum, 1)
    # the photo's lightness spread onto the palette's, as the plan's fidelity matches them
    lo, hi = np.percentile(lum, [2, 98])
    pl = palette_oklab[:, 0]
    scale = (pl.max() - pl.min()) / max(hi - lo, 0.05)
    dev = scale * (light - part_light[parts])
    used_bg = np.unique(index[~subject])
    used_fg = np.unique(index[subject])
    ramp = ramp_of(palette_oklab)
    new = index.copy()
    for side, sign in ((0, -1.0), (1, 1.0)):
        j = ramp[index, side]
        step = np.abs(pl[np.maximum(j, 0)] - pl[index])
        switch = np.where(subject, SUBJECT_SWITCH, BACKGROUND_SWITCH)
        ok = (j >= 0) & (sign * dev >= switch * step) & (count > 0)
        # never across the silhouette: a subject facet does not take a background color, nor the reverse
        ok &= np.where(subject, ~np.isin(j, used_bg), ~np.isin(j, used_fg))
        if keep is not None:
            ok &= ~keep
        new[ok] = j[ok]
    return new


__all__ = ["shade", "ramp_of"]
