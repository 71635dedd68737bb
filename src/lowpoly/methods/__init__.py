"""Methods: named compositions of the pipeline stages (sample → triangulate → optimize → simplify → color).

Importing this package registers every built-in method in `METHODS`.
"""

from .registry import METHODS, Method, Option, get_method, register

from . import artistic  # noqa: E402,F401  (registers "artistic")
from . import delaunay  # noqa: E402,F401  (registers "delaunay")

__all__ = ["METHODS", "Method", "Option", "get_method", "register"]
