"""Fine-to-coarse simplification: 2D edge collapse to exactly F faces (ALPS Sec. 3.4).

>>> from lowpoly.simplify import simplify  # simplify(mesh, faces, ...) -> Mesh
"""

from .decimate import SimplifyError, simplify, vertex_quadrics

__all__ = ["simplify", "vertex_quadrics", "SimplifyError"]
