"""Benchmark: score distillation's cost on this machine, with the tiny random models of the tests (built from
configs; their numbers say what the plumbing costs, not what a real model costs), and a real run when the user
points to real weights.

- the SDS guidance call (resize, VAE encode, UNet + ControlNet with CFG, backward to the render) beside the image
  guidance on the same render, CPU (and CUDA when there is one);
- whole `generate` and `stylize --guidance sds` runs on the tiny models;
- with ``LOWPOLY_SD_MODEL`` (and optionally ``LOWPOLY_CONTROLNET``): `generate` with those weights, scored by
  CLIP against the prompt when ``LOWPOLY_CLIP_MODEL`` is set too.

Run: ``PYTHONPATH=src python -m benchmarks.bench_sds [--quick]``.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common import table

PROMPT = "an ice cream cone"


def _devices() -> list[str]:
    import torch

    return ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])


def _device_name(dev: str) -> str:
    import torch

    return torch.cuda.get_device_name(0) if dev == "cuda" else "CPU (1 torch thread)"


def _paired_steps(guides, render, repeat: int) -> list[tuple[float, float]]:
    """(median wall s, median CPU s) of one loss + backward to the render for each guide, the guides called in
    turn (A B A B ...) so that a drift in the machine's speed hits them alike."""
    import statistics

    import torch

    def step(guide):
        render.grad = None
        guide(render).backward()
        if render.is_cuda:
            torch.cuda.synchronize()

    for g in guides:  # warm-up
        step(g)
        step(g)
    wall = [[] for _ in guides]
    cpu = [[] for _ in guides]
    for _ in range(repeat):
        for i, g in enumerate(guides):
            t, c = time.perf_counter(), time.process_time()
            step(g)
            wall[i].append(time.perf_counter() - t)
            cpu[i].append(time.process_time() - c)
    return [(statistics.median(w), statistics.median(c)) for w, c in zip(wall, cpu, strict=True)]


def step_times(root: Path, repeat: int) -> str:
    import torch
    from tests.tiny_diffusion import build_sd

    from lowpoly.models import load_diffusion
    from lowpoly.optimize.guidance import ImageGuidance
    from lowpoly.optimize.sds import SDSConfig, SDSGuidance

    paths = build_sd(root)
    rows = []
    for dev in _devices():
        models = load_diffusion(paths["model"], device=dev)
        g = SDSGuidance(models, PROMPT, depth=torch.rand(64, 64).numpy(), config=SDSConfig(), steps=1000)
        render = torch.rand(256, 256, 3, device=dev, requires_grad=True)
        image = ImageGuidance(torch.rand(256, 256, 3, device=dev))

        (ts, cs), (ti, ci) = _paired_steps([g, image], render, repeat)
        rows.append([_device_name(dev), 1000 * ts, 1000 * ti, ts / ti, 1000 * cs, 1000 * ci])
    head = [
        "device",
        "SDS + backward, wall (ms)",
        "image guidance, wall (ms)",
        "ratio",
        "SDS CPU (ms)",
        "image CPU (ms)",
    ]
    return (
        "### One guidance step on a 256² render (tiny random SD 1.x-style model + depth ControlNet)\n\n"
        + table(head, rows)
        + "\n\nMedians of calls made in turn (SDS, image, SDS, ...) after two warm-ups each; the tiny model sees 32² pixels (4×16×16 latents), so this "
        "is the cost of the plumbing (resize, augmentations, VAE, CFG batch, backward), not of a real UNet.\n"
    )


