"""`afp-drake simulate`: one run of a scenario, test and controller, or of a part."""

import argparse
import sys
from pathlib import Path

import numpy as np

from afp_drake.cli.common import add_preset_arguments, add_skin_argument, parse_placement
from afp_drake.errors import AfpInputError
from afp_drake.paths.toolpaths import plan_lines
from afp_drake.sim.config import PART_SCENARIO
from afp_drake.sim.outputs import format_summary
from afp_drake.sim.resolve import resolve_config
from afp_drake.sim.scenario import part_plan
from afp_drake.sim.simulation import run_simulation


def resolve_from_args(args: argparse.Namespace):
    """The run's configuration from `simulate`'s arguments (afp_drake.sim.resolve)."""

    flags, names = {}, {}

    def flag(key, value, name):
        flags[key], names[key] = value, name

    scenario = args.scenario
    if getattr(args, "part", None):
        if scenario not in (None, PART_SCENARIO):
            raise AfpInputError(
                f"--part {args.part} with --scenario {scenario}: the paper's scenarios run on "
                "the bundled blade; a part's run is --part alone (or --scenario part)"
            )
        scenario = PART_SCENARIO
        flag("cell.part.stl", args.part, "--part")
    if getattr(args, "units", None):
        flag("cell.part.units", args.units, "--units")
    if getattr(args, "courses", None) is not None:
        names_ = [c.strip() for c in args.courses.split(",") if c.strip()]
        if not names_:
            raise AfpInputError(
                f"--courses {args.courses!r}: give course names, e.g. T03,T07, or all"
            )
        flag("scenario.courses", names_, "--courses")
    if getattr(args, "placement", None):
        placement = parse_placement(args.placement)
        if placement is None:
            flag("cell.part.placement.auto", True, "--placement")
        else:
            flag("cell.part.placement.p_WP", placement.p_WP, "--placement")
            flag("cell.part.placement.rpy_WP_deg", placement.rpy_WP_deg, "--placement")
            flag("cell.part.placement.auto", False, "--placement")
    if getattr(args, "force", None) is not None:
        flag("controller.f_d", args.force, "--force")
    if getattr(args, "feed", None) is not None:
        flag("trajectory.feed_rate", args.feed, "--feed")
    if getattr(args, "skip_unreachable", False):
        flag("scenario.skip_unreachable", True, "--skip-unreachable")
    if getattr(args, "skin", None):
        flag("scenario.toolpaths.skin", args.skin, "--skin")
    if getattr(args, "commission", False):
        flag("commission.enabled", True, "--commission")
    if args.duration is not None:
        if not (np.isfinite(args.duration) and args.duration >= 0):
            raise AfpInputError(
                f"--duration {args.duration} must be a finite number of seconds ≥ 0 "
                "(0: the approach and one pass of the courses)"
            )
        flags["scenario.duration"] = args.duration
    resolved = resolve_config(
        scenario,
        args.test,
        args.controller,
        args.config or None,
        flags,
        args.set or (),
        names,
        cell=args.cell,
    )
    if resolved.config.scenario.name != PART_SCENARIO:
        for name in ("placement", "units", "skip_unreachable", "skin"):
            if getattr(args, name, None):
                raise AfpInputError(
                    f"--{name.replace('_', '-')} is for a part's run (--part PART.stl); the "
                    "paper's scenarios keep the bundled blade where it is"
                )
    return resolved


#: The exit status of a run that measured nothing it claims (afp_drake.sim.sanity).
EXIT_MEASURED_NOTHING = 3


def _run_cli(args: argparse.Namespace) -> int:
    resolved = resolve_from_args(args)
    for line in resolved.conflicts:
        print(f"afp-drake simulate: note: {line}", file=sys.stderr)
    if resolved.config.scenario.name == PART_SCENARIO and not args.quiet:
        for line in plan_lines(part_plan(resolved.config)[1]):  # the side laid, repairs, holes
            print(f"afp-drake simulate: {line}", file=sys.stderr)
    out = Path(args.out)
    result = run_simulation(
        resolved.config,
        out,
        replay=not args.no_replay,
        progress=not args.quiet,
        resolved=resolved,
    )
    print(format_summary(result.summary))
    for kind, path in result.files.items():
        print(f"  {kind}: {path}")
    for line in result.summary.get("warnings", []):
        print(f"afp-drake simulate: warning: {line}", file=sys.stderr)
    if result.summary.get("measured") is False and not args.allow_empty:
        print(
            "afp-drake simulate: the run measured nothing it claims (its files are written); "
            "--allow-empty exits 0 all the same",
            file=sys.stderr,
        )
        return EXIT_MEASURED_NOTHING
    return 0


def register_cli(subparsers) -> None:
    p = subparsers.add_parser(
        "simulate",
        help="simulate one scenario/test/controller and write log, summary, figures, replay",
        description="Simulate the AFP cell under the hybrid controller (docs/design.md §5–7).",
    )
    add_preset_arguments(p)
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        help="simulated time (s); 0: the approach and one pass of the courses (the "
        "presets'); longer than one pass runs the courses again until then (at most 600 s); "
        "default: the preset's or the --config file's",
    )
    p.add_argument(
        "--out", default="results/simulate", help="output directory (default: %(default)s)"
    )
    part = p.add_argument_group(
        "your own part",
        "Lay tow on any STL: its courses are planned as `afp-drake paths` plans them "
        "(scenario.toolpaths), the part placed in the cell, the chosen courses laid one "
        "after another in their order (approach, lay-down, course, unload, lift-off, "
        "transfer) under the same controller, with the same metrics, figures and replay.",
    )
    part.add_argument("--part", metavar="PART.stl", help="the part (sets cell.part.stl)")
    part.add_argument(
        "--units",
        choices=("auto", "m", "mm"),
        default=None,
        help="the STL's units (auto: mm if the largest extent exceeds 20); default auto",
    )
    part.add_argument(
        "--courses",
        metavar="T03,T07|all",
        help="the courses to lay, named as `afp-drake paths` names them, or all; default: the "
        "two middle courses",
    )
    part.add_argument(
        "--placement",
        metavar="auto|X,Y,Z,YAW_DEG",
        help="auto (the default for a part): search a pose in front of the robot where the "
        "courses can be laid (reach with the tool normal to the surface, joint margin, no "
        "arm-part collision), print it and save it in config.yaml; or the part frame's "
        "origin in world (m) and its turn about z (deg)",
    )
    part.add_argument("--force", type=float, help="desired contact force f_d (N); default 10")
    part.add_argument("--feed", type=float, help="feed rate (m/s); default 0.01")
    add_skin_argument(part, default=None)
    part.add_argument(
        "--skip-unreachable",
        action="store_true",
        help="lay the courses that can be laid and list the others in the summary, instead "
        "of stopping with one line per course that cannot",
    )
    p.add_argument(
        "--allow-empty",
        action="store_true",
        help="exit 0 even when the run measured nothing it claims (no contact phase, a "
        "negative contact force, non-finite results: exit 3 otherwise); the warnings stay",
    )
    p.add_argument(
        "--commission",
        action="store_true",
        help="commission the cell first (tool load, F/T offsets, the part's pose by touch, "
        "joint friction, from its own sensors, as `afp-drake commission`) and lay with what "
        "it found, the courses planned on the registered part; the summary reports the "
        "identified values and their errors (sets commission.enabled)",
    )
    p.add_argument("--no-replay", action="store_true", help="do not write replay.html")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_run_cli)
