"""`afp-drake ply`: lay every course of a ply, each its own run, and judge the ply as laid:
gaps and overlaps, fibre angle, steering, start and end, compaction (docs/ply.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from afp_drake import DATA_DIR
from afp_drake.cli.common import (
    add_cell_argument,
    add_controller_argument,
    add_executor_arguments,
    parse_placement,
)
from afp_drake.sim.resolve import resolve_config
from afp_drake.studies.ply import lay_ply


def _run_cli(args: argparse.Namespace) -> int:
    flags: dict[str, object] = {"cell.part.stl": args.part or str(DATA_DIR / "blade_section.stl")}
    names = {"cell.part.stl": "--part"}
    placement = parse_placement(args.placement)
    if placement is None:
        flags["cell.part.placement.auto"] = True
    else:
        flags["cell.part.placement.p_WP"] = placement.p_WP
        flags["cell.part.placement.rpy_WP_deg"] = placement.rpy_WP_deg
        flags["cell.part.placement.auto"] = False
    for key in (
        "cell.part.placement.p_WP",
        "cell.part.placement.rpy_WP_deg",
        "cell.part.placement.auto",
    ):
        names[key] = "--placement"
    resolved = resolve_config(
        "part", 1, args.controller, args.config or None, flags, args.set or (), names, args.cell
    )
    result = lay_ply(
        args.out,
        resolved.config,
        courses=args.courses,
        workers=args.workers,
        scheduler=args.scheduler,
        chained=args.chained,
    )
    v = result.verdict
    print(
        f"ply of {resolved.label}: {v['courses_laid']} of {v['courses_asked']} courses laid "
        f"({v['courses_unreachable']} unreachable, {v['courses_failed']} failed) in "
        f"{result.wall_time_s / 60:.1f} min wall, {result.cpu_time_s / 60:.1f} min of runs' CPU"
    )
    print(
        f"  pairs within gap/overlap tolerance: {v['pairs_pass']} of {v['pairs']}; start/end "
        f"within tolerance: {v['start_end_pass']}; compacted: {v['compaction_pass']}"
    )
    for name in ("ply.md", "ply.csv", "ply_pairs.csv", "ply_map.png", "compaction.png", "ply.html"):
        print(f"  {name}: {Path(args.out) / name}")
    return 1 if v["courses_failed"] else 0


def register_cli(subparsers) -> None:
    p = subparsers.add_parser(
        "ply",
        help="lay a whole ply (every course its own run) and judge it: gaps, overlaps, "
        "compaction; ply.md/.csv, ply_map.png",
        description=__doc__.split("\n\n")[0],
    )
    # a ply lays a part's own courses: the preset is always the part's (no --scenario/--test)
    add_controller_argument(p)
    p.add_argument(
        "--config", default="", help="a YAML file: the fields it sets override the preset"
    )
    add_cell_argument(p)
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override one field of every course's run, YAML-typed (repeatable): "
        "--set ply.gap_tolerance=0.5e-3",
    )
    p.add_argument(
        "--part",
        metavar="PART.stl",
        default=None,
        help="the part (default: the bundled blade, whose ply has 41 courses T01-T41)",
    )
    p.add_argument(
        "--courses",
        default="all",
        help="the courses laid: all (default), names and ranges, e.g. T01-T05,T09",
    )
    p.add_argument(
        "--placement",
        default="auto",
        help="auto (default): the placement search over every course asked for; or "
        "X,Y,Z,YAW_DEG (m, degrees)",
    )
    p.add_argument(
        "--chained",
        action="store_true",
        help="lay the courses in sequence, each starting from the nets' weights the one "
        "before ended with (as a cell runs); one course at a time",
    )
    p.add_argument("--out", required=True, help="the ply's folder")
    add_executor_arguments(p)
    p.set_defaults(func=_run_cli)
