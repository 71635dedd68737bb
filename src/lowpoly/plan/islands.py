"""Islands: a piece of one or a few faces whose palette color none of its neighbours shares reads as confetti
(a stray shard).

`merge_islands` gives such a piece the color it shares the longest border with, unless it carries a feature
of the plan (an eye, a highlight), which is kept on purpose. `calm_background` first clears the background of
larger stray pieces (up to `BACKGROUND_ISLAND_FACES`), each taking a background neighbour's color: judged
blind, that won 23 of the 30 verdicts where it changed the picture (docs/alps.md, fourth round).

Examples
--------
>>> import numpy as np
>>> from lowpoly.mesh import Mesh
>>> from lowpoly.triangulate import delaunay
>>> pts = np.array([[0, 0], [4, 0], [0, 4], [4, 4], [2, 2]], float)
>>> m = Mesh(pts, delaunay(pts), 4, 4)
>>> merge_islands(m, np.array([0, 0, 1, 0])).tolist()
[0, 0, 0, 0]
"""

from __future__ import annotations

import numpy as np

ISLAND_FACES = 3  # a same-colored piece of at most this many faces is an island (a stray shard)
BACKGROUND_ISLAND_FACES = 8  # on the background, which should stay calm, pieces this small go too


def pieces(ef: np.ndarray, index: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(F,) piece label of each face — the connected set of faces of its color, through the shared edges
    `ef` (`Mesh.edge_faces`) — and (P,) faces per piece."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    a, b = ef[:, 0], ef[:, 1]
    same = (b >= 0) & (index[a] == index[np.maximum(b, 0)])
    g = coo_matrix((np.ones(int(same.sum())), (a[same], b[same])), shape=(n, n))
    label = connected_components(g, directed=False)[1]
    return label, np.bincount(label)


def merge_islands(
    mesh,
    index: np.ndarray,
    keep: np.ndarray | None = None,
    passes: int = 3,
    most: int | None = None,
    subject: np.ndarray | None = None,
) -> np.ndarray:
    """(F,) palette indices with islands — pieces of one color of at most `most` faces (`ISLAND_FACES`)
    — merged into the color they share the longest border with; `keep` (F,) bool marks faces never to
    change (a piece with such a face is kept whole); with `subject` (F,) bool, a border across the
    silhouette does not vote, so merging never moves it."""
    most = ISLAND_FACES if most is None else most
    index = np.asarray(index).copy()
    ef = mesh.edge_faces
    inner = ef[:, 1] >= 0
    a, b = ef[inner, 0], ef[inner, 1]
    e = mesh.edges[inner]
    length = np.linalg.norm(mesh.vertices[e[:, 0]] - mesh.vertices[e[:, 1]], axis=1)
    same_side = np.ones(len(a), bool) if subject is None else subject[a] == subject[b]
    n_colors = int(index.max()) + 1
    for _ in range(passes):
        piece, size = pieces(ef, index, mesh.n_faces)
        cross = piece[a] != piece[b]
        bigger = np.zeros(len(size), np.int64)  # the largest piece each piece borders
        np.maximum.at(bigger, piece[a][cross], size[piece[b]][cross])
        np.maximum.at(bigger, piece[b][cross], size[piece[a]][cross])
        island = (size[piece] <= most) & (size[piece] < bigger[piece])
        if keep is not None:
            kept = np.zeros(len(size), bool)
            kept[piece[keep]] = True
            island &= ~kept[piece]
        if not island.any():
            break
        # votes per piece: border length with each other color (edges inside a piece do not vote)
        votes = np.zeros((len(size), n_colors))
        vote = cross & same_side
        np.add.at(votes, (piece[a][vote], index[b][vote]), length[vote])
        np.add.at(votes, (piece[b][vote], index[a][vote]), length[vote])
        has = votes.sum(axis=1) > 0
        new = index.copy()
        change = island & has[piece]
        new[change] = votes[piece[change]].argmax(axis=1)
        if np.array_equal(new, index):
            break
        index = new
    return index


def calm_background(
    mesh, index: np.ndarray, subject: np.ndarray, keep: np.ndarray | None = None
) -> np.ndarray:
    """(F,) palette indices with the background's pieces of up to `BACKGROUND_ISLAND_FACES` faces merged into
    the background color they share the longest border with. `subject` (F,) bool marks the subject's faces,
    which stay as they are, as do `keep` faces; a background piece that touches the subject (a branch it perches
    on, a gap between legs) keeps its color too, so the silhouette never moves."""
    ef = mesh.edge_faces
    a, b = ef[:, 0], np.maximum(ef[:, 1], 0)
    cross = (ef[:, 1] >= 0) & (subject[a] != subject[b])
    # the subject and the background's faces along the silhouette: merge_islands keeps their pieces whole
    fixed = subject.copy()
    fixed[a[cross]] = fixed[b[cross]] = True
    if keep is not None:
        fixed |= keep
    return merge_islands(mesh, index, keep=fixed, most=BACKGROUND_ISLAND_FACES, subject=subject)
