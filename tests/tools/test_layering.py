"""The packages' layers point one way: every import (at module top or inside a function) goes to
the same layer or one below it, and no modules import each other in a cycle.

Layers, lowest first (``docs/architecture.md``):

0. ``raytrace.numerics``, ``raytrace.parallel``, ``raytrace.progress``, ``raytrace.fits``,
   ``raytrace.limits``: constants, launching, progress lines, curve fits and memory budgets;
1. ``raytrace.scene``: the scene model and its loading;
2. ``raytrace.accel``: the BVH and ray queries;
3. ``raytrace.render``: the Whitted renderer; then ``raytrace`` itself, the API over 1–3;
4. ``radiosity``: patches, form factors, solvers, bakes and the two-pass render;
5. ``raytrace.tools`` and ``radiosity.tools``: command lines, studies, benchmarks, verification.
"""
from __future__ import annotations

import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[2]
PACKAGES = ("raytrace", "radiosity")
LAYERS = [  # (prefix, layer); the longest matching prefix wins
    ("raytrace.numerics", 0), ("raytrace.parallel", 0), ("raytrace.progress", 0), ("raytrace.fits", 0),
    ("raytrace.limits", 0),
    ("raytrace.scene", 1), ("raytrace.accel", 2), ("raytrace.render", 3), ("raytrace", 3.5),
    ("radiosity", 4), ("raytrace.tools", 5), ("radiosity.tools", 5),
]


def layer(module: str) -> float:
    best = max((p for p, _ in LAYERS if module == p or module.startswith(p + ".")), key=len)
    return dict(LAYERS)[best]


def module_name(path: pathlib.Path, root: pathlib.Path = ROOT) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def import_graph(root: pathlib.Path = ROOT) -> dict[str, set[str]]:
    """module → the project modules it imports, from every import statement in its file."""
    files = {module_name(p, root): p for pkg in PACKAGES for p in (root / pkg).rglob("*.py")}
    graph = {}
    for mod, path in files.items():
        is_pkg = path.name == "__init__.py"
        targets = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    pkg = mod.split(".") if is_pkg else mod.split(".")[:-1]
                    pkg = pkg[: len(pkg) - node.level + 1]
                    base = ".".join(pkg + ([base] if base else []))
                names = [f"{base}.{a.name}" if f"{base}.{a.name}" in files else base for a in node.names]
            else:
                continue
            targets |= {n for n in names if n in files and n != mod}
        graph[mod] = targets
    return graph


def violations(graph: dict[str, set[str]]) -> list[str]:
    """Imports that go up a layer, and import cycles, as readable lines."""
    out = [f"{a} (layer {layer(a):g}) imports {b} (layer {layer(b):g})"
           for a in sorted(graph) for b in sorted(graph[a]) if layer(b) > layer(a)]
    # cycles: strongly connected components of more than one module (Tarjan)
    index, low, stack, on, comps, n = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = n[0]
        n[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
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
                comps.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    out += ["import cycle: " + " -> ".join(c) for c in comps]
    return out


def test_layers_point_one_way_and_nothing_imports_in_a_cycle():
    graph = import_graph()
    assert len(graph) > 40 and "raytrace.render.host" in graph
    found = violations(graph)
    assert not found, "\n".join(found)


def test_the_check_sees_a_cycle_and_an_upward_import():
    graph = {k: set(v) for k, v in import_graph().items()}
    graph["raytrace.accel.bvh_build"].add("raytrace.accel.accel")      # accel.accel imports bvh_build
    graph["raytrace.scene.model"].add("radiosity.pipeline")
    found = violations(graph)
    assert any(line.startswith("import cycle:") and "raytrace.accel.accel" in line for line in found)
    assert "raytrace.scene.model (layer 1) imports radiosity.pipeline (layer 4)" in found


def test_an_import_inside_a_function_counts(tmp_path):
    # a miniature tree whose only upward import hides in a function body
    for pkg in ("raytrace", "raytrace/render", "radiosity"):
        (tmp_path / pkg).mkdir(parents=True, exist_ok=True)
        (tmp_path / pkg / "__init__.py").write_text("")
    (tmp_path / "radiosity" / "pipeline.py").write_text("X = 1\n")
    (tmp_path / "raytrace" / "render" / "host.py").write_text(
        "def render():\n    from radiosity.pipeline import X\n    return X\n")
    graph = import_graph(tmp_path)
    assert graph["raytrace.render.host"] == {"radiosity.pipeline"}
    assert violations(graph) == ["raytrace.render.host (layer 3) imports radiosity.pipeline (layer 4)"]
