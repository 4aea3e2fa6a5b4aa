"""The `afp-drake` command line (SPEC §7).

Each command lives in the module that implements it; that module exposes
`register_cli(subparsers)`, which adds its sub-parser and sets `func`. This file only
collects them and turns `AfpInputError` into one clear line on stderr.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from afp_drake.errors import AfpInputError

# Modules that contribute sub-commands, in the order `--help` lists them.
COMMAND_MODULES: tuple[str, ...] = (
    "afp_drake.blade",
    "afp_drake.toolpaths",
    "afp_drake.simulate",
    "afp_drake.reproduce",
    "afp_drake.cell_demo",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="afp-drake",
        description="Hybrid force/position control (PID/PI + online NN) for AFP on an LWA 4P.",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register_cli(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        result = args.func(args)
    except AfpInputError as e:
        print(f"afp-drake {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"afp-drake {args.command}: interrupted", file=sys.stderr)
        return 130
    return int(result or 0)
