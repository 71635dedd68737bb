"""`simplify`: fine-to-coarse edge collapse of a 2D image mesh to exactly F faces (ALPS Sec. 3.4).

Greedy quadric-error edge collapse (Garland & Heckbert 1997/1998) over position and color, with line
quadrics (Liu et al. 2025) and per-vertex quadric scaling, written for flat 2D meshes because the libraries
flip triangles there and cannot lock vertices. See docs/simplify.md.

Examples
--------
>>> import numpy as np
>>> from lowpoly.methods.delaunay import delaunay_mesh
>>> from lowpoly.simplify import simplify
>>> m = delaunay_mesh(np.zeros((64, 64, 3), np.float32), 300, rng=np.random.default_rng(0))
>>> m = m.replace(colors=np.random.default_rng(1).random((300, 3)))
>>> s = simplify(m, 101)
>>> s.n_faces, s.is_valid()
(101, True)
"""

from __future__ import annotations

import numpy as np

from .. import geometry
from ..errors import InputError
from ..mesh import Mesh
from . import _collapse
from .quadrics import face_attribute_quadrics, line_quadrics, sample_image, vertex_attribute_quadrics


class SimplifyError(InputError):
    """The face count cannot be reached (too few faces asked for, or locked vertices / checks forbid it)."""


def _sides(mesh: Mesh) -> np.ndarray:
    tol = 1e-9 * max(mesh.width, mesh.height)
    s = geometry.border_sides(mesh.vertices, mesh.width, mesh.height, tol)
    return (s[:, 0] * 1 + s[:, 1] * 2 + s[:, 2] * 4 + s[:, 3] * 8).astype(np.int64)


def _split_longest_border_edge(verts, faces, fidx, vidx):
    """Insert the midpoint of the longest border edge: its face becomes two (the new one keeps the color).

    The new vertex gets index -1 in the vertex map (it has no vertex of the input)."""
    half = geometry.boundary_edges(faces)
    length = np.linalg.norm(verts[half[:, 1]] - verts[half[:, 0]], axis=1)
    a, b = half[np.argmax(length)]
    f = int(np.flatnonzero(((faces == a) | (faces == b)).sum(axis=1) == 2)[0])
    m = len(verts)
    verts = np.concatenate([verts, [(verts[a] + verts[b]) / 2]])
    old = faces[f].copy()
    k = int(np.flatnonzero(old == a)[0])  # the face runs a → b at corner k (it owns the directed edge)
    c = old[(k + 2) % 3]
    faces = faces.copy()
    faces[f] = [a, m, c]
    faces = np.concatenate([faces, [[m, b, c]]])
    return verts, faces, np.append(fidx, fidx[f]), np.append(vidx, -1)


def vertex_quadrics(
    mesh: Mesh,
    attributes: np.ndarray | None = None,
    image: np.ndarray | None = None,
    weights: np.ndarray | None = None,
    line_weight: float = 1e-3,
) -> np.ndarray:
    """The (V, d+1, d+1) summed quadric of every vertex: color data term + line quadrics, times `weights`."""
    v, f = mesh.vertices, mesh.faces
    if image is not None:
        img = np.asarray(image, np.float64)
        if img.ndim not in (2, 3) or img.shape[0] < 2 or img.shape[1] < 2:
            raise InputError(f"the image must be an (H, W, C) array, got shape {img.shape}")
        K = vertex_attribute_quadrics(v, f, sample_image(img, v, mesh.width, mesh.height))
    else:
        a = mesh.colors if attributes is None else np.asarray(attributes, np.float64)
        if a.ndim == 1:
            a = a[:, None]
        if a.shape[0] != mesh.n_faces or not np.all(np.isfinite(a)):
            raise InputError(f"attributes must be a finite F×k array with F = {mesh.n_faces}, got {a.shape}")
        K = face_attribute_quadrics(v, f, a)
    d = K.shape[1] - 1
    if line_weight < 0 or not np.isfinite(line_weight):
        raise InputError(f"line_weight must be a finite number >= 0, got {line_weight!r}")
    if line_weight > 0:
        K += line_quadrics(v, f, d, line_weight)
    if weights is not None:
        w = np.asarray(weights, np.float64).reshape(-1)
        if len(w) != mesh.n_vertices or not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise InputError(f"weights must be {mesh.n_vertices} finite positive numbers (one per vertex)")
        K *= w[:, None, None]
    return K


