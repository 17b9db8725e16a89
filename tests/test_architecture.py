"""The shape of the code: layers point one way, no import cycles, no benchmark code in the
product, small files, and every ``__all__`` names what exists (docs/architecture.md)."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("schemas", "robot_models", "solvers", "service", "grasp_society")

# Tiers from the bottom; a module may import its own tier or any tier below it, never above.
# Within solvers: errors <- programs <- subproblems <- society.
TIERS = {
    "schemas": 0,
    "robot_models": 0,
    "solvers": 1,  # the package itself: its docstring
    "solvers.errors": 1,
    "solvers.programs": 2,
    "solvers.subproblems": 3,
    "solvers.society": 4,
    "service": 5,
    "grasp_society": 6,
}
# Side-by-side tiers that must not see each other (same rank, different worlds).
FORBIDDEN = {
    "schemas": ("robot_models", "solvers", "service", "grasp_society"),
    "robot_models": ("schemas", "solvers", "service", "grasp_society"),
    "solvers": ("schemas", "service", "grasp_society"),
}
MAX_LINES = 300


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        base = ROOT / pkg
        if not base.is_dir():
            continue
        for path in sorted(base.rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = path
    return out


MODULES = _modules()


def _resolve(module: str, node: ast.ImportFrom, is_package: bool) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join([*base, node.module] if node.module else base)


def _imports(module: str) -> set[str]:
    """Every module of ours that ``module`` imports, at any depth of its code."""
    path = MODULES[module]
    tree = ast.parse(path.read_text(), str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(module, node, path.name == "__init__.py")
            names = [target] + [f"{target}.{a.name}" for a in node.names]
        for n in names:
            # the longest prefix that is one of our modules
            parts = n.split(".")
            for k in range(len(parts), 0, -1):
                cand = ".".join(parts[:k])
                if cand in MODULES:
                    if cand != module:
                        found.add(cand)
                    break
    return found


GRAPH = {m: _imports(m) for m in MODULES}


def _tier(module: str) -> tuple[str, int]:
    best = max((t for t in TIERS if module == t or module.startswith(t + ".")), key=len)
    return best, TIERS[best]


def test_the_graph_covers_every_package() -> None:
    """The checks below see every product package and many edges (they would pass vacuously
    on an empty graph)."""
    assert {m.split(".")[0] for m in MODULES} >= {"schemas", "robot_models", "solvers", "service"}
    assert sum(len(v) for v in GRAPH.values()) > 100


def test_no_import_points_up_or_across() -> None:
    """A module imports only its own tier or those below; schemas, robot_models and solvers
    never see the worlds beside or above them."""
    bad = []
    for mod, deps in GRAPH.items():
        tier, rank = _tier(mod)
        top = mod.split(".")[0]
        for dep in deps:
            dtier, drank = _tier(dep)
            if drank > rank or dep.split(".")[0] in FORBIDDEN.get(top, ()):
                bad.append(f"{mod} ({tier}) -> {dep} ({dtier})")
    assert not bad, "upward or sideways imports:\n" + "\n".join(sorted(bad))


def test_no_import_cycles() -> None:
    """The module import graph (lazy imports inside functions included) is acyclic."""
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        stack.append(m)
        for d in sorted(GRAPH[m]):
            if state.get(d) == 1:
                cycles.append([*stack[stack.index(d) :], d])
            elif d not in state:
                visit(d, stack)
        stack.pop()
        state[m] = 2

    for m in sorted(GRAPH):
        if m not in state:
            visit(m, [])
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_the_product_never_imports_benchmark_code() -> None:
    """No product module imports from benchmarks/ or edits sys.path to reach it."""
    bad = []
    bench = {p.stem for p in (ROOT / "benchmarks").glob("*.py")}
    for mod, path in MODULES.items():
        text = path.read_text()
        tree = ast.parse(text)
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom):
                names = (
                    [a.name for a in node.names]
                    if isinstance(node, ast.Import)
                    else [node.module or ""]
                )
                if any(n.split(".")[0] in ({"benchmarks"} | bench) for n in names if n):
                    bad.append(f"{mod} imports {names}")
        if "sys.path" in text:
            bad.append(f"{mod} edits sys.path")
    assert not bad, "\n".join(bad)


def test_every_product_file_is_under_300_lines() -> None:
    """One purpose per file: the largest product file stays under 300 lines."""
    big = {
        str(p.relative_to(ROOT)): n
        for p in MODULES.values()
        if (n := len(p.read_text().splitlines())) >= MAX_LINES
    }
    assert not big, f"files of {MAX_LINES} lines or more: {big}"


def test_array_alias_has_one_home() -> None:
    """``Array = NDArray[...]`` is defined once, in robot_models/arrays.py."""
    homes = [
        str(p.relative_to(ROOT))
        for p in [
            *MODULES.values(),
            *(ROOT / "tests").glob("*.py"),
            *(ROOT / "benchmarks").glob("*.py"),
        ]
        if "\nArray = NDArray" in p.read_text()
    ]
    assert homes == ["robot_models/arrays.py"]


@pytest.mark.parametrize(
    "module", sorted(m for m, p in MODULES.items() if "__all__" in p.read_text())
)
def test_every_public_name_exists(module: str) -> None:
    """Each ``__all__`` names only things the module really has."""
    mod = importlib.import_module(module)
    missing = [n for n in mod.__all__ if not hasattr(mod, n)]
    assert not missing, f"{module}.__all__ names missing {missing}"
