"""The architecture, read off the source: layers point down, no module cycles, no private names shared, no torch in games.

games <- mcts <- training <- selfplay: each layer imports only from those before it. Imports are found
by walking each module's whole AST (module level and inside functions); `importlib.import_module("...")`
calls and "module:attr" registry strings count as imports; imports under `if TYPE_CHECKING:` do not
(annotations only, never run). `from package import name` counts as importing `package.name` where that
is a module. Importing `a.b.c` runs `a/__init__` and `a/b/__init__` too, but those package
initialisers are not edges of the graph: a package re-exporting its modules is not a cycle.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("games", "mcts", "training", "selfplay")  # each may import only from those before it
TEST_KITS = {"games/testing.py", "games/batched/testing.py"}  # conformance suites for users and tests
# Function-level imports of project modules that remain, each for a reason other than dodging a cycle
# (docs/DESIGN.md, "Imports"): "file": {"module", ...}. Registry strings ("module:attr") are not counted here.
LAZY_IMPORTS_ALLOWED: dict[str, set[str]] = {
    # `selfplay bench NAME` imports every benchmark module to build its parser: this one's torch (via the
    # thread pin) would add ~2 s to every `selfplay bench` start, so it is imported where the benchmark runs.
    "selfplay/bench/move_error.py": {"training.threads"},
}


def modules(packages: tuple[str, ...] = LAYERS) -> list[Path]:
    """Every .py file of the given top-level folders."""
    return sorted(p for pkg in packages for p in (ROOT / pkg).rglob("*.py"))


def module_name(path: Path) -> str:
    """'games/batched/checkers.py' -> 'games.batched.checkers'; a package's __init__ -> the package."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def project_modules() -> set[str]:
    """The dotted names of every module and package of the four layers."""
    return {module_name(p) for p in modules()}


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    """ids of the nodes inside `if TYPE_CHECKING:` blocks."""
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and getattr(node.test, "id", getattr(node.test, "attr", "")) == "TYPE_CHECKING":
            for child in node.body:
                skip.update(id(n) for n in ast.walk(child))
    return skip


