"""`lowpoly batch` / `lowpoly.batch`: sweeps, output names, the manifest, failures that do not stop the batch,
resume after Ctrl-C or a kill, and Dask with a worker killed mid-batch. Small images and fast methods."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

import lowpoly
from lowpoly.batching.jobs import find_inputs, make_jobs, split_palettes
from lowpoly.batching.manifest import Manifest
from lowpoly.cli import main
from lowpoly.errors import InputError
from lowpoly.metrics import palette_membership

SRC = str(Path(__file__).resolve().parents[1] / "src")


def _photo(path: Path, name: str = "astronaut", size: int = 64) -> Path:
    from lowpoly.image import load_image, resize

    img = resize(load_image(f"example:{name}"), size, size * 3 // 4)
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray((img * 255 + 0.5).astype(np.uint8)).save(path)
    return path


def _rows(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "manifest.jsonl").read_text().splitlines()]


def _check_outputs(out: Path, rows: list[dict]) -> None:
    """Every ok row's files are complete: the mesh reads back valid with the faces asked for, the PNG opens."""
    for r in rows:
        assert r["status"] == "ok", r
        for rel in r["outputs"]:
            p = out / rel
            if p.suffix in (".svg", ".json"):
                m = lowpoly.load(p)
                assert m.is_valid() and m.n_faces == r["faces"] == r["params"]["faces"], rel
                if r["params"]["palette"]:
                    assert palette_membership(m) == 1.0, rel
            else:
                with Image.open(p) as im:
                    im.load()
                    assert im.size[0] > 0
        assert 0.0 < r["fairness"] <= 1.0 and 0.0 <= r["sa10"] <= 100.0 and r["psnr"] > 5.0


def _no_partial_files(out: Path) -> None:
    names = [p for p in out.rglob("*") if p.is_file()]
    assert not any(".lowpoly-tmp" in p.parts or p.name.endswith(".part") for p in names), names


# -- planning: names, sweeps, inputs, up-front refusals ------------------------------------------------------
def test_names_follow_the_swept_parameters(tmp_path):
    _photo(tmp_path / "in" / "a.png")
    _photo(tmp_path / "in" / "trip" / "b.jpg")
    jobs = make_jobs(
        [tmp_path / "in"],
        {"palette": ["borkfest", "#202215,#ca5a2e"], "faces": [64], "method": ["delaunay", "thinning"]},
        {"formats": ["svg", "json"]},
    )
    keys = [j.key for j in jobs]
    assert len(keys) == 8 == len(set(keys))
    assert "a_borkfest_delaunay" in keys and "trip/b_hex-202215-ca5a2e_thinning" in keys
    assert jobs[0].outputs() == [f"{jobs[0].key}.svg", f"{jobs[0].key}.json"]
    # nothing swept: the plain stem; thinning's own option only for thinning, its other jobs once each
    jobs = make_jobs(
        [tmp_path / "in" / "a.png"], {"method": ["delaunay", "thinning"], "contrast": [0.0, 8.0]}, {}
    )
    assert sorted(j.key for j in jobs) == ["a_delaunay", "a_thinning_contrast-0.0", "a_thinning_contrast-8.0"]
    assert all("contrast" not in j.params for j in jobs if j.params["method"] == "delaunay")
    assert [j.key for j in make_jobs(["example:coffee"], {}, {})] == ["coffee"]


def test_inputs_from_folders_and_globs_never_the_output_folder(tmp_path):
    _photo(tmp_path / "in" / "x" / "c.png")
    _photo(tmp_path / "in" / "d.png")
    (tmp_path / "in" / "notes.txt").write_text("not an image")
    _photo(tmp_path / "in" / "out" / "old.png")  # a previous batch's PNG inside the input folder
    found = find_inputs([tmp_path / "in"], out_dir=tmp_path / "in" / "out")
    assert sorted(s.rel for s in found) == ["d", "x/c"]
    globbed = find_inputs([str(tmp_path / "in" / "**" / "*.png")], out_dir=tmp_path / "in" / "out")
    assert sorted(s.rel for s in globbed) == ["d", "x/c"]


