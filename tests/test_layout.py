"""The package's layout: subpackages, imports only downward, libsumo in one module, package data found."""

import ast
from pathlib import Path

import lavqa_sumo
from lavqa_sumo.core.resources import BUILTIN_SCENARIOS, builtin_scenario_file, data_root, paper_study_file

PACKAGE = Path(lavqa_sumo.__file__).parent
LAYERS = ["core", "ego", "risk", "sim", "decision", "scenario", "study", "console", "commands"]
"""Bottom to top: a module may import its own layer and the layers below it, never one above."""


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path) -> set[str]:
    """The lavqa_sumo modules ``path`` imports (anywhere in the file, deferred imports included)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("lavqa_sumo"))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = _module_name(path).split(".")[: -node.level if path.name != "__init__.py" else None]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.startswith("lavqa_sumo"):
                out.add(mod)
                out.update(f"{mod}.{a.name}" for a in node.names)
    return out


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in PACKAGE.rglob("*.py")}


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and parts[1] in LAYERS) else "commands"


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    return {m: {i for i in _imports(p) if i in mods and i != m} for m, p in mods.items()}


def test_the_package_has_subpackages_named_after_the_layers():
    subpackages = {p.parent.name for p in PACKAGE.glob("*/__init__.py")}
    assert set(LAYERS) - {"commands"} <= subpackages


def test_imports_point_only_downward():
    wrong = []
    for mod, deps in _graph().items():
        rank = LAYERS.index(_layer(mod))
        for dep in deps:
            if dep == "lavqa_sumo":  # the package's __init__: only __version__
                continue
            if LAYERS.index(_layer(dep)) > rank:
                wrong.append(f"{mod} -> {dep}")
    assert not wrong, wrong


def test_no_import_cycles():
    graph = _graph()
    state: dict[str, int] = {}
    cycles = []

    def visit(m, stack):
        state[m] = 1
        for d in sorted(graph.get(m, ())):
            if state.get(d) == 1:
                cycles.append(stack[stack.index(d) :] + [d])
            elif d not in state:
                visit(d, stack + [d])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    # a package's __init__ importing its own modules is not a cycle of modules
    cycles = [c for c in cycles if not any(x == c[0].rsplit(".", 1)[0] for x in c)]
    assert not cycles, cycles


def test_libsumo_is_imported_in_one_module_and_the_pure_core_has_no_edges():
    offenders = {"libsumo": [], "edge": []}
    for mod, path in _modules().items():
        tree = ast.parse(path.read_text())
        names = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        names |= {(n.module or "").split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
        if "libsumo" in names or "traci" in names:
            offenders["libsumo"].append(mod)
        if _layer(mod) in ("risk", "ego", "decision") and names & {"libsumo", "pandas", "matplotlib", "sumolib"}:
            offenders["edge"].append(mod)
    assert offenders["libsumo"] == ["lavqa_sumo.sim.sumo"]
    assert offenders["edge"] == []


def test_the_built_in_scenarios_are_found_through_the_package_data():
    root = data_root()
    for name in BUILTIN_SCENARIOS:
        assert builtin_scenario_file(name).is_file()
    assert paper_study_file().is_file()
    assert {p.name for p in root.iterdir()} >= {"networks", "routes", "experiments"}
