"""One-face islands: a face whose palette color none of its neighbours shares reads as confetti.

`merge_islands` gives such a face the color its neighbours share most (by shared edge length), unless the
face carries a feature of the plan (an eye, a highlight), which is kept on purpose.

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


def merge_islands(mesh, index: np.ndarray, keep: np.ndarray | None = None, passes: int = 3) -> np.ndarray:
    """(F,) palette indices with one-face islands merged into their neighbours; `keep` (F,) bool marks
    faces never to change."""
    index = np.asarray(index).copy()
    ef = mesh.edge_faces
    inner = ef[:, 1] >= 0
    a, b = ef[inner, 0], ef[inner, 1]
    e = mesh.edges[inner]
    length = np.linalg.norm(mesh.vertices[e[:, 0]] - mesh.vertices[e[:, 1]], axis=1)
    n_colors = int(index.max()) + 1
    for _ in range(passes):
        same = np.zeros(mesh.n_faces, np.int64)
        np.add.at(same, a, index[a] == index[b])
        np.add.at(same, b, index[a] == index[b])
        island = same == 0
        if keep is not None:
            island &= ~keep
        if not island.any():
            break
        votes = np.zeros((mesh.n_faces, n_colors))
        np.add.at(votes, (a, index[b]), length)
        np.add.at(votes, (b, index[a]), length)
        new = index.copy()
        new[island] = votes[island].argmax(axis=1)
        index = new
    return index
