"""`afp-drake commission`: the cell identifies its tool load, its F/T sensor's offsets, the
part's pose (by touch) and its joints' friction from its own sensors (docs/commissioning.md)."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import yaml

from afp_drake.cli.common import add_preset_arguments
from afp_drake.sim.commission import commission
from afp_drake.sim.outputs import commission_lines, jsonable
from afp_drake.sim.resolve import resolve_config


def write_commission(result, out: Path, label: str) -> dict[str, Path]:
    """DIR/identified.yaml (the `cell.identified` block a run loads with --config, and
    `controller.friction_feedforward` when the run would use the identified friction),
    DIR/commission.json (the whole report) and DIR/commission.md."""
    out.mkdir(parents=True, exist_ok=True)
    files = {
        "identified": out / "identified.yaml",
        "report": out / "commission.json",
        "markdown": out / "commission.md",
    }
    identified = {"cell": {"identified": dataclasses.asdict(result.identified)}}
    if result.friction_feedforward:  # as `simulate --commission` would lay
        identified["controller"] = {"friction_feedforward": True}
    files["identified"].write_text(
        "# What `afp-drake commission` identified; a run loads it with --config this file\n"
        + yaml.safe_dump(identified, sort_keys=False)
    )
    files["report"].write_text(json.dumps(jsonable(result.report), indent=2) + "\n")
    lines = [f"# Commissioning: {label}", "", *commission_lines(result.report)]
    files["markdown"].write_text("\n".join(lines) + "\n")
    return files


def _run_cli(args: argparse.Namespace) -> int:
    resolved = resolve_config(
        args.scenario,
        args.test,
        args.controller,
        args.config or None,
        {},
        args.set or (),
        cell=args.cell,
    )
    result = commission(resolved.config, progress=not args.quiet)
    files = write_commission(result, Path(args.out), resolved.label)
    for line in commission_lines(result.report):
        print(line)
    for kind, path in files.items():
        print(f"  {kind}: {path}")
    return 0


def register_cli(subparsers) -> None:
    p = subparsers.add_parser(
        "commission",
        help="identify the tool load, the F/T offsets, the part's pose (by touch: the roller "
        "presses on the part) and the joints' friction from the cell's own sensors; write "
        "identified.yaml for later runs",
        description=__doc__.split("\n\n")[0],
    )
    add_preset_arguments(p)
    p.add_argument(
        "--out", default="results/commission", help="output directory (default: %(default)s)"
    )
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=_run_cli)
