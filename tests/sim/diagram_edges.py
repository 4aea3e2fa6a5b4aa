"""A built diagram's connections by name, for the wiring tests."""


def edges(diagram) -> dict[tuple[str, str], tuple[str, str]]:
    """(system, input port) → (system, output port) of every connection in `diagram`."""
    out = {}
    for (sink, i), (source, o) in diagram.connection_map().items():
        out[(sink.get_name(), sink.get_input_port(i).get_name())] = (
            source.get_name(),
            source.get_output_port(o).get_name(),
        )
    return out


def feeds(connections, system: str) -> dict[str, tuple[str, str]]:
    """input port → (system, output port) of everything feeding `system`."""
    return {port: src for (sink, port), src in connections.items() if sink == system}
