"""The modules import only downward: every module of the model library (fmus/common), the FMU
adapters (fmus/) and the orchestration has a layer (LAYERS); the import graph, read from the
sources with `ast`, must have no cycle and no import of a higher layer; nothing but the entry
script imports the command line; and no function imports a project module (or a third-party
one that DEFERRED does not list with its reason)."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

from orchestration.paths import LIBRARY_DIR, PROJECT_ROOT

# The layer of every module; a module may import modules of its own layer or below.
LAYERS = {
    # The model library: plain Python, no FMI.
    "auvmslib": 0, "auvmslib.parameters": 0, "auvmslib.signals": 0, "auvmslib.fuzzy": 0,
    "auvmslib.spd5": 0, "auvmslib.noise": 0,
    "auvmslib.dynamics": 1, "auvmslib.dynamics_reference": 1, "auvmslib.trajectory": 1,
    "auvmslib.plant": 2, "auvmslib.control": 2,
    "auvmslib.controllers": 3, "auvmslib.tuning": 3,
    "auvmslib.interface": 4, "auvmslib.closed_loop": 4, "auvmslib.linear_analysis": 4,
    "auvmslib.factories": 5,
    # The FMI glue, bundled with the library into every FMU.
    "auvmsfmi": 6, "auvmsfmi.slave": 6,
    "auvmsfmi.controller_slave": 7,
    # The FMU adapters (pythonfmu imports each by its file name).
    "AuvmsPlant": 8, "TaskTrajectory": 8, "RsiflcController": 8, "CflcController": 8,
    "SmcController": 8, "PidController": 8,
    # The orchestration. Ground floor: paths, errors, atomic writes, the environment.
    "orchestration": 10, "orchestration.paths": 10, "orchestration.errors": 10,
    "orchestration.atomic": 10, "orchestration.bootstrap": 10,
    "orchestration.interrupt": 10, "orchestration.scratch": 10, "orchestration.workers": 10,
    # SSP systems: format, results; reader; master and builder.
    "orchestration.ssp": 11, "orchestration.ssp.format": 11, "orchestration.ssp.results": 11,
    "orchestration.ssp.archive": 11,
    "orchestration.ssp.reader": 12, "orchestration.ssp.stepper": 12,
    "orchestration.ssp.master": 13, "orchestration.ssp.builder": 13,
    "orchestration.native_codegen": 14, "orchestration.native_build": 14,
    "orchestration.build": 14, "orchestration.systems": 14,
    "orchestration.metrics": 15, "orchestration.conditions": 15,
    "orchestration.claims": 16, "orchestration.figures": 16, "orchestration.report": 16,
    "orchestration.regression": 16,
    "orchestration.in_process": 16,
    "orchestration.runs": 17, "orchestration.sweep": 17, "orchestration.reference": 17,
    "orchestration.sweep_exec": 18,
    "orchestration.sweep_report": 19,
    "orchestration.bench": 20,                 # an entry script of its own
    "orchestration.cli": 21,
    "orchestration.run": 22,                   # the entry script of the command line
}
CLI, CLI_ENTRY = "orchestration.cli", "orchestration.run"
# Third-party modules a function may import, and why it must wait.
DEFERRED = {"distributed": "2 s and 30 MB to import, needed only for a sweep on a cluster",
            "numpy": "the model library's conveniences returning arrays (analysis, tests) "
                     "import it; the FMUs run without it (tests/test_fmu_portability.py)"}


def module_files() -> dict[str, Path]:
    """Module name -> source file of every module of fmus/ and orchestration/."""
    files = {}
    for path in sorted((PROJECT_ROOT / "orchestration").rglob("*.py")):
        files[_module_name(path.relative_to(PROJECT_ROOT))] = path
    for path in sorted((PROJECT_ROOT / "fmus").rglob("*.py")):
        if path.is_relative_to(LIBRARY_DIR):
            files[_module_name(path.relative_to(LIBRARY_DIR))] = path
        else:
            files[path.stem] = path
    return files


def _module_name(relative: Path) -> str:
    parts = list(relative.with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(name: str, source: str, known) -> list[tuple[str, int, bool]]:
    """(imported project module, line, inside a function or class) of every import in the
    module `name`; a name that is not a project module (third party) is kept as it is."""
    tree = ast.parse(source)
    package = name if _is_package(name, known) else name.rpartition(".")[0]
    found = []

    def visit(node, nested: bool):
        for child in ast.iter_child_nodes(node):
            inner = nested or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                 ast.Lambda, ast.ClassDef))
            if isinstance(child, ast.Import):  # names a module exactly
                found.extend((a.name, child.lineno, inner) for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    anchor = package.split(".")[:len(package.split(".")) - child.level + 1]
                    base = ".".join(anchor + ([base] if base else []))
                for alias in child.names:
                    target = f"{base}.{alias.name}"
                    found.append((target if target in known else _known_prefix(base, known),
                                  child.lineno, inner))
            visit(child, inner)
    visit(tree, False)
    return found


def _is_package(name: str, known) -> bool:
    return any(other.startswith(name + ".") for other in known)


def _known_prefix(name: str, known) -> str:
    parts = name.split(".")
    for end in range(len(parts), 0, -1):
        if ".".join(parts[:end]) in known:
            return ".".join(parts[:end])
    return name


def problems(graph: dict[str, list[tuple[str, int, bool]]], layers: dict[str, int]) -> list[str]:
    """Every breach of the rules (module docstring) in `graph`: module -> its imports."""
    tops = {name.split(".")[0] for name in layers}
    found = []
    for module, edges in graph.items():
        for target, line, nested in edges:
            where = f"{module} (line {line})"
            if target.split(".")[0] not in tops:
                if nested and target.split(".")[0] not in DEFERRED:
                    found.append(f"{where} imports {target} inside a function: import it at "
                                 "the top (or list it in DEFERRED with the reason)")
                continue
            if target not in layers:
                found.append(f"{where} imports {target}, a project module with no layer")
                continue
            if nested:
                found.append(f"{where} imports the project module {target} inside a function")
            if layers[target] > layers[module]:
                found.append(f"{where} imports {target}, a higher layer "
                             f"({layers[target]} > {layers[module]})")
            if target == CLI and module != CLI_ENTRY:
                found.append(f"{where} imports the command line {CLI}: only {CLI_ENTRY} may")
    found += [f"import cycle: {' -> '.join(cycle)}" for cycle in cycles(graph)]
    return found


def cycles(graph: dict[str, list[tuple[str, int, bool]]]) -> list[list[str]]:
    """One cycle (a -> ... -> a) through each strongly connected group of modules."""
    edges = {m: sorted({t for t, _, _ in e if t in graph and t != m}) for m, e in graph.items()}
    state, stack, found = {}, [], []

    def visit(module):
        state[module] = "open"
        stack.append(module)
        for target in edges[module]:
            if state.get(target) == "open":
                found.append(stack[stack.index(target):] + [target])
            elif target not in state:
                visit(target)
        stack.pop()
        state[module] = "done"
    for module in sorted(edges):
        if module not in state:
            visit(module)
    return found


def project_graph() -> dict[str, list[tuple[str, int, bool]]]:
    files = module_files()
    return {name: imports(name, path.read_text(encoding="utf-8"), files)
            for name, path in files.items()}


def test_every_module_has_a_layer():
    files = module_files()
    assert sorted(set(files) - set(LAYERS)) == [], "add these modules to LAYERS"
    assert sorted(set(LAYERS) - set(files)) == [], "remove these from LAYERS"


def test_modules_import_only_downward_without_cycles():
    assert problems(project_graph(), LAYERS) == []


def test_the_library_and_the_adapters_import_no_orchestration():
    graph = project_graph()
    for module, edges in graph.items():
        if LAYERS[module] < LAYERS["orchestration"]:
            assert not [t for t, _, _ in edges if t.startswith("orchestration")], module


# -- the checker itself ------------------------------------------------------------------
SYNTHETIC_LAYERS = {"orchestration": 0, "orchestration.a": 1, "orchestration.b": 1,
                    "orchestration.cli": 2, "orchestration.run": 3}


def synthetic(**sources: str) -> dict[str, list[tuple[str, int, bool]]]:
    names = {f"orchestration.{name}" if name != "orchestration" else name: text
             for name, text in sources.items()}
    return {name: imports(name, text, SYNTHETIC_LAYERS) for name, text in names.items()}


@pytest.mark.parametrize("sources, expected", [
    ({"a": "from orchestration import b\n", "b": "import orchestration.a\n"},
     "import cycle: orchestration.a -> orchestration.b -> orchestration.a"),
    ({"a": "from . import b\n", "b": "from .a import thing\n"},
     "import cycle: orchestration.a -> orchestration.b -> orchestration.a"),
    ({"a": "from orchestration.cli import main\n"},
     "orchestration.a (line 1) imports orchestration.cli, a higher layer (2 > 1)"),
    ({"a": "", "run": "", "cli": "", "orchestration": "from orchestration import cli\n"},
     "orchestration (line 1) imports the command line orchestration.cli: only "
     "orchestration.run may"),
    ({"a": "def f():\n    from orchestration import b\n"},
     "orchestration.a (line 2) imports the project module orchestration.b inside a function"),
    ({"a": "def f():\n    import matplotlib\n"},
     "orchestration.a (line 2) imports matplotlib inside a function"),
    ({"a": "import orchestration.nothing\n"},
     "orchestration.a (line 1) imports orchestration.nothing, a project module with no layer"),
])
def test_the_checker_finds_each_breach(sources, expected):
    found = problems(synthetic(**sources), SYNTHETIC_LAYERS)
    assert any(line.startswith(expected) for line in found), found


def test_the_checker_accepts_downward_imports_and_deferred_packages():
    graph = synthetic(a="import orchestration\n", b="from orchestration import a\n"
                      "def f():\n    from distributed import Client\n",
                      cli="from orchestration import a, b\n",
                      run="if __name__ == '__main__':\n    from orchestration.cli import main\n")
    assert problems(graph, SYNTHETIC_LAYERS) == []
