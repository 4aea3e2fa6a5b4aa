"""`afp-drake blade`: write the bundled wind-turbine blade section as an STL."""

from __future__ import annotations

import argparse
from pathlib import Path

from afp_drake.paths.blade import BladeParams, write_blade_stl


def register_cli(subparsers: argparse._SubParsersAction) -> None:
    """Adds `afp-drake blade`."""
    p = subparsers.add_parser(
        "blade",
        help="write the bundled blade section as binary STL (deterministic)",
        description="Generate the lofted NACA blade section (docs/design.md §4) and write it "
        "as binary STL in metres. The same options always give the same bytes.",
    )
    p.add_argument("--out", required=True, type=Path, help="output STL file")
    defaults = BladeParams()
    p.add_argument("--root-naca", default=defaults.root_naca, help="root NACA 4-digit code")
    p.add_argument("--tip-naca", default=defaults.tip_naca, help="tip NACA 4-digit code")
    p.add_argument("--root-chord", type=float, default=defaults.root_chord, help="m")
    p.add_argument("--tip-chord", type=float, default=defaults.tip_chord, help="m")
    p.add_argument("--root-twist", type=float, default=defaults.root_twist_deg, help="deg")
    p.add_argument("--tip-twist", type=float, default=defaults.tip_twist_deg, help="deg")
    p.add_argument("--span", type=float, default=defaults.span, help="m")
    p.add_argument(
        "--points-per-section",
        type=int,
        default=defaults.points_per_section,
        help="points around each airfoil section (even)",
    )
    p.add_argument(
        "--sections",
        type=int,
        default=defaults.n_sections,
        help="sections along the span (stations span/(sections-1) apart)",
    )
    p.set_defaults(func=_run_cli)


def _run_cli(args: argparse.Namespace) -> int:
    params = BladeParams(
        root_naca=args.root_naca,
        tip_naca=args.tip_naca,
        root_chord=args.root_chord,
        tip_chord=args.tip_chord,
        root_twist_deg=args.root_twist,
        tip_twist_deg=args.tip_twist,
        span=args.span,
        points_per_section=args.points_per_section,
        n_sections=args.sections,
    )
    mesh = write_blade_stl(args.out, params)
    print(f"wrote {args.out} ({len(mesh.faces)} triangles)")
    return 0
