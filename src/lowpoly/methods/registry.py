"""The method registry: each method is a short function composing stages, registered by name.

A method module decorates its entry point with `register`; the CLI builds its flags from the `Option`s a
method declares, and `lowpoly.stylize` looks methods up by name.

A method's function is called as ``run(image, faces, *, palette, colors, rng, progress, **options)`` with the
image at working resolution (float32 sRGB, H×W×3), the exact face count (or None where the method allows
another size control), a `Palette` or None, the color mode ('argmax' | 'softmax' | 'mean'), a NumPy Generator
and a progress flag; it returns a colored `Mesh` over that image's domain.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..errors import InputError


@dataclass(frozen=True)
class Option:
    """A method-specific parameter, exposed as a CLI flag and a keyword argument."""

    flag: str  # e.g. "--contrast"
    dest: str  # keyword name passed to the method
    type: Callable | None = float
    default: Any = None
    help: str = ""
    choices: tuple | None = None
    action: str | None = None  # e.g. "store_true"
    metavar: str | None = None


@dataclass(frozen=True)
class Method:
    name: str
    run: Callable
    summary: str
    options: tuple[Option, ...] = field(default_factory=tuple)
    faces_optional: bool = False  # True when another option (e.g. --points) can set the size instead
    default_stat: str = "mean"


METHODS: dict[str, Method] = {}


def register(name: str, summary: str, options=(), faces_optional: bool = False, default_stat: str = "mean"):
    """Decorator: register `run` as method `name` (see the module docstring for its signature)."""

    def wrap(run):
        METHODS[name] = Method(name, run, summary, tuple(options), faces_optional, default_stat)
        return run

    return wrap


def get_method(name: str) -> Method:
    if name not in METHODS:
        raise InputError(f"unknown method {name!r}: choose one of {', '.join(sorted(METHODS))}")
    return METHODS[name]