@pytest.mark.parametrize(
    "inputs, sweeps, export, needle",
    [
        (["nowhere/*.png"], {}, {}, "matches no files"),
        (["missing.png"], {}, {}, "does not exist"),
        (["example:astronaut"], {"palette": ["nosuchpalette"]}, {}, "unknown palette"),
        (["example:astronaut"], {"palette": ["auto:0"]}, {}, "auto:K"),
        (["example:astronaut"], {"method": ["nosuch"]}, {}, "unknown method"),
        (["example:astronaut"], {"method": ["delaunay"], "steps": [5]}, {}, "`steps` is an option of `method` alps"),
        (["example:astronaut"], {}, {"formats": "svg,gif"}, "unknown output format 'gif'"),
        (["example:astronaut"], {}, {"width_mm": 200}, "`fabricate`"),
        (["example:astronaut", "example:astronaut"], {"seed": [1, 1]}, {}, None),
    ],
)
def test_bad_batches_are_refused_before_any_work(tmp_path, inputs, sweeps, export, needle):
    out = tmp_path / "out"
    if needle is None:  # the same input twice and a repeated value: each job once, no error
        rows = lowpoly.batch(inputs, out, faces=16, size=32, workers=1, **sweeps)
        assert [r["job"] for r in rows] == ["astronaut"]
        return
    with pytest.raises(InputError, match=needle):
        lowpoly.batch(inputs, out, workers=1, **sweeps, **export)
    assert not out.exists()


def test_two_inputs_writing_one_name_are_refused(tmp_path):
    a = _photo(tmp_path / "a" / "p.png")
    b = _photo(tmp_path / "b" / "p.jpg")
    with pytest.raises(InputError, match="would both write p"):
        make_jobs([a, b], {}, {})


@settings(deadline=None)
@given(
    st.lists(
        st.one_of(
            st.sampled_from(["borkfest", "slowly", "auto:8", "pal.gpl"]),
            st.lists(st.integers(0, 0xFFFFFF).map("#{:06x}".format), min_size=1, max_size=4).map(",".join),
        ),
        min_size=1,
        max_size=5,
    )
)
def test_palette_sweeps_split_back_into_their_palettes(specs):
    merged: list[str] = []  # adjacent hex lists read as one palette, as the user typed them
    for s in specs:
        if merged and s.startswith("#") and merged[-1].startswith("#"):
            merged[-1] += "," + s
        else:
            merged.append(s)
    assert split_palettes(",".join(specs)) == merged


@settings(deadline=None, max_examples=50)  # the first example imports the methods and scikit-learn
@given(
    st.lists(st.integers(2, 4000), min_size=1, max_size=4),
    st.lists(st.sampled_from(["borkfest", "slowly", "#102030,#fafafa", "auto:4"]), min_size=1, max_size=3),
    st.lists(st.integers(0, 99), min_size=1, max_size=3),
    st.lists(st.sampled_from(["delaunay", "thinning", "alps"]), min_size=1, max_size=3),
)
def test_every_combination_is_one_job_with_its_own_name(faces, palettes, seeds, methods):
    sweeps = {"faces": faces, "palette": palettes, "seed": seeds, "method": methods}
    jobs = make_jobs(["example:astronaut", "example:coffee"], sweeps, {"formats": ["svg"]})
    n = 2 * len(set(faces)) * len(set(palettes)) * len(set(seeds)) * len(set(methods))
    assert len(jobs) == n == len({j.key for j in jobs})
    assert {(j.params["faces"], j.params["palette"], j.params["seed"], j.params["method"]) for j in jobs} == {
        (f, p, s, m) for f in faces for p in palettes for s in seeds for m in methods
    }


def test_cli_sweep_values_are_checked_item_by_item(capsys, tmp_path):
    for argv, needle in [
        (["--colors", "argmax,bogus"], "invalid choice: 'bogus'"),
        (["--faces", "64,lots"], "expected a whole number, got 'lots'"),
        (["--faces", "64,,128"], "empty value"),
    ]:
        with pytest.raises(SystemExit) as e:
            main(["batch", "example:astronaut", "-o", str(tmp_path / "o"), *argv])
        err = capsys.readouterr().err.strip()
        assert e.value.code == 2 and len(err.splitlines()) == 1 and needle in err, err
    assert not (tmp_path / "o").exists()


# -- running ---------------------------------------------------------------------------------------------------
def test_twelve_job_sweep_on_two_workers(tmp_path):
    _photo(tmp_path / "in" / "a.png", "astronaut")
    _photo(tmp_path / "in" / "sub" / "b.png", "coffee")
    out = tmp_path / "out"
    rows = lowpoly.batch(
        tmp_path / "in",
        out,
        method=["delaunay", "thinning"],
        faces=[32, 64, 96],
        palette="borkfest",
        size=64,
        formats="svg,png",
        workers=2,
    )
    assert len(rows) == 12 and all(r["status"] == "ok" for r in rows)
    manifest = _rows(out)
    assert sorted(r["job"] for r in manifest) == sorted(r["job"] for r in rows)
    assert len({r["job"] for r in manifest}) == 12
    assert "sub/b_64_thinning" in {r["job"] for r in rows}
    # the jobs ran in the pool's processes, not in this one; at most the two asked for (both taking jobs is
    # not asserted: jobs this small can all go to the first worker before the second has started)
    pids = {int(r["worker"].rsplit(":", 1)[1]) for r in rows}
    assert 1 <= len(pids) <= 2 and os.getpid() not in pids
    _check_outputs(out, manifest)
    with Image.open(out / "sub" / "b_64_thinning.png") as im:
        assert im.size == (64, 48)
    _no_partial_files(out)


