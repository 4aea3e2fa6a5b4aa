"""The diagram's drawing: nodes named after their systems, every connection an edge with
its own id, the same text from build to build, and the refusals."""

import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder, ConstantVectorSource, Gain

from afp_drake.errors import AfpInputError
from afp_drake.sim import graph


def small(names=("source", "gain", "adder")):
    builder = DiagramBuilder()
    src = builder.AddNamedSystem(names[0], ConstantVectorSource([1.0, 2.0]))
    gain = builder.AddNamedSystem(names[1], Gain(3.0, 2))
    add = builder.AddNamedSystem(names[2], Adder(2, 2))
    builder.Connect(src.get_output_port(), gain.get_input_port())
    builder.Connect(gain.get_output_port(), add.get_input_port(1))
    builder.Connect(src.get_output_port(), add.get_input_port(0))
    builder.ExportOutput(add.get_output_port(), "sum")
    return builder.Build()


def test_nodes_and_edges_by_name():
    dot = graph.graphviz_dot(small())
    nodes, edges = graph.dot_structure(dot)
    assert nodes == {"source", "gain", "adder"}
    assert edges == {"source:y0 -> gain:u0", "gain:y0 -> adder:u1", "source:y0 -> adder:u0"}
    for edge in edges:
        assert f'[id="{edge}"]' in dot
    assert "digraph _0" in dot and not any(f"s{k} " in dot for k in range(10))


def test_the_same_systems_and_connections_from_build_to_build():
    # (within one process Drake's ids still number the port clusters, `clusters19out`;
    # a fresh process, as `afp-drake diagram` is, numbers them alike)
    assert graph.dot_structure(graph.graphviz_dot(small())) == graph.dot_structure(
        graph.graphviz_dot(small(("source", "gain", "adder")))
    )


def test_unnamed_systems_keep_distinct_names():
    builder = DiagramBuilder()
    for _ in range(2):
        builder.AddSystem(Gain(1.0, 1))  # unnamed: Drake names them by id
    builder.AddNamedSystem("g", Gain(1.0, 1))
    nodes, _ = graph.dot_structure(graph.graphviz_dot(builder.Build()))
    assert len(nodes) == 3 and "g" in nodes


def test_edge_names_and_the_svg_structure():
    assert graph._edge_name("a", "y0", "b", "u2") == "a:y0 -> b:u2"
    svg = (
        '<g id="node1" class="node">\n<title>joint_pid</title></g>'
        '<g id="node2" class="node"> <title>nn_&amp;position</title></g>'
        '<g id="joint_pid:y0 -&gt; nn_position:u2" class="edge"><title>x</title></g>'
    )
    nodes, edges = graph.svg_structure(svg)
    assert nodes == {"joint_pid", "nn_&position"}
    assert edges == {"joint_pid:y0 -> nn_position:u2"}


def test_write_refuses_other_suffixes(tmp_path):
    with pytest.raises(AfpInputError) as e:
        graph.write_diagram(None, tmp_path / "d.png")
    assert str(e.value) == f"--out {tmp_path / 'd.png'}: give a .svg or a .dot file"


def test_a_subdiagram_is_one_node():
    inner = DiagramBuilder()
    g = inner.AddNamedSystem("inner_gain", Gain(2.0, 1))
    inner.ExportInput(g.get_input_port(), "u")
    inner.ExportOutput(g.get_output_port(), "y")
    builder = DiagramBuilder()
    sub = builder.AddNamedSystem("sub", inner.Build())
    src = builder.AddNamedSystem("source", ConstantVectorSource([1.0]))
    builder.Connect(src.get_output_port(), sub.get_input_port())
    nodes, edges = graph.dot_structure(graph.graphviz_dot(builder.Build()))
    assert "inner_gain" not in nodes and {"source"} <= nodes


def test_write_the_run_diagram_as_dot(tmp_path):
    import shutil

    from afp_drake.sim.presets import preset

    out = graph.write_diagram(preset("II", 3, "pid-nn"), tmp_path / "a" / "b" / "d.dot")
    assert out == tmp_path / "a" / "b" / "d.dot"
    nodes, edges = graph.dot_structure(out.read_text())
    assert {"joint_pid", "force_pi", "nn_position", "nn_force", "selection_mixer"} <= nodes
    assert any(e.startswith("joint_pid:") for e in edges)
    svg = tmp_path / "d.svg"
    if shutil.which("dot") is None:  # Graphviz is not a dependency: said, not a traceback
        with pytest.raises(AfpInputError, match="drawing an SVG needs Graphviz's `dot` program"):
            graph.write_diagram(preset("II", 3, "pid-nn"), svg)
    else:
        graph.write_diagram(preset("II", 3, "pid-nn"), svg)
        assert graph.svg_structure(svg.read_text())[0] == nodes
