"""lowpoly: images to valid, palette-constrained low-poly vector art.

>>> import lowpoly
>>> mesh = lowpoly.stylize("example:astronaut", faces=128, palette="slowly", size=96)
>>> mesh.n_faces
128
"""

__version__ = "0.1.0"

from .batching import batch  # noqa: E402
from .color.palette import Palette, builtin_palettes, parse_palette  # noqa: E402
from .errors import InputError, MeshError  # noqa: E402
from .export import load, save  # noqa: E402
from .image import load_image  # noqa: E402
from .mesh import Mesh  # noqa: E402
from .pipeline import stylize  # noqa: E402
from .render import face_ids, render  # noqa: E402

__all__ = [
    "Mesh",
    "Palette",
    "InputError",
    "MeshError",
    "builtin_palettes",
    "parse_palette",
    "load_image",
    "stylize",
    "batch",
    "render",
    "face_ids",
    "save",
    "load",
]
