"""Methods: named compositions of the pipeline stages (sample → triangulate → optimize → simplify → color).

Importing this package registers every built-in method in `METHODS` (each module registers itself).
"""

from . import alps, artistic, delaunay, fast, fit, gh98, lawonn, thinning  # noqa: F401
from .registry import METHODS, Coloring, Method, Option, get_method, register, register_mesh

__all__ = ["METHODS", "Coloring", "Method", "Option", "get_method", "register", "register_mesh"]
