"""Islands of the plan's colors (lowpoly.plan.islands): small same-colored pieces merged, features kept."""

import numpy as np

from lowpoly.mesh import Mesh
from lowpoly.plan.islands import merge_islands, pieces
from lowpoly.triangulate import delaunay


def grid_mesh(n=6):
    xs = np.linspace(0, 60, n + 1)
    pts = np.array([[x, y] for y in xs for x in xs], float)
    return Mesh(pts, delaunay(pts), 60, 60)


def piece_of(mesh, faces: int, seed=0):
    """`faces` edge-connected faces grown from the mesh's most central face."""
    c = mesh.vertices[mesh.faces].mean(axis=1)
    start = int(np.argmin(np.linalg.norm(c - [30, 30], axis=1)))
    ef = mesh.edge_faces
    got = [start]
    while len(got) < faces:
        for a, b in ef[ef[:, 1] >= 0]:
            if (a in got) != (b in got):
                got.append(int(b if a in got else a))
                break
    return np.array(got)


def test_a_small_piece_takes_its_surround_color_and_a_kept_one_stays():
    m = grid_mesh()
    idx = np.zeros(m.n_faces, np.int64)
    shard = piece_of(m, 2)
    idx[shard] = 1
    assert (merge_islands(m, idx) == 0).all()
    assert (merge_islands(m, idx, most=1)[shard] == 1).all()  # the old rule: only one-face islands
    keep = np.zeros(m.n_faces, bool)
    keep[shard[0]] = True  # a feature on one of its faces keeps the whole piece
    assert np.array_equal(merge_islands(m, idx, keep=keep), idx)


def test_a_large_piece_stays_and_every_piece_left_is_large_or_kept():
    m = grid_mesh()
    rng = np.random.default_rng(3)
    idx = rng.integers(0, 3, m.n_faces)
    big = piece_of(m, 8)
    idx[big] = 3
    out = merge_islands(m, idx, passes=10)
    assert (out[big] == 3).all()
    assert set(np.unique(out)) <= set(np.unique(idx))  # colors only from the input
    piece, size = pieces(m.edge_faces, out, m.n_faces)
    ef = m.edge_faces[m.edge_faces[:, 1] >= 0]
    for p in np.flatnonzero(size <= 3):  # no island is left: a small piece borders no larger one
        around = [size[piece[b if piece[a] == p else a]] for a, b in ef if (piece[a] == p) != (piece[b] == p)]
        assert max(around, default=0) <= size[p]


def test_calm_background_clears_larger_background_pieces_but_not_the_subject():
    """A 6-face stray piece on the background goes (the background stays calm); the same piece on the
    subject stays (only 3-face islands go there); a background piece that only touches the subject stays."""
    from lowpoly.plan.islands import BACKGROUND_ISLAND_FACES, ISLAND_FACES, calm_background

    m = grid_mesh(8)
    shard = piece_of(m, 6)
    assert ISLAND_FACES < len(shard) <= BACKGROUND_ISLAND_FACES
    idx = np.zeros(m.n_faces, np.int64)
    idx[shard] = 1
    nobody = np.zeros(m.n_faces, bool)
    assert (calm_background(m, idx, nobody)[shard] == 0).all()
    assert np.array_equal(merge_islands(m, idx), idx)  # the ordinary merge leaves a 6-face piece
    on_subject = np.zeros(m.n_faces, bool)
    on_subject[shard] = True
    assert np.array_equal(calm_background(m, idx, on_subject), idx)
    # a background gap of 2 faces in the middle of a subject disc touches no other background face: it stays
    gap = piece_of(m, 2)
    c = m.vertices[m.faces].mean(axis=1)
    subject = np.linalg.norm(c - [30, 30], axis=1) < 22
    subject[gap] = False
    inner = m.edge_faces[m.edge_faces[:, 1] >= 0]
    assert not any((a in gap) != (b in gap) and not subject[b if a in gap else a] for a, b in inner)
    idx = np.where(subject, 2, 0)
    idx[gap] = 1
    out = calm_background(m, idx, subject)
    assert (out[gap] == 1).all() and np.array_equal(out[subject], idx[subject])


def test_a_background_piece_touching_the_subject_stays():
    """A branch the bird perches on: a 6-face background piece that borders both the subject and the rest of
    the background keeps its color, while the same piece away from the subject is calmed."""
    from lowpoly.plan.islands import calm_background

    m = grid_mesh(8)
    c = m.vertices[m.faces].mean(axis=1)
    perch = piece_of(m, 6)
    subject = (c[:, 1] < 22) & ~np.isin(np.arange(m.n_faces), perch)  # the subject's lower edge
    inner = m.edge_faces[m.edge_faces[:, 1] >= 0]
    touches = {int(b if a in perch else a) for a, b in inner if (a in perch) != (b in perch)}
    assert any(subject[f] for f in touches) and any(not subject[f] for f in touches)
    idx = np.where(subject, 2, 0)
    idx[perch] = 1
    out = calm_background(m, idx, subject)
    assert (out[perch] == 1).all()
    far = c[:, 1] < 0  # no subject at all: the same piece is a stray one and goes
    assert (calm_background(m, idx * 0 + np.isin(np.arange(m.n_faces), perch), far)[perch] == 0).all()


def test_islands_merge_on_their_own_side_of_the_silhouette():
    """A thin part of the subject whose facets took another tone (a handlebar against a wall) keeps a subject
    color — its own, or the subject's it touches — never the background's it mostly touches, when the
    silhouette is given."""
    m = grid_mesh(8)
    bar = piece_of(m, 2)
    c = m.vertices[m.faces].mean(axis=1)
    subject = c[:, 1] > 45  # the subject's body, at the top
    subject[bar] = True
    idx = np.where(subject, 2, 0)
    idx[bar] = 1  # the bar's own tone: an island
    assert (merge_islands(m, idx)[bar] == 0).all()  # without the silhouette it joins the wall
    joined = merge_islands(m, idx, subject=subject)[bar]
    assert (joined == 1).all() or (joined == 2).all()
    assert not (joined == 0).any()
