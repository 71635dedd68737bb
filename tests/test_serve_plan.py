"""The web app's color plan and subject brush, in process: a painted subject / background changes the plan
there, and every job that makes a plan (alps, colors=plan) follows the painted subject."""

from __future__ import annotations

import io

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

pytest.importorskip("fastapi")
from fastapi.testclient import TestClient  # noqa: E402
from PIL import Image  # noqa: E402

from lowpoly.serve import create_app  # noqa: E402
from lowpoly.serve.limits import Limits  # noqa: E402
from tests.serve_helpers import photo_png, wait  # noqa: E402

SIZE = 128
SKY = (0.02, 0.02, 0.22, 0.22)  # the top-left corner of the astronaut photo: background to the estimate
SUIT = (0.4, 0.55, 0.8, 0.9)  # the astronaut's suit: subject to the estimate
LIMITS = Limits(workers=1, queue=8, job_seconds=600, warm_up=False)


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(LIMITS)) as c:
        yield c


@pytest.fixture
def photo(client):
    r = client.post("/api/photos", files={"file": ("astronaut.png", photo_png(SIZE), "image/png")})
    assert r.status_code == 200, r.text
    return r.json()["photo"]


def png(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(a).save(buf, "PNG")
    return buf.getvalue()


def painted(box, value: int) -> bytes:
    """The brush's map as the page sends it: gray 128 (let the program decide), `value` inside `box`."""
    m = np.full((SIZE, SIZE), 128, np.uint8)
    x0, y0, x1, y1 = (int(round(b * SIZE)) for b in box)
    m[y0:y1, x0:x1] = value
    return png(m)


def make_plan(client, photo, faces=30, **form):
    files = {"subject": ("subject.png", form.pop("subject"), "image/png")} if "subject" in form else None
    data = {"palette": "borkfest", "detail": "0.5", "faces": str(faces), "seed": "0", **form}
    r = client.post(f"/api/photos/{photo}/plan", data=data, files=files)
    assert r.status_code == 202, r.text
    st_ = wait(client, r.json()["job"])
    assert st_["state"] == "done", st_
    return r.json()["job"], st_


def image_of(client, url) -> np.ndarray:
    r = client.get(url)
    assert r.status_code == 200, r.text
    return np.asarray(Image.open(io.BytesIO(r.content)).convert("RGB"))


def share(client, job, box) -> float:
    """Share of the plan's subject pixels inside `box` (fractions of the photo)."""
    m = image_of(client, f"/api/jobs/{job}/subject.png")[:, :, 0] > 127
    h, w = m.shape
    x0, y0, x1, y1 = box
    return float(m[int(y0 * h) : int(y1 * h), int(x0 * w) : int(x1 * w)].mean())


def test_painting_subject_and_background_changes_the_plan_there(client, photo):
    auto, st_ = make_plan(client, photo)
    assert st_["subject"] is False and 0 < st_["subject_share"] < 1
    assert share(client, auto, SKY) < 0.2 and share(client, auto, SUIT) > 0.8
    plan = image_of(client, f"/api/jobs/{auto}/plan.png")
    assert plan.shape == (SIZE, SIZE, 3)
    hexes = {"#{:02x}{:02x}{:02x}".format(*c) for c in np.unique(plan.reshape(-1, 3), axis=0).tolist()}
    assert hexes <= set(st_["palette"])  # the plan is made of the palette's colors
    overlay = image_of(client, f"/api/jobs/{auto}/overlay.png")
    assert overlay.shape == plan.shape and (overlay != plan).any()

    sky, st_ = make_plan(client, photo, subject=painted(SKY, 255))
    assert st_["subject"] is True
    assert share(client, sky, SKY) > 0.95
    assert (image_of(client, f"/api/jobs/{sky}/plan.png") != plan).any()

    suit, _ = make_plan(client, photo, subject=painted(SUIT, 0))
    assert share(client, suit, SUIT) < 0.05

    cleared, st_ = make_plan(client, photo, clear="1")
    assert st_["subject"] is False
    assert share(client, cleared, SKY) < 0.2 and share(client, cleared, SUIT) > 0.8


def test_jobs_that_make_a_plan_follow_the_painted_subject(client, photo):
    auto, _ = make_plan(client, photo)
    mine, _ = make_plan(client, photo, subject=painted(SKY, 255))  # kept for the photo's later jobs
    mine_rgb = image_of(client, f"/api/jobs/{mine}/plan.png")
    assert (mine_rgb != image_of(client, f"/api/jobs/{auto}/plan.png")).any()
    runs = {
        "alps": {"method": "alps", "options": {"steps": 2, "refine_steps": 0}},
        "colors plan": {"method": "delaunay", "colors": "plan"},
    }
    for name, body in runs.items():
        r = client.post(f"/api/photos/{photo}/stylize", json={"faces": 30, "palette": "borkfest", **body})
        st_ = wait(client, r.json()["job"])
        assert st_["state"] == "done" and st_["subject"] is True, (name, st_)
        assert st_["mesh"]["faces"] == 30
        used = image_of(client, f"/api/jobs/{st_['job']}/plan.png")
        assert (used == mine_rgb).all(), name  # the very plan the page showed, with the painted subject
    # a job that makes no plan takes no subject, and says so
    r = client.post(
        f"/api/photos/{photo}/stylize", json={"method": "delaunay", "faces": 30, "palette": "borkfest"}
    )
    st_ = wait(client, r.json()["job"])
    assert st_["state"] == "done" and st_["subject"] is False
    assert client.get(f"/api/jobs/{st_['job']}/plan.png").status_code == 404


def test_plan_refusals_are_plain(client, photo):
    r = client.post(f"/api/photos/{photo}/plan", data={"detail": "0.5"})
    assert r.status_code == 400 and "palette" in r.json()["error"]
    r = client.post(f"/api/photos/{photo}/plan", data={"palette": "borkfest", "detail": "2"})
    assert r.status_code == 400 and "detail must be" in r.json()["error"]
    text = ("subject.png", b"not a picture\n" * 20, "image/png")
    r = client.post(f"/api/photos/{photo}/plan", data={"palette": "borkfest"}, files={"subject": text})
    assert r.status_code == 415 and "text file" in r.json()["error"]
    ranking = client.post(f"/api/photos/{photo}/rank", data={"superpixels": "100"}).json()["job"]
    wait(client, ranking)
    r = client.get(f"/api/jobs/{ranking}/subject.png")
    assert r.status_code == 404 and "not a color plan" in r.json()["error"]


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    detail=st.one_of(st.text(max_size=8), st.floats(allow_nan=True).map(str)),
    faces=st.one_of(st.text(max_size=8), st.integers(-5, 10**6).map(str)),
)
def test_plan_form_fields_give_a_job_or_a_plain_400(client, photo, detail, faces):
    r = client.post(
        f"/api/photos/{photo}/plan",
        data={"palette": "borkfest", "detail": detail, "faces": faces, "clear": "1"},
    )
    assert r.status_code in (202, 400), r.text
    if r.status_code == 400:
        assert len(r.json()["error"]) > 10
    else:
        client.post(f"/api/jobs/{r.json()['job']}/cancel")
