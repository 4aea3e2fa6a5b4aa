"""`afp-drake diagram`: the real Drake diagram of a run, drawn (docs/diagram.svg)."""

from __future__ import annotations

import argparse

from afp_drake.cli.common import add_preset_arguments
from afp_drake.sim.graph import write_diagram
from afp_drake.sim.resolve import resolve_config


def _run_cli(args: argparse.Namespace) -> int:
    resolved = resolve_config(
        args.scenario, args.test, args.controller, None, None, args.set or (), cell=args.cell
    )
    path = write_diagram(resolved.config, args.out)
    print(f"diagram: {path}")
    return 0


def register_cli(subparsers) -> None:
    p = subparsers.add_parser(
        "diagram",
        help="draw the Drake diagram of a run (systems and connections) as SVG or DOT",
        description=__doc__.split("\n\n")[0],
    )
    add_preset_arguments(p, config=None, set_help="override one field of the preset (repeatable)")
    p.add_argument(
        "--out", default="docs/diagram.svg", help="a .svg or .dot file (default: %(default)s)"
    )
    p.set_defaults(func=_run_cli)
