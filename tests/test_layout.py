"""The package shows its pipeline: stages import only earlier stages and no module imports
itself back, modules and functions are short, argparse lives in the CLI, the tests mirror
the stages, the docs name only paths that exist, the public API is small and lazy, and the
committed diagram is the one the code builds."""

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

import afp_drake

PACKAGE = Path(afp_drake.__file__).parent
#: The pipeline, in order; a module may import only its own stage and earlier ones.
STAGES = ("paths", "cell", "planning", "controllers", "sim", "studies", "cli")
TOP_LEVEL = {"__init__", "__main__", "errors", "interactive"}


def _modules():
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def _stage(module_name: str) -> int | None:
    parts = module_name.split(".")
    if len(parts) > 1 and parts[0] == "afp_drake" and parts[1] in STAGES:
        return STAGES.index(parts[1])
    return None


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return names


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _import_graph() -> dict[str, set[str]]:
    """Module → the package modules it imports (`from pkg import sub` imports the submodule
    `pkg.sub` where there is one, else `pkg`)."""
    modules = {_module_name(p): p for p in _modules()}
    graph = {}
    for name, path in modules.items():
        edges = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                subs = {f"{node.module}.{a.name}" for a in node.names} & modules.keys()
                edges |= subs or ({node.module} & modules.keys())
            elif isinstance(node, ast.Import):
                edges |= {a.name for a in node.names} & modules.keys()
        graph[name] = edges - {name}
    return graph


def test_no_import_cycles():
    graph, cycles = _import_graph(), []
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while not component or component[-1] != v:
                component.append(stack.pop())
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert cycles == []


def test_no_module_over_500_lines():
    long = {
        str(p.relative_to(PACKAGE)): n
        for p in _modules()
        if (n := len(p.read_text().splitlines())) > 500
    }
    assert long == {}


def test_argparse_only_in_the_cli():
    outside = [
        str(p.relative_to(PACKAGE))
        for p in _modules()
        if "argparse" in _imports(p) and p.relative_to(PACKAGE).parts[0] != "cli"
    ]
    assert outside == []


#: The only imports a function may make: a dependency heavy to import that one feature alone
#: uses (drawing the diagram, running a study on Dask), each with a comment saying so.
LAZY_IMPORTS = {"pydot", "distributed"}


def test_function_level_imports_are_heavy_single_use_ones_and_say_so():
    offences = []
    for path in _modules():
        tree, lines = ast.parse(path.read_text()), path.read_text().splitlines()
        top = {id(node) for node in tree.body}
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom) and id(node) not in top:
                module = node.module if isinstance(node, ast.ImportFrom) else node.names[0].name
                said = "#" in lines[node.lineno - 1] or "#" in lines[node.lineno - 2]
                if module.split(".")[0] not in LAZY_IMPORTS or not said:
                    offences.append(f"{path.relative_to(PACKAGE)}:{node.lineno} {module}")
    assert offences == []


def test_tests_mirror_the_stages():
    tests = PACKAGE.parent / "tests"
    for stage in STAGES:
        assert list((tests / stage).glob("test_*.py")), f"tests/{stage}/ has no tests"
    at_top = {p.name for p in tests.glob("test_*.py")}
    assert at_top <= {"test_layout.py", "test_readme.py", "test_interactive.py"}


def test_stages_import_only_earlier_stages():
    offences = []
    for path in _modules():
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        own = _stage(".".join(rel.parts))
        if own is None:
            continue
        for name in _imports(path):
            other = _stage(name)
            if other is not None and other > own:
                offences.append(f"{rel} imports {name}")
    assert offences == []


def test_at_most_six_modules_at_the_top_and_each_stage_says_what_it_does():
    top = {p.stem for p in PACKAGE.glob("*.py")}
    assert top <= TOP_LEVEL and len(top) <= 6
    for stage in STAGES:
        doc = ast.get_docstring(ast.parse((PACKAGE / stage / "__init__.py").read_text()))
        assert doc and "Hands to" in doc, f"afp_drake/{stage}/__init__.py: say what it hands on"


def test_functions_are_short():
    long = {}
    for path in _modules():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = node.end_lineno - node.lineno + 1
                limit = 80 if node.name == "build_afp_diagram" else 120
                if n > limit:
                    long[f"{path.relative_to(PACKAGE)}:{node.name}"] = n
    assert long == {}


def test_public_api_is_lazy_and_complete():
    # `import afp_drake` alone loads no Drake (the CLI's start, `--help`, stay fast).
    code = "import sys, afp_drake; print('pydrake' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    from afp_drake import AfpSimulation, build_afp_diagram, load_config, preset, save_config
    from afp_drake.sim.config import SimulationConfig

    assert callable(build_afp_diagram) and callable(AfpSimulation)
    assert isinstance(preset("I"), SimulationConfig)
    assert {"preset", "load_config", "save_config", "build_afp_diagram", "AfpSimulation"} <= set(
        afp_drake.__all__
    )
    assert load_config and save_config
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        afp_drake.nope  # noqa: B018


def test_the_repository_cites_no_document_outside_it():
    root = PACKAGE.parent
    files = [root / "README.md", *root.glob("docs/*.md"), *root.glob("notebooks/*.ipynb")]
    files += _modules()
    cited = [
        f"{f.relative_to(root)}: {word}"
        for f in files
        for word in (
            "SPEC",
            "STYLE.md",
            "../shared",
            "toolpath-notes",
            "lwa4p-parameters",
            "drake-notes",
            "the notes'",
            "The notes'",
        )
        if word in f.read_text()
    ]
    assert cited == []


#: A path of the repository named in a text (README, docs, notebooks, docstrings).
PATH_IN_TEXT = re.compile(
    r"(?<![\w/.-])(?:afp_drake|tests|docs|benchmarks|models|data|notebooks)/[\w./-]*"
)


def test_the_docs_name_only_paths_that_exist():
    root = PACKAGE.parent
    files = [root / "README.md", *root.glob("docs/*.md"), *root.glob("notebooks/*.ipynb")]
    files += [
        *_modules(),
        *root.glob("benchmarks/*.py"),
        root / "Makefile",
        root / "pyproject.toml",
    ]
    files += [p for p in root.glob("tests/**/*.py") if p.name != "test_layout.py"]
    missing = sorted(
        {
            f"{f.relative_to(root)}: {path}"
            for f in files
            for path in (m.group(0).rstrip(".-") for m in PATH_IN_TEXT.finditer(f.read_text()))
            if not (root / path).exists()
        }
    )
    assert missing == []


def test_the_readme_is_a_front_page():
    assert len((PACKAGE.parent / "README.md").read_text().splitlines()) <= 200


def test_committed_diagram_is_the_one_the_code_builds():
    from afp_drake.sim.diagram import build_afp_diagram
    from afp_drake.sim.graph import dot_structure, graphviz_dot, svg_structure
    from afp_drake.sim.presets import preset

    diagram, _ = build_afp_diagram(preset("II", 3, "pid-nn"))  # `afp-drake diagram`'s default
    built = dot_structure(graphviz_dot(diagram))
    committed = svg_structure((PACKAGE.parent / "docs" / "diagram.svg").read_text())
    assert len(built[0]) > 20 and len(built[1]) > 40  # the parser found the graph
    assert committed[0] == built[0], "systems differ: run `afp-drake diagram`"
    assert committed[1] == built[1], "connections differ: run `afp-drake diagram`"
