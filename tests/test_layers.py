"""The import structure of growshell: no cycles, imports only down the layers of docs/DESIGN.md,
no private names taken from another module.

Every module under ``src/growshell`` is read with :mod:`ast` (not imported); its imports are
those at module level and inside functions and classes (``import growshell.x``, ``from
growshell.x import y``, relative imports, ``importlib.import_module("growshell.x")`` with a
literal name).  ``from growshell.x import y`` is an import of the module ``growshell.x.y`` where
that is a module, else of ``growshell.x``.  The layers are the ``layers`` block of
docs/DESIGN.md, bottom first; an entry names a module or package relative to ``growshell``
(``growshell`` itself: the package's ``__init__``) and holds every module under it, the
longest entry deciding (so ``fem`` holds ``fem.solver`` and any ``fem.*`` subpackage).

``python tests/test_layers.py`` prints the module graph and the layer of each module.
"""

from __future__ import annotations

import ast
import re
import sys
from dataclasses import dataclass
from functools import cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "src" / "growshell"
DESIGN = ROOT / "docs" / "DESIGN.md"
PACKAGE = "growshell"


@dataclass(frozen=True)
class Import:
    """One import statement's target: ``source`` imports ``target`` (both dotted module names)
    at ``path:line``, taking ``names`` from it (empty for ``import x``)."""

    source: str
    target: str
    path: Path
    line: int
    names: tuple[str, ...] = ()

    @property
    def where(self) -> str:
        return f"{self.path.relative_to(ROOT)}:{self.line}"


def short(module: str) -> str:
    """``growshell.fem.solver`` -> ``fem.solver``; the package itself stays ``growshell``."""
    return module[len(PACKAGE) + 1:] if module.startswith(PACKAGE + ".") else module


