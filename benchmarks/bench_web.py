"""Benchmark of the web app (`lowpoly serve`): the thinning slider's redraw time measured in the page (Debian's
chromium driven by Playwright, from the slider's input event to the frame after the SVG is replaced), the
server's share of it, and the bounded loopback load test (50 clients) with the server's peak RSS.

Run: ``PYTHONPATH=src python -m benchmarks.bench_web`` (``--quick``: fewer slider moves;
``--screenshots docs/img`` also writes the page screenshots used in README.md and docs/web.md).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from PIL import Image

from benchmarks.common import table

REPO = Path(__file__).resolve().parents[1]
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def _browser(p):
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    return p.chromium.launch(executable_path=exe, headless=True, args=ARGS)


def _move(pg, faces):
    n = pg.evaluate("window.lowpoly.redraws.length")
    pg.eval_on_selector(
        "#faces",
        "(el, v) => { el.value = v; el.dispatchEvent(new Event('input', {bubbles: true})); }",
        str(faces),
    )
    pg.wait_for_function(f"window.lowpoly.redraws.length > {n} && !window.lowpoly.inflight")
    return pg.evaluate("window.lowpoly.redraws.at(-1)")


def _stats(rows, key):
    v = [r[key] for r in rows]
    return round(statistics.median(v), 1), round(float(np.percentile(v, 90)), 1)


TIMES = ["p90 ms", "max ms", ">= 100 ms", "fetch ms", "server ms", "draw+paint ms"]  # after the median


def _times(got) -> list:
    """A table row's redraw times of the redraws `got`: median, then the `TIMES` columns."""
    total = [r["total_ms"] for r in got]
    return [
        *_stats(got, "total_ms"),
        round(max(total), 1),
        sum(t >= 100 for t in total),
        _stats(got, "fetch_ms")[0],
        _stats(got, "server_ms")[0],
        _stats(got, "draw_ms")[0],
    ]


def _astronaut_page(b, base: str):
    """A page of the app at `base` with the astronaut ranked and the borkfest palette chosen."""
    pg = b.new_page(viewport={"width": 1360, "height": 860})
    pg.goto(base + "/")
    pg.wait_for_function("window.lowpoly.info !== null")
    pg.select_option("#example", "astronaut")
    pg.click("#use-example")
    pg.wait_for_function("window.lowpoly.redraws.length > 0 && !window.lowpoly.inflight")
    pg.select_option("#palette", "borkfest")
    return pg


def redraws(base: str, moves: int, shots: Path | None) -> str:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = _browser(p)
        pg = _astronaut_page(b, base)
        rows = []
        for faces, label in ((200, "200"), (1000, "1000"), (3000, "3000")):
            got = [_move(pg, faces + 2 * i) for i in range(moves)]
            load = os.getloadavg()[0]
            rows.append([label, len(got), *_times(got), round(load, 1)])
        if shots:
            _move(pg, 1000)
            pg.eval_on_selector("#contrast", "el => { el.value = 8; el.dispatchEvent(new Event('input')); }")
            pg.wait_for_timeout(500)
            pg.screenshot(path=str(shots / "web-thinning.png"))
            _screens(pg, shots)
        b.close()
    return table(["faces", "moves", "redraw median ms", *TIMES, "load avg"], rows)


def _screens(pg, shots: Path) -> None:
    """The brush and an alps job mid-run for the docs (then cancelled)."""
    box = pg.locator("#brush").bounding_box()
    rank = pg.evaluate("window.lowpoly.rankJob")
    pg.mouse.move(box["x"] + box["width"] * 0.35, box["y"] + box["height"] * 0.2)
    pg.mouse.down()
    for y in np.linspace(0.2, 0.45, 6):  # the face: more detail
        for x in (0.35, 0.62):
            pg.mouse.move(box["x"] + box["width"] * x, box["y"] + box["height"] * y, steps=6)
    pg.mouse.up()
    pg.wait_for_function(f"window.lowpoly.rankJob !== '{rank}' && !window.lowpoly.inflight")
    pg.wait_for_timeout(500)
    pg.screenshot(path=str(shots / "web-brush.png"))
    _subject(pg)
    pg.screenshot(path=str(shots / "web-subject.png"))
    pg.select_option("#method", "alps")
    pg.eval_on_selector("#faces", "el => { el.value = 400; el.dispatchEvent(new Event('input')); }")
    pg.fill("#opt-steps", "150")
    pg.fill("#opt-refine_steps", "50")
    pg.click("#run")
    pg.wait_for_function(
        "document.querySelector('#job-state').textContent.startsWith('step 6')", timeout=600_000
    )
    pg.screenshot(path=str(shots / "web-alps-running.png"))
    pg.click("#cancel")
    pg.wait_for_function("document.querySelector('#status').textContent.includes('cancelled')")
    for name in (
        "web-thinning",
        "web-brush",
        "web-subject",
        "web-alps-running",
    ):  # 256 colors: a third of the bytes
        path = shots / f"{name}.png"
        Image.open(path).convert("RGB").quantize(256, dither=Image.Dither.NONE).save(path, optimize=True)


