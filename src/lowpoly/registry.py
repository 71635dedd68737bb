"""`Registry`: named entries (methods, fabrication kinds), each with a summary and its `Option`s.

The CLI builds its flags and help from a registry, the web app its forms, and `lookup` refuses an unknown
name with the list of known ones. `lowpoly.methods.METHODS` and `lowpoly.fabricate.KINDS` are registries.

Examples
--------
>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class Shape:
...     name: str
...     run: object
...     summary: str
...     options: tuple = ()
>>> SHAPES = Registry("shape", Shape)
>>> @SHAPES.register("square", "four equal sides")
... def square(side):
...     return side * side
>>> SHAPES.lookup("square").run(3), list(SHAPES)
(9, ['square'])
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .errors import InputError
from .options import with_default


class Registry(dict):
    """name → entry, in registration order (or `order` first); `entry(name, fn, summary, options, **extra)`
    builds an entry from a decorated function."""

    def __init__(self, what: str, entry: Callable, sort_names: bool = False, order: tuple[str, ...] = ()):
        super().__init__()
        self.what = what  # "method", "fabrication kind": for error messages
        self.entry = entry
        self.sort_names = sort_names  # list the known names sorted in errors (else in registry order)
        self.order = order  # names listed first, in this order, whenever they are registered

    def register(self, name: str, summary: str, options=(), **extra: Any):
        """Decorator: register the function as entry `name`; an `Option` declared without a default takes the
        function's default for its keyword (`lowpoly.options.with_default`)."""

        def wrap(fn):
            self.add(self.entry(name, fn, summary, tuple(with_default(o, fn) for o in options), **extra))
            return fn

        return wrap

    def add(self, entry) -> None:
        self[entry.name] = entry
        if self.order:
            rank = {n: i for i, n in enumerate(self.order)}
            for name in sorted(self, key=lambda n: rank.get(n, len(rank))):
                self[name] = self.pop(name)

    def lookup(self, name: str):
        """The entry `name`, or InputError naming the known ones."""
        if name not in self:
            names = sorted(self) if self.sort_names else list(self)
            raise InputError(f"unknown {self.what} {name!r}: choose one of {', '.join(names)}")
        return self[name]
