"""The package shows its pipeline: stages import only earlier stages, the public API is
small and lazy, functions are short, and the committed diagram is the one the code builds."""

import ast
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