def test_a_local_worker_killed_mid_batch_is_replaced_and_its_jobs_retried(tmp_path):
    out = tmp_path / "out"
    killed = {}

    def kill_the_first_worker():
        while not (out / "manifest.jsonl").exists() or not _rows(out):
            time.sleep(0.05)
        killed["pid"] = int(_rows(out)[0]["worker"].rsplit(":", 1)[1])
        os.kill(killed["pid"], signal.SIGKILL)

    killer = threading.Thread(target=kill_the_first_worker, daemon=True)
    killer.start()
    rows = lowpoly.batch(
        "example:astronaut", out, method="thinning", faces=[96, 128, 160, 192], size=160, workers=2
    )
    killer.join(timeout=5)
    assert killed and all(r["status"] == "ok" for r in rows) and len(_rows(out)) == 4
    assert any(r["attempts"] == 2 for r in rows)  # the jobs in hand when it died ran again
    _check_outputs(out, _rows(out))


def test_a_corrupt_image_is_reported_and_the_others_finish(tmp_path, capsys):
    _photo(tmp_path / "in" / "a.png")
    _photo(tmp_path / "in" / "b.png", "coffee")
    (tmp_path / "in" / "broken.jpg").write_bytes(b"\xff\xd8\xff\xe0 not really a jpeg")
    out = tmp_path / "out"
    rc = main(["batch", str(tmp_path / "in"), "-o", str(out), "--faces", "32,64", "--size", "48", "--workers", "2"])
    err = capsys.readouterr().err
    assert rc == 1
    assert "4 done, 2 failed" in err.splitlines()[-1] and "Traceback" not in err
    rows = {r["job"]: r for r in _rows(out)}
    assert len(rows) == 6
    for key in ("broken_32", "broken_64"):
        assert rows[key]["status"] == "failed" and "broken.jpg': it is truncated or corrupt" in rows[key]["error"]
        assert rows[key]["outputs"] == [] and not (out / f"{key}.svg").exists()
    _check_outputs(out, [r for k, r in rows.items() if not k.startswith("broken")])


def test_resume_skips_finished_jobs_and_redoes_changed_ones(tmp_path, capsys):
    out = tmp_path / "out"
    first = lowpoly.batch("example:astronaut", out, faces=[16, 32], size=32, workers=1)
    stamps = {p.name: p.stat().st_mtime_ns for p in out.glob("*.svg")}
    again = lowpoly.batch("example:astronaut", out, faces=[16, 32], size=32, workers=1)
    assert again == first
    assert {p.name: p.stat().st_mtime_ns for p in out.glob("*.svg")} == stamps
    # a lost output, or a new format, or other parameters: that job again; --force: all
    (out / "astronaut_16.svg").unlink()
    assert main(["batch", "example:astronaut", "-o", str(out), "--faces", "16,32", "--size", "32", "--workers", "1"]) == 0
    assert "1 done, 0 failed, 1 already done" in capsys.readouterr().err
    redo = lowpoly.batch("example:astronaut", out, faces=[16, 32], size=32, seed=4, workers=1)
    assert [r["params"]["seed"] for r in _rows(out)] == [4, 4]
    assert all(r["finished"] >= f["finished"] for r, f in zip(redo, first, strict=True))
    assert main(["batch", "example:astronaut", "-o", str(out), "--faces", "16,32", "--size", "32", "--seed", "4", "--force", "--workers", "1"]) == 0
    assert "2 done, 0 failed, 0 already done" in capsys.readouterr().err
    assert len(_rows(out)) == 2


def test_fabrication_files_are_outputs_of_the_job(tmp_path):
    out = tmp_path / "out"
    rows = lowpoly.batch(
        "example:astronaut", out, faces=24, size=32, palette="slowly", fabricate="mosaic", width_mm=120,
        workers=1,
    )
    outs = rows[0]["outputs"]
    assert "astronaut.svg" in outs and "astronaut-mosaic/mosaic-cut.svg" in outs
    assert all((out / o).is_file() for o in outs)
    assert json.loads((out / "astronaut-mosaic" / "report.json").read_text())["kind"] == "mosaic"
    (out / "astronaut-mosaic" / "bom.csv").unlink()  # a lost fabrication file: the job runs again
    again = lowpoly.batch(
        "example:astronaut", out, faces=24, size=32, palette="slowly", fabricate="mosaic", width_mm=120,
        workers=1,
    )
    assert again[0]["status"] == "ok" and (out / "astronaut-mosaic" / "bom.csv").is_file()


