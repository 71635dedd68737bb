"""Benchmark: the numba kernels alone — edge-collapse simplification (`lowpoly.simplify`) and the thinning
ranking (`lowpoly.thinning.rank`) — on fixed inputs, for comparing a change against the code before it.

Run: ``PYTHONPATH=src python -m benchmarks.bench_kernels [--repeat N]``. Prints one JSON line: per kernel the
median wall and CPU seconds of N runs (kernels compiled or loaded from the cache beforehand). To compare two
trees, run it alternately from each in the same session and compare medians.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from lowpoly.color.faces import color_mesh
from lowpoly.image import load_image, resize, working_size
from lowpoly.methods.delaunay import delaunay_mesh
from lowpoly.sampling.superpixels import superpixel_junctions
from lowpoly.simplify import simplify
from lowpoly.thinning import rank


def _image(side: int = 512) -> np.ndarray:
    img = load_image("example:astronaut")
    w, h = working_size(img.shape[1], img.shape[0], side)
    return resize(img, w, h)


def _median(fn, repeat: int) -> dict[str, float]:
    """Median wall and CPU seconds of this process over `repeat` calls (the CPU time moves less than the
    wall time when other jobs share the cores)."""
    wall, cpu = [], []
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return {"wall": statistics.median(wall), "cpu": statistics.median(cpu)}


def cases(img: np.ndarray) -> dict:
    fine = {}
    for n in (8000, 32000):
        m = delaunay_mesh(img, n, np.random.default_rng(0))
        fine[n] = color_mesh(m, img, "mean", None, "mean")
    pts = superpixel_junctions(img, 3000)  # SLIC is not a numba kernel: outside the timing
    return {
        "simplify 8k→512": lambda: simplify(fine[8000], 512),
        "simplify 32k→512": lambda: simplify(fine[32000], 512),
        "simplify 32k→512 image term": lambda: simplify(fine[32000], 512, image=img),
        "simplify 32k→512 safe=False": lambda: simplify(fine[32000], 512, safe=False),
        "thinning rank (3000 superpixels' junctions)": lambda: rank(img, points=pts),
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args(argv)
    img = _image()
    todo = cases(img)
    for fn in todo.values():  # compile / load the numba cache outside the timings
        fn()
    print(json.dumps({name: _median(fn, a.repeat) for name, fn in todo.items()}))


if __name__ == "__main__":
    main()
