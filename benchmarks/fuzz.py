"""The hardening campaign: thousands of seeded random `lowpoly.stylize` calls, each of which must end in a
valid result or a clear refusal.

A case is drawn from its index alone (``numpy.random.default_rng([seed, index])``): an image family (noise,
gradients, solid colors, thin lines, checkerboards, strips from 1×1 to 900×4, 16-bit, gray, RGBA, integer
arrays, NaN/inf floats), a face count from 1 to beyond the pixel count, a palette (none, built-in, 1 to 64
random colors, auto:K), a color mode, a method and random method options (some outside their range, some of
the wrong type), and for `alps` its modes with bounded steps.

Verdicts:
  ok       valid mesh (`Mesh.validate`), exactly F faces, and with ``colors='argmax'`` every face color a
           palette color with a matching palette index
  refused  `InputError` with a one-line message
  FAIL     anything else: another exception, a `MeshError`, a failed check above, a multi-line message, a
           crashed worker (e.g. a segfault), a case over the CPU-time limit (60 s) or the wall-time
           guard against hangs (600 s)

Every 50th ok case is run a second time in the same worker; ``det`` says whether both results were equal.

Run (resumable: finished cases are read back from the results file and skipped)::

    python -m benchmarks.fuzz --cases 10000 --jobs 2
    python -m benchmarks.fuzz --cases 10000 --jobs 2 --write   # also the table in docs/benchmarks.md
    python -m benchmarks.fuzz --cases 500 --seed 1 --only fit --results out/fuzz-fit.jsonl   # one method
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import sys
import time
import traceback
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "out" / "fuzz.jsonl"  # /out/ is git-ignored
DOC = REPO / "docs" / "benchmarks.md"
START, END = "<!-- fuzz:start -->", "<!-- fuzz:end -->"
# alps costs ~2 s a case whatever the image (it fits its color field and renders at 256 px): a smaller share
METHOD_WEIGHTS = {"delaunay": 5, "thinning": 4, "gh98": 4, "lawonn": 4, "artistic": 4, "alps": 1, "fit": 0}
# `fit` came after the 10 000-case campaign: weight 0 keeps every earlier case as it was (a zero weight at the
# end leaves numpy's draw of the others unchanged); `--only fit` runs a campaign of it alone
ONLY = os.environ.get("LOWPOLY_FUZZ_ONLY")  # the environment reaches the worker processes too
MODES = ("argmax", "softmax", "mean", None)
BUILTIN = ("borkfest", "slowly", "pico-8", "gameboy", "black-white", "grayscale-8")
DETERMINISM_EVERY = 50


# -- cases ----------------------------------------------------------------------------------------------
def _size(rng) -> tuple[int, int]:
    r = rng.random()
    if r < 0.08:  # degenerate and tiny
        return int(rng.integers(1, 5)), int(rng.integers(1, 5))
    if r < 0.16:  # strips
        long, short = int(rng.integers(100, 901)), int(rng.integers(2, 9))
        return (long, short) if rng.random() < 0.5 else (short, long)
    if r < 0.96:
        return int(rng.integers(5, 97)), int(rng.integers(5, 97))
    return int(rng.integers(97, 241)), int(rng.integers(97, 241))


def make_image(rng, w: int, h: int):
    """(array, family) of one of the image families."""
    fam = rng.choice(
        [
            "noise",
            "gradient",
            "solid",
            "lines",
            "checker",
            "uint16",
            "gray",
            "rgba",
            "ints",
            "nan",
            "nearflat",
        ]
    )
    y, x = np.mgrid[0:h, 0:w]
    if fam == "noise":
        a = rng.random((h, w, 3))
    elif fam == "gradient":
        a = np.stack([x / max(w - 1, 1), y / max(h - 1, 1), 0.5 + 0 * x], -1)
    elif fam == "solid":
        a = np.broadcast_to(rng.random(3), (h, w, 3)).copy()
    elif fam == "lines":
        a = np.ones((h, w, 3))
        a[:: int(rng.integers(2, 12)), :] = 0
        a[:, :: int(rng.integers(2, 14))] = [1, 0, 0]
    elif fam == "checker":
        k = int(rng.integers(1, 9))
        a = np.repeat((((x // k) + (y // k)) % 2)[:, :, None], 3, 2).astype(float)
    elif fam == "nearflat":
        a = 0.4 + 0.01 * rng.random((h, w, 3))
    else:
        a = rng.random((h, w, 3))
    if fam == "uint16":
        return (a * 65535).astype(np.uint16), fam
    if fam == "gray":
        return (a[:, :, 0] * 255).astype(np.uint8), fam
    if fam == "rgba":
        return np.concatenate([(a * 255).astype(np.uint8), rng.integers(0, 256, (h, w, 1), np.uint8)], 2), fam
    if fam == "ints":
        return (a * 255).astype(rng.choice([np.int32, np.int64])), fam
    if fam == "nan":
        a = a.astype(np.float32)
        a.flat[int(rng.integers(a.size))] = rng.choice([np.nan, np.inf, -np.inf])
        return a, fam
    return a.astype(rng.choice([np.float32, np.float64])), fam


def _palette(rng):
    r = rng.random()
    if r < 0.2:
        return None
    if r < 0.5:
        return str(rng.choice(BUILTIN))
    if r < 0.8:
        k = int(rng.choice([1, 2, 3, 8, 16, 64]))
        return ",".join("#" + bytes(c.astype(np.uint8)).hex() for c in rng.integers(0, 256, (k, 3)))
    return f"auto:{int(rng.choice([1, 2, 4, 16, 64]))}"


def _faces(rng, w: int, h: int) -> int:
    top = 2 * w * h
    r = rng.random()
    if r < 0.05:
        return int(rng.integers(-2, 2))
    if r < 0.12:
        return int(top + rng.integers(0, 3))  # at and beyond the pixel count
    return int(np.exp(rng.uniform(np.log(2), np.log(min(max(top, 3), 5000)))))


def _options(rng, method: str) -> dict:
    """Random options of a method: mostly in range, now and then zero, negative, huge or of a wrong type."""
    o: dict = {}
    odd = rng.random() < 0.1

    def maybe(key, good, bad):
        if rng.random() < 0.5:
            o[key] = bad if odd and rng.random() < 0.5 else good

    if method == "alps":
        o["steps"] = int(rng.integers(0, 7))
        o["refine_steps"] = int(rng.integers(0, 4))
        mode = rng.choice(["plain", "plain", "symmetry", "grid", "circle", "density"])
        if mode == "density":
            o["density"] = rng.random((int(rng.integers(2, 40)), int(rng.integers(2, 40))))
        elif mode != "plain":
            o[str(mode)] = True
        maybe("gamma", float(rng.uniform(0.3, 3)), float(rng.choice([0.0, -1.0, np.inf])))
        maybe("fairness", float(rng.uniform(0, 0.1)), ["cuda", -1.0][int(rng.integers(2))])
        if odd and rng.random() < 0.3:
            o["device"] = str(rng.choice(["nan", "cuda", "bogus"]))
    elif method == "thinning":
        maybe("n_superpixels", int(rng.integers(4, 400)), int(rng.choice([0, -5, 3])))
        maybe("contrast", float(rng.uniform(0, 12)), float(rng.choice([-1.0, np.nan])))
        maybe("criterion", str(rng.choice(["increment", "local"])), "bogus")
    elif method == "gh98":
        maybe("cell", float(rng.choice([0.5, 1.0, 2.0, 4.0])), float(rng.choice([0.0, -1.0])))
        maybe("color_scale", float(rng.uniform(0.1, 4)), -1.0)
    elif method == "lawonn":
        o["iterations"] = int(rng.integers(0, 6)) if not odd else int(rng.choice([-1, 0]))
        maybe("step", float(rng.uniform(0.5, 5)), 0.0)
        maybe("flips", str(rng.choice(["energy", "delaunay"])), "none")
    elif method == "artistic":
        o["iterations"] = int(rng.integers(0, 6))
        maybe("eta", float(rng.uniform(0.01, 0.5)), float(rng.choice([0.0, -0.1, 5.0])))
        maybe("lam", float(rng.uniform(0.5, 1)), 2.0)
        maybe("max_constrained", float(rng.uniform(0, 0.6)), -0.5)
    elif method == "fit":
        o["steps"] = int(rng.integers(0, 25)) if not odd else int(rng.choice([-1, 0]))
        maybe("solve", str(rng.choice(["lsq", "mean"])), "bogus")
        maybe("min_angle", float(rng.uniform(0, 20)), float(rng.choice([-1.0, 90.0])))
        maybe("flips", bool(rng.random() < 0.5), True)
        maybe("seconds", float(rng.uniform(0.05, 2)), 0.0)
        maybe("n_superpixels", int(rng.integers(4, 400)), int(rng.choice([0, -5])))
    elif method == "delaunay":
        maybe("edge_weight", float(rng.uniform(0, 1)), float(rng.choice([-1.0, 2.0])))
        maybe("floor", float(rng.uniform(0, 0.5)), -1.0)
    return o


def make_case(seed: int, index: int) -> dict:
    """The keyword arguments of case `index` (reproducible from the pair alone), plus 'family'."""
    rng = np.random.default_rng([seed, index])
    names = list(METHOD_WEIGHTS)
    p = np.array([METHOD_WEIGHTS[n] for n in names], float)
    if ONLY:
        p = np.array([n in ONLY.split(",") for n in names], float)
    method = str(rng.choice(names, p=p / p.sum()))
    w, h = _size(rng)
    image, family = make_image(rng, w, h)
    case = dict(
        image=image,
        method=method,
        faces=_faces(rng, w, h),
        palette=_palette(rng),
        colors=MODES[int(rng.integers(len(MODES)))],
        seed=int(rng.integers(0, 2**31)),
        size=[None, 512, 128, 64, int(rng.integers(2, 64))][int(rng.integers(5))],
        **_options(rng, method),
    )
    if method in ("alps", "fit"):  # a bounded cost: alps renders at 256 px whatever the image
        case["size"] = min(case["size"] or 64, 64)
    case["family"] = family
    return case


# -- checks ---------------------------------------------------------------------------------------------
def check_result(mesh, faces: int, colors: str | None) -> list[str]:
    """What is wrong with a result `stylize` returned for `faces` and `colors` (empty: nothing)."""
    problems = list(mesh.problems())
    if mesh.n_faces != faces:
        problems.append(f"{mesh.n_faces} faces, {faces} asked for")
    mode = mesh.meta.get("colors", colors)
    if mode == "argmax":
        pal = mesh.palette
        if pal is None or mesh.palette_index is None:
            problems.append("argmax colors without a palette index")
        else:
            idx = np.asarray(mesh.palette_index)
            if idx.min() < 0 or idx.max() >= len(pal):
                problems.append("palette index out of range")
            elif not np.allclose(mesh.colors, np.asarray(pal.colors)[idx], atol=1e-9):
                problems.append("argmax colors that are not their palette color")
    return problems


def run_case(case: dict) -> dict:
    """Run one case in this process: {'verdict', 'seconds', 'reason' | 'error'}."""
    import lowpoly

    kwargs = {k: v for k, v in case.items() if k != "family"}
    t, c = time.perf_counter(), time.process_time()

    def took():
        return dict(seconds=time.perf_counter() - t, cpu=time.process_time() - c)

    try:
        mesh = lowpoly.stylize(**kwargs)
    except lowpoly.InputError as e:
        msg = str(e)
        return dict(verdict="refused" if msg and "\n" not in msg else "FAIL", reason=msg, **took())
    except Exception as e:  # noqa: BLE001 - every other outcome is what the campaign looks for
        tb = traceback.format_exc(limit=-3)
        return dict(verdict="FAIL", error=f"{type(e).__name__}: {e}", tb=tb, **took())
    spent = took()
    problems = check_result(mesh, case["faces"], case["colors"])
    out = dict(verdict="FAIL" if problems else "ok", **spent)
    if problems:
        out["error"] = "; ".join(problems)
    out["_mesh"] = mesh
    return out


def _same(a, b) -> bool:
    return (
        np.array_equal(a.vertices, b.vertices)
        and np.array_equal(a.faces, b.faces)
        and np.array_equal(a.colors, b.colors)
    )


def _warm_up() -> None:
    """One tiny call per method, so that imports and compiled-kernel loading are not timed as a case."""
    import lowpoly

    img = np.random.default_rng(0).random((16, 16, 3))
    for method in METHOD_WEIGHTS:
        opts = {"steps": 1, "refine_steps": 0} if method == "alps" else {}
        try:
            lowpoly.stylize(img, method=method, faces=8, palette="borkfest", **opts)
        except lowpoly.InputError:
            pass


def _cpu_limit(seconds: float) -> None:
    """Let this process spend at most `seconds` more CPU time (the kernel ends it with SIGXCPU past that)."""
    import resource

    used = sum(resource.getrusage(resource.RUSAGE_SELF)[:2])
    hard = resource.getrlimit(resource.RLIMIT_CPU)[1]
    resource.setrlimit(resource.RLIMIT_CPU, (int(used + seconds) + 1, hard))


def _worker(conn, seed: int, cpu_limit: float) -> None:
    _warm_up()
    conn.send("ready")
    while True:
        index = conn.recv()
        if index is None:
            return
        _cpu_limit(cpu_limit)
        case = make_case(seed, index)
        res = run_case(case)
        mesh = res.pop("_mesh", None)
        if mesh is not None and res["verdict"] == "ok" and index % DETERMINISM_EVERY == 0:
            again = run_case(case).pop("_mesh", None)
            res["det"] = again is not None and _same(mesh, again)
            if not res["det"]:
                res["verdict"], res["error"] = "FAIL", "not deterministic"
        conn.send(res)


def _describe(case: dict) -> dict:
    img = case["image"]
    return dict(
        method=case["method"],
        family=case["family"],
        shape=list(np.shape(img)),
        dtype=str(np.asarray(img).dtype),
        faces=case["faces"],
        palette=case["palette"] if case["palette"] is None or len(case["palette"]) < 40 else "hex list",
        colors=case["colors"],
        options={
            k: (f"array{list(np.shape(v))}" if isinstance(v, np.ndarray) else v)
            for k, v in case.items()
            if k not in ("image", "method", "faces", "palette", "colors", "seed", "size", "family")
        },
    )


class _Slot:
    """One worker process and the case it is running."""

    def __init__(self, ctx, seed, cpu_limit):
        self.ctx, self.seed, self.cpu_limit = ctx, seed, cpu_limit
        self.index, self.started = None, 0.0
        self._start()

    def _start(self):
        self.conn, child = self.ctx.Pipe()
        self.proc = self.ctx.Process(target=_worker, args=(child, self.seed, self.cpu_limit), daemon=True)
        self.proc.start()
        child.close()
        if not self.conn.poll(900) or self.conn.recv() != "ready":  # warm-up is not a case's time
            raise RuntimeError("a fuzz worker did not start")

    def submit(self, index):
        self.conn.send(index)
        self.index, self.started = index, time.perf_counter()

    def death(self) -> dict:
        """The record of a case whose worker ended before answering."""
        self.proc.join(timeout=10)
        code = self.proc.exitcode
        why = f"over the {self.cpu_limit:g} s CPU limit" if code == -24 else f"worker crashed (exit {code})"
        return dict(verdict="FAIL", seconds=time.perf_counter() - self.started, error=why)

    def restart(self):
        self.proc.kill()
        self.proc.join()
        self._start()


def campaign(
    cases: int, seed: int, jobs: int, timeout: float, results: Path, quiet: bool = False, wall: float = 600.0
) -> list[dict]:
    """Run cases 0…cases−1 not yet in `results` (JSON lines), `jobs` at a time; return all records.

    A case may use `timeout` seconds of CPU time (enforced by the kernel: on a shared machine wall time
    measures the other users as much as the case) and `wall` seconds of wall time (a guard against hangs)."""
    results.parent.mkdir(parents=True, exist_ok=True)
    done = {}
    if results.exists():
        for line in results.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                if r.get("seed") == seed:
                    done[r["index"]] = r
    todo = [i for i in range(cases) if i not in done]
    ctx = mp.get_context("fork" if sys.platform != "win32" else "spawn")
    slots = [_Slot(ctx, seed, timeout) for _ in range(min(jobs, max(len(todo), 1)))]
    queue = list(reversed(todo))
    t0 = time.perf_counter()
    n_new = 0
    with results.open("a") as out:

        def record(index, res):
            nonlocal n_new
            rec = dict(seed=seed, index=index, **_describe(make_case(seed, index)), **res)
            rec["seconds"] = round(rec["seconds"], 4)
            if "cpu" in rec:
                rec["cpu"] = round(rec["cpu"], 4)
            done[index] = rec
            out.write(json.dumps(rec, default=str) + "\n")
            out.flush()
            n_new += 1
            if not quiet and (rec["verdict"] == "FAIL" or n_new % 100 == 0):
                rate = n_new / (time.perf_counter() - t0)
                print(
                    f"[{len(done)}/{cases}] {rate:.1f} cases/s  last: #{index} {rec['method']} {rec['verdict']}"
                    + (f"  {rec.get('error', '')[:160]}" if rec["verdict"] == "FAIL" else ""),
                    file=sys.stderr,
                    flush=True,
                )

        for s in slots:
            if queue:
                s.submit(queue.pop())
        while any(s.index is not None for s in slots):
            for s in slots:
                if s.index is None:
                    continue
                if s.conn.poll(0.05):
                    try:
                        res = s.conn.recv()
                    except EOFError:
                        res = None
                    if res is None:
                        res = s.death()
                        s.restart()
                    record(s.index, res)
                elif not s.proc.is_alive():
                    record(s.index, s.death())
                    s.restart()
                elif time.perf_counter() - s.started > wall:
                    record(
                        s.index,
                        dict(verdict="FAIL", seconds=wall, error=f"over the {wall:g} s wall-time guard"),
                    )
                    s.restart()
                else:
                    continue
                s.index = None
                if queue:
                    s.submit(queue.pop())
        for s in slots:
            s.conn.send(None)
            s.proc.join(timeout=5)
    return [done[i] for i in sorted(done) if i < cases]


# -- the table ------------------------------------------------------------------------------------------
def _reason(msg: str) -> str:
    """A refusal's message with its numbers and quoted values taken out, so equal reasons group."""
    import re

    s = re.sub(r"'[^']*'|\"[^\"]*\"", "'…'", msg)
    s = re.sub(r"-?\d+(\.\d+)?(e-?\d+)?", "N", s)
    return s[:90] + ("…" if len(s) > 90 else "")


