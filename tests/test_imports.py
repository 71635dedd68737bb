"""Every module imports on its own (no import cycle), and the modules' dependency graph has no cycle but the
one known below."""

import ast
import os
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
PKG = SRC / "lowpoly"
# dependency cycles through function-level imports only (so not import cycles; the module-level graph has
# none): Mesh's notebook view (_repr_svg_) calls export.svg, and importing it runs the export package,
# whose formats take a Mesh (by design: the views belong on the Mesh, the formats in export/)
KNOWN_CYCLES = [
    {"lowpoly.mesh", "lowpoly.export", "lowpoly.export.json", "lowpoly.export.svg"},
]


def _modules() -> list[str]:
    out = []
    for p in sorted(PKG.rglob("*.py")):
        parts = p.relative_to(SRC).with_suffix("").parts
        out.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return out


def _imports(module: str, top_level_only: bool) -> set[str]:
    """The lowpoly modules `module` imports (at the top level, or anywhere in it). Importing ``a.b.c`` runs
    the packages ``a`` and ``a.b`` first, so they count too, unless `module` is inside them (then they are
    already being imported)."""
    path = PKG.parent / (module.replace(".", "/") + ".py")
    if not path.exists():
        path = PKG.parent / module.replace(".", "/") / "__init__.py"
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    tree = ast.parse(path.read_text())
    nodes = tree.body if top_level_only else list(ast.walk(tree))
    known, direct = set(_modules()), set()
    for node in nodes:
        if isinstance(node, ast.Import):
            direct |= {a.name for a in node.names if a.name in known}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            subs = {f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in known}
            direct |= subs
            if base in known and len(subs) < len(node.names):  # a name from the module itself
                direct.add(base)
    out = set()
    for d in direct:
        parts = d.split(".")
        for i in range(1, len(parts) + 1):
            dep = ".".join(parts[:i])
            if dep in known and not (module == dep or module.startswith(dep + ".")):
                out.add(dep)
    return out


def _cycles(graph: dict[str, set[str]]) -> list[set[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(comp)

    for v in graph:
        if v not in index:
            visit(v)
    return out


def _graph(top_level_only: bool) -> dict[str, set[str]]:
    # a package's __init__ importing its own submodules is how a package is built, not a cycle
    return {m: {d for d in _imports(m, top_level_only) if not m.startswith(d + ".")} for m in _modules()}


def test_no_import_cycle_at_module_level():
    assert _cycles(_graph(top_level_only=True)) == []


def test_no_dependency_cycle_but_the_known_one():
    assert sorted(map(sorted, _cycles(_graph(top_level_only=False)))) == sorted(map(sorted, KNOWN_CYCLES))


def test_every_module_imports_in_a_fresh_interpreter():
    # one interpreter, lowpoly's modules dropped before each import: a cycle that only bites when a module
    # is imported first shows; third-party modules stay loaded, so the whole list takes seconds
    code = (
        "import importlib, sys\n"
        "bad = []\n"
        "for name in sys.argv[1:]:\n"
        "    for m in [m for m in sys.modules if m == 'lowpoly' or m.startswith('lowpoly.')]:\n"
        "        del sys.modules[m]\n"
        "    try:\n"
        "        importlib.import_module(name)\n"
        "    except Exception as e:\n"
        "        bad.append(f'{name}: {type(e).__name__}: {e}')\n"
        "print('\\n'.join(bad))\n"
    )
    modules = [m for m in _modules() if m != "lowpoly.__main__"]  # the CLI script: importing it runs it
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    out = subprocess.run(
        [sys.executable, "-c", code, *modules], capture_output=True, text=True, env=env, timeout=600
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == ""