def imported_modules(tree: ast.AST, here: str, is_package: bool = False) -> list[tuple[int, str, bool]]:
    """(line, dotted module, inside a function) of every import in the tree, relative imports resolved.

    For `from a.b import c` both 'a.b' and 'a.b.c' are listed; `module_edges` keeps 'a.b.c' where it is a
    module (and then not 'a.b': importing a submodule is not importing its package's names).
    """
    found: list[tuple[int, str, bool]] = []
    skip = _type_checking_nodes(tree)
    in_function: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
            in_function.update(id(n) for n in ast.walk(node) if n is not node)
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        lazy = id(node) in in_function
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name, lazy) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = here.split(".") if is_package else here.split(".")[:-1]
                anchor = anchor[: len(anchor) - (node.level - 1)]
                base = ".".join([*anchor, base]) if base else ".".join(anchor)
            found.append((node.lineno, base, lazy))
            found += [(node.lineno, f"{base}.{alias.name}", lazy) for alias in node.names]
        elif (
            isinstance(node, ast.Call)
            and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            found.append((node.lineno, node.args[0].value, lazy))
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            head = node.value.split(":")[0]  # lazy registry entries: "package.module:Name"
            if ":" in node.value and head.split(".")[0] in LAYERS and head.count(".") >= 1 and " " not in head:
                found.append((node.lineno, head, lazy))
    return found


def layer_of(module: str) -> int | None:
    """The layer index of a dotted module name, None for third-party and the standard library."""
    top = module.split(".")[0]
    return LAYERS.index(top) if top in LAYERS else None


def module_edges() -> dict[str, dict[str, int]]:
    """{module: {imported project module: line}} over the four layers (packages' __init__ included as nodes)."""
    known = project_modules()
    graph: dict[str, dict[str, int]] = {}
    for path in modules():
        here = module_name(path)
        edges = graph.setdefault(here, {})
        tree = ast.parse(path.read_text())
        found = imported_modules(tree, here, path.name == "__init__.py")
        submodules = {(line, t.rpartition(".")[0]) for line, t, _ in found if t in known}
        for line, target, _ in found:
            if target in known and target != here and (line, target) not in submodules:
                edges.setdefault(target, line)
    return graph


def find_cycles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """Every strongly connected component of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, {}):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def upward_imports() -> list[str]:
    """'file:line imports module' for every import of a higher layer."""
    bad = []
    for path in modules(LAYERS[:-1]):
        here = module_name(path)
        mine = layer_of(here)
        for line, target, _ in imported_modules(ast.parse(path.read_text()), here, path.name == "__init__.py"):
            theirs = layer_of(target)
            if theirs is not None and theirs > mine:  # type: ignore[operator]
                bad.append(f"{path.relative_to(ROOT)}:{line} imports {target}")
    return sorted(set(bad))


def test_no_module_imports_a_higher_layer() -> None:
    """games, mcts and training import nothing above them, at module level or inside functions."""
    assert upward_imports() == []


def test_no_import_cycle_among_modules() -> None:
    """The module graph of all four layers (inside a layer too, function-level imports counted) has no cycle."""
    assert find_cycles(module_edges()) == []


def test_the_cycle_finder_finds_a_cycle_and_ignores_type_checking_imports() -> None:
    """A planted two-module cycle is reported; the same edge under `if TYPE_CHECKING:` is not an edge."""
    graph = {"games.a": {"games.b": 1}, "games.b": {"games.c": 1}, "games.c": {"games.a": 3}, "games.d": {}}
    assert find_cycles(graph) == [["games.a", "games.b", "games.c"]]
    src = "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from games.a import X\nimport games.b\n"
    assert [m for _, m, _ in imported_modules(ast.parse(src), "games.c")] == [
        "typing",
        "typing.TYPE_CHECKING",
        "games.b",
    ]


def test_the_checker_sees_imports_inside_functions() -> None:
    """The walk is not fooled by a lazy import (the way training/ once reached selfplay/)."""
    tree = ast.parse("def f():\n    from selfplay.arena import store\n    importlib.import_module('selfplay.cli')\n")
    targets = [(m, lazy) for _, m, lazy in imported_modules(tree, "training.td.loop")]
    assert targets == [("selfplay.arena", True), ("selfplay.arena.store", True), ("selfplay.cli", True)]
    assert layer_of("selfplay.arena") > layer_of("training.td")  # type: ignore[operator]


def lazy_project_imports() -> list[str]:
    """'file:line module' for every import of a project module inside a function, beyond the allowed few."""
    known = project_modules()
    bad = []
    for path in modules():
        rel = path.relative_to(ROOT).as_posix()
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            for inner in ast.walk(node):
                if isinstance(inner, ast.Import):
                    names = [a.name for a in inner.names]
                elif isinstance(inner, ast.ImportFrom) and not inner.level:
                    names = [inner.module or ""]
                else:
                    continue
                for name in names:
                    if name in known and name not in LAZY_IMPORTS_ALLOWED.get(rel, set()):
                        bad.append(f"{rel}:{inner.lineno} {name}")
    return sorted(set(bad))


def test_no_function_level_import_of_a_project_module() -> None:
    """Project modules are imported at the top of a module, where the reader sees them (DESIGN.md, "Imports")."""
    assert lazy_project_imports() == []


def torch_in_games() -> list[str]:
    """'file:line' of every import of torch under games/ (the engines are pure Python and numpy)."""
    bad = []
    for path in modules(("games",)):
        for line, target, _ in imported_modules(ast.parse(path.read_text()), module_name(path)):
            if target.split(".")[0] == "torch":
                bad.append(f"{path.relative_to(ROOT)}:{line}")
    return bad


def test_games_never_import_torch() -> None:
    """games/ imports no torch, at any level: an engine runs where only numpy is installed."""
    assert torch_in_games() == []


def private_imports(folders: tuple[str, ...] = (*LAYERS, "benchmarks", "tools", "tests")) -> list[str]:
    """'file:line name' for every `_private` name taken from another project module (by from-import or attribute)."""
    bad = []
    for path in modules(tuple(f for f in folders if (ROOT / f).is_dir())):
        here = module_name(path)
        tree = ast.parse(path.read_text())
        aliases: dict[str, str] = {}  # local name -> a project module imported whole
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and layer_of(node.module) is not None:
                for alias in node.names:
                    if alias.name.startswith("_") and not alias.name.startswith("__"):
                        bad.append(f"{path.relative_to(ROOT)}:{node.lineno} from {node.module} import {alias.name}")
                    aliases[alias.asname or alias.name] = f"{node.module}.{alias.name}"
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if layer_of(alias.name) is not None:
                        aliases[alias.asname or alias.name.split(".")[0]] = alias.name
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Attribute)
                and isinstance(node.value, ast.Name)
                and node.value.id in aliases
                and node.attr.startswith("_")
                and not node.attr.startswith("__")
                and aliases[node.value.id] != here
            ):
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.value.id}.{node.attr}")
    return bad


def test_no_private_name_is_imported_from_another_module() -> None:
    """Modules, benchmarks and tests share only public names: a `_name` stays inside the module that defines it."""
    assert private_imports() == []


def test_production_code_does_not_import_the_test_kit() -> None:
    """games.testing is for tests and for users checking their own engines, not for the platform's code."""
    bad = []
    for path in modules():
        rel = path.relative_to(ROOT).as_posix()
        if rel in TEST_KITS:
            continue
        for line, target, _ in imported_modules(ast.parse(path.read_text()), module_name(path)):
            if target in ("games.testing", "games.batched.testing"):
                bad.append(f"{rel}:{line} imports {target}")
    assert bad == []


def test_a_games_package_imports_no_other_game() -> None:
    """games/backgammon, games/checkers and games/tictactoe each import only the shared contract and themselves."""
    packages = {p.parent.name for p in (ROOT / "games").glob("*/__init__.py")} - {"batched"}
    assert {"backgammon", "checkers", "tictactoe"} <= packages
    bad = []
    for game in packages:
        for path in modules((f"games/{game}",)):
            for line, target, _ in imported_modules(ast.parse(path.read_text()), module_name(path)):
                parts = target.split(".")
                if len(parts) > 1 and parts[0] == "games" and parts[1] in packages and parts[1] != game:
                    bad.append(f"{path.relative_to(ROOT)}:{line} imports {target}")
    assert bad == []


@pytest.mark.parametrize("layer", LAYERS)
def test_every_layer_has_modules(layer: str) -> None:
    """The walk covers each package (a renamed folder would silently pass the checks)."""
    assert len(modules((layer,))) >= 3
