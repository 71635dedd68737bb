"""The web app in a real browser: Playwright (python) driving Debian's chromium against `lowpoly serve`.

Set LOWPOLY_WEB_OUT=folder to keep the screenshots and the measured redraw times (docs/img/web-*.png and
the figures in docs/benchmarks.md come from such a run)."""

from __future__ import annotations

import json
import os
import shutil
import statistics
import warnings
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("fastapi")
sync_api = pytest.importorskip("playwright.sync_api")

from lowpoly.export import load  # noqa: E402
from tests.serve_helpers import photo_png, running_server  # noqa: E402

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="needs Debian's chromium (apt-get install -y chromium)"
)
OUT = os.environ.get("LOWPOLY_WEB_OUT")
PAINT = (0.55, 0.08, 0.95, 0.45)  # the painted box, as fractions of the photo (the astronaut's flag and sky)


@pytest.fixture(scope="module")
def server():
    with running_server() as (base, proc):
        yield base


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(
            executable_path=CHROMIUM,
            headless=True,
            args=[
                "--no-sandbox",
                "--disable-gpu",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
            ],
        )
        yield b
        b.close()


@pytest.fixture
def page(browser, server):
    ctx = browser.new_context(viewport={"width": 1360, "height": 860}, accept_downloads=True)
    pg = ctx.new_page()
    pg.set_default_timeout(60_000)
    errors = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(server + "/")
    pg.wait_for_function("window.lowpoly.info !== null")
    yield pg
    ctx.close()
    assert not errors, errors


def shot(pg, tmp_path, name):
    path = tmp_path / f"{name}.png"
    pg.screenshot(path=str(path))
    assert path.read_bytes().startswith(b"\x89PNG")
    if OUT:
        Path(OUT).mkdir(parents=True, exist_ok=True)
        shutil.copy(path, Path(OUT) / path.name)


def set_range(pg, selector, value):
    """Move a slider as a user does: set its value and fire the input event."""
    pg.eval_on_selector(
        selector,
        "(el, v) => { el.value = v; el.dispatchEvent(new Event('input', {bubbles: true})); }",
        str(value),
    )


def triangles(pg) -> np.ndarray:
    """(T, 3, 2) the triangles drawn in the result SVG: one closed subpath "M…L…L…Z" each, in one
    <path> per color."""
    ds = pg.evaluate("Array.from(document.querySelectorAll('#result path')).map(p => p.getAttribute('d'))")
    tris = [t for d in ds for t in d.split("Z") if t]
    xy = [[float(v) for v in t.replace("M", " ").replace("L", " ").split()] for t in tris]
    assert all(len(v) == 6 for v in xy), "a subpath that is not a triangle"
    return np.array(xy).reshape(-1, 3, 2)


def drawn(pg):
    """Faces shown in the page's face count and triangles in the result SVG."""
    shown = int(pg.inner_text("#face-count").split()[0])
    return shown, len(triangles(pg))


def redraws(pg):
    return pg.evaluate("window.lowpoly.redraws.length")


def wait_redraw(pg, before):
    pg.wait_for_function(f"window.lowpoly.redraws.length > {before} && !window.lowpoly.inflight")


def vertices_in_box(pg, box):
    """Distinct mesh vertices drawn inside `box` (fractions of the photo)."""
    xy = np.unique(triangles(pg).reshape(-1, 2), axis=0)
    x0, y0, x1, y1 = (b * 512 for b in box)
    return int(((xy[:, 0] > x0) & (xy[:, 0] < x1) & (xy[:, 1] > y0) & (xy[:, 1] < y1)).sum())


def stroke(pg, canvas, box, rows=5):
    """Zigzag brush strokes across `box` (fractions of the photo) on `canvas`, the button still down."""
    pg.locator(canvas).scroll_into_view_if_needed()
    at = pg.locator(canvas).bounding_box()
    x0, y0, x1, y1 = box[0] + 0.05, box[1] + 0.05, box[2] - 0.05, box[3] - 0.05
    pg.mouse.move(at["x"] + at["width"] * x0, at["y"] + at["height"] * y0)
    pg.mouse.down()
    for y in np.linspace(y0, y1, rows):
        for x in (x0, x1):
            pg.mouse.move(at["x"] + at["width"] * x, at["y"] + at["height"] * y, steps=8)


def use_example(pg, name="astronaut"):
    pg.select_option("#example", name)
    n = redraws(pg)
    pg.click("#use-example")
    wait_redraw(pg, n)


