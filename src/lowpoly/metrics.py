"""Metrics for meshes and renders: triangle quality (fairness, SA<10°, smallest angle and area), overlaps and
gaps, fidelity (PSNR, SSIM, ΔE in Oklab) and palette membership.

Fairness is the mean over faces of 4·√3·area/(a²+b²+c²) (1 = equilateral); over ALPS' published 512-face
results this reproduces the 0.8208 of their Table 2.

Examples
--------
>>> import numpy as np
>>> from lowpoly.mesh import Mesh
>>> h = np.sqrt(3) / 2
>>> m = Mesh([[0, 0], [1, 0], [0.5, h]], [[0, 2, 1]], 1, h)
>>> round(mesh_quality(m)["fairness"], 6)
1.0
"""

from __future__ import annotations

import numpy as np

from . import geometry
from .color.space import srgb_to_oklab


def mesh_quality(mesh) -> dict:
    """faces, fairness (mean), SA<10° (% of faces), smallest angle (degrees), smallest area (px²)."""
    ang = np.degrees(mesh.angles.min(axis=1))
    return {
        "faces": int(mesh.n_faces),
        "fairness": float(mesh.fairness.mean()),
        "sa10": float(100.0 * np.mean(ang < 10.0)),
        "min_angle": float(ang.min()),
        "min_area": float(np.abs(mesh.areas).min()),
    }


def overlaps(vertices: np.ndarray, faces: np.ndarray) -> int:
    """Number of faces whose interior overlaps another face (0 for a valid tiling)."""
    pairs = geometry.overlapping_pairs(vertices, faces)
    return int(len(np.unique(pairs))) if len(pairs) else 0


def coverage(mesh, width: int | None = None, height: int | None = None) -> dict:
    """Pixel-centre coverage counts: how many pixels no face covers (gaps) and how many several cover."""
    from .render.raster import output_size

    w, h = output_size(mesh, width, height)
    count = np.zeros((h, w), np.int32)
    sx, sy = w / mesh.width, h / mesh.height
    ys, xs = np.mgrid[0:h, 0:w]
    px, py = (xs + 0.5) / sx, (ys + 0.5) / sy
    a, b, c = geometry.corners(mesh.vertices, mesh.faces)
    for f in range(mesh.n_faces):
        lo = np.minimum(np.minimum(a[f], b[f]), c[f])
        hi = np.maximum(np.maximum(a[f], b[f]), c[f])
        x0, x1 = max(int(lo[0] * sx) - 1, 0), min(int(hi[0] * sx) + 2, w)
        y0, y1 = max(int(lo[1] * sy) - 1, 0), min(int(hi[1] * sy) + 2, h)
        qx, qy = px[y0:y1, x0:x1], py[y0:y1, x0:x1]
        tri = np.array([a[f], b[f], c[f]])
        if geometry.signed_areas(tri, np.array([[0, 1, 2]]))[0] < 0:
            tri = tri[[0, 2, 1]]
        inside = np.ones(qx.shape, bool)
        for k in range(3):
            p, q = tri[k], tri[(k + 1) % 3]
            e = (q[0] - p[0]) * (qy - p[1]) - (q[1] - p[1]) * (qx - p[0])
            inside &= e > 0
        count[y0:y1, x0:x1] += inside
    return {"gaps": int((count == 0).sum()), "multiple": int((count > 1).sum())}


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    """Peak signal-to-noise ratio in dB between two sRGB float images in [0, 1]."""
    mse = float(np.mean((np.asarray(a, np.float64) - np.asarray(b, np.float64)) ** 2))
    return float("inf") if mse == 0 else float(10 * np.log10(1.0 / mse))


def ssim(a: np.ndarray, b: np.ndarray) -> float:
    """Structural similarity (scikit-image, over color channels) between two float images."""
    from skimage.metrics import structural_similarity

    return float(
        structural_similarity(
            np.asarray(a, np.float64), np.asarray(b, np.float64), channel_axis=2, data_range=1.0
        )
    )


