"""`afp-drake press`: a cell demo, the arm presses the roller on a part with a known force."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from afp_drake import PROJECT_ROOT
from afp_drake.cell.config import PartConfig, missing_part_message, part_stl_path
from afp_drake.cell.press_rig import make_plate
from afp_drake.cell.workpiece import PartPlacement
from afp_drake.cli.common import parse_placement
from afp_drake.errors import AfpInputError
from afp_drake.sim.press import PRESS_FORCE_TOLERANCE, build_press_demo, part_press_point, run_press


def _run_cli(args: argparse.Namespace) -> int:
    if not (np.isfinite(args.force) and args.force > 0):
        raise AfpInputError(f"--force {args.force} must be a finite force > 0 N")
    if not (np.isfinite(args.duration) and args.duration > 0):
        raise AfpInputError(f"--duration {args.duration} must be a finite time > 0 s")
    if args.part:
        part = PartConfig(stl=args.part, units=args.units)
        if not part_stl_path(part).exists():
            raise AfpInputError(missing_part_message(part, "--part"))
        press = part_press_point(
            part, args.point, args.course, parse_placement(args.placement or "auto")
        )
        part, p_WQ, n_W, t_W, part_mesh = (
            press.part,
            press.p_WQ,
            press.n_W,
            press.t_W,
            press.part_mesh,
        )
        print(press.where)
    else:
        if args.point is not None or args.course or args.placement:
            raise AfpInputError(
                "--point, --course and --placement apply to a part given with --part; the "
                "default plate is pressed at its centre"
            )
        cache = PROJECT_ROOT / "cache"
        cache.mkdir(exist_ok=True)
        part = PartConfig(
            stl=str(make_plate(cache / "plate.stl")), placement=PartPlacement(p_WP=[0.45, 0, 0.2])
        )
        p_WQ, n_W = np.array([0.45, 0.0, 0.2]), np.array([0.0, 0.0, 1.0])
        t_W = np.array([-1.0, 0.0, 0.0])
        part_mesh = None
    demo = build_press_demo(part, p_WQ, n_W, t_W, args.force, part_mesh=part_mesh)
    out = run_press(demo, args.duration)
    rtf = out["realtime_factor"]
    print(f"pressed {args.force:g} N for {args.duration:g} s (realtime factor {rtf:.2f})")
    print(f"  contact force (ContactResults): {out['contact_force_N']:.3f} N")
    print(f"  F/T sensor normal force:        {out['sensor_normal_force_N']:.3f} N")
    deviation = abs(out["contact_force_N"] - args.force) / args.force
    if deviation > PRESS_FORCE_TOLERANCE:
        print(
            f"warning: the contact force is {out['contact_force_N']:.3f} N, "
            f"{100 * deviation:.0f} % off the {args.force:g} N commanded (no contact at the "
            "point, a press still settling, or a force beyond the arm's effort limits)",
            file=sys.stderr,
        )
        return 1
    return 0


def register_cli(subparsers) -> None:
    p = subparsers.add_parser(
        "press",
        help="press the roller on a part with a known force and print the measured force",
        description=__doc__.split("\n\n")[0],
    )
    p.add_argument("--part", default="", help="part STL (default: a flat plate)")
    p.add_argument("--units", default="auto", choices=("auto", "m", "mm"))
    p.add_argument(
        "--point",
        type=float,
        nargs=3,
        default=None,
        metavar=("X", "Y", "Z"),
        help="with --part: the press point in the PART's frame (the STL's coordinates, in "
        "metres after --units), pressed at the surface point nearest it along that face's "
        "normal; default: the middle of the part's middle course",
    )
    p.add_argument(
        "--course",
        default="",
        help="with --part: press at the middle of this course (T01, … as `afp-drake paths` "
        "names them) instead of the middle course",
    )
    p.add_argument(
        "--placement",
        default="",
        metavar="auto|X,Y,Z,YAW_DEG",
        help="with --part: where the part goes in the cell, as for `afp-drake simulate` "
        "(default auto: the pose simulate would search for the part's two middle courses, or "
        "for --course)",
    )
    p.add_argument("--force", type=float, default=10.0, help="press force (N)")
    p.add_argument("--duration", type=float, default=2.0, help="simulated time (s)")
    p.set_defaults(func=_run_cli)