def compare(ref: str, moves: int, rounds: int) -> str:
    """The slider's redraw at ~1000 faces, this tree against the package as of git `ref`, in the same run:
    two servers side by side, one browser, the two pages taking turns (`rounds` blocks of `moves` moves
    each), so both see the same machine load."""
    import subprocess
    import tempfile

    from playwright.sync_api import sync_playwright
    from tests.serve_helpers import running_server

    with tempfile.TemporaryDirectory(prefix="lowpoly-before-") as tmp:
        archive = subprocess.run(
            ["git", "-C", str(REPO), "archive", ref, "src"], check=True, capture_output=True
        )
        subprocess.run(["tar", "-x", "-C", tmp], input=archive.stdout, check=True)
        runs = {f"before ({ref})": Path(tmp) / "src", "after (this tree)": REPO / "src"}
        got: dict[str, list] = {name: [] for name in runs}
        with contextlib.ExitStack() as stack, sync_playwright() as p:
            b = _browser(p)
            pages = {}
            for name, src in runs.items():
                base, _ = stack.enter_context(running_server(src=src))
                pg = _astronaut_page(b, base)
                _move(pg, 1000)
                pages[name] = pg
            loads = []
            for r in range(rounds):
                for name, pg in pages.items():
                    got[name] += [_move(pg, 1000 + 2 * ((r * moves + i) % 50)) for i in range(moves)]
                loads.append(os.getloadavg()[0])
            b.close()
    rows = [[name, len(rs), *_times(rs)] for name, rs in got.items()]
    return (
        table(["code", "redraws", "median ms", *TIMES], rows)
        + f"\n\nload average during the run: {min(loads):.1f}–{max(loads):.1f}\n"
    )


def _subject(pg) -> None:
    """The automatic color plan, then "subject" painted over the sky at the top left: the overlay shows it."""
    pg.click("#plan-run")
    pg.wait_for_function("window.lowpoly.plans === 1", timeout=120_000)
    pg.check("#paint-subject")
    pg.locator("#subject-brush").scroll_into_view_if_needed()
    box = pg.locator("#subject-brush").bounding_box()
    pg.mouse.move(box["x"] + box["width"] * 0.04, box["y"] + box["height"] * 0.06)
    pg.mouse.down()
    for y in np.linspace(0.06, 0.36, 6):
        for x in (0.04, 0.2):
            pg.mouse.move(box["x"] + box["width"] * x, box["y"] + box["height"] * y, steps=6)
    pg.mouse.up()
    pg.wait_for_function("window.lowpoly.plans === 2", timeout=120_000)
    pg.locator("#plan-panel").scroll_into_view_if_needed()
    pg.wait_for_timeout(300)


def server_share(repeat: int) -> str:
    """The server's part of a redraw in this process (no HTTP), wall and CPU time: what an idle core takes."""
    import json

    from lowpoly.image import load_image
    from lowpoly.serve import work

    photo = work.Photo("bench", "astronaut", load_image("example:astronaut"))
    ranking = work.rank_photo(photo)
    rows = []
    for faces in (200, 1000, 3000):
        wall, cpu = [], []
        for i in range(repeat):
            t, c = time.perf_counter(), time.process_time()
            m = work.thinning_mesh(ranking, photo, faces + 2 * i, 0.0, "borkfest", None)
            json.dumps(work.mesh_json(m))
            wall.append(1000 * (time.perf_counter() - t))
            cpu.append(1000 * (time.process_time() - c))
        rows.append([faces, repeat, round(statistics.median(wall), 1), round(statistics.median(cpu), 1)])
    return table(["faces", "meshes", "server part wall ms", "server part CPU ms"], rows)


def load_test(base: str, proc) -> str:
    sys.path.insert(0, str(REPO))
    from tests.serve_helpers import peak_rss_mb, photo_png
    from tests.test_serve_load import CLIENTS, run_clients

    _, answers, codes, meshes, wall = run_clients(base, photo_png(128), timeout=300)
    return table(
        ["clients", "requests", "wall s", "200", "202", "503", "other", "got a mesh", "peak RSS MiB"],
        [
            [
                CLIENTS,
                len(answers),
                round(wall, 1),
                codes.get(200, 0),
                codes.get(202, 0),
                codes.get(503, 0),
                sum(v for k, v in codes.items() if k not in (200, 202, 503)),
                meshes,
                round(peak_rss_mb(proc.pid)),
            ]
        ],
    )


def run(quick: bool = False, shots: Path | None = None) -> str:
    sys.path.insert(0, str(REPO))
    if not (shutil.which("chromium") or shutil.which("chromium-browser")):
        return "## Web app (`lowpoly serve`)\n\nNot measured: needs Debian's chromium (apt-get install -y chromium).\n"
    from tests.serve_helpers import running_server

    with running_server() as (base, proc):
        slider = redraws(base, 8 if quick else 30, shots)
        load = load_test(base, proc)
    share = server_share(8 if quick else 30)
    return f"""## Web app (`lowpoly serve`)

Slider redraws measured in the page (chromium 512² astronaut, `thinning`, palette borkfest): from the
slider's `input` event to the first task after the next frame is painted, sequential moves of 2 faces
around each count. `fetch` is the request (the server's share: `server`, `Ranking.mesh` with its
validation plus the JSON), `draw+paint` replacing the SVG's paths (one per color) and painting. `load avg` is the
machine's 1-minute load during the run (2 cores, shared).

{slider}

The server's part alone, in one process without HTTP (`work.thinning_mesh` + the JSON), wall and CPU
time: the CPU time is what an idle core takes.

{share}

Load: {50} concurrent loopback clients, each uploading a 128² PNG, asking for a ranking and then a
150-face mesh (no retries); every answer is 200/202 or 503 with a message; the server's peak resident
memory (VmHWM) over its whole life, warm-up included.

{load}
"""


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--screenshots", type=Path, default=None)
    ap.add_argument(
        "--compare", metavar="GIT_REF", default=None, help="only the 1000-face redraw, before/after"
    )
    ap.add_argument("--rounds", type=int, default=6)
    a = ap.parse_args()
    if a.compare:
        sys.path.insert(0, str(REPO))
        print(compare(a.compare, 10, a.rounds))
    else:
        print(run(a.quick, a.screenshots))
