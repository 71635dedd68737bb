"""The web app's API, in process: the thinning and stylize paths, limits, and hostile requests (each a clear
4xx with a message, the server still serving afterwards)."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

pytest.importorskip("fastapi")
from fastapi.testclient import TestClient  # noqa: E402

from lowpoly.export import load  # noqa: E402
from lowpoly.serve import LOOPBACK_NAMES, create_app, is_loopback  # noqa: E402
from lowpoly.serve.jobs import JobQueue  # noqa: E402
from lowpoly.serve.limits import Limits  # noqa: E402
from lowpoly.serve.uploads import UploadError, check_header, display_name, sniff  # noqa: E402
from tests.serve_helpers import photo_png, png_header, wait  # noqa: E402

LIMITS = Limits(max_upload_bytes=1024 * 1024, workers=1, queue=2, job_seconds=600)
QUIET = {"warm_up": False}  # the apps made for one test only skip the background warm-up


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(LIMITS)) as c:
        yield c


@pytest.fixture(scope="module")
def photo(client):
    r = client.post("/api/photos", files={"file": ("../../etc/astronaut.png", photo_png(96), "image/png")})
    assert r.status_code == 200, r.text
    return r.json()


@pytest.fixture(scope="module")
def ranking(client, photo):
    r = client.post(f"/api/photos/{photo['photo']}/rank", data={"superpixels": "400"})
    assert r.status_code == 202
    st_ = wait(client, r.json()["job"])
    assert st_["state"] == "done", st_
    return r.json()["job"], st_


def refused(r, status):
    """A refusal: the expected status and a sentence in the JSON body."""
    assert r.status_code == status, (r.status_code, r.text)
    msg = r.json()["error"]
    assert isinstance(msg, str) and len(msg) > 10
    return msg


# -- the working paths ---------------------------------------------------------------------------------------
def test_upload_keeps_only_the_display_name(photo):
    assert photo["name"] == "astronaut.png"
    assert (photo["width"], photo["height"]) == (96, 96)


def test_thinning_mesh_any_face_count_exact_and_valid(client, ranking):
    job, st_ = ranking
    assert st_["max_faces"] > 300
    for faces in (20, 101, 300):
        m = client.get(f"/api/jobs/{job}/mesh", params={"faces": faces, "palette": "borkfest"}).json()
        assert m["faces"] == faces == len(m["triangles"]) // 3 == len(m["colors"])
        assert set(m["colors"]) <= set(m["palette"])


def test_downloads_are_what_the_cli_writes(client, ranking, tmp_path):
    job, _ = ranking
    q = {"faces": 150, "palette": "slowly", "contrast": 6}
    for fmt in ("svg", "json"):
        r = client.get(f"/api/jobs/{job}/download/{fmt}", params=q)
        assert r.status_code == 200
        path = tmp_path / f"m.{fmt}"
        path.write_bytes(r.content)
        m = load(path)
        assert m.n_faces == 150 and m.is_valid()
    r = client.get(f"/api/jobs/{job}/download/png", params=q)
    assert r.content.startswith(b"\x89PNG")
    r = client.get(f"/api/jobs/{job}/download/stencil", params={**q, "width_mm": 200})
    assert r.status_code == 200 and r.content.startswith(b"PK")
    assert 'stencil-150.zip"' in r.headers["content-disposition"]


def test_alps_job_reports_progress_and_ends_with_exact_faces(client, photo):
    body = {"method": "alps", "faces": 30, "palette": "borkfest", "options": {"steps": 8, "refine_steps": 2}}
    r = client.post(f"/api/photos/{photo['photo']}/stylize", json=body)
    assert r.status_code == 202
    job = r.json()["job"]
    with client.stream("GET", f"/api/jobs/{job}/events") as s:
        events = [json.loads(line[5:]) for line in s.iter_lines() if line.startswith("data:")]
    final = events[-1]
    assert final["state"] == "done", final
    progress = [e for e in events if "step" in e]
    assert [e["step"] for e in progress][-1] == 10
    assert all(np.isfinite(e["loss"]) and len(e["mesh"]["colors"]) == e["faces"] for e in progress)
    assert final["mesh"]["faces"] == 30


def test_queue_full_is_503_with_a_message_and_cancel_frees_it(photo):
    limits = Limits(workers=1, queue=1, job_seconds=60, **QUIET)
    with TestClient(create_app(limits)) as c:
        pid = c.post("/api/photos", files={"file": ("a.png", photo_png(64), "image/png")}).json()["photo"]
        body = {"method": "alps", "faces": 20, "options": {"steps": 2000}}
        running = c.post(f"/api/photos/{pid}/stylize", json=body).json()["job"]
        t0 = time.monotonic()
        while c.get(f"/api/jobs/{running}").json()["state"] == "queued" and time.monotonic() - t0 < 30:
            time.sleep(0.05)
        queued = c.post(f"/api/photos/{pid}/stylize", json=body).json()
        assert queued["state"] == "queued" and queued["position"] == 1
        r = c.post(f"/api/photos/{pid}/stylize", json=body)
        assert "busy" in refused(r, 503) and r.headers["retry-after"]
        assert c.post(f"/api/jobs/{queued['job']}/cancel").json()["state"] == "cancelled"
        c.post(f"/api/jobs/{running}/cancel")
        assert wait(c, running)["state"] == "cancelled"


def test_time_limit_stops_a_job(photo):
    with TestClient(create_app(Limits(job_seconds=0.5, **QUIET))) as c:
        pid = c.post("/api/photos", files={"file": ("a.png", photo_png(64), "image/png")}).json()["photo"]
        job = c.post(
            f"/api/photos/{pid}/stylize", json={"method": "alps", "faces": 20, "options": {"steps": 2000}}
        )
        st_ = wait(c, job.json()["job"])
        assert st_["state"] == "failed" and "time limit" in st_["error"]


def test_photos_and_results_expire():
    with TestClient(create_app(Limits(keep_seconds=0.2, **QUIET))) as c:
        pid = c.post("/api/photos", data={"example": "camera"}).json()["photo"]
        assert c.get(f"/api/photos/{pid}/image.png").status_code == 200
        time.sleep(0.4)
        assert "upload it again" in refused(c.get(f"/api/photos/{pid}/image.png"), 404)


def test_a_method_refusal_is_reported_in_its_own_words(client, photo):
    r = client.post(
        f"/api/photos/{photo['photo']}/stylize",
        json={"method": "alps", "faces": 31, "options": {"symmetry": True}},
    )
    st_ = wait(client, r.json()["job"])
    assert st_["state"] == "failed" and "even face count" in st_["error"]


def test_palette_file(client):
    gpl = b"GIMP Palette\nName: two\n0 0 0 black\n255 255 255 white\n"
    r = client.post("/api/palette", files={"file": ("../x/two.gpl", gpl, "text/plain")})
    assert r.json() == {"name": "two", "hex": ["#000000", "#ffffff"]}
    assert "unknown palette file type" in refused(
        client.post("/api/palette", files={"file": ("p.exe", b"#000000", "text/plain")}), 400
    )


# -- hostile requests -------------------------------------------------------------------------------------------
def test_oversized_body_is_413(client):
    big = b"\0" * (LIMITS.max_upload_bytes + 10)
    assert "larger than the limit" in refused(
        client.post("/api/photos", files={"file": ("a.png", big, "image/png")}), 413
    )

    def chunks():  # no Content-Length: counted while it streams in
        for _ in range(40):
            yield b"\0" * 65536

    r = client.post(
        "/api/photos", content=chunks(), headers={"Content-Type": "multipart/form-data; boundary=x"}
    )
    assert "larger than the limit" in refused(r, 413)


def test_decompression_bomb_refused_before_decoding(client):
    r = client.post("/api/photos", files={"file": ("bomb.png", png_header(30000, 30000), "image/png")})
    msg = refused(r, 413)
    assert "megapixels" in msg
    with pytest.raises(UploadError, match="12000 × 9000"):
        check_header(png_header(12000, 9000), 40_000_000)  # under Pillow's own bomb limit, over ours


def test_text_named_png_is_415(client):
    r = client.post("/api/photos", files={"file": ("photo.png", b"hello, I am text\n" * 20, "image/png")})
    assert "text file" in refused(r, 415)
    r = client.post(
        "/api/photos", files={"file": ("photo.png", b"\x89PNG\r\n\x1a\n" + b"\xff" * 50, "image/png")}
    )
    assert "header is broken" in refused(r, 415)


def test_path_like_names_never_become_paths(client, ranking, photo, tmp_path):
    assert display_name("C:\\Users\\me\\..\\cat.jpg") == "cat.jpg"
    assert display_name("\x00\x01") == "upload"
    job, _ = ranking
    refused(client.post("/api/photos", data={"example": "../../etc/passwd"}), 400)
    refused(client.get(f"/api/jobs/{job}/download/..%2F..%2Fetc"), 404)
    refused(client.get("/api/photos/..%2F..%2Fetc/image.png"), 404)
    gpl = tmp_path / "real.gpl"  # a palette file that exists on the server is still not read
    gpl.write_text("GIMP Palette\n0 0 0 black\n255 255 255 white\n")
    assert "no files on the server" in refused(
        client.get(f"/api/jobs/{job}/mesh", params={"palette": str(gpl)}), 400
    )
    r = client.post(f"/api/photos/{photo['photo']}/stylize", json={"palette": "../palettes/x.gpl"})
    assert "no files on the server" in refused(r, 400)
    assert client.get("/static/../../serve/app.py").status_code == 404


@pytest.mark.parametrize(
    "body, needle",
    [
        (b"{not json", "not valid JSON"),
        (b"[1, 2]", "JSON object"),
        (b'{"faces": "many"}', "faces must be a whole number"),
        (b'{"faces": 1e9}', "faces must be"),
        (b'{"faces": 512.5}', "faces must be"),
        (b'{"faces": 1e999}', "faces must be"),
        (b'{"method": "nope"}', "unknown method"),
        (b'{"method": "alps", "options": {"steps": 10000000}}', "steps must be"),
        (b'{"method": "alps", "options": {"symmetry": "yes"}}', "true or false"),
        (b'{"method": "alps", "options": {"density": "/etc/passwd"}}', "no option"),
        (b'{"method": "alps", "options": [1]}', "JSON object"),
        (b'{"colors": 3}', "colors must be"),
        (b"\xff\xfe", "not valid JSON"),
    ],
)
def test_malformed_json_fields_are_400(client, photo, body, needle):
    r = client.post(
        f"/api/photos/{photo['photo']}/stylize", content=body, headers={"Content-Type": "application/json"}
    )
    assert needle in refused(r, 400)


def test_malformed_form_fields_are_400(client, photo, ranking):
    job, _ = ranking
    refused(client.post(f"/api/photos/{photo['photo']}/rank", data={"superpixels": "lots"}), 400)
    refused(client.post(f"/api/photos/{photo['photo']}/rank", data={"criterion": "x"}), 400)
    refused(client.get(f"/api/jobs/{job}/mesh", params={"faces": "-3"}), 400)
    refused(client.get(f"/api/jobs/{job}/mesh", params={"faces": "100000"}), 400)
    refused(client.get(f"/api/jobs/{job}/mesh", params={"contrast": "nan"}), 400)
    refused(client.get(f"/api/jobs/{job}/mesh", params={"colors": "argmax"}), 400)  # no palette
    refused(
        client.post("/api/photos", content=b"garbage", headers={"Content-Type": "multipart/form-data"}), 400
    )
    refused(client.post("/api/photos", data={}), 400)


def test_cut_off_upload_is_400(client):
    body = b'--xx\r\nContent-Disposition: form-data; name="file"; filename="a.png"\r\n\r\n\x89PNG\r\n\x1a\n'
    r = client.post("/api/photos", content=body, headers={"Content-Type": "multipart/form-data; boundary=xx"})
    assert r.status_code == 400 or r.status_code == 415
    assert client.get("/api/info").status_code == 200


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    data=st.one_of(
        st.binary(max_size=300), st.builds(lambda b: b"\x89PNG\r\n\x1a\n" + b, st.binary(max_size=200))
    )
)
def test_any_bytes_are_answered_with_an_image_or_a_4xx(client, data):
    r = client.post("/api/photos", files={"file": ("x.png", data, "image/png")})
    assert r.status_code == 200 or (400 <= r.status_code < 500 and r.json()["error"])


def test_loopback_server_refuses_other_host_names():
    with TestClient(create_app(Limits(**QUIET), LOOPBACK_NAMES), base_url="http://127.0.0.1:8000") as c:
        assert c.get("/api/info").status_code == 200
        assert c.get("/api/info", headers={"host": "attacker.example"}).status_code == 400


def test_finished_jobs_are_bounded():
    q = JobQueue(workers=1, queue=4, job_seconds=10, keep_seconds=60, keep=3)
    jobs = []
    for i in range(6):
        jobs.append(q.submit("n", lambda job, i=i: i))
        assert jobs[-1].wait(5)
    q.submit("n", lambda job: 0).wait(5)  # a submit drops the least recently used beyond `keep`
    assert [q.get(j.id) is not None for j in jobs] == [False, False, False, True, True, True]
    q.close()


def test_sniff_and_loopback():
    assert sniff(b"\xff\xd8\xff\xe0rest") == "JPEG"
    assert sniff(b"RIFF\0\0\0\0WEBPVP8 ") == "WEBP"
    with pytest.raises(UploadError):
        sniff(b"<svg></svg>")
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost")
    assert not is_loopback("0.0.0.0")


def test_cli_refuses_a_bad_or_busy_port_in_one_line(capsys):
    import socket

    from lowpoly.cli import main

    assert main(["serve", "--port", "70000"]) == 2
    assert "--port must be from 1 to 65535" in capsys.readouterr().err
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        assert main(["serve", "--port", str(s.getsockname()[1])]) == 2
    err = capsys.readouterr().err
    assert err.startswith("lowpoly: error: cannot listen on 127.0.0.1:") and err.count("\n") == 1