def test_upload_then_slider_redraws_exact_face_counts(page, tmp_path):
    use_example(page)
    assert drawn(page) == (512, 512)
    t = triangles(page)
    e1, e2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    areas = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]) / 2
    assert areas.sum() == pytest.approx(512 * 512, rel=1e-3)  # they tile the photo (points rounded to 0.01)
    times = []
    for faces in [1000 + 7 * i for i in range(15)] + [200, 2000, 1000]:
        n = redraws(page)
        set_range(page, "#faces", faces)
        wait_redraw(page, n)
        assert drawn(page) == (faces, faces)
        assert page.inner_text("#faces-value") == str(faces)
        times.append(page.evaluate("window.lowpoly.redraws.at(-1)"))
    at_1000 = [t for t in times if 1000 <= t["faces"] < 1200]
    median = statistics.median(t["total_ms"] for t in at_1000)
    print(f"redraw at 512² ~1000 faces: median {median:.1f} ms over {len(at_1000)}")
    if OUT:
        Path(OUT).mkdir(parents=True, exist_ok=True)
        Path(OUT, "redraws.json").write_text(json.dumps(times, indent=1))
    # the bound is 100 ms per redraw (goal 50 ms; benchmarks/bench_web.py reports it). A CPU shared
    # several times over (load above its core count) cannot measure that: there the redraws only have to
    # stay well under a re-ranking's time, and the test says so
    load = os.getloadavg()[0]
    if load <= (os.cpu_count() or 1):
        assert median < 100, times
    else:
        warnings.warn(
            f"redraw median {median:.0f} ms not checked against 100 ms: load average {load:.1f}", stacklevel=1
        )
        assert median < 2000, times
    n = redraws(page)
    page.select_option("#palette", "borkfest")  # a palette: exact palette colors, redrawn at once
    wait_redraw(page, n)
    colors = page.evaluate(
        "Array.from(document.querySelectorAll('#result path')).map(p => p.getAttribute('fill'))"
    )
    assert set(colors) <= set(page.evaluate("window.lowpoly.info.palettes.borkfest"))
    n = redraws(page)
    set_range(page, "#contrast", 12)  # live contrast: same faces, new colors
    wait_redraw(page, n)
    assert drawn(page) == (1000, 1000)
    shot(page, tmp_path, "web-thinning")


def test_brush_puts_more_vertices_in_the_painted_area(page, tmp_path):
    use_example(page)
    n = redraws(page)
    set_range(page, "#faces", 1000)
    wait_redraw(page, n)
    before = vertices_in_box(page, PAINT)
    rank = page.evaluate("window.lowpoly.rankJob")
    stroke(page, "#brush", PAINT)
    n = redraws(page)
    page.mouse.up()
    page.wait_for_function(f"window.lowpoly.rankJob !== '{rank}'")
    wait_redraw(page, n)
    after = vertices_in_box(page, PAINT)
    assert drawn(page) == (1000, 1000)
    print(f"vertices in the painted box at 1000 faces: {before} -> {after}")
    assert after > 1.3 * before, (before, after)
    shot(page, tmp_path, "web-brush")


def upload_small(pg, tmp_path, size=128):
    f = tmp_path / "small.png"
    f.write_bytes(photo_png(size))
    pg.set_input_files("#file", str(f))
    pg.wait_for_function("window.lowpoly.photo !== null")


def choose_alps(pg, faces, steps, refine):
    pg.select_option("#method", "alps")
    pg.select_option("#palette", "borkfest")
    set_range(pg, "#faces", faces)
    pg.fill("#opt-steps", str(steps))
    pg.fill("#opt-refine_steps", str(refine))


def test_alps_job_streams_progress_and_downloads_exact_faces(page, tmp_path):
    upload_small(page, tmp_path, 96)
    choose_alps(page, 40, 10, 5)
    page.evaluate(
        "window.seen = []; new MutationObserver(() => window.seen.push(document.querySelector('#job-state').textContent))"
        ".observe(document.querySelector('#job-state'), {childList: true, characterData: true, subtree: true})"
    )
    page.click("#run")
    page.wait_for_function(
        "document.querySelector('#status').textContent.includes('faces in')", timeout=120_000
    )
    seen = page.evaluate("window.seen")
    steps = [s for s in seen if s.startswith("step ")]
    assert len(steps) >= 3, seen  # progress arrived while it ran (every 5 steps, with the mesh)
    assert page.locator("#loss").inner_text().startswith("· loss")
    assert drawn(page) == (40, 40)
    shot(page, tmp_path, "web-alps")
    with page.expect_download() as dl:
        page.click("#dl-svg")
    path = tmp_path / "alps.svg"
    dl.value.save_as(path)
    m = load(path)
    assert m.n_faces == 40 and m.is_valid()
    with page.expect_download() as dl:
        page.select_option("#kind", "mosaic")
        page.click("#dl-kind")
    assert dl.value.suggested_filename.endswith(".zip")


