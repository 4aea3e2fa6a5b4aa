"""Stage 7, cli: the `afp-drake` command line (docs/cli.md), argparse only here.

One module a command (`blade`, `paths`, `simulate`, `config`, `reproduce`, `claims`,
`sweep`, `robustness`, `ply`, `press`, `compaction-check`, `diagram`), each exposing
`register_cli(subparsers)`, which adds its sub-parser and sets `func`; `common` declares the
arguments several commands share (the preset, its layers, where many runs go). This module
collects them and turns bad input (`AfpInputError`, a bad argument, a file that cannot be
read or written) into one clear line on stderr and a non-zero exit status. Hands to the
user: the commands' outputs and exit status.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from afp_drake.errors import AfpInputError

# Modules that contribute sub-commands, in the order `--help` lists them.
COMMAND_MODULES: tuple[str, ...] = tuple(
    f"afp_drake.cli.{name}"
    for name in (
        "blade",
        "paths",
        "simulate",
        "commission",
        "config",
        "reproduce",
        "claims",
        "sweep",
        "robustness",
        "ply",
        "press",
        "compaction_check",
        "diagram",
    )
)


class _DefaultsFormatter(argparse.HelpFormatter):
    """`--help` says each option's default (where it has one worth saying)."""

    def _get_help_string(self, action):
        text = action.help or ""
        default = action.default
        if (
            action.option_strings
            and "%(default)" not in text
            and default not in (None, False, "", argparse.SUPPRESS)
            and not isinstance(default, list)
        ):
            text += " (default: %(default)s)"
        return text


class _Parser(argparse.ArgumentParser):
    """argparse, but a bad argument is one line on stderr (no usage block; `--help` has it),
    and every sub-command's `--help` shows the defaults."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", _DefaultsFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="afp-drake",
        description="Hybrid force/position control (PID/PI + online NN) for AFP on an LWA 4P.",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register_cli(subparsers)
    return parser


def _joined_negative_values(argv: list[str]) -> list[str]:
    """`--skin -z` as `--skin=-z`: argparse takes a value that starts with '-' for an
    option (and says the flag lacks its argument)."""
    out: list[str] = []
    for arg in argv:
        if out and out[-1] in NEGATIVE_VALUE_FLAGS and arg.startswith("-") and arg[1:2].isalpha():
            out[-1] = f"{out[-1]}={arg}"
        else:
            out.append(arg)
    return out


#: Flags whose value may start with '-' (`--skin -z`).
NEGATIVE_VALUE_FLAGS = ("--skin",)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(_joined_negative_values(sys.argv[1:] if argv is None else argv))
    try:
        result = args.func(args)
    except AfpInputError as e:
        print(f"afp-drake {args.command}: error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `afp-drake config show | head`: the reader has what it wanted
        # (an OSError too: caught before the clause below, which would re-raise it)
        sys.stdout = None  # nothing more to flush into the closed pipe at exit
        return 0
    except OSError as e:
        # A file the user named that cannot be read or written has a file name; any other
        # OSError is a fault of ours and keeps its traceback (so does AFP_DEBUG=1).
        if not e.filename or os.environ.get("AFP_DEBUG"):
            raise
        where = f"{e.filename}" + (f" -> {e.filename2}" if e.filename2 else "")
        what = e.strerror or type(e).__name__
        print(f"afp-drake {args.command}: error: {where}: {what}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"afp-drake {args.command}: interrupted", file=sys.stderr)
        return 130
    return int(result or 0)
