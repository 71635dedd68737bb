"""The mesh as geometry other Python tools take: shapely polygons and the ``__geo_interface__`` protocol
(GeoJSON-like; read by shapely.geometry.shape, geopandas.GeoDataFrame.from_features, …).

Coordinates are the mesh's own: image pixels, y down. Each ring lists a face's corners in the mesh's
orientation (positive signed area in those coordinates) and repeats the first corner at the end.

Examples
--------
>>> from lowpoly.mesh import Mesh
>>> m = Mesh([[0, 0], [4, 0], [4, 3], [0, 3]], [[0, 1, 2], [0, 2, 3]], 4, 3, colors=[[1, 0, 0], [0, 0, 1]])
>>> [p.area for p in to_shapely(m)]
[6.0, 6.0]
>>> feature = geo_interface(m)["features"][0]
>>> feature["properties"]["fill"], feature["geometry"]["coordinates"][0][:2]
('#ff0000', [[0.0, 0.0], [4.0, 0.0]])
"""

from __future__ import annotations

import numpy as np

from ..color.palette import to_hex


def to_shapely(mesh) -> np.ndarray:
    """One shapely Polygon per face (an object array, indexed like `mesh.faces`)."""
    import shapely

    tri = mesh.vertices[mesh.faces]
    return shapely.polygons(np.concatenate([tri, tri[:, :1]], axis=1))


def geo_interface(mesh) -> dict:
    """A FeatureCollection: one Polygon feature per face with its fill color (and palette index)."""
    tri = mesh.vertices[mesh.faces]
    rings = np.concatenate([tri, tri[:, :1]], axis=1).tolist()
    pi = None if mesh.palette_index is None else mesh.palette_index.tolist()
    features = []
    for f, ring in enumerate(rings):
        props = {"face": f, "fill": to_hex(mesh.colors[f])}
        if pi is not None:
            props["palette_index"] = pi[f]
        features.append(
            {"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [ring]}, "properties": props}
        )
    return {"type": "FeatureCollection", "features": features}