def test_manifest_survives_a_torn_line_and_a_second_batch_is_locked_out(tmp_path):
    out = tmp_path / "out"
    with Manifest(out) as m:
        m.append({"job": "a", "status": "ok"})
        with pytest.raises(InputError, match="another lowpoly batch"):
            Manifest(out).__enter__()
    with open(out / "manifest.jsonl", "a") as f:
        f.write('{"job": "b", "sta')  # a kill in the middle of a write
    assert list(Manifest(out).read()) == ["a"]


def _batch_cmd(out: Path, extra=()) -> list[str]:
    return [
        sys.executable, "-m", "lowpoly", "batch", "example:astronaut", "example:coffee", "-o", str(out),
        "--method", "thinning", "--faces", "128,160,192", "--palette", "borkfest,slowly", "--size", "160",
        "--format", "svg,json", "--workers", "2", *extra,
    ]  # fmt: skip


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _wait_rows(out: Path, n: int, proc, timeout: float = 240) -> int:
    end = time.monotonic() + timeout
    while time.monotonic() < end and proc.poll() is None:
        if (out / "manifest.jsonl").exists() and len(_rows(out)) >= n:
            return len(_rows(out))
        time.sleep(0.05)
    raise AssertionError(f"the batch ended or stalled before {n} jobs (rc {proc.poll()})")


def test_interrupted_and_killed_batches_resume_without_redoing_anything(tmp_path):
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": SRC}
    # 1. Ctrl-C after some jobs: exit 130, summary, nothing half-written left, not even in the staging folder
    # a shell runs a background job with Ctrl-C ignored and a child inherits that: give it the default back
    proc = subprocess.Popen(
        _batch_cmd(out), env=env, stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint
    )
    _wait_rows(out, 2, proc)
    proc.send_signal(signal.SIGINT)
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == 130, err
    assert "interrupted" in err and "rerun the same command to resume" in err and "Traceback" not in err
    _no_partial_files(out)
    # 2. a hard kill of the whole process group later on: finished jobs are all recorded and complete
    proc = subprocess.Popen(_batch_cmd(out), env=env, stderr=subprocess.PIPE, text=True, start_new_session=True)
    first = {r["job"] for r in _rows(out)}
    seen = _wait_rows(out, len(first) + 2, proc)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    done = {r["job"]: r for r in _rows(out)}
    assert first < set(done) and seen <= len(done) < 12, (first, seen, list(done))
    _check_outputs(out, list(done.values()))
    stamps = {p: p.stat().st_mtime_ns for r in done.values() for p in (out / o for o in r["outputs"])}
    # 3. the rerun does only what is left
    res = subprocess.run(_batch_cmd(out), env=env, stderr=subprocess.PIPE, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert f"{12 - len(done)} done, 0 failed, {len(done)} already done" in res.stderr
    rows = _rows(out)
    assert len(rows) == 12 and len({r["job"] for r in rows}) == 12
    assert all(r == done[r["job"]] for r in rows if r["job"] in done)
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    _check_outputs(out, rows)
    _no_partial_files(out)


# -- Dask --------------------------------------------------------------------------------------------------
def test_dask_cluster_loses_a_worker_mid_batch_and_every_job_is_done_once(tmp_path):
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "out"
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=50
    ) as cluster, distributed.Client(cluster) as client:
        pids = client.run(os.getpid)
        victim = sorted(pids.values())[0]
        killed = {}

        def kill_when_started():
            while not (out / "manifest.jsonl").exists() or len(_rows(out)) < 2:
                time.sleep(0.05)
            killed["rows"] = len(_rows(out))
            os.kill(victim, signal.SIGKILL)

        killer = threading.Thread(target=kill_when_started, daemon=True)
        killer.start()
        rows = lowpoly.batch(
            ["example:astronaut", "example:coffee"],
            out,
            method="thinning",
            faces=[128, 192, 256],
            palette=["borkfest", "slowly"],
            size=192,
            formats="svg,png",
            dask=cluster.scheduler_address,
            workers=2,
        )
        killer.join(timeout=5)
        assert killed and killed["rows"] < 12  # the worker died mid-batch
        assert victim not in client.run(os.getpid).values()
    manifest = _rows(out)
    assert len(manifest) == 12 and len({r["job"] for r in manifest}) == 12
    assert all(r["status"] == "ok" for r in rows)
    _check_outputs(out, manifest)
    _no_partial_files(out)


def test_dask_return_writes_the_files_on_the_client(tmp_path):
    pytest.importorskip("distributed")
    src = _photo(tmp_path / "in" / "a.png")
    out = tmp_path / "out"
    rows = lowpoly.batch(
        [src], out, faces=[32, 64], size=48, formats="svg,json", dask="local", dask_return=True, workers=2
    )
    assert [r["job"] for r in rows] == ["a_32", "a_64"]
    assert all(r["worker"] and r["status"] == "ok" for r in rows)
    _check_outputs(out, _rows(out))
    _no_partial_files(out)
