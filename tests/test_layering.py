"""The package's layering, read from its own imports (module- and function-level, via ``ast``).

Every module of ``lipwalk_drake`` has a floor (:data:`FLOORS`, the "Layout" table of
docs/model.md); a module may import only from its own floor or below, the imports form no
cycle, and floor 0 (plain numpy: the paper's closed forms, log metrics, small utilities)
imports no Drake.

A new module needs a line in :data:`FLOORS` (or sits in a package listed there): the test names
it and says where to add it.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = "lipwalk_drake"
ROOT = Path(__file__).resolve().parent.parent / PACKAGE

#: Module -> floor. ``pkg.*`` covers a package: its ``__init__`` and every module inside it; an
#: exact name wins over a package entry, and a deeper package entry over a shallower one.
FLOORS: dict[str, int] = {
    # floor 0: plain numpy / standard library, no Drake
    "lipwalk_drake": 0,  # the package's __init__
    "lipwalk_drake.lip": 0,  # eqs 3-18, 45-49
    "lipwalk_drake.swing": 0,  # eqs 19-28
    "lipwalk_drake.metrics": 0,  # energy per step, slip, friction ratio, from logs only
    "lipwalk_drake.resources": 0,  # where models/ and diagrams/ are
    "lipwalk_drake.files": 0,  # atomic file writes
    "lipwalk_drake.progress": 0,  # the one progress display of every command
    # floor 1: model, configuration, dynamics, the controller's math
    "lipwalk_drake.model": 1,
    "lipwalk_drake.control_config": 1,
    "lipwalk_drake.scenario": 1,
    "lipwalk_drake.dynamics": 1,
    "lipwalk_drake.planar": 1,  # the same pinned terms in closed form (Python floats)
    "lipwalk_drake.control.*": 1,  # the controller's math, one concept per module (DESIGN.md)
    # floor 2: LeafSystems
    "lipwalk_drake.systems.*": 2,
    "lipwalk_drake.replay": 2,  # the replay's annotation systems
    # floor 3: the diagram
    "lipwalk_drake.diagram": 3,
    # floor 4: a run
    "lipwalk_drake.simulate": 4,
    # floor 5: what is done with runs
    "lipwalk_drake.plots": 5,
    "lipwalk_drake.outputs": 5,
    "lipwalk_drake.live": 5,  # lipwalk live: the walk in real time in Meshcat
    "lipwalk_drake.analysis.*": 5,
    # floor 6: the command line
    "lipwalk_drake.cli": 6,
    "lipwalk_drake.__main__": 6,
}
#: Floors whose modules must not import Drake.
NO_DRAKE_FLOORS = (0,)


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def package_modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(ROOT.rglob("*.py")) if "_data" not in p.parts}


def floor_of(module: str) -> int | None:
    """The module's floor from :data:`FLOORS`; None when it has none."""
    if module in FLOORS:
        return FLOORS[module]
    name = module
    while name:
        if f"{name}.*" in FLOORS:
            return FLOORS[f"{name}.*"]
        if "." not in name:
            return None
        name = name.rsplit(".", 1)[0]
    return None


