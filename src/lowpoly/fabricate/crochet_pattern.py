"""The crochet pattern of one triangular piece at a gauge: foundation, rows and stitch counts, worked flat
in single crochet from its longest edge up to the opposite corner.

A gauge of ``g`` stitches and ``rg`` rows per 10 cm (measured on the maker's swatch) fixes everything:

- the base is the longest edge (its two corners are acute, so the rows shrink from both sides and the
  shape is worked without increases), ``L`` cm long; the height over it ``h`` cm;
- rows: ``R = max(1, round(h · rg / 10))``;
- row ``i`` (1 = the base) has ``max(1, round(L · (1 − (i − ½)/R) · g / 10))`` stitches: the piece's
  width halfway up that row, so the rows together cover the triangle's area (a staircase of bottom widths
  would be 1/R too large: half again for a two-row piece); the foundation chain is row 1's count + 1;
- each row's decreases are split between its two ends in proportion to how far the corner leans (where the
  apex stands over the base), so the piece keeps its own shape, not an isosceles one;
- yarn: stitches × the yarn one stitch takes (default 6 stitch widths, a rule of thumb for single crochet;
  measure a swatch and give ``yarn_per_stitch_cm``), plus `ALLOWANCE` for the foundation chain, tails and
  the joining seams.

Examples
--------
>>> import numpy as np
>>> p = piece_pattern(np.array([[0.0, 0.0], [10.0, 0.0], [5.0, 8.0]]), gauge=20, row_gauge=20)
>>> p.base_stitches, p.rows, p.row_stitches[:4], p.row_stitches[-1], p.stitches  # area 40 cm² = 160 sc
(19, 16, [19, 18, 17, 16], 1, 160)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

YARN_PER_STITCH_WIDTHS = 6.0  # one single crochet uses about six times its width in yarn (rule of thumb)
ALLOWANCE = 0.15  # foundation chains, tails to weave in, the seams joining the pieces
MIN_STITCHES = 2  # an edge shorter than this many stitches cannot be worked
MIN_ROWS = 2


@dataclass
class PiecePattern:
    base_edge: int  # 0, 1, 2: edge (corner k → corner k+1) that is the foundation
    base_cm: float
    height_cm: float
    rows: int
    row_stitches: list[int]
    decreases: list[tuple[int, int]]  # per row after the first: (at the start, at the end)
    shortest_edge_stitches: float

    @property
    def base_stitches(self) -> int:
        return self.row_stitches[0]

    @property
    def stitches(self) -> int:
        return int(sum(self.row_stitches))

    @property
    def too_small(self) -> bool:
        return self.shortest_edge_stitches < MIN_STITCHES or self.rows < MIN_ROWS

    def text(self) -> str:
        """The rows in the usual shorthand (ch = chain, sc = single crochet, dec = sc2tog, one stitch
        fewer)."""
        parts = [f"ch {self.base_stitches + 1}", f"row 1: {self.base_stitches} sc"]
        for i, (a, b) in enumerate(self.decreases, 2):
            how = ", ".join(
                x for x in (f"dec {a} at start" if a else "", f"dec {b} at end" if b else "") if x
            )
            parts.append(f"row {i}: {how or 'even'} ({self.row_stitches[i - 1]})")
        return "; ".join(parts) + "; fasten off"


def piece_pattern(tri_cm: np.ndarray, gauge: float, row_gauge: float) -> PiecePattern:
    """The pattern of a triangle given by its corners in cm (3×2)."""
    t = np.asarray(tri_cm, float)
    lens = np.array([np.linalg.norm(t[(k + 1) % 3] - t[k]) for k in range(3)])
    k = int(np.argmax(lens))
    b, c, apex = t[k], t[(k + 1) % 3], t[(k + 2) % 3]
    L = float(lens[k])
    e1, e2 = c - b, apex - b
    h = abs(e1[0] * e2[1] - e1[1] * e2[0]) / L
    lean = float(np.clip(np.dot(e2, e1) / L**2, 0.0, 1.0))  # where the apex stands over the base, 0..1
    R = max(1, int(round(h * row_gauge / 10)))
    widths = L * (1 - (np.arange(R) + 0.5) / R)
    counts = np.maximum(1, np.round(widths * gauge / 10)).astype(int).tolist()
    dec, taken = [], 0.0
    for i in range(1, R):
        d = counts[i - 1] - counts[i]
        total = counts[0] - counts[i]
        start = int(round(total * lean - taken))
        start = min(max(start, 0), d)
        dec.append((start, d - start))
        taken += start
    return PiecePattern(k, L, h, R, counts, dec, float(lens.min() * gauge / 10))


def yarn_cm(stitches: int, gauge: float, yarn_per_stitch_cm: float | None = None) -> float:
    """Yarn for `stitches` single crochets at `gauge`, with the allowance for chains, tails and seams."""
    per = yarn_per_stitch_cm if yarn_per_stitch_cm is not None else YARN_PER_STITCH_WIDTHS * 10 / gauge
    return stitches * per * (1 + ALLOWANCE)
