"""Benchmark of `lowpoly batch`: jobs per minute for `thinning` and `alps` at 1 and 2 local workers, and
the start-up cost one batch saves against the same jobs as separate ``lowpoly stylize`` runs.

Every figure is a whole-process wall time (``python -m lowpoly ...`` started and waited for), start-up
included, because that is what a user waits for. Within a round the commands run back to back, so their
ratios are measured under the same load.

Run: ``PYTHONPATH=src python -m benchmarks.bench_batch`` (``--quick``: fewer jobs, one round).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time

from benchmarks.common import REPO, gallery_images, table

PALETTES = ("borkfest", "slowly")
# method: (images, faces, working size) -- thinning at the default size; alps smaller, it takes minutes
SETUPS = {"thinning": (6, 512, 512), "alps": (2, 128, 128)}


def _env() -> dict:
    return {**os.environ, "PYTHONPATH": str(REPO / "src")}


def _wall(cmd: list[str]) -> float:
    t = time.perf_counter()
    subprocess.run(cmd, env=_env(), check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    return time.perf_counter() - t


def _common(method: str, faces: int, size: int) -> list[str]:
    return ["--method", method, "--faces", str(faces), "--size", str(size), "-q"]


def _batch(images, method, faces, size, workers: int) -> float:
    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, "-m", "lowpoly", "batch", *images, "-o", out, "--palette", ",".join(PALETTES)]
        return _wall(cmd + _common(method, faces, size) + ["--workers", str(workers)])


def _separate(images, method, faces, size) -> float:
    """The same jobs as one ``lowpoly stylize`` process each, one after another."""
    total = 0.0
    with tempfile.TemporaryDirectory() as out:
        for k, img in enumerate(images):
            for pal in PALETTES:
                cmd = [sys.executable, "-m", "lowpoly", "stylize", img, "-o", f"{out}/{k}_{pal}.svg"]
                total += _wall(cmd + ["--palette", pal] + _common(method, faces, size))
    return total


def measure(method: str, n_images: int, faces: int, size: int, rounds: int, separate: bool) -> dict:
    images = list(gallery_images().values())[:n_images]
    times: dict[str, list[float]] = {"w1": [], "w2": [], "separate": []}
    for _ in range(rounds):
        times["w1"].append(_batch(images, method, faces, size, 1))
        times["w2"].append(_batch(images, method, faces, size, 2))
        if separate:
            times["separate"].append(_separate(images, method, faces, size))
    med = {k: statistics.median(v) for k, v in times.items() if v}
    ratios = {
        "w1/w2": statistics.median(a / b for a, b in zip(times["w1"], times["w2"], strict=True)),
    }
    if separate:
        ratios["separate/w1"] = statistics.median(
            a / b for a, b in zip(times["separate"], times["w1"], strict=True)
        )
    return {"jobs": len(images) * len(PALETTES), "median": med, "ratios": ratios, "rounds": rounds}


def run(quick: bool = False) -> str:
    load = os.getloadavg()[0]
    results = {}
    for method, (n, faces, size) in SETUPS.items():
        n = 2 if quick and method == "thinning" else (1 if quick else n)
        rounds = 1 if quick or method == "alps" else 3
        results[method] = measure(method, n, faces, size, rounds, separate=method == "thinning")
    rows = []
    for method, r in results.items():
        n, faces, size = SETUPS[method]
        for w in (1, 2):
            s = r["median"][f"w{w}"]
            speed = "1" if w == 1 else f"{r['ratios']['w1/w2']:.2f}"
            rows.append([method, f"{faces} / {size} px", r["jobs"], w, r["rounds"], s, 60 * r["jobs"] / s, speed])
    t = results["thinning"]
    jobs = t["jobs"]
    sep, w1 = t["median"]["separate"], t["median"]["w1"]
    return "\n\n".join(
        [
            "## Batches (`lowpoly batch`)",
            f"Jobs per minute of one `lowpoly batch` process over {len(PALETTES)} palettes × the first gallery "
            "images, local workers (`--workers`), whole-process wall time with start-up (Python, torch, "
            "numba's cached kernels) and writing the SVGs and the manifest; median of the rounds. The "
            f"2 cores are shared with other work (load average {load:.1f} when the suite started): where "
            "they are already busy, a second worker competes with other processes instead of filling an "
            "idle core, so the speed-up column is what this run got, not what an idle machine gets.",
            table(
                ["method", "faces / size", "jobs", "workers", "rounds", "wall s", "jobs per min", "speed-up"],
                rows,
            ),
            f"The same {jobs} `thinning` jobs as {jobs} separate `lowpoly stylize` processes, one after "
            f"another: {sep:.1f} s against {w1:.1f} s for one batch on 1 worker (ratio "
            f"{t['ratios']['separate/w1']:.2f}, median of paired rounds): a batch saves about "
            f"{(sep - w1) / max(jobs - 1, 1):.2f} s of start-up per job after the first.",
        ]
    )


if __name__ == "__main__":
    print(run(quick="--quick" in sys.argv))