def table(records: list[dict], seconds: float | None = None) -> str:
    by = defaultdict(list)
    for r in records:
        by[r["method"]].append(r)
    lines = [
        "| method | cases | ok | refused | FAIL | CPU p50 | p90 | p99 | max | wall max | same result twice |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]

    def row(name, rs):
        # CPU seconds of the case (wall seconds, an upper bound, for records made before CPU was logged)
        t = np.array([r.get("cpu", r["seconds"]) for r in rs]) if rs else np.zeros(1)
        wall = max((r["seconds"] for r in rs), default=0.0)
        v = Counter(r["verdict"] for r in rs)
        det = [r["det"] for r in rs if "det" in r]
        p50, p90, p99 = np.percentile(t, [50, 90, 99])
        return (
            f"| {name} | {len(rs)} | {v['ok']} | {v['refused']} | {v['FAIL']} | {p50:.2f} s | {p90:.2f} s | "
            f"{p99:.2f} s | {t.max():.2f} s | {wall:.1f} s | {sum(det)}/{len(det)} |"
        )

    for name in sorted(by):
        lines.append(row(name, by[name]))
    lines.append(row("**all**", records))
    reasons = Counter(_reason(r["reason"]) for r in records if r["verdict"] == "refused")
    lines += ["", "| refusals by reason (numbers and names as N and '…') | cases |", "|---|---:|"]
    lines += [f"| {k.replace('|', '/')} | {n} |" for k, n in reasons.most_common(25)]
    if len(reasons) > 25:
        lines.append(
            f"| ({len(reasons) - 25} more kinds) | {sum(n for _, n in reasons.most_common()[25:])} |"
        )
    fails = [r for r in records if r["verdict"] == "FAIL"]
    if fails:
        lines += ["", "Failures:", ""]
        lines += [
            f"- #{r['index']} {r['method']} {r['family']}: {r.get('error', r.get('reason'))}"
            for r in fails[:30]
        ]
    walls = sum("cpu" not in r for r in records)
    if walls:
        lines += [
            "",
            f"{walls} of the {len(records)} records hold wall time only (made before CPU time was logged); "
            "for them the CPU columns show wall time, an upper bound.",
        ]
    fam = Counter(r["family"] for r in records)
    lines += ["", "Image families: " + ", ".join(f"{k} {n}" for k, n in sorted(fam.items())) + "."]
    if seconds is not None:
        lines.append(f"Wall time of this run: {seconds / 60:.1f} min.")
    return "\n".join(lines)


def write_doc(text: str, cases: int, seed: int, jobs: int, timeout: float) -> None:
    body = (
        f"{START}\n## Hardening: the fuzz campaign (`benchmarks/fuzz.py`)\n\n"
        f"`python -m benchmarks.fuzz --cases {cases} --seed {seed} --jobs {jobs} --timeout {timeout:g}`: "
        "seeded random `lowpoly.stylize` calls (image families, face counts from -2 to beyond 2 per pixel, "
        "no/built-in/random/auto palettes, every color mode, every method with random, sometimes invalid, "
        "options; alps in all its modes with 0-6 steps at <= 64 px). ok = valid mesh, exactly F faces, "
        "argmax colors on the palette; refused = `InputError` with a one-line message; FAIL = anything "
        "else (exception, failed check, crash, timeout). Times are per case on the shared 2-core machine, "
        "imports excluded (workers are reused).\n\n"
        f"{text}\n{END}\n"
    )
    doc = DOC.read_text()
    if START in doc and END in doc:
        head, rest = doc.split(START, 1)
        doc = head + body + rest.split(END, 1)[1].lstrip("\n")
    else:
        doc = doc.rstrip("\n") + "\n\n" + body
    DOC.write_text(doc)


def _index(record: dict) -> int:
    return record["index"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=max(1, (os.cpu_count() or 2)))
    ap.add_argument("--timeout", type=float, default=60.0, help="CPU seconds a case may take")
    ap.add_argument("--wall", type=float, default=600.0, help="wall seconds before a case counts as hung")
    ap.add_argument("--results", type=Path, default=RESULTS, help="JSON lines, read back to resume")
    ap.add_argument("--write", action="store_true", help="write the table into docs/benchmarks.md")
    ap.add_argument("--show", type=int, default=None, metavar="INDEX", help="print one case's arguments")
    ap.add_argument("--only", default=None, metavar="METHODS", help="draw only these methods (comma list)")
    ap.add_argument("--report", action="store_true", help="only tabulate the cases already in --results")
    args = ap.parse_args(argv)
    if args.only:
        global ONLY
        ONLY = os.environ["LOWPOLY_FUZZ_ONLY"] = args.only
    if args.show is not None:
        print(_describe(make_case(args.seed, args.show)))
        return 0
    t = time.perf_counter()
    if args.report:
        records = [json.loads(line) for line in args.results.read_text().splitlines() if line.strip()]
        records = sorted(
            (r for r in records if r["seed"] == args.seed and r["index"] < args.cases), key=_index
        )
        text = table(records)
    else:
        records = campaign(args.cases, args.seed, args.jobs, args.timeout, args.results, wall=args.wall)
        text = table(records, time.perf_counter() - t)
    print(text)
    if args.write:
        write_doc(text, args.cases, args.seed, args.jobs, args.timeout)
    return 1 if any(r["verdict"] == "FAIL" for r in records) else 0


if __name__ == "__main__":
    sys.exit(main())
