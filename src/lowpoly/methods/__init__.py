"""Methods: named compositions of the pipeline stages (sample → triangulate → optimize → simplify → color).

Importing this package registers every built-in method in `METHODS`.
"""

from . import (
    delaunay,  # noqa: E402,F401  (registers "delaunay")
    gh98,  # noqa: E402,F401  (registers "gh98")
)
from .registry import METHODS, Method, Option, get_method, register

__all__ = ["METHODS", "Method", "Option", "get_method", "register"]