def delta_e_oklab(a: np.ndarray, b: np.ndarray) -> float:
    """Mean Euclidean color difference in Oklab (×100, so ≈ 1 is just noticeable)."""
    return float(100 * np.linalg.norm(srgb_to_oklab(a) - srgb_to_oklab(b), axis=-1).mean())


def palette_membership(mesh, palette=None, tol: float = 0.5 / 255) -> float:
    """Fraction of faces whose color is exactly (within `tol`) a palette color."""
    pal = palette if palette is not None else mesh.palette
    if pal is None:
        return 0.0
    d = np.abs(mesh.colors[:, None, :] - pal.colors[None, :, :]).max(axis=2)
    return float(np.mean(d.min(axis=1) <= tol))


def fidelity(mesh, image: np.ndarray) -> dict:
    """PSNR, SSIM and Oklab ΔE of the mesh rendered at the image's size against the image."""
    from .render.raster import render

    h, w = image.shape[:2]
    out = render(mesh, w, h)
    return {"psnr": psnr(out, image), "ssim": ssim(out, image), "delta_e": delta_e_oklab(out, image)}


# -- one call for everything, and other tools' results ----------------------------------------------------
def evaluate(mesh, image: np.ndarray | None = None) -> dict:
    """Every metric of a mesh in one dict: `mesh_quality`, overlapping faces, validity and, with an image,
    `fidelity` (the mesh rendered by our rasterizer at the image's size).

    This is the one measuring function of `lowpoly compare` and the benchmarks, so our methods, ALPS'
    published SVGs and peers' SVGs are all measured by the same code.

    Examples
    --------
    >>> import numpy as np
    >>> from lowpoly.mesh import Mesh
    >>> m = Mesh([[0, 0], [8, 0], [8, 8], [0, 8]], [[0, 1, 2], [0, 2, 3]], 8, 8)
    >>> r = evaluate(m, np.full((8, 8, 3), 0.5))
    >>> r["overlaps"], r["valid"], r["psnr"]
    (0, True, inf)
    """
    out = mesh_quality(mesh)
    out["overlaps"] = overlaps(mesh.vertices, mesh.faces)
    out["valid"] = mesh.is_valid()
    if image is not None:
        if out["valid"]:
            out.update(fidelity(mesh, image))
        else:  # folded meshes render ambiguously with our rasterizer; read the SVG semantics instead
            from .export.svg import to_svg

            out.update(fidelity_of_render(render_svg(to_svg(mesh, seams=False), *image.shape[1::-1]), image))
    return out


def fidelity_of_render(render: np.ndarray, image: np.ndarray) -> dict:
    """PSNR, SSIM and Oklab ΔE of an already rendered image against the reference."""
    return {"psnr": psnr(render, image), "ssim": ssim(render, image), "delta_e": delta_e_oklab(render, image)}


def render_svg(svg: str, width: int, height: int, background: str = "#ffffff") -> np.ndarray:
    """Render SVG text with resvg (the SVG's own semantics: painter's order, opacity) to an sRGB float image.

    For results that are not tilings (primitive's translucent shapes, folded meshes)."""
    import io

    import resvg_py
    from PIL import Image

    png = resvg_py.svg_to_bytes(svg_string=svg, width=int(width), height=int(height), background=background)
    img = Image.open(io.BytesIO(bytes(png))).convert("RGB")
    if img.size != (width, height):
        img = img.resize((width, height), Image.BILINEAR)
    return np.asarray(img, dtype=np.float32) / 255.0


def load_result(path, weld_tol: float = 5e-3, snap: float = 0.25):
    """Another tool's SVG of triangles as a Mesh (`lowpoly.export.svg.load`: vertices welded within
    `weld_tol` px, boundary vertices within `snap` px of the canvas border put onto it). Not validated: the
    caller measures what it got (`evaluate` reports ``valid``)."""
    from .export.svg import load

    return load(path, weld_tol=weld_tol, snap=snap)
