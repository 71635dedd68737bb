"""Method `fast`: the quick art preset (beyond the papers) — `thinning`'s mesh, denser where the color plan
wants detail, in the plan's colors with the same finishing as `alps`.

The color plan (`lowpoly.plan`: subject, bold parts, palette colors chosen per part) weights the thinning's
candidates (`--weight-mode scale`: importance × (1 + 4w), w half the subject mask and half the plan's
density), so the mesh spends its faces on the subject and along the plan's boundaries while following the
photo's own edges; each face then takes the plan's majority color, the background is calmed and stray
islands merged (`Plan.finished_index`, as `alps` finishes its argmax result), and the outlines' wobbles are
straightened (`lowpoly.optimize.straighten`, as `alps`). No optimizer runs: about a fifth of `alps`' time.
Judged blind against `alps` on the gallery (20 pairs, 3 judges) it tied, 30 of 60 (docs/alps.md, fifth
round). Its triangles are thinning's, made fairer where that changes no pixel (`lowpoly.optimize.polish`:
mean fairness ~0.71 → ~0.82 on the gallery), without `alps`' fairness and smallest-angle guarantees (some
angles under 10°).

Without a palette there is no plan, and `fast` is `thinning` with mean colors; with ``colors`` 'softmax'
or 'mean' the faces keep thinning's own coloring.

Examples
--------
>>> import numpy as np
>>> from lowpoly.color.palette import parse_palette
>>> from lowpoly.methods.fast import run
>>> img = np.random.default_rng(0).random((64, 64, 3)).astype(np.float32)
>>> m = run(img, 60, palette=parse_palette("borkfest"), rng=np.random.default_rng(0))
>>> m.n_faces, m.is_valid(), bool(np.isin(m.palette_index, range(8)).all())
(60, True, True)
"""

from __future__ import annotations

import numpy as np

from ..optimize.polish import polish
from ..optimize.straighten import straighten
from ..plan import Plan, color_plan
from .registry import Option, register
from .thinning import run as thinning

SUBJECT_WEIGHT = 0.5  # share of the thinning's weight map that is the subject mask (the rest: plan density)


def plan_weights(plan: Plan) -> np.ndarray:
    """(H, W) weights in [0, 1] for the thinning: half the subject mask, half the plan's density."""
    dens = plan.density()
    return SUBJECT_WEIGHT * plan.subject + (1 - SUBJECT_WEIGHT) * dens / max(float(dens.max()), 1e-12)


@register(
    "fast",
    "quick art preset: thinning's mesh weighted by the color plan, the plan's colors (no optimizer)",
    options=(
        Option(
            "--no-plan",
            "plan",
            None,
            help="no color plan: plain thinning, colored from the photo",
            action="store_false",
        ),
    ),
)
def run(image, faces, coloring, rng, progress, plan=True):
    pal = coloring.palette
    if plan is True and pal is not None:  # a direct call: make the plan here (stylize passes its own)
        plan = color_plan(
            image, pal, seed=int((rng or np.random.default_rng(0)).integers(2**31)), faces=faces
        )
    planned = isinstance(plan, Plan)
    hard = planned and coloring.colors == "argmax"  # the plan's colors; otherwise thinning's own
    mesh = thinning(
        image,
        faces,
        palette=None if hard else pal,
        colors="mean" if hard else coloring.colors,
        rng=rng,
        stat="mean",
        weights=plan_weights(plan) if planned else None,
        weight_mode="scale",
    )
    if not hard:
        return mesh
    idx = plan.finished_index(mesh, image)
    # the outlines' wobbles straightened (judged blind: "jagged", "sawtooth" before), then thinning's
    # triangles made fairer where that changes no pixel (inside one color)
    return polish(straighten(mesh.replace(colors=pal.colors[idx], palette=pal, palette_index=idx)))
