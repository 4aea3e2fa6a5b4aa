"""`afp-drake diagram`: the real Drake diagram of a run, drawn (docs/diagram.svg).

    afp-drake diagram --out docs/diagram.svg [--scenario II --test 3 --controller pid-nn]

Drake's `GetGraphvizString` names every system by a process-dependent id (`s1195`);
`graphviz_dot` renames each node after its system (`joint_pid`, `log_state`, …) so that
the drawing is the same from run to run and can be compared with the code: the node
titles and edge ids of the SVG that Graphviz writes are exactly the systems and the
connections (an edge's id, `joint_pid:y0 -> nn_position:u2`, is output port 0 to input port 2).
Rendering needs Graphviz's `dot` program (`apt-get install graphviz`); `--out FILE.dot`
writes the graph without it.
"""

from __future__ import annotations

import html
import re
from pathlib import Path

from afp_drake.errors import AfpInputError
from afp_drake.sim.diagram import build_afp_diagram

_NODE = re.compile(r"^(s\d+) \[shape=none.*?^>\];", re.S | re.M)
_EDGE = re.compile(
    r'^"?([\w.]+)"?:([uy]\d+)(?::[nsew])? -> "?([\w.]+)"?:([uy]\d+)(?::[nsew])?(?= \[|$)', re.M
)


def graphviz_dot(diagram) -> str:
    """The diagram's Graphviz text (one level deep), nodes named after their systems."""
    dot = diagram.GetGraphvizString(max_depth=1)
    names: dict[str, str] = {}
    for m in _NODE.finditer(dot):
        name = re.search(r"^name=([^\n<]+)$", m.group(0), re.M)
        kind = re.search(r"<B>([^<]+)</B>", m.group(0))
        names[m.group(1)] = name.group(1) if name else f"{kind.group(1)}_{m.group(1)}"
    if len(set(names.values())) != len(names):
        raise AfpInputError("two systems of the diagram share a name; name every system")
    dot = re.sub(
        r"\b(s\d+)\b",
        lambda m: f'"{names[m.group(1)]}"' if m.group(1) in names else m.group(0),
        dot,
    )
    # Graphviz drops the port from an edge's SVG title: give each edge its own id.
    dot = _EDGE.sub(lambda m: f'{m.group(0)} [id="{_edge_name(*m.groups())}"]', dot)
    return re.sub(r"(digraph _|cluster)\d+", r"\g<1>0", dot)


def _edge_name(a: str, pa: str, b: str, pb: str) -> str:
    return f"{a}:{pa} -> {b}:{pb}"


def dot_structure(dot: str) -> tuple[set[str], set[str]]:
    """(systems, connections) of a `graphviz_dot` text; a connection reads
    `source:yK -> destination:uK`."""
    nodes = set(re.findall(r'^"([\w.]+)" \[shape=none', dot, re.M))
    edges = {_edge_name(*m) for m in _EDGE.findall(dot)}
    return nodes, edges


def svg_structure(svg: str) -> tuple[set[str], set[str]]:
    """(systems, connections) of the SVG Graphviz rendered from a `graphviz_dot` text."""
    nodes = {html.unescape(t) for t in re.findall(r'class="node">\s*<title>(.*?)</title>', svg)}
    edges = {html.unescape(i) for i in re.findall(r'<g id="([^"]*)" class="edge">', svg)}
    return nodes, edges


def render_svg(dot: str) -> str:
    """SVG text from Graphviz's `dot` (through pydot)."""
    import pydot  # heavy to import: only drawing an SVG needs it (and Graphviz)

    (graph,) = pydot.graph_from_dot_data(dot)
    try:
        return graph.create_svg().decode()
    except FileNotFoundError as e:
        raise AfpInputError(
            "drawing an SVG needs Graphviz's `dot` program, which is not installed "
            "(apt-get install graphviz); or give --out FILE.dot for the graph text"
        ) from e


def write_diagram(config, out: str | Path) -> Path:
    """Builds the run's diagram for `config` and writes it to `out` (.svg or .dot)."""

    out = Path(out)
    if out.suffix not in (".svg", ".dot"):
        raise AfpInputError(f"--out {out}: give a .svg or a .dot file")
    diagram, _ = build_afp_diagram(config)
    dot = graphviz_dot(diagram)
    text = render_svg(dot) if out.suffix == ".svg" else dot
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    return out
