"""lowpoly: images to valid, palette-constrained low-poly vector art.

>>> import lowpoly
>>> mesh = lowpoly.stylize("example:astronaut", method="delaunay", faces=128, palette="slowly", size=96)
>>> mesh.n_faces
128
"""

__version__ = "0.1.0"

# The public names load on first use (PEP 562), so `import lowpoly` and `lowpoly --version` stay fast and
# each command imports only what it needs (torch only inside the methods that optimize).
_PUBLIC = {
    "batch": "batching",
    "Palette": "color.palette",
    "builtin_palettes": "color.palette",
    "parse_palette": "color.palette",
    "InputError": "errors",
    "MeshError": "errors",
    "load": "export",
    "save": "export",
    "load_image": "image",
    "Mesh": "mesh",
    "stylize": "pipeline",
    "face_ids": "render",
    "render": "render",
}

__all__ = list(_PUBLIC)


def __getattr__(name):
    if name not in _PUBLIC:
        raise AttributeError(f"module 'lowpoly' has no attribute {name!r}")
    from importlib import import_module

    value = getattr(import_module(f".{_PUBLIC[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted([*globals(), *__all__])