def imports_of(module: str, path: Path, known: set[str]) -> list[tuple[str, int]]:
    """Every import in the file, at any depth (functions, ``if TYPE_CHECKING``): (module
    imported, line). ``from pkg import name`` counts as an import of ``pkg.name`` when that is a
    module, else of ``pkg``; relative imports are resolved against the importing module."""
    tree = ast.parse(path.read_text(), filename=str(path))
    is_pkg = path.name == "__init__.py"
    here = module if is_pkg else module.rsplit(".", 1)[0]
    found: list[tuple[str, int]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = here.split(".")
                anchor = anchor[: len(anchor) - (node.level - 1)]
                base = ".".join([*anchor, base] if base else anchor)
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                found.append((sub if sub in known else base, node.lineno))
    return found


def import_graph() -> dict[str, list[tuple[str, int]]]:
    mods = package_modules()
    known = set(mods)
    return {m: imports_of(m, p, known) for m, p in mods.items()}


def _internal(target: str, known: set[str]) -> str | None:
    """The package module an import names (``a.b.c`` of ``import a.b.c.d`` when d is no module)."""
    name = target
    while name:
        if name in known:
            return name
        if "." not in name:
            return None
        name = name.rsplit(".", 1)[0]
    return None


def test_every_module_has_a_floor():
    unknown = [m for m in package_modules() if floor_of(m) is None]
    assert not unknown, (
        f"modules without a floor: {unknown}; add each to FLOORS in tests/test_layering.py "
        "(and to docs/model.md's Layout table) with the floor it belongs to"
    )


def test_no_module_imports_from_a_floor_above_its_own():
    graph = import_graph()
    known = set(graph)
    upward: list[str] = []
    for mod, imps in graph.items():
        f = floor_of(mod)
        for target, line in imps:
            dep = _internal(target, known)
            if dep is None or dep == mod:
                continue
            fd = floor_of(dep)
            if f is not None and fd is not None and fd > f:
                upward.append(f"{mod} (floor {f}) imports {dep} (floor {fd}) at line {line}")
    assert not upward, "upward imports:\n" + "\n".join(dict.fromkeys(upward))


def test_the_layout_table_names_every_module():
    """docs/model.md's Layout table names each module (``sweep/`` for the sweep package)."""
    text = (ROOT.parent / "docs" / "model.md").read_text()
    table = text[text.index("## Layout") :]
    missing = []
    for mod, path in package_modules().items():
        parts = mod.split(".")[1:]
        if not parts or parts[0] == "systems":
            continue  # the package's __init__; systems/ is one row
        if parts[:2] == ["analysis", "sweep"]:
            name = "analysis/sweep/"
        elif path.name == "__init__.py":
            continue  # a sub-package's __init__: its modules have rows
        else:
            name = "/".join(parts) + ".py"
        if f"`{name}`" not in table and f"`{name.rsplit('/', 1)[-1]}`" not in table:
            missing.append(name)
    assert not missing, f"add to the Layout table of docs/model.md: {missing}"


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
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
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def module_edges() -> dict[str, set[str]]:
    graph = import_graph()
    known = set(graph)
    edges: dict[str, set[str]] = {}
    for mod, imps in graph.items():
        for target, _ in imps:
            dep = _internal(target, known)
            if dep is None or dep == mod:
                continue
            edges.setdefault(mod, set()).add(dep)
    return edges


def test_imports_form_no_cycle():
    cycles = _cycles(module_edges())
    assert not cycles, "import cycles (module- or function-level imports):\n" + "\n".join(
        " <-> ".join(c) for c in cycles
    )


def test_floor_zero_imports_no_drake():
    bad = []
    for mod, imps in import_graph().items():
        if floor_of(mod) in NO_DRAKE_FLOORS:
            bad += [
                f"{mod} imports {t} at line {n}"
                for t, n in imps
                if t.split(".")[0] in ("pydrake", "drake")
            ]
    assert not bad, "floor 0 is plain numpy:\n" + "\n".join(bad)


# --- the checker itself ---------------------------------------------------------------------------


def test_the_checker_finds_cycles_and_floors():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []
    assert floor_of("lipwalk_drake.systems.planner") == 2
    assert floor_of("lipwalk_drake.analysis.sweep.grid") == 5
    assert floor_of("lipwalk_drake.stepping") is None  # a new module: no floor until listed


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        ("def f():\n    from lipwalk_drake import plots\n", "lipwalk_drake.plots"),
        ("from . import sweep\n", "lipwalk_drake.analysis.sweep"),
        ("from .sweep.grid import parse_grid\n", "lipwalk_drake.analysis.sweep.grid"),
        ("import lipwalk_drake.systems.walking as w\n", "lipwalk_drake.systems.walking"),
        ("from lipwalk_drake.lip import GRAVITY\n", "lipwalk_drake.lip"),
    ],
)
def test_the_checker_reads_every_kind_of_import(tmp_path, source, expected):
    path = tmp_path / "mod.py"
    path.write_text(source)
    known = set(package_modules())
    found = [t for t, _ in imports_of("lipwalk_drake.analysis.mod", path, known)]
    assert expected in found


def test_no_module_is_over_600_lines():
    long = {
        m: n for m, p in package_modules().items() if (n := len(p.read_text().splitlines())) > 600
    }
    assert not long, f"split these by job: {long}"
