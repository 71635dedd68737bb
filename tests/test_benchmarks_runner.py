"""The benchmark runner: discovers every bench_*.py suite, survives a broken one, writes the report."""

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks import run as runner  # noqa: E402


def test_discovers_the_suites_in_the_folder():
    names = runner.discover()
    assert {"methods", "peers"} <= set(names)
    assert names == sorted(names)


def test_discovery_and_failures_in_a_package(tmp_path, monkeypatch):
    pkg = tmp_path / "fakebench"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "bench_good.py").write_text("def run(quick=False):\n    return '## good\\n\\nquick=%s' % quick\n")
    (pkg / "bench_broken.py").write_text("def run(quick=False):\n    raise ValueError('boom')\n")
    (pkg / "helper.py").write_text("x = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert runner.discover(pkg) == ["broken", "good"]
    text, secs = runner.run_suite("good", True, package="fakebench")
    assert text.startswith("## good") and "quick=True" in text and secs >= 0
    text, _ = runner.run_suite("broken", False, package="fakebench")
    assert "## broken" in text and "ValueError: boom" in text


def test_unknown_suite_is_an_error(capsys):
    assert runner.main(["--only", "nosuchsuite", "--no-write"]) == 2
    assert "no suite nosuchsuite" in capsys.readouterr().err


def test_writes_report_with_header(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PATH", str(tmp_path))  # no peers on PATH: the suite says it skipped
    out = tmp_path / "bench.md"
    assert runner.main(["--only", "peers", "--quick", "-o", str(out)]) == 0
    text = out.read_text()
    assert text.startswith("# Benchmarks")
    for needle in (
        "- machine:",
        "- date:",
        "- reproduce:",
        "python -m benchmarks.run",
        "## Peers",
        "Skipped",
    ):
        assert needle in text
    assert str(ROOT) not in text  # no absolute paths of this machine


@pytest.mark.parametrize("name", ["methods", "peers"])
def test_suites_expose_run(name):
    import importlib

    mod = importlib.import_module(f"benchmarks.bench_{name}")
    assert callable(mod.run)


def test_plain_variant_lookup(monkeypatch):
    import types

    import numpy as np
    from benchmarks.bench_methods import _plain

    calls = []

    def fakegh_mesh(image, faces, *, safe=True, cell=1.0):
        calls.append((faces, safe))
        return "mesh"

    mod = types.ModuleType("lowpoly.methods.fakegh")
    mod.fakegh_mesh = fakegh_mesh
    monkeypatch.setitem(sys.modules, "lowpoly.methods.fakegh", mod)
    assert _plain("fakegh")(None, 12, np.random.default_rng(0)) == "mesh"
    assert calls == [(12, False)]  # the gh98 shape: `<method>_mesh(..., safe=False)`
    assert _plain("lawonn").__name__ == "plain_overlaps"
    assert _plain("delaunay") is None
