"""`Mesh`: the one type that flows through the pipeline (sample → triangulate → optimize → simplify → color →
export).

A Mesh holds primary arrays — vertices, faces, per-face colors, optional palette indices — and the domain
rectangle. Everything else (areas, angles, edges, adjacency, boundary) is a cached property computed from
those arrays by `lowpoly.geometry`. The arrays are read-only: a changed mesh is a new Mesh (`replace`), so a
cached property can never go stale.

Conventions
-----------
- Coordinates are pixels of the image, origin at the top-left corner, x to the right, y down; the domain is
  the rectangle [0, width] × [0, height].
- Faces are positive: ``cross(b - a, c - a) > 0`` in those coordinates (clockwise on screen).
- Colors are sRGB floats in [0, 1], one row per face.

Examples
--------
>>> import numpy as np
>>> from lowpoly.mesh import Mesh
>>> m = Mesh(np.array([[0, 0], [4, 0], [4, 3], [0, 3]], float), np.array([[0, 1, 2], [0, 2, 3]]), 4, 3)
>>> m.n_faces, float(m.areas.sum())
(2, 12.0)
>>> m.validate() is m  # raises MeshError when anything is wrong
True
"""

from __future__ import annotations

from functools import cached_property
from typing import Any

import numpy as np

from . import geometry
from .errors import MeshError


def _frozen(a: np.ndarray | None, dtype) -> np.ndarray | None:
    if a is None:
        return None
    a = np.array(a, dtype=dtype, copy=True)
    a.setflags(write=False)
    return a


def _cached(fn):
    """A cached property whose array is read-only, like the primary arrays: ``m.areas[0] = 0`` raises
    instead of silently corrupting the cache."""

    def get(self):
        a = fn(self)
        a.setflags(write=False)
        return a

    get.__doc__, get.__name__ = fn.__doc__, fn.__name__
    return cached_property(get)


