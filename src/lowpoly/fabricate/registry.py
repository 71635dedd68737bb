"""The fabrication kinds' registry: each kind module registers its ``run`` with `register` (see
`lowpoly.fabricate`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from ..options import Option
from ..registry import Registry


@dataclass(frozen=True)
class Kind:
    name: str
    run: Callable  # run(mesh, width_mm, folder, *, image=None, **options) -> report dict
    summary: str
    options: tuple[Option, ...] = field(default_factory=tuple)


# listed as in the paper's Sec. 5 and the docs, whatever order the modules register in
KINDS: Registry = Registry(
    "fabrication kind", Kind, order=("mosaic", "stencil", "patchwork", "embroidery", "crochet")
)


def register(name: str, summary: str, options=()):
    """Decorator: register ``run(mesh, width_mm, folder, *, image, **options) -> dict`` as kind `name`."""
    return KINDS.register(name, summary, options)


def get_kind(name: str) -> Kind:
    return KINDS.lookup(name)
