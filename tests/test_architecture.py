"""The layout of the package, read from its source with ``ast``
(docs/architecture.md): layers that import only from the layers before them,
no import cycle (function-level imports included), no module over 600 lines,
at most five modules directly in ``circuitgen/``, no two modules or classes
of one name, and no function-level import of the project's own modules but
one that defers a heavy optional library, with a comment saying which."""

import ast
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "circuitgen"

#: the layers in order: a module may import only from its own layer and the
#: ones before it (docs/architecture.md)
LAYERS = ("core", "model", "analysis", "synth", "io", "emit", "sim", "verify", "report",
          "montecarlo", "identify", "build", "cli")
#: montecarlo and identify are one layer (neither imports the other)
SAME_LAYER = {"identify": "montecarlo"}
MAX_LINES = 600
MAX_TOP_MODULES = 5


def _modules():
    """{dotted name: path} of every module of the package."""
    out = {}
    for p in sorted(PACKAGE.rglob("*.py")):
        parts = list(p.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


MODULES = _modules()


def _resolve(name):
    """The module of ``name`` (a module, or a name inside one)."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _imports(mod):
    """[(imported module, line, inside a function)] of one module."""
    path = MODULES[mod]
    base = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = []

    def visit(node, in_func):
        for child in ast.iter_child_nodes(node):
            f = in_func or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            names = []
            if isinstance(child, ast.Import):
                names = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    b = base.split(".")
                    src = ".".join(b[:len(b) - (child.level - 1)] + ([child.module] if child.module
                                                                      else []))
                else:
                    src = child.module or ""
                subs = [f"{src}.{a.name}" for a in child.names if f"{src}.{a.name}" in MODULES]
                names = subs or [src]
            for n in names:
                if n.split(".")[0] == "circuitgen":
                    r = _resolve(n)
                    if r and r != mod:
                        out.append((r, child.lineno, in_func))
            visit(child, f)

    visit(tree, False)
    return out


GRAPH = {m: _imports(m) for m in MODULES}


def _layer(mod):
    parts = mod.split(".")
    if len(parts) == 1:
        return None                       # circuitgen/__init__.py: the package's face
    key = parts[1]
    key = SAME_LAYER.get(key, key)
    return LAYERS.index(key) if key in LAYERS else None


def test_every_module_sits_in_a_layer():
    top = sorted(p.name for p in PACKAGE.glob("*.py"))
    assert len(top) <= MAX_TOP_MODULES, top
    stray = [m for m in MODULES if m != "circuitgen" and _layer(m) is None
             and m not in ("circuitgen.__main__",)]
    assert not stray, stray


def test_no_import_runs_up_the_layers():
    bad = []
    for m, imps in GRAPH.items():
        lm = _layer(m)
        if lm is None:
            continue
        for t, line, _f in imps:
            lt = _layer(t)
            if lt is not None and lt > lm:
                bad.append(f"{MODULES[m].relative_to(PACKAGE.parent)}:{line} imports {t}")
    assert not bad, "\n".join(bad)


def test_no_import_cycle():
    """Tarjan's strongly connected components over every import, those
    inside functions included."""
    graph = {m: {t for t, _l, _f in imps} for m, imps in GRAPH.items()}
    index, low, stack, on, cycles, n = {}, {}, [], set(), [], [0]

    def scc(v):
        index[v] = low[v] = n[0]
        n[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                scc(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in graph:
        if v not in index:
            scc(v)
    assert not cycles, cycles


def _says_why(mod, line):
    """Whether the import at ``line`` of ``mod`` has a comment, on its line or
    the comment lines just above it, saying which heavy library it defers."""
    lines = MODULES[mod].read_text(encoding="utf-8").splitlines()
    i = line - 1
    if "# defers" in lines[i]:
        return True
    while i > 0 and lines[i - 1].strip().startswith("#"):
        i -= 1
        if lines[i].strip().startswith("# defers"):
            return True
    return False


def test_no_function_level_import_of_the_project():
    """Imports of circuitgen's own modules sit at the top of a module, but
    where one defers a heavy optional library (``# defers schemdraw ...``):
    the graph above holds those too."""
    bad = [f"{MODULES[m].relative_to(PACKAGE.parent)}:{line} imports {t}"
           for m, imps in GRAPH.items() for t, line, in_func in imps
           if in_func and not _says_why(m, line)]
    assert not bad, "\n".join(bad)


def test_modules_are_short():
    long = {str(p.relative_to(PACKAGE.parent)): n for p in MODULES.values()
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES}
    assert not long, long


def test_no_two_modules_or_classes_share_a_name():
    leaf = {}
    for m in MODULES:
        name = m.rpartition(".")[2]
        if MODULES[m].name != "__init__.py":
            leaf.setdefault(name, []).append(m)
    same = {k: v for k, v in leaf.items() if len(v) > 1}
    assert not same, same
    classes = {}
    for m, p in MODULES.items():
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ClassDef):
                classes.setdefault(node.name, []).append(m)
    same = {k: v for k, v in classes.items() if len(v) > 1}
    assert not same, same


@pytest.mark.parametrize("mutation", ["cycle", "function-level", "upward"])
def test_the_checks_see_a_planted_fault(mutation, monkeypatch):
    """The graph above is read from the source: a planted import of each kind
    is found (the checks can fail)."""
    core, model = "circuitgen.core.units", "circuitgen.model.circuit"
    planted = {m: list(v) for m, v in GRAPH.items()}
    if mutation == "cycle":
        planted[core] = planted[core] + [(model, 1, False)]
        monkeypatch.setattr(sys.modules[__name__], "GRAPH", planted)
        with pytest.raises(AssertionError):
            test_no_import_cycle()
    elif mutation == "function-level":
        planted[model] = planted[model] + [(core, 1, True)]
        monkeypatch.setattr(sys.modules[__name__], "GRAPH", planted)
        with pytest.raises(AssertionError):
            test_no_function_level_import_of_the_project()
    else:
        planted[core] = planted[core] + [(model, 1, False)]
        monkeypatch.setattr(sys.modules[__name__], "GRAPH", planted)
        with pytest.raises(AssertionError):
            test_no_import_runs_up_the_layers()


def _unannotated(path):
    """Public functions and methods of a module without a type annotation on
    a parameter or the return: [name(missing)]."""
    out = []

    def visit(node, cls=None, in_func=False):
        for ch in ast.iter_child_nodes(node):
            if isinstance(ch, ast.ClassDef):
                visit(ch, "_" if ch.name.startswith("_") else ch.name, in_func)
            elif isinstance(ch, (ast.FunctionDef, ast.AsyncFunctionDef)):
                dunder = ch.name.startswith("__") and ch.name.endswith("__")
                if (not ch.name.startswith("_") or dunder) and not in_func and cls != "_":
                    args = ch.args.posonlyargs + ch.args.args + ch.args.kwonlyargs
                    if cls is not None and args and args[0].arg in ("self", "cls"):
                        args = args[1:]
                    missing = [a.arg for a in args if a.annotation is None]
                    missing += [f"*{a.arg}" for a in (ch.args.vararg, ch.args.kwarg)
                                if a is not None and a.annotation is None]
                    if ch.returns is None:
                        missing.append("return")
                    if missing:
                        out.append(f"{cls + '.' if cls else ''}{ch.name}({', '.join(missing)})")
                visit(ch, cls, True)

    visit(ast.parse(path.read_text(encoding="utf-8")))
    return out


def test_every_public_function_is_annotated():
    """Every public function and method of the package annotates its
    parameters and its return (mypy then checks its body)."""
    bare = {str(p.relative_to(PACKAGE.parent)): u for p in MODULES.values()
            if (u := _unannotated(p))}
    assert not bare, bare


def test_the_annotation_check_sees_a_bare_function(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("def f(x: int) -> int:\n    return x\n\n\ndef g(y):\n    return y\n\n\n"
                 "class C:\n    def m(self, z: int):\n        return z\n")
    assert _unannotated(f) == ["g(y, return)", "C.m(return)"]
