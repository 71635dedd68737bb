import numpy as np
import pytest

from lowpoly.mesh import Mesh


def grid_mesh(nx: int = 3, ny: int = 2, width: float = 6.0, height: float = 4.0) -> Mesh:
    """A regular grid of nx×ny quads split along one diagonal: a valid tiling."""
    xs, ys = np.linspace(0, width, nx + 1), np.linspace(0, height, ny + 1)
    v = np.array([[x, y] for y in ys for x in xs])
    faces = []
    for j in range(ny):
        for i in range(nx):
            a, b = j * (nx + 1) + i, j * (nx + 1) + i + 1
            c, d = a + nx + 1, b + nx + 1
            faces += [[a, b, d], [a, d, c]]
    return Mesh(v, faces, width, height)


@pytest.fixture
def grid():
    return grid_mesh()


@pytest.fixture
def photo():
    """A small real photo (scikit-image's astronaut, bundled offline) at 96×96."""
    from lowpoly.image import load_image, resize

    return resize(load_image("example:astronaut"), 96, 96)
