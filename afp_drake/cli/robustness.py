"""`afp-drake robustness`: how each controller degrades under what a real cell does to it."""

from __future__ import annotations

import argparse
from pathlib import Path

from afp_drake.cli.common import add_executor_arguments, add_preset_arguments
from afp_drake.studies.robustness import (
    CASES,
    DEFAULT_CONTROLLERS,
    STUDY_DURATION_S,
    bar_lines,
    parse_cases,
    parse_controllers,
    robustness,
)


def _run_cli(args: argparse.Namespace) -> int:
    result = robustness(
        args.out,
        scenario=args.scenario,
        test=args.test,
        controllers=parse_controllers(args.controllers),
        cases=parse_cases(args.cases),
        sets=args.set or (),
        duration=args.duration,
        workers=args.workers,
        scheduler=args.scheduler,
        allow_empty=args.allow_empty,
        cell=args.cell,
    )
    failed = [r for r in result.rows if r["error"]]
    print(
        f"robustness: {len(result.rows)} runs ({result.ran} run now, "
        f"{result.wall_time_s / 60:.1f} min wall), {len(failed)} failed"
    )
    for line in bar_lines(result.rows):
        print(f"  {line[2:]}")
    for name in ("robustness.csv", "robustness.md", "robustness.png"):
        print(f"  {name[11:]}: {Path(args.out) / name}")
    return 1 if failed else 0


def register_cli(subparsers) -> None:
    p = subparsers.add_parser(
        "robustness",
        help="the standard disturbance cases for several controllers on Dask; "
        "robustness.csv/.md/.png",
        description=__doc__.split("\n\n")[0],
    )
    add_preset_arguments(
        p, controller=False, config=None, set_help="override every run (repeatable)"
    )
    p.add_argument(
        "--controllers",
        default=",".join(DEFAULT_CONTROLLERS),
        help="comma-separated controller presets",
    )
    p.add_argument(
        "--cases",
        default=None,
        help=f"comma-separated cases of the standard set (default: all: {', '.join(CASES)})",
    )
    p.add_argument(
        "--duration",
        type=float,
        default=STUDY_DURATION_S,
        help="simulated s per run (0: the approach and one whole pass)",
    )
    p.add_argument("--out", required=True, help="the study's folder")
    add_executor_arguments(p)
    p.add_argument(
        "--allow-empty",
        action="store_true",
        help="keep a run that measured nothing it claims (no contact phase, …) as a row; "
        "without it such a run is a failed row",
    )
    p.set_defaults(func=_run_cli)