def simplify(
    mesh: Mesh,
    faces: int,
    *,
    attributes: np.ndarray | None = None,
    image: np.ndarray | None = None,
    weights: np.ndarray | None = None,
    line_weight: float = 1e-3,
    locked: np.ndarray | None = None,
    safe: bool = True,
    min_area: float | None = None,
    min_angle: float | None = None,
    fallback: bool = True,
    return_maps: bool = False,
):
    """Collapse edges of `mesh` in order of quadric error until exactly `faces` faces remain.

    Parameters
    ----------
    mesh : Mesh
        A valid planar mesh over its rectangle (it need not be valid when ``safe=False``).
    faces : int
        The exact face count of the result (at most ``mesh.n_faces``).
    attributes : (F, k) array, optional
        Flat per-face attributes for the GH98 attribute quadrics; default the mesh's colors.
    image : (H, W, C) array, optional
        Build the data term from the image instead: GH98 triangle quadrics through (x, y, pixel color at
        each vertex), which couple position and color.
    weights : (V,) array, optional
        Per-vertex quadric scaling (e.g. the sampling density): larger keeps more detail there.
    line_weight : float
        Weight of the line quadrics (Liu et al. 2025), times each vertex's area.
    locked : (V,) bool array, optional
        Vertices that never move and are never removed (the 4 corners always are).
    safe : bool
        True: reject collapses that invert or degenerate a face of the one-ring. False: plain GH98 placement
        with no geometric check (the baseline; the result may fold over).
    min_area, min_angle : float, optional
        Also reject collapses creating a face under `min_area` px² or with an angle under `min_angle`
        degrees (safe mode) — unless it is still no worse than the worst face of the one-ring it replaces,
        so slivers and tiny faces already in the mesh can be collapsed away rather than frozen. When no
        collapse passes, the thresholds are dropped for the rest of the run and
        ``meta["simplify"]["relaxed"]`` is True.
    fallback : bool
        True: when the quadric's optimum is singular or fails a check, place at the cheapest of the two
        ends and the midpoint (GH98 Sec. 4). False: the optimum only, as libigl's qslim (``p = -b A⁻¹``);
        an edge whose quadric is singular is never collapsed.
    return_maps : bool
        Also return, for each vertex and face of the result, its index in `mesh` (−1 for the one vertex
        a final border split may add; see Notes).

    Returns
    -------
    Mesh, or (Mesh, vertex_index, face_index) with `return_maps`
        Exactly `faces` faces; each surviving face keeps its color (and palette index) — colors are carried,
        not re-averaged. Valid (``validate()``) when `safe`.

    Raises
    ------
    SimplifyError (an InputError)
        When `faces` is out of range or no sequence of allowed collapses reaches it.

    Notes
    -----
    The order and placement come from the summed quadric of the two ends (ALPS Sec. 3.4: QEM over position
    and color, line quadrics, quadric scaling); the placement is the quadric's optimum, or the cheapest of
    the two ends and the midpoint when the optimum is singular or fails a check. Corners are locked, a
    border vertex only moves along its side, an edge between two border vertices collapses only along the
    border, and the link condition keeps the mesh a manifold (in both modes, as libigl's qslim does). An
    interior collapse removes two faces and a border one removes one, so the last step is a border collapse
    when one face is left to remove; the last free border vertex is kept while an odd number of faces is
    left to remove. In the rare case that no border collapse is allowed at that last step, one more
    interior edge is collapsed and the longest border edge is split at its midpoint (+1 face, never an
    inversion; ``meta["simplify"]["split"]`` is True).
    """
    if not isinstance(mesh, Mesh):
        raise InputError(f"simplify needs a lowpoly Mesh, got {type(mesh).__name__}")
    if isinstance(faces, bool) or not isinstance(faces, int | np.integer):
        raise SimplifyError(f"the face count must be a whole number, got {faces!r}")
    faces = int(faces)
    if faces < 2 or faces > mesh.n_faces:
        raise SimplifyError(
            f"cannot simplify {mesh.n_faces} faces to {faces}: ask for 2 to {mesh.n_faces} faces"
        )
    V = mesh.n_vertices
    K = vertex_quadrics(mesh, attributes, image, weights, line_weight)
    side = _sides(mesh)
    nbits = (side & 1) + (side >> 1 & 1) + (side >> 2 & 1) + (side >> 3 & 1)
    fixed = nbits >= 2
    if locked is not None:
        lk = np.asarray(locked).reshape(-1)
        if lk.dtype != bool or len(lk) != V:
            raise InputError(f"locked must be a boolean array with one entry per vertex ({V})")
        fixed |= lk
    if (mesh.n_faces - faces) % 2 and not np.any((side > 0) & ~fixed):
        raise SimplifyError(
            f"cannot simplify {mesh.n_faces} faces to {faces}: an interior collapse removes 2 faces and only "
            "a border collapse removes 1, and this mesh has no free border vertex besides the corners; ask "
            "for "
            f"{faces - 1} or {faces + 1} faces"
        )
    domain = mesh.width * mesh.height
    eps = 1e-8 * domain
    amin = eps if min_area is None else max(float(min_area), eps)
    ang = 0.0 if min_angle is None else np.radians(float(min_angle))
    P = np.array(mesh.vertices, np.float64)
    Fa = np.array(mesh.faces, np.int64)
    valive = np.ones(V, bool)
    falive = np.ones(mesh.n_faces, bool)
    fixed = fixed.copy()
    args = (mesh.width, mesh.height, bool(safe), 2 * amin, ang, 2 * eps, bool(fallback))
    status, ncoll, relaxed = _collapse.collapse_to(P, Fa, K, side, fixed, valive, falive, faces, *args)
    split = False
    if status != _collapse.OK and falive.sum() == faces + 1:
        # one face to go and no border collapse allowed: collapse one more interior edge, then split the
        # longest border edge (which adds one face and can never invert one)
        status, n2, r2 = _collapse.collapse_to(P, Fa, K, side, fixed, valive, falive, faces - 1, *args)
        ncoll, relaxed, split = ncoll + n2, relaxed or r2, status == _collapse.OK
    if status != _collapse.OK:
        raise SimplifyError(
            f"cannot simplify to {faces} faces: no allowed collapse is left at {int(falive.sum())} faces "
            "(locked vertices or the validity checks forbid every remaining one); ask for more faces"
        )
    vidx = np.flatnonzero(valive)
    fidx = np.flatnonzero(falive)
    remap = np.full(V, -1, np.int64)
    remap[vidx] = np.arange(len(vidx))
    new_faces = remap[Fa[fidx]]
    verts = P[vidx]
    # border vertices exactly on their side (a side pins one coordinate; keep it bit-exact)
    s = side[vidx]
    verts[(s & 1) > 0, 0] = 0.0
    verts[(s & 2) > 0, 1] = 0.0
    verts[(s & 4) > 0, 0] = mesh.width
    verts[(s & 8) > 0, 1] = mesh.height
    if split:
        verts, new_faces, fidx, vidx = _split_longest_border_edge(verts, new_faces, fidx, vidx)
    meta = dict(mesh.meta)
    meta["simplify"] = {"from_faces": mesh.n_faces, "collapses": int(ncoll), "safe": bool(safe),
                        "relaxed": bool(relaxed), "split": bool(split)}
    out = Mesh(
        verts,
        new_faces,
        mesh.width,
        mesh.height,
        colors=mesh.colors[fidx],
        palette=mesh.palette,
        palette_index=None if mesh.palette_index is None else mesh.palette_index[fidx],
        meta=meta,
    )
    if safe:
        out.validate()
    return (out, vidx, fidx) if return_maps else out