class Mesh:
    """A planar triangle mesh with flat per-face colors over the image rectangle."""

    def __init__(
        self,
        vertices: np.ndarray,
        faces: np.ndarray,
        width: float,
        height: float,
        colors: np.ndarray | None = None,
        palette: Any = None,
        palette_index: np.ndarray | None = None,
        meta: dict | None = None,
    ):
        self.vertices = _frozen(np.asarray(vertices, dtype=np.float64).reshape(-1, 2), np.float64)
        self.faces = _frozen(np.asarray(faces, dtype=np.int64).reshape(-1, 3), np.int64)
        self.width = float(width)
        self.height = float(height)
        if colors is None:
            colors = np.full((len(self.faces), 3), 0.5)
        self.colors = _frozen(np.asarray(colors, dtype=np.float64).reshape(-1, 3), np.float64)
        self.palette = palette
        self.palette_index = _frozen(palette_index, np.int64)
        self.meta = dict(meta or {})
        if len(self.colors) != len(self.faces):
            raise ValueError(f"{len(self.colors)} colors for {len(self.faces)} faces")
        if self.palette_index is not None and len(self.palette_index) != len(self.faces):
            raise ValueError(f"{len(self.palette_index)} palette indices for {len(self.faces)} faces")

    # -- construction ---------------------------------------------------------------------------------
    def replace(self, **changes) -> Mesh:
        """A new Mesh with some primary fields changed (the caches start empty)."""
        fields = dict(
            vertices=self.vertices,
            faces=self.faces,
            width=self.width,
            height=self.height,
            colors=self.colors,
            palette=self.palette,
            palette_index=self.palette_index,
            meta=self.meta,
        )
        if "faces" in changes and "colors" not in changes:
            fields["colors"] = None
            fields["palette_index"] = None
        fields.update(changes)
        return Mesh(**fields)

    def scaled(self, width: float, height: float) -> Mesh:
        """The same mesh stretched to a new domain size (working resolution → original resolution)."""
        s = np.array([width / self.width, height / self.height])
        v = self.vertices * s
        # keep border vertices exactly on the border after the float multiply
        v[np.isclose(self.vertices[:, 0], self.width), 0] = width
        v[np.isclose(self.vertices[:, 1], self.height), 1] = height
        return self.replace(vertices=v, width=width, height=height)

    # -- sizes ------------------------------------------------------------------------------------------
    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @property
    def n_faces(self) -> int:
        return len(self.faces)

    def __len__(self) -> int:
        return self.n_faces

    def __repr__(self) -> str:
        pal = f", palette={len(self.palette)} colors" if self.palette is not None else ""
        return f"<Mesh {self.n_vertices} vertices, {self.n_faces} faces, {self.width:g}×{self.height:g}{pal}>"

    # -- other tools' views ------------------------------------------------------------------------------
    def _repr_svg_(self) -> str:
        """Notebooks show the mesh as our (seamless) SVG."""
        from .export.svg import to_svg

        return to_svg(self)

    def _repr_png_(self) -> bytes:
        """A PNG at most 800 px wide, for frontends that prefer a bitmap."""
        from .export.png import dumps

        width = min(800, max(1, int(round(self.width))))
        return dumps(self, width=width)

    @property
    def __geo_interface__(self) -> dict:
        """GeoJSON-like FeatureCollection, one Polygon per face (`lowpoly.export.geo`)."""
        from .export.geo import geo_interface

        return geo_interface(self)

    def to_shapely(self):
        """One shapely Polygon per face, as an object array indexed like `faces`."""
        from .export.geo import to_shapely

        return to_shapely(self)

    # -- derived geometry (cached) -----------------------------------------------------------------------
    @_cached
    def areas(self) -> np.ndarray:
        """Signed face areas in px² (positive for valid faces)."""
        return geometry.signed_areas(self.vertices, self.faces)

    @_cached
    def angles(self) -> np.ndarray:
        """F×3 corner angles in radians."""
        return geometry.angles(self.vertices, self.faces)

    @_cached
    def edge_lengths(self) -> np.ndarray:
        return geometry.edge_lengths(self.vertices, self.faces)

    @_cached
    def centroids(self) -> np.ndarray:
        return self.vertices[self.faces].mean(axis=1)

    @cached_property
    def _unique_edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`geometry.unique_edges` once for `edges`, `edge_faces`, `boundary_edges` and `problems`."""
        out = geometry.unique_edges(self.faces)
        for a in out:
            a.setflags(write=False)
        return out

    @_cached
    def edges(self) -> np.ndarray:
        """E×2 undirected edges (sorted vertex pairs)."""
        return self._unique_edges[0]

    @_cached
    def edge_faces(self) -> np.ndarray:
        """E×2 faces on each side of `edges` (−1 on the boundary)."""
        return geometry.edge_faces(self.faces, self._unique_edges)[1]

    @_cached
    def face_adjacency(self) -> np.ndarray:
        """K×2 pairs of faces sharing an edge."""
        sides = self.edge_faces
        return sides[sides[:, 1] >= 0]

    @_cached
    def boundary_edges(self) -> np.ndarray:
        """Directed boundary half-edges."""
        _, inverse, counts = self._unique_edges
        return geometry.directed_edges(self.faces)[counts[inverse] == 1]

    @_cached
    def boundary_vertices(self) -> np.ndarray:
        return np.unique(self.boundary_edges)

    @_cached
    def fairness(self) -> np.ndarray:
        """Per-face fairness 4·√3·area/(a²+b²+c²)."""
        return geometry.fairness(self.vertices, self.faces)

    # -- checks ----------------------------------------------------------------------------------------
    def problems(self, min_area: float | None = None) -> list[str]:
        """Every invariant this mesh breaks, as short sentences (empty when valid).

        Checked: indices in range and every vertex used; every face positive with area above `min_area`
        (default 1e-9 of the domain); every edge used by one or two faces with opposite directions
        (manifold, consistently oriented); every vertex inside the domain; boundary edges only along the
        domain's sides; angle sums of 2π inside, π on a side, π/2 at a corner; areas summing to the domain.
        The last three together mean the faces tile the rectangle exactly: a positively oriented surface
        whose boundary runs once around the rectangle covers every point the same number of times, and the
        area sum says that number is one (no gap, no overlap)."""
        out: list[str] = []
        V, F = self.n_vertices, self.n_faces
        if F == 0:
            return ["the mesh has no faces"]
        if self.faces.min() < 0 or self.faces.max() >= V:
            return [f"face indices out of range [0, {V})"]
        if (
            np.any(self.faces[:, 0] == self.faces[:, 1])
            or np.any(self.faces[:, 1] == self.faces[:, 2])
            or np.any(self.faces[:, 0] == self.faces[:, 2])
        ):
            out.append("a face repeats a vertex")
        if len(np.unique(self.faces)) != V:
            out.append(f"{V - len(np.unique(self.faces))} vertices are used by no face")
        if not np.all(np.isfinite(self.vertices)):
            return out + ["vertex coordinates are not finite"]
        domain = self.width * self.height
        thr = 1e-9 * domain if min_area is None else float(min_area)
        inverted = np.flatnonzero(self.areas < 0)
        if len(inverted):
            out.append(f"{len(inverted)} inverted faces (first: {inverted[:5].tolist()})")
        tiny = np.flatnonzero((self.areas >= 0) & (self.areas <= thr))
        if len(tiny):
            out.append(f"{len(tiny)} faces with area <= {thr:.3g} px² (first: {tiny[:5].tolist()})")
        half = geometry.directed_edges(self.faces)
        edges, inverse, counts = self._unique_edges
        if np.any(counts > 2):
            out.append(f"{int((counts > 2).sum())} non-manifold edges (used by more than two faces)")
        dup = len(np.unique(half[:, 0] * V + half[:, 1])) != len(half)  # indices are in range here
        if dup:
            out.append("inconsistent orientation: a directed edge is used twice")
        tol = 1e-7 * max(self.width, self.height)
        outside = ~geometry.point_in_domain(self.vertices, self.width, self.height, tol)
        if outside.any():
            out.append(f"{int(outside.sum())} vertices outside the {self.width:g}×{self.height:g} domain")
        bnd = half[counts[inverse] == 1]
        sides = geometry.border_sides(self.vertices, self.width, self.height, tol)
        on_same_side = (sides[bnd[:, 0]] & sides[bnd[:, 1]]).any(axis=1)
        if not on_same_side.all():
            out.append(f"{int((~on_same_side).sum())} boundary edges inside the domain (a hole or a gap)")
        if not out:
            sums = geometry.vertex_angle_sums(self.vertices, self.faces)
            n_sides = sides.sum(axis=1)
            expect = np.where(n_sides == 0, 2 * np.pi, np.where(n_sides == 1, np.pi, np.pi / 2))
            bad = np.flatnonzero(np.abs(sums - expect) > 1e-6)
            if len(bad):
                out.append(
                    f"{len(bad)} vertices whose faces fold over (angle sum off; first: {bad[:5].tolist()})"
                )
            total = float(self.areas.sum())
            if abs(total - domain) > 1e-7 * domain:
                out.append(f"faces cover {total:.6g} px² of a {domain:.6g} px² domain (gap or overlap)")
        if self.colors is not None and not np.all((self.colors >= -1e-9) & (self.colors <= 1 + 1e-9)):
            out.append("face colors outside [0, 1]")
        if self.palette_index is not None and self.palette is not None:
            pi = self.palette_index
            if pi.min() < 0 or pi.max() >= len(self.palette):
                out.append("palette indices out of range")
        return out

    def is_valid(self, min_area: float | None = None) -> bool:
        return not self.problems(min_area)

    def validate(self, min_area: float | None = None) -> Mesh:
        """Raise `MeshError` listing every broken invariant; return self when valid."""
        found = self.problems(min_area)
        if found:
            raise MeshError(found)
        return self
