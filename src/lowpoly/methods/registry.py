"""The method registry: each method is a short function composing stages, registered by name.

The registry owns what every method shares: the head (`Method.run` takes the image at working resolution,
the face count, the coloring and the seeded rng) and, for a method that only builds a mesh, the coloring
tail. So a method is one of

- a **mesh builder**, ``build(image, faces, rng, progress, **options) -> Mesh`` (uncolored, or with colors
  that the tail replaces), registered with `register_mesh`: the registry colors its faces from the image
  (`lowpoly.color.faces.color_mesh` with the request's statistic, palette and color mode);
- a **full method**, ``run(image, faces, coloring, rng, progress, **options) -> Mesh`` (colored), registered
  with `register`, for a method whose coloring is part of the algorithm (`artistic`, `thinning`, `alps`).

``image`` is float32 sRGB (H×W×3) at working resolution, ``faces`` the exact face count (or None where the
method allows another size control), ``coloring`` a `Coloring` (palette or None, color mode 'argmax' |
'softmax' | 'mean', face statistic), ``rng`` a NumPy Generator and ``progress`` a flag. The CLI builds its
flags from the `Option`s a method declares, and `lowpoly.stylize` looks methods up by name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..options import Option
from ..registry import Registry


@dataclass(frozen=True)
class Coloring:
    """How a method colors its faces: `palette` (a `Palette` or None), `colors` ('argmax' | 'softmax' |
    'mean') and `stat` ('mean' | 'band', how a face's color is read from its pixels)."""

    palette: Any = None
    colors: str = "argmax"
    stat: str = "mean"


@dataclass(frozen=True)
class Method:
    name: str
    fn: Callable  # the registered function: a mesh builder or a full method (see the module docstring)
    summary: str
    options: tuple[Option, ...] = field(default_factory=tuple)
    faces_optional: bool = False  # True when another option (e.g. --points) can set the size instead
    default_stat: str = "mean"
    builds_mesh: bool = False  # fn is a mesh builder: the registry adds the coloring tail

    def run(
        self, image, faces, *, palette=None, colors="argmax", rng=None, progress=False, stat=None, **options
    ):
        """The colored Mesh of `image` with `faces` faces (the one head every method shares)."""
        coloring = Coloring(palette, colors, stat or self.default_stat)
        if not self.builds_mesh:
            return self.fn(image, faces, coloring, rng, progress, **options)
        from ..color.faces import color_mesh

        mesh = self.fn(image, faces, rng, progress, **options)
        return color_mesh(mesh, image, coloring.stat, coloring.palette, coloring.colors)


METHODS: Registry = Registry("method", Method, sort_names=True)


def _registrar(name: str, summary: str, options, **fields):
    def wrap(fn):
        METHODS.register(name, summary, options, **fields)(fn)
        # the module's name for it becomes the shared head, so ``delaunay.run(image, faces, rng=...)``
        # is called as before; the registered function itself is `METHODS[name].fn`
        return METHODS[name].run

    return wrap


def register(name: str, summary: str, options=(), faces_optional: bool = False, default_stat: str = "mean"):
    """Decorator: register a full method ``run(image, faces, coloring, rng, progress, **options)``; it
    returns the method's `Method.run`."""
    return _registrar(name, summary, options, faces_optional=faces_optional, default_stat=default_stat)


def register_mesh(
    name: str, summary: str, options=(), faces_optional: bool = False, default_stat: str = "mean"
):
    """Decorator: register a mesh builder ``build(image, faces, rng, progress, **options) -> Mesh``; the
    registry colors its faces. It returns the method's `Method.run`."""
    return _registrar(
        name, summary, options, faces_optional=faces_optional, default_stat=default_stat, builds_mesh=True
    )


def get_method(name: str) -> Method:
    return METHODS.lookup(name)


__all__ = ["METHODS", "Coloring", "Method", "Option", "get_method", "register", "register_mesh"]