def whole_runs(root: Path, quick: bool) -> str:
    from tests.tiny_diffusion import build_dpt, build_sd

    from lowpoly.cli import main

    paths = build_sd(root)
    dpt = build_dpt(root)
    steps, faces = (10, 64) if quick else (40, 128)
    out = root / "out.svg"
    common = ["--faces", str(faces), "--steps", str(steps), "--refine-steps", "10", "-q"]
    runs = {
        "alps, image guidance": ["stylize", "example:astronaut", "-o", str(out), "--method", "alps"]
        + ["--size", "128", "--palette", "slowly"],
        "alps --guidance sds (+ depth model)": [
            "stylize",
            "example:astronaut",
            "-o",
            str(out),
            "--method",
            "alps",
        ]
        + ["--size", "128", "--palette", "slowly", "--guidance", "sds", "--prompt", PROMPT]
        + ["--model", str(paths["model"]), "--depth-model", str(dpt)],
        "alps --guidance image+sds": ["stylize", "example:astronaut", "-o", str(out), "--method", "alps"]
        + ["--size", "128", "--palette", "slowly", "--guidance", "image+sds", "--prompt", PROMPT]
        + ["--model", str(paths["model"])],
        "generate": ["generate", PROMPT, "-o", str(out), "--model", str(paths["model"]), "--size", "128"]
        + ["--palette", "borkfest"],
    }
    main(runs["alps, image guidance"] + common)  # warm-up: numba's compile cache, the libraries' first calls
    rows = []
    for name, args in runs.items():
        t, c = time.perf_counter(), time.process_time()
        rc = main(args + common)
        wall, cpu = time.perf_counter() - t, time.process_time() - c
        rows.append([name, wall, cpu, "ok" if rc == 0 else f"exit {rc}"])
    return (
        f"### Whole runs on the tiny models (CPU, F = {faces}, {steps} + 10 steps, 128 px)\n\n"
        + table(["run", "wall s", "CPU s", "result"], rows)
        + "\n\nOne run each in this process after one uncounted warm-up run (the libraries imported, models loaded "
        "from disk every run).\n"
    )


def real_model(quick: bool) -> str:
    model = os.environ.get("LOWPOLY_SD_MODEL")
    if not model:
        return (
            "### Real weights\n\nNot run: set `LOWPOLY_SD_MODEL` (and `LOWPOLY_CONTROLNET`, `LOWPOLY_CLIP_MODEL`) to "
            "local weights to time `generate` with them and score the result.\n"
        )
    from lowpoly.generate import generate
    from lowpoly.render.raster import render
    from lowpoly.semantic import Scorer

    scorer, skipped = Scorer.from_paths(None, None)
    rows = []
    for dev in _devices()[-1:]:  # the GPU when there is one
        t = time.perf_counter()
        mesh = generate(
            PROMPT,
            512,
            model=model,
            controlnet=os.environ.get("LOWPOLY_CONTROLNET"),
            palette="borkfest",
            steps=50 if quick else 250,
            device=dev,
        )
        sec = time.perf_counter() - t
        clip = ""
        if scorer is not None:
            clip = scorer.scores(render(mesh, 512, 512), prompt=PROMPT)["clip_text"]
        rows.append([_device_name(dev), sec, mesh.n_faces, str(mesh.is_valid()), clip])
    note = "; ".join(skipped) if skipped else "CLIP text score from the local model."
    return (
        f"### Real weights: `generate` with `{Path(model).name}`\n\n"
        + table(["device", "seconds", "faces", "valid", "CLIP (prompt)"], rows)
        + f"\n\n{note}\n"
    )


def run(quick: bool = False) -> str:
    try:
        import diffusers  # noqa: F401
    except ImportError:
        return (
            "## Score distillation\n\nSkipped: diffusers is not installed (`pip install 'lowpoly[sds]'`).\n"
        )
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # as `alps` runs
    t = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            parts = [
                "## Score distillation",
                step_times(Path(tmp) / "a", 5 if quick else 20),
                whole_runs(Path(tmp) / "b", quick),
                real_model(quick),
            ]
    finally:
        torch.set_num_threads(threads)
    parts.append(f"(suite time {time.perf_counter() - t:.0f} s)\n")
    return "\n".join(parts)


if __name__ == "__main__":
    print(run(quick="--quick" in sys.argv))
