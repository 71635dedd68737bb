"""Errors that lowpoly raises on purpose.

`InputError` is the user's mistake (a bad file, palette, count or path): the CLI prints its message on one
line and exits with status 2. `MeshError` is *our* mistake: a mesh that fails `Mesh.validate()`. It is never
downgraded to a warning.
"""


class InputError(ValueError):
    """Bad input from the user; the message says what was wrong and what would be right."""


class MeshError(AssertionError):
    """A mesh broke an invariant (inversion, gap, overlap, non-manifold edge, ...)."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("invalid mesh: " + "; ".join(self.problems))
