"""The package's layers import one way, and nothing imports in a circle (eager or deferred):
util, native -> problems -> blocks -> gp, policy, plant -> objective -> codegen -> learning ->
envs -> runs -> cli. Imports inside functions count: they must not dodge a circle either.
Only envs imports gymnasium (an optional dependency)."""

from __future__ import annotations

import ast
from pathlib import Path

import aepilco_sym

ROOT = Path(aepilco_sym.__file__).parent
#: rank of each top-level part; a module may import only parts of its own rank or lower
LAYERS = {"util": 0, "native": 0, "_version": 0, "problems": 1, "blocks": 2, "gp": 3,
          "policy": 3, "plant": 3, "objective": 4, "codegen": 5, "learning": 6, "envs": 7,
          "runs": 8, "cli": 9}
#: third-party packages only one layer may import: package -> that layer
OPTIONAL = {"gymnasium": "envs"}
MAX_LINES = 400


def _modules() -> dict[str, Path]:
    mods = {}
    for root, prefix in ((ROOT, "aepilco_sym"),
                         (Path(aepilco_sym.problems.__file__).parent, "aepilco_sym.problems")):
        for f in root.rglob("*.py"):
            parts = f.relative_to(root).with_suffix("").parts
            name = ".".join((prefix, *parts))
            mods[name.removesuffix(".__init__")] = f
    return mods


def _imports(name: str, path: Path, mods: dict) -> set[str]:
    """Package modules that ``name`` imports (every import statement, at any depth)."""
    pkg = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            targets = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        out |= {t for t in targets if t in mods and t != name}
    return out


def _external(path: Path) -> set[str]:
    """Top-level names of the absolute imports in ``path`` (at any depth)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            out.add(node.module.split(".")[0])
    return out


def _part(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def test_layers_import_one_way():
    mods = _modules()
    bad = []
    for name, path in mods.items():
        src = _part(name)
        if src not in LAYERS:  # aepilco_sym itself and __main__: the public surface
            assert name in ("aepilco_sym", "aepilco_sym.__main__"), name
            continue
        for target in _imports(name, path, mods):
            dst = _part(target)
            if dst is None or LAYERS[dst] > LAYERS[src]:
                bad.append(f"{name} -> {target}")
    assert not bad, "imports against the layer order:\n" + "\n".join(sorted(bad))


def test_optional_packages_stay_in_their_layer():
    bad = [f"{name} imports {pkg}" for name, path in _modules().items()
           for pkg, layer in OPTIONAL.items()
           if pkg in _external(path) and _part(name) != layer]
    assert not bad, bad


def test_no_import_cycles():
    mods = _modules()
    graph = {n: _imports(n, p, mods) for n, p in mods.items()}
    # a package's __init__ re-exports its own modules; those edges point down, not around
    graph = {n: {t for t in ts if not n.startswith(t + ".")} for n, ts in graph.items()}
    state, cycle = {}, []

    def visit(n, stack):
        state[n] = 1
        for t in sorted(graph[n]):
            if state.get(t) == 1:
                cycle.append(" -> ".join(stack[stack.index(t):] + [t]))
            elif t not in state:
                visit(t, stack + [t])
        state[n] = 2

    for n in sorted(graph):
        if n not in state:
            visit(n, [n])
    assert not cycle, "import cycles:\n" + "\n".join(cycle)


def test_modules_are_small():
    long = [f"{n} ({len(p.read_text().splitlines())} lines)" for n, p in _modules().items()
            if len(p.read_text().splitlines()) > MAX_LINES]
    assert not long, long


def test_the_checks_can_fail():
    """The parser sees deferred imports and relative levels (a check that sees nothing
    passes vacuously)."""
    mods = _modules()
    loop = _imports("aepilco_sym.learning.loop", mods["aepilco_sym.learning.loop"], mods)
    assert {"aepilco_sym.objective.numeric", "aepilco_sym.gp.model",
            "aepilco_sym.codegen.compiled"} <= loop
    runner = _imports("aepilco_sym.runs.runner", mods["aepilco_sym.runs.runner"], mods)
    assert "aepilco_sym.problems" in runner
    assert "gymnasium" in _external(mods["aepilco_sym.envs.problem_env"])
    assert "gymnasium" not in _external(mods["aepilco_sym.learning.loop"])