@cache
def modules() -> dict[str, Path]:
    """Every module of the package: dotted name -> file (a package is its ``__init__.py``)."""
    found = {}
    for path in sorted(SOURCE.rglob("*.py")):
        parts = list(path.relative_to(SOURCE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        found[".".join(parts)] = path
    return found


def known_module(name: str) -> str | None:
    """``name`` or its longest prefix that is a module of the package."""
    mods = modules()
    while name and name not in mods:
        name = name.rpartition(".")[0]
    return name or None


def _absolute(module: str, node: ast.ImportFrom) -> str:
    """The module a ``from ... import`` names, relative imports resolved against ``module``."""
    if not node.level:
        return node.module or ""
    package = module if modules()[module].name == "__init__.py" else module.rpartition(".")[0]
    base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports_of(module: str) -> list[Import]:
    path = modules()[module]
    found = []

    def add(name: str, line: int, names: tuple[str, ...] = ()) -> None:
        if name == PACKAGE or name.startswith(PACKAGE + "."):
            target = known_module(name)
            if target is not None:
                found.append(Import(module, target, path, line, names))

    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name, node.lineno)
        elif isinstance(node, ast.ImportFrom):
            base = _absolute(module, node)
            for alias in node.names:
                submodule = f"{base}.{alias.name}"
                if submodule in modules():
                    add(submodule, node.lineno)
                else:
                    add(base, node.lineno, (alias.name,))
        elif (isinstance(node, ast.Call) and isinstance(node.func, (ast.Attribute, ast.Name))
              and getattr(node.func, "attr", getattr(node.func, "id", None)) == "import_module"
              and node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            add(node.args[0].value, node.lineno)
    return found


@cache
def imports() -> tuple[Import, ...]:
    """Every intra-package import of every module (a module's imports of itself left out)."""
    return tuple(imp for module in modules() for imp in _imports_of(module) if imp.target != module)


def graph() -> dict[str, set[str]]:
    out = {module: set() for module in modules()}
    for imp in imports():
        out[imp.source].add(imp.target)
    return out


# ------------------------------------------------------------------------------------------ cycles
def strongly_connected(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative), sorted."""
    index, low, on_stack, stack, found = {}, {}, set(), [], []
    for start in sorted(edges):
        if start in index:
            continue
        work = [(start, iter(sorted(edges[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(edges[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return sorted(found)


def a_cycle(component: list[str], edges: dict[str, set[str]]) -> list[str]:
    """One closed path through the first module of ``component`` (first and last the same)."""
    start, members = component[0], set(component)
    parents, queue = {start: None}, [start]
    for node in queue:  # breadth first: the shortest way back to start
        for child in sorted(edges[node] & members):
            if child == start:
                path = [node]
                while parents[path[-1]] is not None:
                    path.append(parents[path[-1]])
                return [*reversed(path), start]
            if child not in parents:
                parents[child] = node
                queue.append(child)
    raise AssertionError(f"no cycle through {start}")  # pragma: no cover - a component has one


def describe_cycle(cycle: list[str]) -> str:
    steps = []
    for a, b in zip(cycle, cycle[1:]):
        where = sorted({imp.where for imp in imports() if imp.source == a and imp.target == b})
        steps.append(f"{short(a)} -> {short(b)} ({', '.join(where)})")
    return "; ".join(steps)


def test_no_import_cycles():
    edges = graph()
    cycles = [f"{', '.join(short(m) for m in c)}: {describe_cycle(a_cycle(c, edges))}"
              for c in strongly_connected(edges)]
    assert not cycles, "import cycles:\n  " + "\n  ".join(cycles)


# ------------------------------------------------------------------------------------------ layers
def layers() -> list[list[str]]:
    """The layers of docs/DESIGN.md, bottom first: per layer its entries (``# ...`` comments dropped)."""
    blocks = re.findall(r"^```layers\n(.*?)^```", DESIGN.read_text(encoding="utf-8"), re.S | re.M)
    assert len(blocks) == 1, f"{DESIGN}: expected one ```layers block, found {len(blocks)}"
    out = [line.split("#", 1)[0].split() for line in blocks[0].splitlines()]
    return [entries for entries in out if entries]


def entry_module(entry: str) -> str:
    return PACKAGE if entry == PACKAGE else f"{PACKAGE}.{entry}"


def layer_of() -> dict[str, int]:
    """Module -> index of its layer (the layer of the longest entry holding it)."""
    entries = {}
    for k, layer in enumerate(layers()):
        for entry in layer:
            assert entry not in entries, f"{DESIGN}: {entry!r} is in two layers"
            entries[entry_module(entry)] = k
    out = {}
    for module in modules():
        holders = [e for e in entries if module == e or (e != PACKAGE and module.startswith(e + "."))]
        if holders:
            out[module] = entries[max(holders, key=len)]
    return out


def test_every_module_is_in_one_layer_and_every_entry_names_modules():
    found = layer_of()
    missing = sorted(short(m) for m in modules() if m not in found)
    assert not missing, f"modules in no layer of the ```layers block of {DESIGN.name}: {', '.join(missing)}"
    empty = [e for layer in layers() for e in layer
             if not any(m == entry_module(e) or m.startswith(entry_module(e) + ".") for m in modules())]
    assert not empty, f"layers naming no module: {', '.join(empty)}"


def test_imports_go_down_the_layers():
    level, names = layer_of(), [" ".join(layer) for layer in layers()]

    def layer(module: str) -> str:
        return f"{short(module)} (layer {level[module]}: {names[level[module]]})"

    upward = dict.fromkeys(f"{imp.where}: {layer(imp.source)} imports {layer(imp.target)}" for imp in imports()
                           if imp.source in level and imp.target in level and level[imp.target] > level[imp.source])
    assert not upward, "imports against the layer order of docs/DESIGN.md:\n  " + "\n  ".join(upward)


# ----------------------------------------------------------------------------------- private names
def test_no_private_names_imported_from_another_module():
    private = [f"{imp.where}: {short(imp.source)} imports {name} from {short(imp.target)}"
               for imp in imports() for name in imp.names
               if name.startswith("_") and not (name.startswith("__") and name.endswith("__"))]
    assert not private, "private names imported across modules:\n  " + "\n  ".join(private)


# -------------------------------------------------------------------------------- the scan itself
def test_the_scan_sees_imports_at_every_depth():
    """Module level, inside functions and ``if TYPE_CHECKING``, relative, and submodules taken by name."""
    by_source = {}
    for imp in imports():
        by_source.setdefault(imp.source, set()).add(imp.target)
    assert "growshell.cli.main" in by_source["growshell.__main__"]           # from growshell.cli.main import main
    assert "growshell.case" in by_source["growshell.api"]                     # under TYPE_CHECKING and in functions
    assert "growshell.fem" in by_source["growshell.api"]                      # from growshell import fem (a function's)
    assert "growshell.plot.figures" in by_source["growshell.plot"]            # the package's __init__
    components = strongly_connected({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}})
    assert components == [["a", "b", "c"]]
    assert a_cycle(["a", "b", "c"], {"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]


if __name__ == "__main__":  # pragma: no cover - the module graph, for a reader
    level = layer_of()
    names = [" ".join(layer) for layer in layers()]
    for module, targets in sorted(graph().items()):
        where = names[level[module]] if module in level else "NO LAYER"
        print(f"{short(module):40s} [{where}] -> {' '.join(sorted(short(t) for t in targets))}")
    for component in strongly_connected(graph()):
        print("cycle:", describe_cycle(a_cycle(component, graph())))
    sys.exit(0)
