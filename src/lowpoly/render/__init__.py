"""Rendering: rasterize a Mesh to pixels (`raster`)."""

from .raster import face_ids, render

__all__ = ["render", "face_ids"]
