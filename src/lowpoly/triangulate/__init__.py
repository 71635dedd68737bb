"""Triangulation: point sets → faces (`delaunay`)."""

from .delaunay import delaunay, orient

__all__ = ["delaunay", "orient"]
