"""`afp-drake paths`: AFP tool paths (courses) from a part STL."""

from __future__ import annotations

import argparse
from pathlib import Path

from afp_drake.cli.common import add_skin_argument
from afp_drake.errors import AfpInputError
from afp_drake.paths.mesh_io import UNITS
from afp_drake.paths.toolpaths import (
    METHODS,
    SKINS,
    ToolpathParams,
    plan_courses,
    plan_lines,
    write_plan,
)


def register_cli(subparsers: argparse._SubParsersAction) -> None:
    """Adds `afp-drake paths`."""
    defaults = ToolpathParams()
    p = subparsers.add_parser(
        "paths",
        help="AFP tool paths (courses) from a part STL",
        description="Cut the part's layup skin into courses one tow width apart and write "
        "DIR/T01.txt … (x y z nx ny nz per line, metres, part frame) and DIR/paths.json "
        "(per-course quality and the mesh repair report).",
    )
    p.add_argument("part", type=Path, help="part mesh (STL)")
    p.add_argument("--out", required=True, type=Path, help="output directory")
    p.add_argument(
        "--spacing", type=float, default=defaults.spacing, help="tow width / course spacing, m"
    )
    p.add_argument(
        "--n-max", type=int, default=defaults.n_max, help="each course has fewer points than this"
    )
    p.add_argument(
        "--method",
        choices=METHODS,
        default=defaults.method,
        help="slice: plane slicing, any mesh; vertices: the paper's rows of STL vertices",
    )
    p.add_argument("--units", choices=UNITS, default="auto", help="units of the STL")
    p.add_argument(
        "--max-tilt",
        type=float,
        default=defaults.max_tilt_deg,
        help="deg: lay only faces whose normal is this close to the tool direction",
    )
    add_skin_argument(p)
    p.set_defaults(func=_run_cli)


def _run_cli(args: argparse.Namespace) -> int:
    params = ToolpathParams(
        spacing=args.spacing,
        n_max=args.n_max,
        method=args.method,
        max_tilt_deg=args.max_tilt,
        approach=SKINS[args.skin],
    )
    plan = plan_courses(args.part, params, units=args.units)
    if not plan.courses:
        dropped = plan.summary["dropped"]
        why = f"; {len(dropped)} cut pieces dropped, e.g. {dropped[0]['reason']}" if dropped else ""
        raise AfpInputError(
            f"{args.part}: no course could be laid on the {plan.summary['skin']['faces']} faces "
            f"within {params.max_tilt_deg:g} deg of the tool direction{why}"
        )
    index = write_plan(plan, args.out)
    lengths = [c.length for c in plan.courses]
    print(
        f"wrote {len(plan.courses)} courses ({min(lengths):.3f}-{max(lengths):.3f} m, "
        f"{max(c.n_points for c in plan.courses)} points max) and {index}"
    )
    for line in plan_lines(plan):
        print(line)
    return 0