def test_bad_upload_shows_the_error(page, tmp_path):
    f = tmp_path / "notes.png"
    f.write_text("this is not a picture\n" * 10)
    page.set_input_files("#file", str(f))
    page.wait_for_selector("#error:not([hidden])")
    assert "text file" in page.inner_text("#error")


def test_cancel_stops_the_job(page, tmp_path):
    upload_small(page, tmp_path, 96)
    choose_alps(page, 30, 2000, 0)
    page.click("#run")
    page.wait_for_function("document.querySelector('#job-state').textContent.startsWith('step ')")
    job = page.evaluate("window.lowpoly.running")
    page.click("#cancel")
    page.wait_for_function("document.querySelector('#status').textContent.includes('cancelled')")
    st = page.evaluate(f"fetch('/api/jobs/{job}').then(r => r.json())")
    assert st["state"] == "cancelled" and st["progress"]["step"] < 2000
    assert not page.is_disabled("#run")


SKY = (0.0, 0.03, 0.24, 0.42)  # the top-left of the astronaut photo: background to the automatic estimate


def fetch_image(pg, url) -> np.ndarray:
    """An image the server sends, decoded here (fetched by the page, so through its own origin)."""
    import io

    from PIL import Image

    data = pg.evaluate(
        "(u) => fetch(u).then(r => r.arrayBuffer()).then(b => Array.from(new Uint8Array(b)))", url
    )
    return np.asarray(Image.open(io.BytesIO(bytes(data))).convert("RGB"))


def in_box(a: np.ndarray, box) -> np.ndarray:
    h, w = a.shape[:2]
    x0, y0, x1, y1 = box
    return a[int(y0 * h) : int(y1 * h), int(x0 * w) : int(x1 * w)]


def plans(pg):
    return pg.evaluate("window.lowpoly.plans")


def test_subject_brush_fixes_the_plan_and_alps_follows_it(page, tmp_path):
    use_example(page)
    n = redraws(page)
    set_range(page, "#faces", 120)  # the plan is made for the face count alps will run at
    wait_redraw(page, n)
    page.select_option("#palette", "borkfest")
    page.click("#plan-run")
    page.wait_for_function("window.lowpoly.plans === 1")
    auto = page.evaluate("window.lowpoly.planJob")
    assert page.is_visible("#plan-overlay")
    before = in_box(fetch_image(page, f"/api/jobs/{auto}/subject.png"), SKY)[..., 0] > 127
    overlay_before = in_box(fetch_image(page, f"/api/jobs/{auto}/overlay.png"), SKY)

    page.check("#paint-subject")
    page.check("#subject-on")  # "subject" over sky the automatic estimate calls background
    stroke(page, "#subject-brush", SKY, rows=7)
    page.mouse.up()
    page.wait_for_function("window.lowpoly.plans === 2")
    mine = page.evaluate("window.lowpoly.planJob")
    after = in_box(fetch_image(page, f"/api/jobs/{mine}/subject.png"), SKY)[..., 0] > 127
    overlay_after = in_box(fetch_image(page, f"/api/jobs/{mine}/overlay.png"), SKY)
    print(f"subject share in the painted box: {before.mean():.2f} automatic -> {after.mean():.2f} painted")
    assert before.mean() < 0.2 and after.mean() > 0.8, (before.mean(), after.mean())
    assert np.abs(overlay_after.astype(int) - overlay_before).mean() > 10  # the overlay changed there
    assert page.get_attribute("#plan-overlay", "src").endswith(f"/api/jobs/{mine}/overlay.png")
    assert "with your painted subject" in page.inner_text("#status")
    page.locator("#plan-panel").scroll_into_view_if_needed()  # the photo stays in view (sticky)
    shot(page, tmp_path, "web-subject")

    page.select_option("#method", "alps")  # the default color plan of alps: it takes the painted subject
    page.fill("#opt-steps", "3")
    page.fill("#opt-refine_steps", "0")
    page.click("#run")
    page.wait_for_function(
        "document.querySelector('#status').textContent.includes('faces in')", timeout=120_000
    )
    assert "with your painted subject" in page.inner_text("#status")
    assert drawn(page) == (120, 120)
    job = page.evaluate("window.lowpoly.resultJob")
    used = fetch_image(page, f"/api/jobs/{job}/plan.png")
    assert (used == fetch_image(page, f"/api/jobs/{mine}/plan.png")).all()  # the plan shown, exactly
    assert (used != fetch_image(page, f"/api/jobs/{auto}/plan.png")).any()
