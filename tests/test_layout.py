"""The layout shows the architecture: layers that import one way, no import cycles.

Every import counts, at module level or inside a function (a lazy import is
still a dependency).  The core's layers (docs/architecture.md)::

    commands -> outputs -> method -> input, statistics
    commands -> measurement -> method

``data`` holds the example surveys and styles and imports nothing; the
package's ``__init__`` re-exports the public API lazily and ``__main__`` runs
the command.  The plugin may import the core and itself; the core never the
plugin.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: layer -> the core layers it may import (besides itself)
ALLOWED = {
    "input": set(),
    "statistics": set(),
    "data": set(),
    "method": {"input", "statistics"},
    "measurement": {"method", "input", "statistics"},
    "outputs": {"method", "input", "statistics", "data"},
    "commands": {"outputs", "measurement", "method", "input", "statistics", "data"},
}


def _modules(top, prefix):
    """{dotted name: path} of the Python files under ``top``."""
    out = {}
    for p in sorted(top.rglob("*.py")):
        rel = p.relative_to(top).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join([prefix] + parts)] = p
    return out


def _is_package(path):
    return path.name == "__init__.py"


def imports_of(name, path, known):
    """Dotted names of the package modules that the module ``name`` imports."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if _is_package(path) else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = package.split(".")
            if node.level > 1:
                base = base[:-(node.level - 1)]
            target = ".".join(base + ([node.module] if node.module else []))
            if node.module is None or target in known:
                for alias in node.names:
                    sub = f"{target}.{alias.name}"
                    found.add(sub if sub in known else target)
            else:
                found.add(target)
    return {m for m in found if m in known and m != name}


def import_graph():
    known = {**_modules(ROOT / "core", "core"), **_modules(ROOT / "plugin", "plugin")}
    return {name: imports_of(name, path, known) for name, path in known.items()}


def find_cycles(graph):
    """Strongly connected components of more than one module (or a self-loop):
    Tarjan's algorithm, iterative."""
    index, low, on, stack, out = {}, {}, set(), [], []
    counter = [0]
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1 or v in graph.get(v, ()):
                    out.append(sorted(comp))
    return out


def test_the_cycle_finder_finds_cycles():
    assert find_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert find_cycles({"a": {"b"}, "b": set(), "c": {"b"}}) == []
    assert find_cycles({"a": {"a"}}) == [["a"]]


def test_the_import_resolver_sees_lazy_and_relative_imports(tmp_path):
    (tmp_path / "pkg" / "sub").mkdir(parents=True)
    for f in ("pkg/__init__.py", "pkg/sub/__init__.py", "pkg/sub/b.py", "pkg/c.py"):
        (tmp_path / f).write_text("")
    a = tmp_path / "pkg" / "sub" / "a.py"
    a.write_text("from . import b\ndef f():\n    from ..c import x\n")
    known = _modules(tmp_path / "pkg", "pkg")
    assert imports_of("pkg.sub.a", a, known) == {"pkg.sub.b", "pkg.c"}


def test_no_import_cycles():
    cycles = find_cycles(import_graph())
    assert not cycles, "import cycles: " + "; ".join(" <-> ".join(c) for c in cycles)


def _layer(name):
    parts = name.split(".")
    return parts[1] if len(parts) > 1 else None


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_core_layers_import_one_way(layer):
    bad = []
    for mod, deps in import_graph().items():
        if not mod.startswith("core.") or _layer(mod) != layer:
            continue
        for d in deps:
            if d.startswith("plugin"):
                bad.append(f"{mod} imports the plugin ({d})")
            elif _layer(d) is None:
                if layer != "commands":     # the version, for --version
                    bad.append(f"{mod} imports the package root ({d})")
            elif _layer(d) != layer and _layer(d) not in ALLOWED[layer]:
                bad.append(f"{mod} imports {d}")
    assert not bad, "\n".join(bad)


def test_every_core_module_is_in_a_layer():
    stray = [m for m in import_graph() if m.startswith("core.") and m.count(".") == 1
             and _layer(m) not in ALLOWED and m not in ("core.__main__",)]
    assert not stray, f"core modules outside the layers: {stray}"


def test_every_layer_says_what_it_may_import():
    for layer in ALLOWED:
        doc = ast.get_docstring(ast.parse((ROOT / "core" / layer / "__init__.py").read_text()))
        assert doc and ("May import" in doc or "imports nothing" in doc.lower()), layer


MAX_FUNCTION_LINES = 80


def test_functions_fit_on_a_screen():
    """No function of the core or the plugin is longer than MAX_FUNCTION_LINES
    (docstring included): a long one is split at its named steps."""
    long = []
    for top in ("core", "plugin"):
        for path in sorted((ROOT / top).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    n = node.end_lineno - node.lineno + 1
                    if n > MAX_FUNCTION_LINES:
                        long.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name} ({n})")
    assert not long, "functions over %d lines:\n%s" % (MAX_FUNCTION_LINES, "\n".join(long))
